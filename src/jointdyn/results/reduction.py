"""What a Craig-Bampton reduction returns: :class:`Reduction` and its :class:`ReductionCheck`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jointdyn.fe.matrices import FEMatrices
from jointdyn.structure import Structure


@dataclass(frozen=True)
class ReductionCheck:
    """The reduced model's stuck modes against the full model's.

    Both with every joint stuck (``K + sum_j k_j b_j b_j^T``). Mode ``k`` of
    one is paired with mode ``k`` of the other.

    Attributes
    ----------
    omega_full : ndarray, shape (n_check,)
        Lowest stuck angular frequencies of the full model (rad/s).
    omega_reduced : ndarray, shape (n_check,)
        Same of the reduced model (rad/s); by Rayleigh-Ritz never below
        ``omega_full`` beyond round-off.
    relative_error : ndarray, shape (n_check,)
        ``(omega_reduced - omega_full) / omega_full`` (-).
    mac : ndarray, shape (n_check,)
        Modal assurance criterion of the full mode and the expanded reduced
        mode ``T phi_r`` over all DOFs, ``(a.b)^2 / ((a.a)(b.b))`` (-).
    wall_time_s : float
        Time of the full model's eigen-solve (s).
    """

    omega_full: np.ndarray
    omega_reduced: np.ndarray
    relative_error: np.ndarray
    mac: np.ndarray
    wall_time_s: float = 0.0

    @property
    def max_relative_error(self) -> float:
        return float(np.max(np.abs(self.relative_error))) if self.relative_error.size else 0.0

    @property
    def min_mac(self) -> float:
        return float(np.min(self.mac)) if self.mac.size else 1.0

    def to_dict(self) -> dict:
        """JSON-ready: ``omega_full``, ``omega_reduced``, ``relative_error``, ``mac`` (lists), ``wall_time_s``."""
        return {"omega_full": self.omega_full.tolist(), "omega_reduced": self.omega_reduced.tolist(),
                "relative_error": self.relative_error.tolist(), "mac": self.mac.tolist(),
                "wall_time_s": float(self.wall_time_s)}


@dataclass(frozen=True)
class Reduction:
    """A Craig-Bampton reduced model and how well it represents the full one.

    Attributes
    ----------
    structure : Structure
        The reduced structure (dense), joints attached; DOF names
        ``n<node>.<direction>`` for boundary DOFs, then ``q1 .. q<n_modes>``.
    matrices : FEMatrices
        The same matrices with the reduced DOF map (for
        :func:`~jointdyn.fe.archive.write_npz`).
    boundary : ndarray of int, shape (n_boundary,)
        Rows of the boundary DOFs in the full model, in reduced order.
    basis : ndarray, shape (n_full, n_reduced)
        ``T``: full displacement ``x = T y`` of reduced coordinates ``y``.
    fixed_interface_omega : ndarray, shape (n_modes,)
        Angular frequencies of the kept fixed-interface modes (rad/s).
    check : ReductionCheck or None
        Stuck modes against the full model's; None if not asked for.
    n_full : int
        DOFs of the full model.
    wall_time_s : float
        Time of the reduction, check included (s).
    timings : dict
        Seconds per phase: ``factorization``, ``constraint_modes``,
        ``fixed_interface_modes``, ``projection``, ``check``.
    """

    structure: Structure
    matrices: FEMatrices
    boundary: np.ndarray
    basis: np.ndarray
    fixed_interface_omega: np.ndarray
    check: ReductionCheck | None
    n_full: int
    wall_time_s: float = 0.0
    timings: dict = field(default_factory=dict, compare=False)

    @property
    def n_boundary(self) -> int:
        return int(self.boundary.size)

    @property
    def n_modes(self) -> int:
        return int(self.fixed_interface_omega.size)

    def expand(self, reduced) -> np.ndarray:
        """Full-model displacement ``T y`` of reduced coordinates `reduced` (shape (n_reduced, ...))."""
        return self.basis @ np.asarray(reduced, dtype=float)

    def summary(self) -> str:
        """One line: sizes, time and the stuck-mode error."""
        n_reduced = self.structure.n_dof
        line = (f"Craig-Bampton {self.n_full} -> {n_reduced} DOFs ({self.n_boundary} boundary + {self.n_modes} "
                f"fixed-interface modes) in {self.wall_time_s:.3g} s")
        if self.check is not None and self.check.omega_full.size:
            line += (f"; {self.check.omega_full.size} lowest stuck modes against the full model: max frequency "
                     f"error {self.check.max_relative_error:.2e}, min MAC {self.check.min_mac:.6f}")
        return line

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn reduce --json`` writes): ``n_full``, ``n_reduced``, ``boundary`` (DOF
        names), ``fixed_interface_omega``, ``wall_time_s``, ``timings``, ``check`` (:meth:`ReductionCheck.to_dict`
        or None)."""
        return {"n_full": int(self.n_full), "n_reduced": int(self.structure.n_dof),
                "boundary": list(self.matrices.dof_map.names()[:self.n_boundary]),
                "fixed_interface_omega": self.fixed_interface_omega.tolist(),
                "wall_time_s": float(self.wall_time_s), "timings": dict(self.timings),
                "check": None if self.check is None else self.check.to_dict()}

    def info(self) -> dict:
        """Numbers describing the reduction (stored with the reduced matrices)."""
        out = {"n_full": self.n_full, "boundary_rows": self.boundary,
               "fixed_interface_omega": self.fixed_interface_omega, "wall_time_s": self.wall_time_s}
        if self.check is not None:
            out.update({"check_omega_full": self.check.omega_full, "check_omega_reduced": self.check.omega_reduced,
                        "check_mac": self.check.mac})
        return out
