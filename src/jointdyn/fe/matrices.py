"""Sparse finite-element matrices with their DOF map, checked once when built.

The matrices of a linear FE model (consistent units of the user's choosing)::

    M x'' + C x' + K x = f

stay sparse (``scipy.sparse`` CSR) from the file to the reduction; nothing
here forms a dense ``n_dof x n_dof`` array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

from jointdyn.fe.dof_map import DofMap

#: Largest relative asymmetry accepted, ``max |A - A^T| / max |A|``.
SYMMETRY_TOLERANCE = 1e-8
#: A negative eigenvalue of ``(K, M)`` above ``-SEMIDEFINITE_TOLERANCE * max_k K_kk / M_kk`` is round-off.
SEMIDEFINITE_TOLERANCE = 1e-10
#: A pivot of the mass matrix below this times its largest diagonal entry counts as zero.
DEFINITE_TOLERANCE = 1e-14


class MatrixError(ValueError):
    """A matrix that cannot be a mass, stiffness or damping matrix; the message says why."""


def as_sparse(name: str, matrix, n: int | None = None) -> sparse.csr_matrix:
    """`matrix` as a real, finite, square CSR matrix, or raise naming `name`.

    Parameters
    ----------
    name : str
        Used in the messages (``"mass"``, ``"stiffness"``, ``"damping"``).
    matrix : array_like or scipy.sparse matrix
        The matrix; complex entries are refused unless every imaginary part is zero.
    n : int or None
        Required size (``n x n``), e.g. the number of DOFs of the DOF map.

    Raises
    ------
    TypeError
        If `matrix` is not numeric.
    MatrixError
        For complex entries, NaN or inf, a non-square shape or the wrong size.
    """
    if sparse.issparse(matrix):
        result = sparse.csr_matrix(matrix, copy=True)
    else:
        try:
            array = np.asarray(matrix)
        except Exception as error:  # ragged lists and the like
            raise TypeError(f"`{name}` must be a numeric matrix ({error})") from None
        if array.dtype == object or not (np.issubdtype(array.dtype, np.number) or array.dtype == bool):
            raise TypeError(f"`{name}` must be a numeric matrix, got dtype {array.dtype}")
        if array.ndim != 2:
            raise MatrixError(f"`{name}` must be a 2-D matrix, got shape {array.shape}")
        result = sparse.csr_matrix(array)
    if np.iscomplexobj(result.data):
        imaginary = np.abs(result.data.imag)
        if np.any(imaginary > 0):
            k = int(np.argmax(imaginary))
            row, col = _position(result, k)
            raise MatrixError(f"`{name}` must be real: entry ({row}, {col}) is {complex(result.data[k])}")
        result = sparse.csr_matrix((result.data.real, result.indices, result.indptr), shape=result.shape)
    if not np.issubdtype(result.dtype, np.number) and result.dtype != bool:
        raise TypeError(f"`{name}` must be a numeric matrix, got dtype {result.dtype}")
    result = result.astype(np.float64)
    finite = np.isfinite(result.data)
    if not np.all(finite):
        row, col = _position(result, int(np.flatnonzero(~finite)[0]))
        raise MatrixError(f"`{name}` must contain only finite numbers: entry ({row}, {col}) is "
                          f"{result.data[~finite][0]}")
    if result.shape[0] != result.shape[1]:
        raise MatrixError(f"`{name}` must be square, got shape {result.shape}")
    if n is not None and result.shape != (n, n):
        raise MatrixError(f"`{name}` is {result.shape[0]} x {result.shape[1]} but the DOF map has {n} DOFs")
    result.sum_duplicates()
    result.eliminate_zeros()
    return result


def _position(matrix: sparse.csr_matrix, k: int) -> tuple[int, int]:
    """(row, column) of the `k`-th stored entry of a CSR matrix."""
    row = int(np.searchsorted(matrix.indptr, k, side="right") - 1)
    return row, int(matrix.indices[k])


def symmetric(name: str, matrix: sparse.csr_matrix, tolerance: float = SYMMETRY_TOLERANCE) -> sparse.csr_matrix:
    """``(A + A^T) / 2`` after checking ``max |A - A^T| <= tolerance * max |A|``.

    Raises
    ------
    MatrixError
        Naming the most asymmetric entry.
    """
    if matrix.nnz == 0:
        return matrix
    scale = float(np.max(np.abs(matrix.data)))
    difference = (matrix - matrix.T).tocsr()
    difference.eliminate_zeros()
    if difference.nnz:
        k = int(np.argmax(np.abs(difference.data)))
        worst = abs(float(difference.data[k]))
        if worst > tolerance * scale:
            row, col = _position(difference, k)
            raise MatrixError(f"`{name}` must be symmetric: entries ({row}, {col}) and ({col}, {row}) differ by "
                              f"{worst:.3g}, {worst / scale:.2g} of the largest entry (tolerance {tolerance:g})")
    return ((matrix + matrix.T) * 0.5).tocsr()


def symmetric_pivots(matrix: sparse.spmatrix) -> np.ndarray | None:
    """Pivots ``d`` of a symmetric factorisation ``P A P^T = L D L^T``, or None.

    SuperLU is run with diagonal pivoting only (symmetric mode), so that the
    row and column permutations agree; then ``U = D L^T`` and, by Sylvester's
    law of inertia, the signs of ``d`` are those of the eigenvalues of ``A``.
    None if the factorisation had to leave the diagonal (an exactly zero
    pivot: ``A`` is singular or indefinite) or failed.
    """
    try:
        factor = sparse_linalg.splu(sparse.csc_matrix(matrix), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                    options={"SymmetricMode": True})
    except RuntimeError:  # exactly singular
        return None
    if not np.array_equal(factor.perm_r, factor.perm_c):
        return None
    return factor.U.diagonal()


def check_positive_definite(name: str, matrix: sparse.csr_matrix) -> None:
    """Raise unless the symmetric `matrix` is positive definite.

    Notes
    -----
    Gershgorin first: a positive diagonal that dominates each row
    (``A_kk > sum_{l != k} |A_kl|``) proves definiteness without a
    factorisation (lumped and most consistent bar/beam masses). Otherwise
    every pivot of a symmetric ``L D L^T`` factorisation must be positive
    (Sylvester's law of inertia: the pivots' signs are the eigenvalues'
    signs); a pivot below ``DEFINITE_TOLERANCE`` times the largest diagonal
    entry counts as zero.
    """
    diagonal = matrix.diagonal()
    scale = float(np.max(np.abs(diagonal))) if diagonal.size else 0.0
    if diagonal.size == 0 or scale == 0.0 or np.any(diagonal <= DEFINITE_TOLERANCE * scale):
        k = int(np.argmin(diagonal)) if diagonal.size else 0
        raise MatrixError(f"`{name}` must be positive definite: diagonal entry {k} is "
                          f"{float(diagonal[k]) if diagonal.size else 0.0:g}")
    off = np.asarray(abs(matrix).sum(axis=1)).ravel() - np.abs(diagonal)
    if np.all(diagonal > off):
        return
    pivots = symmetric_pivots(matrix)
    if pivots is None:
        raise MatrixError(f"`{name}` must be positive definite: it is singular or indefinite (its symmetric "
                          f"factorisation meets a zero pivot; massless DOFs do this)")
    if np.any(pivots <= DEFINITE_TOLERANCE * scale):
        count = int(np.sum(pivots <= DEFINITE_TOLERANCE * scale))
        raise MatrixError(f"`{name}` must be positive definite: its L D L^T factorisation has {count} pivot(s) "
                          f"that are not positive, so it has as many eigenvalues <= 0")


def check_positive_semidefinite(name: str, matrix: sparse.csr_matrix, mass: sparse.csr_matrix,
                                tolerance: float = SEMIDEFINITE_TOLERANCE) -> None:
    """Raise unless ``(matrix, mass)`` has no eigenvalue below round-off.

    Notes
    -----
    With ``s = tolerance * max_k A_kk / M_kk`` (a lower bound of the largest
    eigenvalue of ``(A, M)``: the Rayleigh quotient of a unit vector), the
    number of negative pivots of a symmetric factorisation of ``A + s M``
    is, by Sylvester's law of inertia, the number of eigenvalues of
    ``A phi = lambda M phi`` below ``-s``. Zero pivots do not arise when
    ``A`` is positive semi-definite (``A + s M`` is then definite), so
    singular stiffness (rigid-body modes) passes and negative stiffness
    beyond round-off does not. One sparse factorisation; no eigen-solve.
    """
    if matrix.nnz == 0:
        return
    ratio = matrix.diagonal() / mass.diagonal()
    scale = float(np.max(ratio))
    if scale <= 0.0:
        raise MatrixError(f"`{name}` must be positive semi-definite: its largest diagonal entry is {scale:g}")
    shift = tolerance * scale
    pivots = symmetric_pivots(matrix + shift * mass)
    negative = None if pivots is None else int(np.sum(pivots <= 0.0))
    if negative != 0:
        count = "at least one" if negative is None else str(negative)
        raise MatrixError(f"`{name}` must be positive semi-definite: it has {count} eigenvalue(s) below "
                          f"-{shift:.3g} (relative to the mass; round-off allowance {tolerance:g} of "
                          f"max {name}_kk / mass_kk)")


@dataclass(frozen=True)
class FEMatrices:
    """Mass, stiffness and damping of a finite-element model, and its DOF map.

    Checked once when built: real, finite, square, of the DOF map's size,
    symmetric (to ``SYMMETRY_TOLERANCE``; then symmetrised), mass positive
    definite, stiffness and damping positive semi-definite (see
    :func:`check_positive_definite` and :func:`check_positive_semidefinite`
    for what is proved and how). Stored as CSR.

    Parameters
    ----------
    mass : array_like or sparse, shape (n_dof, n_dof)
        Mass matrix (mass).
    stiffness : array_like or sparse, shape (n_dof, n_dof)
        Stiffness matrix (force/length).
    damping : array_like or sparse or None, shape (n_dof, n_dof)
        Viscous damping (force*time/length); None for none.
    dof_map : DofMap
        Node and direction of each row.
    source : str
        Where the matrices came from (shown in reports).
    """

    mass: sparse.csr_matrix
    stiffness: sparse.csr_matrix
    damping: sparse.csr_matrix | None
    dof_map: DofMap
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.dof_map, DofMap):
            raise TypeError(f"`dof_map` must be a DofMap, got {type(self.dof_map).__name__}")
        n = self.dof_map.n_dof
        mass = symmetric("mass", as_sparse("mass", self.mass, n))
        stiffness = symmetric("stiffness", as_sparse("stiffness", self.stiffness, n))
        damping = None if self.damping is None else symmetric("damping", as_sparse("damping", self.damping, n))
        check_positive_definite("mass", mass)
        check_positive_semidefinite("stiffness", stiffness, mass)
        if damping is not None:
            check_positive_semidefinite("damping", damping, mass)
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "damping", damping)

    @property
    def n_dof(self) -> int:
        return self.dof_map.n_dof

    def damping_or_zero(self) -> sparse.csr_matrix:
        """The damping matrix, or an empty sparse matrix."""
        return self.damping if self.damping is not None else sparse.csr_matrix((self.n_dof, self.n_dof))

    def with_rayleigh_damping(self, mass_factor: float, stiffness_factor: float) -> "FEMatrices":
        """A copy with ``C = C + mass_factor M + stiffness_factor K``.

        Parameters
        ----------
        mass_factor : float
            ``alpha`` (1/time), >= 0.
        stiffness_factor : float
            ``beta`` (time), >= 0.
        """
        for label, value in (("mass_proportional_damping", mass_factor),
                             ("stiffness_proportional_damping", stiffness_factor)):
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"`{label}` must be a non-negative number, got {value}")
        damping = self.damping_or_zero() + mass_factor * self.mass + stiffness_factor * self.stiffness
        return FEMatrices(self.mass, self.stiffness, damping, self.dof_map, self.source)
