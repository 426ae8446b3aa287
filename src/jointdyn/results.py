"""Result types. Frozen dataclasses with documented fields and ``.plot()``.

Every method, exact or approximate, reports the local extrema of the
response in the same form (:class:`Extrema` per DOF or mode), so that
comparing any method with the exact one is one loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Extrema:
    """Local extrema of one signal, release point excluded.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Times of the extrema (time), increasing, all > 0.
    values : ndarray, shape (n,)
        Signal values there (length, or modal coordinate).
    """

    times: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    def as_pairs(self) -> list[list[float]]:
        """``[[t, x], ...]``, the JSON form."""
        return [[float(t), float(x)] for t, x in zip(self.times, self.values)]


def per_dof(n_dof: int, tracked, extrema) -> tuple:
    """Extrema of the `tracked` DOFs (in that order) spread to one entry per DOF, None elsewhere."""
    out = [None] * n_dof
    for i, item in zip(tracked, extrema):
        out[int(i)] = item
    return tuple(out)


@dataclass(frozen=True)
class EnergyAccount:
    """Where the initial energy went (energy units).

    ``initial = remaining + viscous + friction`` up to :attr:`residual`.

    Attributes
    ----------
    initial : float
        Strain energy of structure and joint springs plus kinetic energy at release.
    remaining : float
        Same at the end time.
    viscous : float
        ``integral v^T C v dt``, dissipated by the dampers.
    friction : float
        ``sum_j slip_force_j * |slider travel_j|``, dissipated by the joints.
    """

    initial: float
    remaining: float
    viscous: float
    friction: float

    @property
    def residual(self) -> float:
        """``initial - remaining - viscous - friction``."""
        return self.initial - self.remaining - self.viscous - self.friction

    @property
    def relative_residual(self) -> float:
        """:attr:`residual` divided by :attr:`initial` (0 if nothing was stored)."""
        return self.residual / self.initial if self.initial > 0 else 0.0

    def as_dict(self) -> dict:
        return {"initial": self.initial, "remaining": self.remaining, "viscous": self.viscous, "friction": self.friction}


@dataclass(frozen=True)
class JointEvent:
    """A stick/slip switch of one joint.

    Attributes
    ----------
    time : float
        When it happened (time).
    joint : int
        Index of the joint in ``structure.joints``.
    kind : str
        ``"slip"`` (starts slipping) or ``"stick"`` (sticks again).
    direction : int
        For ``"slip"``, the sign of the joint force (+1 or -1); 0 for ``"stick"``.
    """

    time: float
    joint: int
    kind: str
    direction: int = 0


@dataclass(frozen=True)
class TimeResponse:
    """Result of a time integration (:mod:`jointdyn.simulate`).

    Attributes
    ----------
    method : str
        ``"exact"`` or ``"rk4"``.
    dof_names : tuple of str
    t_end : float
        End time (time).
    extrema : tuple of Extrema or None
        One per DOF: local extrema of the displacement, ``0 < t <= t_end``;
        None for a DOF whose extrema were not tracked (``extrema_dofs`` of
        :func:`~jointdyn.simulate.simulate`).
    events : tuple of JointEvent
        Every stick/slip switch, in time order.
    rest_position : ndarray or None, shape (n_dof,)
        Equilibrium the structure oscillates about once no joint can slip
        again (length); None if that is not certain by ``t_end``.
    final_sliders : ndarray, shape (n_joints,)
        Slider positions at ``t_end`` (length).
    energy : EnergyAccount
    time : ndarray or None, shape (n_times,)
        Output times, if a time history was asked for (time).
    displacement, velocity : ndarray or None, shape (n_dof, n_times)
        Time history (length, length/time).
    modal_extrema : tuple of Extrema or None
        Extrema of the modal coordinates ``y = Phi^T M x``, one per given mode.
    n_steps : int
        Integration steps (RK4) or linear phases (exact).
    wall_time_s : float
        Wall-clock time of the integration (s).
    diagnostics : dict
        Method-specific cost counters (exact: ``n_factorizations``,
        ``n_patterns``, ``n_fallback_phases``).
    """

    method: str
    dof_names: tuple
    t_end: float
    extrema: tuple
    events: tuple
    rest_position: np.ndarray | None
    final_sliders: np.ndarray
    energy: EnergyAccount
    time: np.ndarray | None = None
    displacement: np.ndarray | None = None
    velocity: np.ndarray | None = None
    modal_extrema: tuple | None = None
    n_steps: int = 0
    wall_time_s: float = 0.0
    diagnostics: dict = field(default_factory=dict, compare=False)

    @property
    def n_events(self) -> int:
        return len(self.events)

    def plot(self, ax=None, dof: int = 0):
        """Displacement of DOF `dof` against time, with its extrema. Returns the axes."""
        from jointdyn.plot import response

        return response.plot_time_response(self, ax=ax, dof=dof)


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
        return f"mode {self.index}"


@dataclass(frozen=True)
class DecayEstimate:
    """Result of an approximate method (:mod:`jointdyn.estimate`).

    Attributes
    ----------
    method : str
        ``"half-cycle"``, ``"amplitude-averaging"`` or ``"modal-amplitude-averaging"``.
    labels : tuple of str
        What each row describes: DOF names (single DOF) or mode labels.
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
        Per-mode linearisation (multi-DOF modal methods).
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
    wall_time_s: float = 0.0

    def plot(self, ax=None, row: int = 0):
        """Predicted extrema and envelope of row `row`. Returns the axes."""
        from jointdyn.plot import response

        return response.plot_decay_estimate(self, ax=ax, row=row)
