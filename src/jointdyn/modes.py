"""Eigenmodes of the linear(ised) structure: the modal layer every method uses.

With mass-normalised shapes ``u_i`` (``u_i^T M u_i = 1``) of a stiffness
``K`` (``K u_i = lambda_i M u_i``, ``lambda_i = omega_i^2``):

- the modal coordinates are ``y_i = u_i^T M x``, and the release
  ``y_i0 = u_i^T M x0``;
- joint ``j`` takes part in mode ``i`` with ``phi_ij = b_j @ u_i``
  (:func:`participation`): mode ``i`` alone stretches it by ``phi_ij y_i``;
- the *modal SDF* of mode ``i`` (:func:`modal_structure`) is the single-DOF
  structure ``y'' + c_i y' + k_i y = -sum_j phi_ij f_j(phi_ij y)`` with
  ``k_i = u_i^T K_o u_i`` (joints excluded) and ``c_i = u_i^T C u_i``
  (NOTES.md §2, §4);
- repeated (or close) frequencies make the shapes non-unique; a cluster's
  basis is chosen by the release (:func:`align_repeated`).

The *stuck* structure (every joint a linear spring of its stuck stiffness,
``K_s = K + sum_j k_j b_j b_j^T``) gives the reference periods:
:func:`stuck_modes`, :func:`lowest_stuck_period`, :func:`default_t_end`.

Modes are numbered from 1 in labels and arguments across the package
("mode 1" is the lowest frequency); arrays of modes are indexed from 0.
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn import _lazy
from jointdyn.structure import Structure

#: Eigenvalues closer than this (relative) form one repeated-frequency cluster.
DEGENERACY_TOLERANCE = 1e-6

#: Periods of the lowest stuck mode in the default time span (:func:`default_t_end`).
DEFAULT_PERIODS = 30

# |phi_ij| below this fraction of |b_j| |u_i| counts as no participation (round-off of a zero)
_PARTICIPATION_CUTOFF = 1e-12

# Stuck eigenvalues below this fraction of the largest count as rigid-body modes.
_RIGID_TOLERANCE = 1e-12


def fix_signs(shapes: np.ndarray) -> np.ndarray:
    """Flip each column so its largest-magnitude entry is positive.

    Among entries equal in magnitude up to round-off (e.g. ``[1, -1]/sqrt 2``)
    the first one decides, so the choice does not flicker between passes.
    """
    shapes = np.array(shapes, dtype=float)
    for column in shapes.T:
        magnitude = np.abs(column)
        lead = int(np.argmax(magnitude >= (1.0 - 1e-8) * magnitude.max()))
        if column[lead] < 0.0:
            column *= -1.0
    return shapes


def eigenmodes(stiffness: np.ndarray, mass: np.ndarray, n_modes: int | None = None):
    """Lowest eigenpairs of ``K u = lambda M u``, mass-normalised and sign-fixed.

    Parameters
    ----------
    stiffness, mass : ndarray, shape (n_dof, n_dof)
        Symmetric stiffness (force/length) and positive definite mass (mass).
    n_modes : int or None
        How many of the lowest modes; None for all.

    Returns
    -------
    eigenvalues : ndarray, shape (n_modes,)
        ``omega^2`` (1/time^2), increasing.
    shapes : ndarray, shape (n_dof, n_modes)
        ``U`` with ``U^T M U = I``, each column's largest entry positive.
    """
    n = mass.shape[0]
    count = n if n_modes is None else n_modes
    stiffness = 0.5 * (stiffness + stiffness.T)
    eigenvalues, shapes = _lazy.linalg().eigh(stiffness, mass, subset_by_index=[0, count - 1])
    return eigenvalues, fix_signs(shapes)


def eigenmodes_near(stiffness: np.ndarray, mass: np.ndarray, guess: np.ndarray):
    """The lowest eigenpairs of ``K u = lambda M u`` approximated from nearby shapes, or None.

    One step of block inverse iteration with Rayleigh-Ritz: the Ritz pairs of
    ``span(U, K^-1 M U)``, ``U`` = `guess`, M-orthonormalised by two passes of
    Gram-Schmidt (the two blocks are nearly parallel once ``U`` is close:
    forming their Gram matrix would lose the digits). Each Ritz vector's
    error is that of `guess` times ``lambda_i / lambda_(c+1)``; the cost is
    one Cholesky factorisation and a few products, against a full reduction
    of ``K`` for :func:`eigenmodes`. For iterations whose stiffness changes
    little between passes (the modal linearisation); the caller confirms
    the converged result with :func:`eigenmodes`.

    Parameters
    ----------
    stiffness, mass : ndarray, shape (n_dof, n_dof)
        Symmetric positive definite stiffness and mass.
    guess : ndarray, shape (n_dof, n_modes)
        Mass-orthonormal shapes near the wanted ones.

    Returns
    -------
    (eigenvalues, shapes) as :func:`eigenmodes`, or None if ``K`` is not
    positive definite or the subspace lost rank.
    """
    linalg = _lazy.linalg()
    count = guess.shape[1]
    try:
        factor = linalg.cho_factor(0.5 * (stiffness + stiffness.T))
    except np.linalg.LinAlgError:
        return None

    def orthonormal(previous, block):
        for _ in range(2):
            for basis in previous:
                block = block - basis @ (basis.T @ (mass @ block))
        weights, vectors = np.linalg.eigh(block.T @ mass @ block)
        keep = weights > 1e-14 * max(float(weights[-1]), np.finfo(float).tiny)
        return block @ (vectors[:, keep] / np.sqrt(weights[keep]))

    first = orthonormal([], guess)
    second = orthonormal([first], linalg.cho_solve(factor, mass @ first))
    basis = np.hstack([first, second])
    if basis.shape[1] < count:
        return None
    ritz, rotation = np.linalg.eigh(basis.T @ stiffness @ basis)
    return ritz[:count], fix_signs(basis @ rotation[:, :count])


def stuck_modes(structure, n_modes: int | None = None):
    """:func:`eigenmodes` of the stuck structure ``(K_s, M)`` (every joint stuck).

    Returns ``(eigenvalues, shapes)``: ``omega^2`` (1/time^2) increasing and
    mass-normalised shapes, shape (n_dof, n_modes).
    """
    return eigenmodes(structure.stuck_stiffness(), structure.mass, n_modes)


def stuck_eigenvalues(structure) -> np.ndarray:
    """All ``omega^2`` of the stuck structure (1/time^2), increasing; round-off negatives set to 0."""
    if structure.n_dof == 1:  # k / m, without importing scipy.linalg
        return np.maximum(structure.stuck_stiffness()[0] / structure.mass[0, 0], 0.0)
    values = _lazy.linalg().eigvalsh(structure.stuck_stiffness(), structure.mass)
    return np.maximum(values, 0.0)


def lowest_stuck_period(structure) -> float:
    """Period of the lowest elastic mode of the stuck structure (time).

    Rigid-body modes (``omega^2`` below 1e-12 of the largest) are skipped.

    Raises
    ------
    ValueError
        If the stuck structure has no elastic mode (no stiffness at all).
    """
    values = stuck_eigenvalues(structure)
    top = float(values[-1])
    elastic = values[values > _RIGID_TOLERANCE * top] if top > 0.0 else values[:0]
    if elastic.size == 0:
        raise ValueError("the structure with its joints stuck has no elastic mode (no stiffness), so it has no "
                         "period to set a time span by; give `t_end`")
    return 2.0 * math.pi / math.sqrt(float(elastic[0]))


def default_t_end(structure, periods: int = DEFAULT_PERIODS) -> float:
    """``periods`` periods of the lowest elastic stuck mode (time): the default time span.

    Raises ValueError as :func:`lowest_stuck_period`.
    """
    return float(periods * lowest_stuck_period(structure))


def clusters(eigenvalues: np.ndarray, tolerance: float = DEGENERACY_TOLERANCE) -> list[tuple[int, int]]:
    """Index ranges ``(start, stop)`` of (nearly) repeated eigenvalues.

    Walking up the increasing `eigenvalues`, an eigenvalue joins the cluster
    of the first one of the cluster, ``eigenvalues[start]``, while
    ``|lambda - lambda_start| <= tolerance |lambda|`` (relative gap, -); so a
    cluster's spread is below `tolerance` whatever the spacing inside it.
    """
    n = len(eigenvalues)
    ranges = []
    start = 0
    while start < n:
        stop = start + 1
        while stop < n and abs(eigenvalues[stop] - eigenvalues[start]) <= tolerance * max(
                abs(eigenvalues[stop]), np.finfo(float).tiny):
            stop += 1
        ranges.append((start, stop))
        start = stop
    return ranges


def align_repeated(eigenvalues: np.ndarray, shapes: np.ndarray, mass: np.ndarray, x0: np.ndarray,
                   tolerance: float = DEGENERACY_TOLERANCE) -> np.ndarray:
    """Choose the basis of each repeated-frequency cluster by the release.

    Within a cluster of (nearly) equal eigenvalues (:func:`clusters` with
    relative gap `tolerance`, by default :data:`DEGENERACY_TOLERANCE`, e.g.
    the two bending directions of a symmetric truss) any rotation of the
    shapes is an eigenbasis, and the modal decoupling would depend on that
    arbitrary choice. The first shape of the cluster is put along the
    release's component in the cluster, ``Q Q^T M x0`` (so the others are
    not excited: ``y_i0 = 0``), the rest completed orthonormally (in ``M``)
    by a QR factorisation; signs fixed as in :func:`eigenmodes`. Clusters
    the release does not excite are left as they are. The result depends on
    the cluster only through its subspace ``span(Q)`` and on `x0`, except
    for the unexcited shapes.
    """
    shapes = np.array(shapes, dtype=float)
    for start, stop in clusters(eigenvalues, tolerance):
        if stop - start > 1:
            block = shapes[:, start:stop]
            coefficients = block.T @ mass @ x0
            norm = np.linalg.norm(coefficients)
            if norm > 0.0:
                basis = np.column_stack([coefficients / norm, np.eye(stop - start)])
                rotation, _ = np.linalg.qr(basis)
                rotation = rotation[:, : stop - start]
                if rotation[:, 0] @ coefficients < 0:
                    rotation[:, 0] *= -1.0
                shapes[:, start:stop] = block @ rotation
    return fix_signs(shapes)


def participation(structure, shapes: np.ndarray) -> np.ndarray:
    """``phi_ij = b_j @ u_i``, shape (n_joints, n_modes) (1/sqrt(mass)); round-off zeros set to 0."""
    b = structure.connections
    phi = b @ shapes
    scale = np.linalg.norm(b, axis=1)[:, None] * np.linalg.norm(shapes, axis=0)[None, :]
    phi[np.abs(phi) <= _PARTICIPATION_CUTOFF * scale] = 0.0
    return phi


def modal_structure(structure, shape: np.ndarray, name: str = ""):
    """The modal SDF of mode `shape` (unit modal mass), a single-DOF :class:`~jointdyn.structure.Structure`.

    ``k_i = u^T K_o u`` (joints excluded), ``c_i = u^T C u``, and every joint
    with ``phi_ij != 0`` connected with factor ``phi_ij``.

    Parameters
    ----------
    structure : Structure
    shape : ndarray, shape (n_dof,)
        Mass-normalised mode shape.
    name : str
    """
    shape = np.asarray(shape, dtype=float)
    phi = participation(structure, shape[:, None])[:, 0]
    keep = [j for j in range(structure.n_joints) if phi[j] != 0.0]
    return Structure(
        mass=[[1.0]],
        stiffness=[[max(float(shape @ structure.stiffness @ shape), 0.0)]],
        damping=[[max(float(shape @ structure.damping @ shape), 0.0)]],
        joints=tuple(structure.joints[j] for j in keep),
        connections=phi[keep].reshape(len(keep), 1),
        dof_names=("y",),
        name=name,
    )


def modal_release(shapes: np.ndarray, mass: np.ndarray, initial_displacement) -> np.ndarray:
    """``y_0 = U^T M x0``, the modal coordinates of the release, shape (n_modes,)."""
    return shapes.T @ mass @ np.asarray(initial_displacement, dtype=float)
