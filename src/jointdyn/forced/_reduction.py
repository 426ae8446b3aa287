"""A Ritz basis for the forced response of a large structure: stuck modes, static joint and load responses.

``x = T r`` with the columns of ``T`` spanning

- the lowest ``n_modes`` modes of the stuck structure (``K_s phi = omega^2 M phi``),
- the static responses ``K_s^-1 b_j`` to a unit force in every joint, and
- the static responses ``K_s^-1 F`` to every load,

mass-orthonormalised (``T^T M T = I``, dependent directions dropped). The
reduced structure has ``T^T M T``, ``T^T K T``, ``T^T C T`` and the
connection rows ``b_j^T T``, the same joints. Because the static responses
to joint forces and loads are in the basis, the Galerkin solution
reproduces the full model's quasi-static response to any joint forces and
any load (the residual flexibility of the modes left out); the dynamics of
the kept modes are exact. What is lost is the inertia of the modes above
the ``n_modes``-th, which matters only when the forcing or its harmonics
reach their frequencies.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from jointdyn.structure import Structure


def ritz_basis(structure: Structure, loads: np.ndarray, n_modes: int) -> np.ndarray:
    """The basis ``T`` of the module docstring, shape (n_dof, m).

    Parameters
    ----------
    structure : Structure
    loads : ndarray, shape (n_loads, n_dof)
        Force amplitude vectors (force).
    n_modes : int
        Stuck modes kept, >= 1.

    Raises
    ------
    ValueError
        If the stuck stiffness is not positive definite (a rigid-body mode).
    """
    n = structure.n_dof
    stiffness = structure.stuck_stiffness()
    _, shapes = scipy.linalg.eigh(stiffness, structure.mass, subset_by_index=[0, min(n_modes, n) - 1])
    try:
        factor = scipy.linalg.cho_factor(stiffness)
    except np.linalg.LinAlgError:
        raise ValueError("`n_modes` needs a positive definite stuck stiffness (no rigid-body mode)") from None
    right = np.vstack([structure.connections.reshape(-1, n), np.asarray(loads, dtype=float).reshape(-1, n)]).T
    static = scipy.linalg.cho_solve(factor, right)
    columns = np.column_stack([shapes, static])
    norms = np.linalg.norm(columns, axis=0)
    columns = columns[:, norms > 0.0] / norms[norms > 0.0]
    # with L^T columns = U S V^T, columns V S^-1 is mass-orthonormal; dependent directions are dropped
    _, singular, vt = np.linalg.svd(np.linalg.cholesky(structure.mass).T @ columns, full_matrices=False)
    keep = singular > 1e-10 * singular[0]
    return columns @ (vt[keep].T / singular[keep])


def reduce_structure(structure: Structure, basis: np.ndarray) -> Structure:
    """The Galerkin projection of `structure` on the columns of `basis` (DOFs ``r1, r2, ...``)."""

    def project(matrix):
        reduced = basis.T @ matrix @ basis
        return 0.5 * (reduced + reduced.T)

    names = tuple(f"r{i + 1}" for i in range(basis.shape[1]))
    return Structure(mass=project(structure.mass), stiffness=project(structure.stiffness),
                     damping=project(structure.damping), joints=structure.joints,
                     connections=structure.connections @ basis, dof_names=names,
                     name=f"{structure.name} (Ritz basis of {basis.shape[1]})".strip())
