"""What an approximate method returns: :class:`DecayEstimate` (:class:`SwingMapEstimate` for the swing map) and the
linearised systems and half-swings they hold."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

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


class Swing(NamedTuple):
    """One half-swing of the swing map, from a turning point to the next (an immutable record).

    Attributes
    ----------
    time : float
        When it ends, at the next turning point (time).
    amplitude : float
        Half its peak-to-peak excursion (length for a single DOF, modal
        coordinate of the mapped mode for several DOF).
    slipping : int
        Number of joints that slipped during it; 0 for the first half-swing
        after the lock-in.
    friction : float
        Energy dissipated by the joints during it (energy).
    viscous : float
        Energy dissipated by the viscous damping during it (energy; for
        several DOF, that of the mapped mode's coordinate).
    """

    time: float
    amplitude: float
    slipping: int
    friction: float = 0.0
    viscous: float = 0.0

    def to_dict(self) -> dict:
        """``{"t", "amplitude", "slipping"}``, the JSON form."""
        return {"t": float(self.time), "amplitude": float(self.amplitude), "slipping": int(self.slipping)}


@dataclass(frozen=True)
class SwingMapEstimate(DecayEstimate):
    """Result of the swing map (:class:`~jointdyn.estimate.swing_map.SwingMap`): a :class:`DecayEstimate` plus
    where the structure comes to rest and how it gets there.

    Rows (``labels``, ``extrema``, ``envelope``) are the DOF of a single-DOF
    model and the stuck modes (``"mode 1"`` the lowest) of a multi-DOF one;
    the envelope is the polyline of the predicted half-swing amplitudes
    (half peak-to-peak, at the swings' mid-times, from ``|x0|`` at ``t = 0``).

    Attributes
    ----------
    rest_position : ndarray or None, shape (n_dof,)
        Equilibrium the structure rings about once no joint slips (length):
        ``x_off = K_s^-1 sum_j k_j b_j y_j`` with the frozen sliders. None if
        the joints still slip at ``t_end``.
    lock_in_time : float or None
        Time from which no joint slips again (time); 0 if none ever slips;
        None if they still slip at ``t_end``.
    swings : tuple of Swing
        The half-swings up to the lock-in (the first one after it included).
    route : str
        How the estimate was made: ``"single-dof"``, ``"stuck"``, ``"map"``
        or ``"reference"`` (see :class:`~jointdyn.estimate.swing_map.SwingMap`).
    route_reason : str
        Why that route (one line).
    dof_extrema : tuple or None
        One entry per DOF of the model: :class:`~jointdyn.results.Extrema`
        of its displacement for a tracked DOF, None otherwise.
    mapped_modes : tuple of int
        Mode numbers (from 1) that had their own pushover map (several DOF).
    row_rest : tuple of float
        The rest position of each row's coordinate (the DOF, or
        ``u_i^T M x_rest`` of mode ``i``); empty without a rest position.

    The inherited ``variant`` names a forced route (``"map"`` or
    ``"reference"``), None for the automatic choice, so that :attr:`key`
    tells them apart (``"swing-map (map)"``).
    """

    rest_position: np.ndarray | None = None
    lock_in_time: float | None = None
    swings: tuple = ()
    route: str = ""
    route_reason: str = ""
    dof_extrema: tuple | None = None
    mapped_modes: tuple = ()
    row_rest: tuple = ()

    def plot(self, ax=None, row: int = 0):
        """Predicted extrema and half-swing envelope of row `row` about its rest position. Returns the axes."""
        from jointdyn.plot import response

        centre = self.row_rest[row] if self.row_rest else 0.0
        ax = response.plot_decay_estimate(self, ax=ax, row=row, center=centre)
        if self.row_rest:
            ax.axhline(centre, color="0.5", lw=0.6, ls=":")
        return ax

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn estimate --method swing-map --json`` writes).

        Keys: ``method``, ``route``, ``t_end``, ``extrema`` (tracked DOF name
        -> ``[[t, x], ...]``, ``0 < t <= t_end``), ``modal_extrema``
        (``"mode 1"`` ... -> pairs; several DOF), ``rest_position`` (DOF name
        -> x, or None), ``lock_in_time`` (or None), ``swings``
        (``[{"t", "amplitude", "slipping"}, ...]``), ``wall_time_s`` and, for
        several DOF, ``modes`` (:meth:`LinearizedMode.to_dict`).
        """
        tracked = self.dof_extrema or ()
        out = {
            "method": self.method,
            "route": self.route,
            "t_end": float(self.t_end),
            "extrema": {name: e.as_pairs() for name, e in zip(self.dof_names, tracked) if e is not None},
        }
        if self.modes:
            out["modal_extrema"] = {label: e.as_pairs() for label, e in zip(self.labels, self.extrema)}
        out.update({
            "rest_position": None if self.rest_position is None
            else {name: float(x) for name, x in zip(self.dof_names, self.rest_position)},
            "lock_in_time": None if self.lock_in_time is None else float(self.lock_in_time),
            "swings": [swing.to_dict() for swing in self.swings],
            "wall_time_s": float(self.wall_time_s),
        })
        if self.modes:
            out["modes"] = [mode.to_dict(self.dof_names) for mode in self.modes]
        return out

    def summary(self, name: str = "") -> str:
        """One line: route, lock-in, rest offset and extrema per row."""
        lock = "no lock-in by t_end" if self.lock_in_time is None else f"lock-in at t = {self.lock_in_time:.6g}"
        rest = "" if self.rest_position is None else f", rest offset max |x| {np.max(np.abs(self.rest_position)):.4g}"
        rows = ", ".join(f"{label}: {len(e)} extrema" for label, e in list(zip(self.labels, self.extrema))[:6])
        return f"{name or 'model'}: {self.method} ({self.route}); {lock}{rest}; {len(self.swings)} swings; {rows}"
