"""What an approximate method returns: :class:`DecayEstimate` and the linearised systems it holds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn.results.response import mode_label


@dataclass(frozen=True)
class LinearizedSystem:
    """Constant equivalent parameters of a single-DOF system (Amplitude Averaging).

    Attributes
    ----------
    mass : float
        (mass)
    stiffness : float
        ``kbar_eff = k + kbar_e`` (force/length), paper Eq. (17).
    damping : float
        ``cbar_eff = c + cbar_e`` (force*time/length), paper Eq. (16).
    friction_stiffness, friction_damping : float
        The joints' shares ``kbar_e`` and ``cbar_e``.
    omega : float
        ``sqrt(kbar_eff / m)`` (rad/s).
    zeta : float
        ``cbar_eff / (2 sqrt(m kbar_eff))`` (-).
    b0_star : dict
        Joint name -> ``B0* = B0 / x_crit`` of its stretch (-).
    amplitude_range : tuple of float
        ``(lower, upper)`` amplitude range the averages are taken over (length).
    """

    mass: float
    stiffness: float
    damping: float
    friction_stiffness: float
    friction_damping: float
    omega: float
    zeta: float
    b0_star: dict
    amplitude_range: tuple


@dataclass(frozen=True)
class LinearizedMode:
    """One converged linearised mode of a multi-DOF structure.

    Attributes
    ----------
    index : int
        Mode number, 1 = lowest frequency; the row label is ``f"mode {index}"``.
    omega : float
        Linearised frequency ``sqrt(k_i + kbar_e,i)`` of the modal SDF (rad/s).
        In the ``"physical"`` variant it can differ slightly from the square
        root of the eigenvalue of ``K_(n)`` when a joint is stretched by
        several modes (each mode averages the joint over its own amplitude).
    zeta : float
        Total modal damping ratio, viscous plus friction (-).
    viscous_zeta : float
        Viscous share ``c_i / (2 omega)`` (-).
    shape : ndarray, shape (n_dof,)
        Mode shape ``u_i``, ``u_i^T M u_i = 1``, its largest-magnitude entry
        positive (length per unit modal coordinate).
    modal_initial_displacement : float
        ``y_i0 = u_i^T M x0`` (modal coordinate, length * sqrt(mass)).
    b0_star : dict
        Joint name -> ``B0* = |phi_ij y_i0| / linear_limit_j`` (-); 0 for a
        joint the mode does not stretch.
    participation : dict
        Joint name -> ``phi_ij = b_j @ u_i`` (1/sqrt(mass)); exactly 0 below
        round-off.
    friction_stiffness, friction_damping : float
        The joints' shares ``kbar_e,i`` (1/time^2) and ``cbar_e,i`` (1/time)
        of the modal SDF (unit modal mass).
    iterations : int
        Passes of the mode iteration (same for every mode).
    linearized : LinearizedSystem
        The modal SDF's Amplitude Averaging linearisation (unit mass).
    stuck : LinearizedSystem
        The modal SDF with every joint stuck: where the decay goes once the
        amplitude falls below :attr:`handover_amplitude`.
    handover_amplitude : float
        ``min_j linear_limit_j / |phi_ij|`` (modal coordinate), inf if no
        joint takes part.
    """

    index: int
    omega: float
    zeta: float
    viscous_zeta: float
    shape: np.ndarray
    modal_initial_displacement: float
    b0_star: dict
    participation: dict
    friction_stiffness: float
    friction_damping: float
    iterations: int
    linearized: LinearizedSystem
    stuck: LinearizedSystem
    handover_amplitude: float

    @property
    def label(self) -> str:
        return mode_label(self.index)

    def to_dict(self, dof_names) -> dict:
        """JSON-ready: ``index``, ``omega``, ``zeta``, ``shape`` (DOF name -> value),
        ``modal_initial_displacement``, ``B0_star`` (joint -> value), ``iterations``."""
        return {
            "index": int(self.index),
            "omega": float(self.omega),
            "zeta": float(self.zeta),
            "shape": {name: float(value) for name, value in zip(dof_names, self.shape)},
            "modal_initial_displacement": float(self.modal_initial_displacement),
            "B0_star": {name: float(value) for name, value in self.b0_star.items()},
            "iterations": int(self.iterations),
        }


@dataclass(frozen=True)
class DecayEstimate:
    """Result of an approximate method (:mod:`jointdyn.estimate`).

    Attributes
    ----------
    method : str
        ``"half-cycle"``, ``"amplitude-averaging"``, ``"backbone"``, ...
    labels : tuple of str
        What each row describes: the DOF name (single DOF) or mode labels
        (``"mode 1"`` the lowest).
    t_end : float
        End time (time).
    extrema : tuple of Extrema
        Predicted local extrema per label, ``0 < t <= t_end``.
    envelope_time : ndarray, shape (n_times,)
        Times of the predicted decay envelope (time).
    envelope : ndarray, shape (n_labels, n_times)
        Predicted amplitude envelope (length or modal coordinate).
    linearized : LinearizedSystem or None
        Equivalent constant system (Amplitude Averaging, single DOF).
    modes : tuple of LinearizedMode or None
        Per-mode linearisation (multi-DOF structures).
    dof_names : tuple of str
        The model's DOF names (they label the mode shapes).
    variant : str or None
        The modal variant (multi-DOF), None for a single DOF; for the
        slow-flow estimate (``"backbone"``) the backbone route.
    backbones : tuple of Backbone or None
        Slow-flow estimate: the backbone of each row
        (:class:`~jointdyn.results.backbone.Backbone`).
    wall_time_s : float
        Wall-clock time of the estimate (s).
    """

    method: str
    labels: tuple
    t_end: float
    extrema: tuple
    envelope_time: np.ndarray
    envelope: np.ndarray
    linearized: LinearizedSystem | None = None
    modes: tuple | None = None
    dof_names: tuple = ()
    variant: str | None = None
    backbones: tuple | None = None
    wall_time_s: float = 0.0

    @property
    def key(self) -> str:
        """The method's name, with the modal variant for a multi-DOF model: how tables label it."""
        return f"{self.method} ({self.variant})" if self.variant else self.method

    def plot(self, ax=None, row: int = 0):
        """Predicted extrema and envelope of row `row`. Returns the axes."""
        from jointdyn.plot import response

        return response.plot_decay_estimate(self, ax=ax, row=row)

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn estimate --json`` writes).

        Keys: ``method``, ``variant`` (None for one DOF), ``t_end``,
        ``extrema`` (label -> ``[[t, x], ...]``), ``wall_time_s``; for a
        single-DOF Amplitude Averaging also ``stiffness``, ``damping``,
        ``omega``, ``zeta``, ``B0_star`` (joint -> value) of the linearised
        system; for a multi-DOF model ``modes`` (:meth:`LinearizedMode.to_dict`,
        lowest first).
        """
        out = {
            "method": self.method,
            "variant": self.variant,
            "t_end": float(self.t_end),
            "extrema": {label: e.as_pairs() for label, e in zip(self.labels, self.extrema)},
            "wall_time_s": float(self.wall_time_s),
        }
        if self.linearized is not None:
            lin = self.linearized
            out.update({"stiffness": float(lin.stiffness), "damping": float(lin.damping), "omega": float(lin.omega),
                        "zeta": float(lin.zeta), "B0_star": {k: float(v) for k, v in lin.b0_star.items()}})
        if self.modes:
            out["modes"] = [mode.to_dict(self.dof_names) for mode in self.modes]
        return out

    def summary(self, name: str = "") -> str:
        """One line: method and the extrema predicted per row."""
        return f"{name or 'model'}: {self.key}; " + ", ".join(
            f"{label}: {len(e)} extrema" for label, e in zip(self.labels, self.extrema))
