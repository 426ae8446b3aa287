"""The slow-flow transient of a backbone (method ``"backbone"``).

Single nonlinear mode theory: a free decay that stays close to one
nonlinear mode is that mode's periodic motion with a slowly varying
amplitude ``a`` and phase ``theta``, governed by the mode's backbone
(:func:`jointdyn.backbone.backbone`): the energy ``E(a)`` of the mode falls
by what the backbone dissipates per cycle, at the rate of the cycles::

    dE/dt = -E_d(a) omega(a) / (2 pi),      dtheta/dt = omega(a)

so that ``da/dt = -zeta(a) omega(a) a / rho(a)`` with ``zeta = E_d / (2 pi
omega^2 a^2)`` the EPMC damping ratio and ``rho = E'(a) / (omega^2 a)``.

**Energy** (``energy``). What ``E(a)`` is decides ``rho``:

``"potential"`` (default)
    The energy stored at a turning point, where the velocity vanishes:
    the springs' and the joints' elastic energy, not what the joints have
    dissipated on the way. For joints that follow Masing's rule (Jenkins
    joints, Iwan joints and any parallel arrangement of Jenkins elements,
    loaded along the mode) it follows from the backbone's friction
    dissipation ``E_f = E_d - E_viscous`` alone (:func:`stored_energy`)::

        omega_s^2(a) = omega(a_1)^2 - integral_{a_1}^a E_f'(s) / (4 s^2) ds     (secant of the static backbone)
        E(a) = omega_s^2 a^2 / 2 - E_f / 8,      E'(a) = a omega_s^2 - E_f' / 4

    ``E'(a) / a`` is the modal tangent stiffness of the static backbone.
    For a single Jenkins DOF without viscous damping this makes the slow
    flow the continuous form of the exact half-cycle map
    ``E(a_k) - E(a_{k+1}) = E_f((a_k + a_{k+1}) / 2) / 2`` (the spring of a
    slipping joint stores ``mu N^2 / (2 k_d)`` at every turning point, so
    in macroslip ``E'(a) = k a``, below ``omega^2 a`` by the joint's share).
``"in-phase"``
    ``E(a) = integral_0^a omega(s)^2 s ds``, the work of the first
    harmonic's in-phase restoring force, which gives
    ``da/dt = -zeta omega a`` (``rho = 1``). It counts the energy a
    slipping joint dissipates as stored, so the amplitude decays too slowly
    where the joints slip: on the single-DOF Jenkins grid of ``jointdyn
    bench --sections backbone`` its envelope error is about nine times the
    potential energy's (median), on discretised Iwan joints in microslip
    about twenty times. Kept for comparison.

``rho = 1`` where the joints are stuck, so a linear mode is reproduced
exactly either way. ``rho`` is floored at :data:`RHO_FLOOR`: where the
joints are the only springs and all slip, nothing more is stored and the
amplitude falls at once.

The phase advances at the damped frequency ``omega(a) sqrt(1 - zeta(a)^2)``
rather than ``omega(a)`` (the same to first order in ``zeta``), so that a
linear mode is reproduced exactly: extrema ``pi / omega_d`` apart, decaying
as ``a0 exp(-zeta omega t)``. Both rates depend on ``a`` only, so phase and
time are integrals over ``ln a`` (:class:`_SlowFlow`), and the extrema are
at ``theta = k pi``, with the value of the mode's
coordinate there, ``(-1)^k sign(y0) a r(a)``, ``r(a)`` the coordinate's
value per unit amplitude at the extremum phase
(:attr:`~jointdyn.results.backbone.Backbone.extremum_shape`; 1 for one
harmonic on one DOF).

Rows are as in the other estimates: the DOF of a single-DOF model, else
the lowest modes (``n_modes``), each with its own backbone and slow flow
from its release ``y_i0 = phi_i^T M x0`` (``phi_i`` the stuck mode; the
release amplitude ``a0`` solves ``a0 r(a0) = |y_i0|``), uncoupled as in the
modal Amplitude Averaging. The backbone is tabulated from
``LOWEST_FRACTION |y_i0|`` (or half the mode's linear amplitude, below which
a Jenkins joint is exactly stuck) to ``1.2 |y_i0|`` and interpolated in
``ln a`` (PCHIP, so no overshoot between points); below its lowest
amplitude ``omega`` and ``zeta`` keep their values there (exact where the
joints are stuck).

What it assumes, stated rather than hidden: the motion follows one mode
(no modal interaction), the amplitude changes little over a period (the
slow flow averages over a cycle), and the release is a point of the
periodic motion at rest. A Jenkins joint whose first swing goes from far
in macroslip to below its slip amplitude violates the second; the
single-DOF tables of ``jointdyn demo backbones`` measure the error.
"""

from __future__ import annotations

import math
import numbers
import time
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

from jointdyn import _validate
from jointdyn.backbone import METHODS as ROUTES
from jointdyn.backbone import _common
from jointdyn.joints.base import b0_star
from jointdyn.modes import participation
from jointdyn.results import DecayEstimate, Extrema, LinearizedMode, LinearizedSystem
from jointdyn.structure import Model

#: The backbone's lowest tabulated amplitude, as a fraction of the release amplitude, for joints
#: without a linear range (an Iwan joint).
LOWEST_FRACTION = 1e-4

#: The energy models of the slow flow (module docstring, *Energy*).
ENERGY_MODELS = ("potential", "in-phase")

#: Smallest ratio of the stored energy's slope to the in-phase one, ``rho``: where the modal tangent stiffness
#: vanishes (a joint that is the only spring, in macroslip) the amplitude falls at once, not infinitely fast.
RHO_FLOOR = 1e-6

#: Modes kept by default above this many DOF (``n_modes="auto"``), as for the modal estimates.
AUTO_ALL_MODES_LIMIT = 50
AUTO_MODES = 10


@dataclass(frozen=True, kw_only=True)
class BackboneEstimate:
    """Slow-flow estimate options (method ``"backbone"``).

    Parameters
    ----------
    route : str or backbone method object
        How the backbone is computed: ``"describing-function"`` (default),
        ``"epmc"``, ``"qsma"``, or a configured
        :class:`~jointdyn.backbone.DescribingFunction`,
        :class:`~jointdyn.backbone.EPMC`, :class:`~jointdyn.backbone.QSMA`.
    n_amplitudes : int
        Backbone points per mode (log-spaced), >= 4.
    n_modes : int, None or "auto"
        Multi-DOF: the lowest `n_modes` stuck modes; None all; ``"auto"``
        all up to 50 DOF, else the lowest 10.
    n_envelope : int
        Points of the envelope grid on ``[0, t_end]``, >= 2.
    energy : {"potential", "in-phase"}
        The mode's energy in the balance (module docstring, *Energy*):
        ``"potential"`` (default), the energy stored at a turning point,
        from the backbone's friction dissipation by Masing's rule;
        ``"in-phase"``, the work of the first harmonic's in-phase force
        ``integral omega^2 a da`` (the amplitude-frequency balance
        ``da/dt = -zeta omega a``).
    """

    route: object = "describing-function"
    n_amplitudes: int = 121
    n_modes: int | str | None = "auto"
    n_envelope: int = 400
    energy: str = "potential"
    name = "backbone"

    def __post_init__(self):
        _validate.method("route", self.route, ROUTES, "backbone")
        if not isinstance(self.energy, str):
            raise TypeError(f"`energy` must be a string, one of {ENERGY_MODELS}, got {type(self.energy).__name__}")
        if self.energy not in ENERGY_MODELS:
            raise ValueError(f"`energy` must be one of {ENERGY_MODELS}, got {self.energy!r}")
        for field, lowest in (("n_amplitudes", 4), ("n_envelope", 2)):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lowest:
                raise ValueError(f"`{field}` must be an integer >= {lowest}, got {value!r}")
        if self.n_modes is not None and self.n_modes != "auto" and (
                isinstance(self.n_modes, bool) or not isinstance(self.n_modes, numbers.Integral) or self.n_modes < 1):
            raise ValueError(f"`n_modes` must be None, 'auto' or an integer >= 1, got {self.n_modes!r}")

    @property
    def route_name(self) -> str:
        """The route's name (``"describing-function"``, ``"epmc"``, ``"qsma"``; ``"describing-function, real mode"``
        for that route's ``variant="real"``)."""
        if isinstance(self.route, str):
            return self.route
        if getattr(self.route, "variant", None) == "real":
            return f"{self.route.name}, real mode"
        return self.route.name

    @property
    def variant(self) -> str:
        """The estimate's variant label: the route's name, and the energy model unless it is the default."""
        if self.energy == "potential":
            return self.route_name
        return f"{self.route_name}, {self.energy} energy"

    def estimate(self, model: Model, t_end: float) -> DecayEstimate:
        """Predicted extrema and envelope up to `t_end` (time), one row per DOF (single DOF) or mode."""
        if not isinstance(model, Model):
            raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
        t_end = _validate.positive("t_end", t_end)
        start = time.perf_counter()
        structure = model.structure
        x0 = np.asarray(model.initial_displacement, dtype=float)
        n = structure.n_dof
        count = n if n == 1 else self._mode_count(n)
        release = x0 if np.any(x0) else None
        grid = np.linspace(0.0, t_end, self.n_envelope)
        extrema, envelopes, modes, backbones = [], [], [], []
        for number in range(1, count + 1):
            omega2, shape = _common.stuck_mode(structure, number, release)
            y0 = float(shape @ structure.mass @ x0)
            flow = self._slow_flow(structure, number, shape, y0, t_end, release)
            extrema.append(flow.extrema)
            envelopes.append(flow.envelope(grid))
            backbones.append(flow.backbone)
            if n > 1:
                modes.append(_mode(structure, number, shape, omega2, y0, flow))
        envelope = np.array(envelopes).reshape(count, grid.size)
        return DecayEstimate(
            method=self.name,
            labels=structure.dof_names if n == 1 else tuple(mode.label for mode in modes),
            t_end=float(t_end),
            extrema=tuple(extrema),
            envelope_time=grid,
            envelope=envelope,
            modes=tuple(modes) if modes else None,
            dof_names=structure.dof_names,
            variant=self.variant,
            backbones=tuple(backbones),
            wall_time_s=time.perf_counter() - start,
        )

    def _mode_count(self, n: int) -> int:
        if self.n_modes == "auto":
            return n if n <= AUTO_ALL_MODES_LIMIT else AUTO_MODES
        if self.n_modes is None:
            return n
        if self.n_modes > n:
            raise ValueError(f"`n_modes` must be at most n_dof = {n}, got {self.n_modes}")
        return int(self.n_modes)

    def _slow_flow(self, structure, number: int, shape: np.ndarray, y0: float, t_end: float,
                   release) -> "_SlowFlow":
        release_amplitude = abs(y0)
        if release_amplitude == 0.0:
            return _SlowFlow.at_rest(t_end)
        linear = _common.linear_amplitude(structure, shape)
        if linear == 0.0:  # dissipates at every amplitude (Iwan): down to a small fraction
            low = LOWEST_FRACTION * release_amplitude
        else:  # exactly linear below `linear`: half of it (or of the release) is low enough
            low = 0.5 * min(linear, release_amplitude)
        top = min(1.2 * release_amplitude, _common.amplitude_ceiling(structure, shape))
        amplitudes = np.geomspace(low, top, self.n_amplitudes)
        if low < linear < top:  # the kink at the slip onset is a node
            amplitudes = np.unique(np.append(amplitudes, linear))
        solver = _validate.method("route", self.route, ROUTES, "backbone")
        curve = solver.compute(structure, number, amplitudes, release)
        return _SlowFlow(curve, shape, structure, y0, t_end, self.energy)


#: Points of the table in ``ln a`` on which the slow flow's phase and time are integrated.
_TABLE_POINTS = 8001


class _SlowFlow:
    """The slow flow of one mode (module docstring): its extrema and envelope.

    With ``l = ln a`` and ``r = zeta / rho`` the flow has the first integrals
    ``theta(l) = integral_l^l0 sqrt(1 - zeta^2) / r dl'`` and
    ``t(l) = integral_l^l0 dl' / (r omega)``, evaluated by the trapezoidal
    rule on :data:`_TABLE_POINTS` points between the backbone's lowest
    amplitude and the release (relative error ~1e-8), and below the lowest
    amplitude in closed form with the values there. The extrema are where
    ``theta = k pi`` (the table inverted by interpolation). A point where
    ``zeta`` vanishes (no damping at all at some amplitude) is a barrier the
    amplitude approaches but does not cross; beyond the table the motion
    keeps that amplitude.
    """

    def __init__(self, backbone, shape, structure, y0: float, t_end: float, energy: str = "potential"):
        self.backbone = backbone
        self.t_end = t_end
        self.energy = energy
        if backbone is None:
            return
        log_a = np.log(backbone.amplitude)
        mass = structure.mass
        # coordinate per unit amplitude at the extremum phase (the stuck-mode projection for several DOF)
        ratio = np.abs(shape @ mass @ backbone.extremum_shape) if shape.size > 1 else np.abs(
            backbone.extremum_shape[0])
        self.viscous = backbone.viscous_energy
        if self.viscous is None:  # a route that did not separate it: the stuck shape's viscous work
            self.viscous = np.pi * backbone.omega * backbone.amplitude**2 * float(shape @ structure.damping @ shape)
        self.zeta = PchipInterpolator(log_a, backbone.zeta, extrapolate=False)
        self.omega = PchipInterpolator(log_a, backbone.omega, extrapolate=False)
        self.ratio = PchipInterpolator(log_a, ratio, extrapolate=False)
        self.bounds = (float(log_a[0]), float(log_a[-1]))
        a0 = abs(y0)
        for _ in range(20):  # a0 r(a0) = |y0|
            new = abs(y0) / self._value(self.ratio, math.log(a0))
            if abs(new - a0) <= 1e-13 * a0:
                break
            a0 = new
        self.a0 = a0
        self.sign = 1.0 if y0 >= 0.0 else -1.0
        self._integrate()

    @classmethod
    def at_rest(cls, t_end: float) -> "_SlowFlow":
        flow = cls(None, None, None, 0.0, t_end)
        flow.extrema = Extrema(np.empty(0), np.empty(0))
        flow.times = np.array([0.0, t_end])
        flow.amplitudes = np.zeros(2)
        return flow

    def _value(self, curve, log_a):
        clipped = np.clip(log_a, self.bounds[0], self.bounds[1])
        value = curve(clipped)
        return float(value) if np.ndim(value) == 0 else value

    def _integrate(self) -> None:
        low = self.bounds[0]
        top = math.log(self.a0)
        ell = np.linspace(top, low, _TABLE_POINTS) if top > low else np.array([top])
        zeta = self._value(self.zeta, ell)
        omega = self._value(self.omega, ell)
        rate = zeta / self.stored_energy_factor(ell, omega)  # da/dt = -rate omega a
        barrier = np.flatnonzero(zeta <= 0.0)
        if barrier.size:  # the flow stops short of the first amplitude without damping
            ell, zeta, omega, rate = ell[:barrier[0]], zeta[:barrier[0]], omega[:barrier[0]], rate[:barrier[0]]
        if ell.size == 0:  # no damping at the release: the motion keeps its amplitude
            ell, zeta, omega = np.array([top]), np.array([0.0]), np.array([self._value(self.omega, top)])
            rate = zeta
        damped = np.sqrt(np.maximum(1.0 - zeta**2, 0.0))
        with np.errstate(divide="ignore"):
            d_theta, d_time = damped / rate, 1.0 / (rate * omega)
        step = -np.diff(ell)
        theta = np.concatenate([[0.0], np.cumsum(0.5 * step * (d_theta[1:] + d_theta[:-1]))])
        times = np.concatenate([[0.0], np.cumsum(0.5 * step * (d_time[1:] + d_time[:-1]))])
        # below the table: constant zeta and omega (closed form), or a constant amplitude at a barrier
        last_zeta, last_omega, last_rate = float(zeta[-1]), float(omega[-1]), float(rate[-1])
        if barrier.size or last_zeta <= 0.0:
            rate_ell, rate_time = 0.0, 1.0 / last_omega
        else:
            rate_ell = -last_rate / math.sqrt(max(1.0 - last_zeta**2, 1e-300))  # d ell / d theta
            rate_time = 1.0 / (last_omega * math.sqrt(max(1.0 - last_zeta**2, 1e-300)))
        extra = max(0.0, (self.t_end - times[-1]) / rate_time)
        theta_end = float(theta[-1]) + extra if times[-1] < self.t_end else float(np.interp(self.t_end, times, theta))
        k = np.arange(1, int(theta_end / np.pi) + 1)
        phase = k * np.pi
        inside = phase <= theta[-1]
        ell_k = np.where(inside, np.interp(phase, theta, ell), ell[-1] + rate_ell * (phase - theta[-1]))
        t_k = np.where(inside, np.interp(phase, theta, times), times[-1] + rate_time * (phase - theta[-1]))
        keep = t_k <= self.t_end
        ell_k, t_k, k = ell_k[keep], t_k[keep], k[keep]
        values = self.sign * np.exp(ell_k) * self._value(self.ratio, ell_k) * np.where(k % 2 == 1, -1.0, 1.0)
        self.extrema = Extrema(t_k, np.atleast_1d(values))
        tail_times = np.linspace(times[-1], max(self.t_end, times[-1]), 64)
        tail_ell = ell[-1] + rate_ell * (tail_times - times[-1]) / rate_time
        self.times = np.concatenate([times, tail_times[1:]])
        all_ell = np.concatenate([ell, tail_ell[1:]])
        self.amplitudes = np.exp(all_ell) * self._value(self.ratio, all_ell)

    def stored_energy_factor(self, ell: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """``rho(a) = E'(a) / (omega(a)^2 a)`` on the decreasing ``ell = ln a`` table (module docstring, *Energy*).

        1 for ``energy="in-phase"``; else :func:`stored_energy`'s slope,
        floored at :data:`RHO_FLOOR`.
        """
        if self.energy == "in-phase":
            return np.ones_like(ell)
        _, slope = stored_energy(self.backbone, np.exp(ell[::-1]), self.viscous)
        return np.maximum(slope[::-1] / omega**2, RHO_FLOOR)

    def envelope(self, times: np.ndarray) -> np.ndarray:
        """The amplitude of the row's coordinate at `times` (interpolated in time)."""
        return np.interp(times, self.times, self.amplitudes)


#: Points per unit of ``ln a`` of the table on which :func:`stored_energy` integrates (at least 2001 in all).
_ENERGY_DENSITY = 400


def stored_energy(backbone, amplitudes=None, viscous_energy=None) -> tuple[np.ndarray, np.ndarray]:
    """What a mode stores at a turning point, from its backbone by Masing's rule (module docstring, *Energy*).

    Parameters
    ----------
    backbone : Backbone
        The mode's backbone (any route), amplitudes increasing.
    amplitudes : array_like or None
        Modal amplitudes (length * sqrt(mass)) within the backbone's range,
        increasing; None: the backbone's own.
    viscous_energy : array_like or None
        The viscous share of the dissipation per cycle at the backbone's
        amplitudes (energy); None: the backbone's
        :attr:`~jointdyn.results.backbone.Backbone.viscous_energy` (which
        must then be set).

    Returns
    -------
    secant : ndarray
        ``omega_s^2(a)``, the squared secant frequency of the static modal
        backbone (rad^2/s^2).
    slope : ndarray
        ``E'(a) / a``, the slope of the stored energy per unit amplitude
        (rad^2/s^2): the modal tangent stiffness of the static backbone.

    Notes
    -----
    With ``E_f`` the friction share of the dissipation per cycle and
    ``F(a) = omega_s^2 a`` the static modal restoring force, Masing's rule
    (``E_f' = 4 (F - a F')``) integrates to::

        omega_s^2(a) = omega(a_1)^2 - integral_{a_1}^a E_f'(s) / (4 s^2) ds
        E(a) = a F(a) / 2 - E_f(a) / 8,      E'(a) / a = omega_s^2(a) - E_f'(a) / (4 a)

    from the backbone's lowest amplitude ``a_1``, where the joints store
    what they would stuck (``E_f`` is interpolated in ``ln a`` by PCHIP; the
    integral by the trapezoidal rule, :data:`_ENERGY_DENSITY` points per unit
    of ``ln a``). For a Jenkins joint in macroslip ``E'(a) / a`` is the
    stiffness of the springs alone: the joint's spring stores ``mu N^2 / (2
    k_d)`` at every turning point.
    """
    log_a = np.log(backbone.amplitude)
    viscous = backbone.viscous_energy if viscous_energy is None else np.asarray(viscous_energy, dtype=float)
    if viscous is None:
        raise ValueError("the backbone does not separate its viscous dissipation; give `viscous_energy`")
    friction = PchipInterpolator(log_a, np.maximum(backbone.dissipated_energy - viscous, 0.0), extrapolate=False)
    slope_of = friction.derivative()
    points = log_a if amplitudes is None else np.log(np.asarray(amplitudes, dtype=float))
    low, high = float(log_a[0]), float(points.max())
    if points.min() < low - 1e-12 or high > float(log_a[-1]) + 1e-12:
        raise ValueError("`amplitudes` must lie within the backbone's amplitude range")
    points = np.clip(points, low, float(log_a[-1]))
    count = max(2001, int(_ENERGY_DENSITY * (high - low)) + 1)
    table = np.union1d(np.linspace(low, high, count), points)
    density = slope_of(table) / (4.0 * np.exp(2.0 * table))  # E_f'(a) / (4 a) / a, per d ln a
    integral = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(table) * (density[1:] + density[:-1]))])
    secant = float(backbone.omega[0]) ** 2 - integral
    where = np.searchsorted(table, points)
    return secant[where], secant[where] - density[where]


def _mode(structure, number: int, shape: np.ndarray, omega2: float, y0: float, flow: _SlowFlow) -> LinearizedMode:
    """The :class:`LinearizedMode` a modal row carries (what :mod:`jointdyn.compare` projects the reference on)."""
    phi = participation(structure, shape[:, None])[:, 0]
    stuck_k = float(shape @ structure.stiffness @ shape)
    viscous = float(shape @ structure.damping @ shape)
    b0 = {joint.name: b0_star(joint, abs(p * y0)) for joint, p in zip(structure.joints, phi)}
    if flow.backbone is None:
        omega, zeta, a0 = math.sqrt(omega2), viscous / (2.0 * math.sqrt(omega2)), 0.0
    else:
        a0 = flow.a0
        omega = flow._value(flow.omega, math.log(a0))
        zeta = flow._value(flow.zeta, math.log(a0))
    stuck_omega = math.sqrt(omega2)
    joints_stuck = omega2 - stuck_k
    linearized = LinearizedSystem(mass=1.0, stiffness=omega**2, damping=2.0 * zeta * omega,
                                  friction_stiffness=omega**2 - stuck_k, friction_damping=2.0 * zeta * omega - viscous,
                                  omega=omega, zeta=zeta, b0_star=b0, amplitude_range=(a0, a0))
    stuck = LinearizedSystem(mass=1.0, stiffness=omega2, damping=viscous, friction_stiffness=joints_stuck,
                             friction_damping=0.0, omega=stuck_omega, zeta=viscous / (2.0 * stuck_omega),
                             b0_star={name: 0.0 for name in b0}, amplitude_range=(0.0, 0.0))
    return LinearizedMode(index=number, omega=omega, zeta=zeta, viscous_zeta=viscous / (2.0 * omega), shape=shape,
                          modal_initial_displacement=y0, b0_star=b0,
                          participation={joint.name: float(p) for joint, p in zip(structure.joints, phi)},
                          friction_stiffness=omega**2 - stuck_k, friction_damping=2.0 * zeta * omega - viscous,
                          iterations=0 if flow.backbone is None else int(flow.backbone.iterations),
                          linearized=linearized, stuck=stuck,
                          handover_amplitude=_common.linear_amplitude(structure, shape))
