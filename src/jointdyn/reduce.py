"""Craig-Bampton reduction of a sparse FE model, keeping the joint DOFs.

The DOFs split into boundary DOFs ``b`` (every DOF a joint connects, and
the DOFs the user names) and interior DOFs ``i``. The reduced coordinates
are the boundary displacements and the amplitudes ``q`` of the lowest
fixed-interface modes (Craig and Bampton, AIAA J. 6 (1968) 1313)::

    [x_b]   [ I    0  ] [x_b]         Psi = -K_ii^-1 K_ib   (static constraint modes)
    [x_i] = [ Psi  Phi] [ q ] = T y,  K_ii Phi = M_ii Phi Omega^2,  Phi^T M_ii Phi = I

    M_r = T^T M T,  C_r = T^T C T,
    K_r = [[K_bb + K_bi Psi, 0], [0, Omega^2]]

Joints act on boundary DOFs only, so their connection vectors are those of
the full model restricted to ``b`` (zero on ``q``), exactly. The reduced
model is a normal dense :class:`~jointdyn.structure.Structure`, so every
method applies to it. The full model stays sparse: one sparse ``L D L^T``
factorisation of ``K_ii`` gives both ``Psi`` and, as the shift-invert
operator at ``sigma = 0``, the modes from :func:`scipy.sparse.linalg.eigsh`.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from jointdyn import _validate
from jointdyn.fe.dof_map import DofMap
from jointdyn.fe.matrices import FEMatrices
from jointdyn.joints.base import Joint
from jointdyn.results.reduction import Reduction, ReductionCheck
from jointdyn.structure import Structure

#: Interior eigenproblems up to this size are solved dense (all modes available).
DENSE_LIMIT = 400
#: Most fixed-interface modes a frequency cut-off may select (sparse eigen-solves grow with the count).
MAX_CUTOFF_MODES = 1000
#: A pivot of ``K_ii`` below this times its diagonal entry means the interior is not held.
MECHANISM_TOLERANCE = 1e-10


class ReductionError(ValueError):
    """The model cannot be reduced as asked; the message says why."""


def _connections(connections, n_joints: int, n: int) -> sparse.csr_matrix:
    if connections is None:
        if n_joints:
            raise ValueError("`connections` must be given with `joints`")
        return sparse.csr_matrix((0, n))
    matrix = sparse.csr_matrix(connections, dtype=float) if sparse.issparse(connections) else \
        sparse.csr_matrix(_validate.finite_array("connections", connections).reshape(n_joints, -1))
    if matrix.shape != (n_joints, n):
        raise ValueError(f"`connections` must have shape (n_joints, n_dof) = ({n_joints}, {n}), got {matrix.shape}")
    if not np.all(np.isfinite(matrix.data)):
        raise ValueError("`connections` must contain only finite numbers")
    return matrix


def _keep_rows(keep, dof_map: DofMap) -> list[int]:
    rows = []
    for item in keep:
        if isinstance(item, str):
            rows.append(dof_map.find(item))
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= item < dof_map.n_dof:
                raise ValueError(f"`keep`: DOF row {item} is outside [0, {dof_map.n_dof - 1}]")
            rows.append(int(item))
        else:
            raise TypeError(f"`keep` entries must be DOF labels ('node 12 z') or rows (int), got {item!r}")
    return rows


class _InteriorFactor:
    """``K_ii = P^T L D L^T P``: solves and the mechanism check."""

    def __init__(self, stiffness: sparse.csr_matrix):
        try:
            self.lu = sparse_linalg.splu(sparse.csc_matrix(stiffness), permc_spec="MMD_AT_PLUS_A",
                                         diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        except RuntimeError:
            raise ReductionError(self._message()) from None
        if not np.array_equal(self.lu.perm_r, self.lu.perm_c):
            raise ReductionError(self._message())
        pivots = self.lu.U.diagonal()
        # SuperLU factors Pr A Pc = L U; with Pr = Pc, A[j, j] sits at position perm_c[j]. Compare each
        # pivot with the diagonal entry it came from.
        order = np.empty_like(self.lu.perm_c)
        order[self.lu.perm_c] = np.arange(self.lu.perm_c.size)
        source = stiffness.diagonal()[order]
        if np.any(pivots <= MECHANISM_TOLERANCE * np.maximum(source, np.finfo(float).tiny)):
            raise ReductionError(self._message())

    @staticmethod
    def _message() -> str:
        return ("the interior stiffness K_ii is singular: with the boundary DOFs held the rest of the model can "
                "still move (a rigid-body motion or mechanism). Constrain the model or keep more DOFs as boundary "
                "DOFs (`keep`)")

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        return self.lu.solve(np.asarray(rhs, dtype=float))


def _fixed_interface_modes(stiffness, mass, factor: _InteriorFactor, n_modes, cutoff_omega):
    """Lowest eigenpairs of ``(K_ii, M_ii)``, mass-normalised: by count or up to `cutoff_omega`."""
    n = stiffness.shape[0]
    if n == 0 or n_modes == 0:
        return np.zeros(0), np.zeros((n, 0))
    if n <= DENSE_LIMIT:
        last = n - 1 if cutoff_omega is not None else n_modes - 1
        values, vectors = scipy.linalg.eigh(stiffness.toarray(), mass.toarray(), subset_by_index=[0, last])
        if cutoff_omega is not None:
            keep = values <= cutoff_omega ** 2
            values, vectors = values[keep], vectors[:, keep]
        return values, vectors
    operator = sparse_linalg.LinearOperator((n, n), matvec=factor.solve, dtype=float)

    def lowest(k):
        values, vectors = sparse_linalg.eigsh(stiffness, k=k, M=mass, sigma=0.0, which="LM", OPinv=operator)
        order = np.argsort(values)
        return values[order], vectors[:, order]

    if cutoff_omega is None:
        if n_modes >= n - 1:
            raise ReductionError(f"`n_modes` = {n_modes} needs a dense eigen-solve of {n} interior DOFs; ask for "
                                 f"fewer than {n - 1} modes")
        values, vectors = lowest(n_modes)
    else:
        k = min(20, n - 2)
        while True:
            values, vectors = lowest(k)
            if values[-1] > cutoff_omega ** 2:
                break
            if k >= min(n - 2, MAX_CUTOFF_MODES):
                raise ReductionError(f"`cutoff_omega` = {cutoff_omega:g} rad/s lies above {k} of the {n} interior "
                                     f"modes (at most {MAX_CUTOFF_MODES} are selected by a cut-off); lower it or "
                                     f"give `n_modes`")
            k = min(2 * k, n - 2, MAX_CUTOFF_MODES)
        keep = values <= cutoff_omega ** 2
        values, vectors = values[keep], vectors[:, keep]
    return values, vectors


def _partitioned_inverse(factor: _InteriorFactor, psi, schur_stuck, boundary, interior):
    """``x = K_s^-1 f`` by block elimination on the boundary/interior split, or None if ``S_s`` is singular.

    The joints act on boundary DOFs only, so the stuck stiffness differs from ``K`` in the ``bb`` block alone
    and ``K_s^-1`` needs only the factor of ``K_ii`` and the small stuck Schur complement
    ``S_s = K_bb + sum_j k_j b_j b_j^T + K_bi Psi``::

        y_i = K_ii^-1 f_i,   x_b = S_s^-1 (f_b + Psi^T f_i),   x_i = y_i + Psi x_b
    """
    try:
        cholesky = scipy.linalg.cho_factor(schur_stuck)
    except np.linalg.LinAlgError:
        return None
    if np.any(np.diag(cholesky[0]) ** 2 <= MECHANISM_TOLERANCE * np.diag(schur_stuck)):
        return None

    def solve(f):
        f = np.asarray(f, dtype=float).ravel()
        y = factor.solve(f[interior])
        x_b = scipy.linalg.cho_solve(cholesky, f[boundary] + psi.T @ f[interior])
        x = np.empty_like(f)
        x[boundary] = x_b
        x[interior] = y + psi @ x_b
        return x

    return solve


def _lowest_modes(stiffness, mass, k: int, solve=None):
    """Lowest `k` eigenpairs of a sparse or dense pencil (stiffness possibly singular).

    `solve`, if given, applies ``stiffness^-1`` (shift-invert at 0 without a new factorisation).
    """
    n = stiffness.shape[0]
    k = min(k, n)
    if n <= DENSE_LIMIT or k >= n - 1:
        dense_k = stiffness.toarray() if sparse.issparse(stiffness) else stiffness
        dense_m = mass.toarray() if sparse.issparse(mass) else mass
        return scipy.linalg.eigh(dense_k, dense_m, subset_by_index=[0, k - 1])
    if solve is not None:
        operator = sparse_linalg.LinearOperator((n, n), matvec=solve, dtype=float)
        values, vectors = sparse_linalg.eigsh(stiffness, k=k, M=mass, sigma=0.0, which="LM", OPinv=operator)
        order = np.argsort(values)
        return values[order], vectors[:, order]
    shift = -1e-8 * float(np.max(stiffness.diagonal() / mass.diagonal()))
    shifted = sparse.csc_matrix(stiffness - shift * mass)
    lu = sparse_linalg.splu(shifted, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                            options={"SymmetricMode": True})
    operator = sparse_linalg.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    values, vectors = sparse_linalg.eigsh(stiffness, k=k, M=mass, sigma=shift, which="LM", OPinv=operator)
    order = np.argsort(values)
    return values[order], vectors[:, order]


def _omega(values: np.ndarray) -> np.ndarray:
    return np.sqrt(np.maximum(values, 0.0))


def craig_bampton(matrices: FEMatrices, joints=(), connections=None, keep=(), n_modes: int | None = None,
                  cutoff_omega: float | None = None, n_check: int | None = None, name: str = "") -> Reduction:
    """Reduce a sparse FE model to its joint DOFs and lowest fixed-interface modes.

    Parameters
    ----------
    matrices : FEMatrices
        The full model (sparse), with its DOF map.
    joints : sequence of Joint
        The joints, in the order of the rows of `connections`.
    connections : array_like or sparse, shape (n_joints, n_dof)
        Row ``j`` is ``b_j`` over the full model's DOFs (stretch ``b_j @ x``).
    keep : sequence of str or int
        Further boundary DOFs: labels (``"node 12 z"``) or rows, e.g. where
        the initial displacement or load is given or where the response is
        wanted.
    n_modes : int or None
        Number of fixed-interface modes kept (>= 0).
    cutoff_omega : float or None
        Instead of `n_modes`: keep every fixed-interface mode with
        ``omega <= cutoff_omega`` (rad/s).
    n_check : int or None
        Number of lowest stuck modes compared with the full model's
        (``ReductionCheck``); None: ``min(10, max(1, n_modes))``; 0: no check
        (saves a sparse eigen-solve of the full model).
    name : str
        Name of the reduced structure.

    Returns
    -------
    Reduction

    Raises
    ------
    ReductionError
        If the interior is not held by the boundary (singular ``K_ii``), or
        more modes are asked for than the interior has.
    ValueError, TypeError
        For bad arguments (named in the message).

    Notes
    -----
    See the module docstring for the transformation. Properties the tests
    check: the reduced frequencies are Rayleigh-Ritz upper bounds that fall
    monotonically as modes are added; with every interior mode kept the
    reduced model has exactly the full model's eigenvalues; a static load on
    boundary DOFs gives the full model's boundary displacement exactly (the
    constraint modes are the exact static response, ``K_bb + K_bi Psi`` the
    exact Schur complement).

    The check solves the full stuck model ``K_s phi = omega^2 M phi``
    (``K_s = K + sum_j k_j b_j b_j^T``) with ``eigsh`` shift-inverted at 0,
    applying ``K_s^-1`` by block elimination with the factor of ``K_ii``
    already computed and the small stuck Schur complement (joints change
    only the boundary block), so no second sparse factorisation is made;
    models up to ``DENSE_LIMIT`` DOFs are solved dense, and a stuck model
    with a rigid-body mode is factorised with a small negative shift.
    """
    start = time.perf_counter()
    if not isinstance(matrices, FEMatrices):
        raise TypeError(f"`matrices` must be FEMatrices, got {type(matrices).__name__}")
    joints = tuple(joints)
    for joint in joints:
        if not isinstance(joint, Joint):
            raise TypeError(f"`joints` must hold joint models, got {type(joint).__name__}")
    if (n_modes is None) == (cutoff_omega is None):
        raise ValueError("give exactly one of `n_modes` and `cutoff_omega`")
    if n_modes is not None:
        if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or n_modes < 0:
            raise ValueError(f"`n_modes` must be an integer >= 0, got {n_modes!r}")
        n_modes = int(n_modes)
    else:
        cutoff_omega = _validate.positive("cutoff_omega", cutoff_omega)
    n = matrices.n_dof
    b = _connections(connections, len(joints), n)
    boundary = np.unique(np.concatenate([b.indices.astype(np.int64),
                                         np.array(_keep_rows(keep, matrices.dof_map), dtype=np.int64)]))
    interior = np.setdiff1d(np.arange(n), boundary)
    if n_modes is not None and n_modes > interior.size:
        raise ReductionError(f"`n_modes` = {n_modes} exceeds the {interior.size} interior DOFs")
    if n_check is None:
        n_check = min(10, max(1, n_modes if n_modes is not None else 10))
    if isinstance(n_check, bool) or not isinstance(n_check, (int, np.integer)) or n_check < 0:
        raise ValueError(f"`n_check` must be an integer >= 0, got {n_check!r}")
    timings = {}

    K, M = matrices.stiffness, matrices.mass
    K_ii = K[interior][:, interior].tocsr()
    M_ii = M[interior][:, interior].tocsr()
    K_ib = K[interior][:, boundary]
    clock = time.perf_counter()
    factor = _InteriorFactor(K_ii) if interior.size else None
    timings["factorization"] = time.perf_counter() - clock

    clock = time.perf_counter()
    psi = -factor.solve(K_ib.toarray()) if interior.size and boundary.size else np.zeros((interior.size,
                                                                                           boundary.size))
    timings["constraint_modes"] = time.perf_counter() - clock

    clock = time.perf_counter()
    values, phi = _fixed_interface_modes(K_ii, M_ii, factor, n_modes, cutoff_omega)
    if phi.shape[1]:
        phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, M_ii @ phi))
    timings["fixed_interface_modes"] = time.perf_counter() - clock

    clock = time.perf_counter()
    n_b, n_q = boundary.size, phi.shape[1]
    basis = np.zeros((n, n_b + n_q))
    basis[boundary, np.arange(n_b)] = 1.0
    basis[interior, :n_b] = psi
    basis[interior, n_b:] = phi

    def project(matrix):
        reduced = basis.T @ (matrix @ basis)
        return 0.5 * (reduced + reduced.T)

    K_bb = K[boundary][:, boundary].toarray()
    schur = K_bb + K_ib.T @ psi
    stiffness_r = np.zeros((n_b + n_q, n_b + n_q))
    stiffness_r[:n_b, :n_b] = 0.5 * (schur + schur.T)
    modal = phi.T @ (K_ii @ phi)
    stiffness_r[n_b:, n_b:] = 0.5 * (modal + modal.T)
    mass_r = project(M)
    damping_r = project(matrices.damping) if matrices.damping is not None else np.zeros_like(mass_r)
    dof_map = matrices.dof_map.take(boundary).append(DofMap.generalised(n_q))
    reduced = FEMatrices(mass_r, stiffness_r, damping_r if matrices.damping is not None else None, dof_map,
                         source=f"Craig-Bampton reduction of {matrices.source or 'a model'}")
    connections_r = np.hstack([b[:, boundary].toarray(), np.zeros((len(joints), n_q))])
    structure = Structure(mass=mass_r, stiffness=stiffness_r, damping=damping_r, joints=joints,
                          connections=connections_r, dof_names=dof_map.names(), name=name)
    timings["projection"] = time.perf_counter() - clock

    check = None
    if n_check:
        clock = time.perf_counter()
        k = np.array([joint.stuck_stiffness for joint in joints], dtype=float)
        stuck = (K + b.T @ sparse.diags(k) @ b).tocsr() if joints else K
        count = min(n_check, structure.n_dof, n)
        solve = None
        if interior.size and boundary.size:
            solve = _partitioned_inverse(factor, psi, structure.stuck_stiffness()[:n_b, :n_b], boundary, interior)
        full_values, full_vectors = _lowest_modes(stuck, M, count, solve)
        red_values, red_vectors = scipy.linalg.eigh(structure.stuck_stiffness(), structure.mass,
                                                    subset_by_index=[0, count - 1])
        expanded = basis @ red_vectors
        mac = np.einsum("ij,ij->j", full_vectors, expanded) ** 2 / (
            np.einsum("ij,ij->j", full_vectors, full_vectors) * np.einsum("ij,ij->j", expanded, expanded))
        omega_full, omega_reduced = _omega(full_values), _omega(red_values)
        floor = 1e-8 * max(float(np.max(omega_full)), np.finfo(float).tiny)
        error = (omega_reduced - omega_full) / np.maximum(omega_full, floor)
        timings["check"] = time.perf_counter() - clock
        check = ReductionCheck(omega_full=omega_full, omega_reduced=omega_reduced, relative_error=error, mac=mac,
                               wall_time_s=timings["check"])
    for array in (boundary, basis, values):
        array.setflags(write=False)
    return Reduction(structure=structure, matrices=reduced, boundary=boundary, basis=basis,
                     fixed_interface_omega=_omega(values), check=check, n_full=n,
                     wall_time_s=time.perf_counter() - start, timings=timings)
