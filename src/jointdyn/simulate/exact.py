"""Event-driven integration, exact up to round-off.

Between stick/slip switches the equations are linear with constant
coefficients (NOTES.md §4), so each *phase* is solved in closed form
(:mod:`jointdyn.simulate._phase`) and the switches are located as roots of
the closed form. The result is a reference for every approximate method.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from jointdyn import _lazy, _validate
from jointdyn.results import EnergyAccount, JointEvent, TimeResponse
from jointdyn.simulate import _closed_form, _common, _phase
from jointdyn.simulate._phase import EPS
from jointdyn.simulate.base import Integrator

_TAYLOR_ORDERS = 4  # derivatives 0..3 of a velocity-type quantity

#: Values of :attr:`Exact.kernel`.
KERNELS = ("auto", "general")


@dataclass(frozen=True)
class Exact(Integrator):
    """Event-driven integration with closed-form phases (the reference).

    Parameters
    ----------
    samples_per_period : int
        Sampling density of the switch/extremum search (-): samples per
        period of the phase's highest oscillation frequency, >= 8. See
        *Notes*.
    max_events : int
        Safety limit on the number of linear phases (-); exceeding it raises
        ``RuntimeError`` with the time reached.
    extrema_floor : float
        Once no joint can slip again, extrema are searched only while the
        amplitude about the rest position exceeds ``extrema_floor`` times the
        initial amplitude ``max |x0|`` (-); below that the "extrema" would be
        round-off. In (0, 1).
    max_extrema : int
        Bound on the extrema recorded (all tracked signals together, -),
        which bounds the run's memory (about 64 bytes each). When nothing
        damps the motion (zero damping matrix) their number is predicted
        before starting (``n_signals * t_end * omega_max / pi``,
        ``omega_max`` the highest stuck frequency) and a run predicted to
        exceed it is refused (``ValueError``); otherwise exceeding it during
        the run raises ``RuntimeError``. CLI ``--max-extrema``.
    kernel : {"auto", "general"}
        ``"auto"`` (default): closed forms where they exist (a single DOF
        whose phases are all underdamped: :mod:`jointdyn.simulate._closed_form`,
        agreeing with the general path to round-off), the general n-DOF
        machinery otherwise. ``"general"``: the general machinery for every
        model (the reference of the closed forms).

    Notes
    -----
    **Phases.** With the stick/slip pattern fixed the structure obeys
    ``M x'' + C x' + K_p x = f_p`` (see :mod:`jointdyn.simulate._phase`),
    solved as ``z(t) = V exp(Lambda t) V^-1 z0`` plus the forcing term (eigen
    path), or by matrix exponentials where ``V`` is ill conditioned
    (critically damped or undamped rigid-body motion). Each pattern's
    decomposition is computed once and cached (keyed by the set of stuck
    joints, which alone fixes ``K_p``; slip directions and slider positions
    only change the forcing).

    **Events.** Switch functions: ``muN_j -+ f_j`` for stuck joints (slip
    starts when one reaches 0), ``s_j b_j @ v`` for slipping joints (stick
    when it reaches 0). Reported, not switches: ``v_i`` (extrema of each
    DOF) and modal velocities. All are sampled on a grid and bracketed roots
    are located to ``4 eps |t|`` (``scipy.optimize.brentq`` for switches, a
    vectorised safeguarded Newton iteration for extrema).

    **Sampling grid.** Phase-local times ``t_k``: the step starts at
    ``2 pi / (N max|lambda|)`` (resolves the fastest decay), grows
    geometrically by ``1 + 2 pi / N`` and is capped at ``2 pi / (N omega_max)``
    with ``omega_max = max |Im lambda|`` and ``N = samples_per_period``.
    Besides sign changes between samples, a sign change of the derivative
    (a local minimum of a switch function, or of ``|v_i|``) is refined to the
    exact minimum, so a root pair inside one interval is found too. A root
    can be missed only if a function has more than one local minimum inside
    one interval, i.e. an interval of ``1/N`` of the shortest period
    contains two extrema of one function's derivative.

    **New pattern.** At a switch, every joint whose force is at its slip
    limit (within round-off) is classified from the Taylor series of
    ``s_j b_j @ v``: the first derivative that is not round-off decides
    (positive: slipping, else stuck). Orders 0 and 1 do not depend on the
    pattern; higher orders are evaluated with the candidate pattern, which
    is iterated to a fixed point. Several joints switching at the same
    instant are so handled together.

    **Joints at the limit with round-off Taylor terms.** After a release
    from static equilibrium only the loaded nodes are out of balance: the
    force of a joint far from the load moves like ``t^(2k)``, so all its
    Taylor terms are round-off and it stays stuck. Its switch function is
    then shifted to start at its round-off level, so that the switch is
    where the force has passed its start value (and the limit) by that
    level; a joint found past the limit by more than round-off slips unless
    its stretch rate resolvably points back.

    **Stopping.** In an all-stuck phase the energy certificate of
    :class:`~jointdyn.simulate._phase.StuckEquilibrium` proves that no joint
    slips again; from then on only extrema are searched (up to `t_end`, or
    until the amplitude falls below `extrema_floor`), and ``rest_position``
    is the equilibrium of the all-stuck system.

    **Energy.** Viscous dissipation in closed form per phase; friction
    ``sum muN_j |slider travel|``; stored energy at both ends. The residual
    is round-off.

    **Decoupled motion.** Directions that no stiffness, damper or joint acts
    on (undamped rigid-body modes of a free structure) keep their initial
    value and are removed before integrating, so that free-free structures
    stay on the eigen path. Under a load they move as
    ``a (1 - cos(omega t))`` (:func:`jointdyn.simulate._common.decouple`),
    added to the signals, the history and the energy account.

    **Harmonic forcing** (``force`` of :func:`~jointdyn.simulate.simulate`).
    With ``F cos(omega t)`` on the structure, a phase of pattern ``p`` is
    ``x(t) = x_h(t) + Re(X_p e^{i omega t})`` with
    ``X_p = (K_p - omega^2 M + i omega C)^-1 F`` (computed once per pattern,
    :func:`jointdyn.simulate._phase.particular_amplitude`) and ``x_h`` the
    unforced closed form from the state minus the particular one at the
    phase's start ``t0`` (the forcing's clock is absolute). Switch functions
    and extrema stay sums of exponentials, now with ``+- i omega`` among
    the rates, and the sampling grid resolves ``omega`` as well; the Taylor
    terms at a switch include the load's derivatives. A pattern whose
    undamped system has a natural frequency at ``omega`` (no periodic
    particular solution) is refused with a ``ValueError`` naming both
    frequencies, when the run first meets it (the all-stuck system at the
    start). The all-stuck certificate bounds the motion about the forced
    all-stuck response (:class:`~jointdyn.simulate._phase.StuckEquilibrium`);
    once it holds, the run goes on without switch search to `t_end` (no
    extrema floor: the motion does not decay), ``result.diagnostics``
    ``t_certified`` gives the time, and ``rest_position`` is None (a forced
    structure does not come to rest). Energy: the work of the load
    ``integral F^T v cos(omega t) dt`` in closed form per phase
    (``EnergyAccount.work``), so that ``initial + work = remaining +
    viscous + friction`` to round-off. The single-DOF closed-form kernel
    does not take forcing: forced runs take the general path.

    **Cost counters.** The result carries ``result.diagnostics``, a dict with
    ``n_factorizations`` (decompositions computed), ``n_patterns`` (distinct
    stuck sets met) and ``n_fallback_phases`` (phases on the
    matrix-exponential path).
    """

    samples_per_period: int = 16
    max_events: int = 100_000
    extrema_floor: float = 1e-12
    max_extrema: int = 1_000_000
    kernel: str = "auto"

    name: ClassVar[str] = "exact"

    def __post_init__(self):
        if isinstance(self.samples_per_period, bool) or not isinstance(self.samples_per_period, int):
            raise TypeError(f"`samples_per_period` must be an int, got {self.samples_per_period!r}")
        if self.samples_per_period < 8:
            raise ValueError(f"`samples_per_period` must be at least 8, got {self.samples_per_period}")
        if isinstance(self.max_events, bool) or not isinstance(self.max_events, int):
            raise TypeError(f"`max_events` must be an int, got {self.max_events!r}")
        if self.max_events < 1:
            raise ValueError(f"`max_events` must be positive, got {self.max_events}")
        floor = _validate.positive("extrema_floor", self.extrema_floor)
        if floor >= 1.0:
            raise ValueError(f"`extrema_floor` must be below 1, got {floor}")
        _validate.integer("max_extrema", self.max_extrema, 1)
        if not isinstance(self.kernel, str) or self.kernel not in KERNELS:
            raise ValueError(f"`kernel` must be one of {KERNELS}, got {self.kernel!r}")

    def integrate(self, model, t_end: float, recording, progress=None, force=None) -> TimeResponse:
        """Integrate `model` from release to `t_end` (see :class:`~jointdyn.simulate.base.Integrator`)."""
        self._check_work(model.structure, t_end, recording, force)
        if self.kernel == "auto" and force is None:
            response = _closed_form.run(self, model, t_end, recording)
            if response is not None:
                return response
        return _ExactRun(self, model, t_end, recording, progress, force).run()

    def _check_work(self, structure, t_end, recording, force=None) -> None:
        """Refuse a run whose extrema are predicted to exceed `max_extrema` (nothing damps the motion)."""
        if np.any(structure.damping) or recording.n_signals == 0:
            return
        omega = _common.fastest_rate(structure)
        if force is not None:
            omega = max(omega, force.omega)
        predicted = recording.n_signals * (t_end * omega / math.pi + 1.0)
        if predicted > self.max_extrema:
            raise ValueError(
                f"exact integration: about {predicted:.3g} extrema predicted (nothing damps the motion: "
                f"{recording.n_signals} signal(s) x t_end * omega_max / pi, omega_max = {omega:.4g} rad/time), "
                f"more than max_extrema = {self.max_extrema}; raise `max_extrema` on the method "
                f"(CLI --max-extrema), shorten `t_end` or track fewer DOFs"
            )


def _taylor_sign(terms, tolerance, ratio):
    """Sign of ``sum_k T_k eps^k`` for small ``eps > 0``, ignoring round-off.

    Parameters
    ----------
    terms : ndarray, shape (n, K)
        Scaled Taylor terms ``f^(k) tau^k / k!``.
    tolerance : ndarray, shape (n,)
        Absolute round-off level of the terms.
    ratio : float
        Time uncertainty over ``tau`` (root location error): term ``k`` is
        round-off if below ``tolerance + sum_{m>k} |T_m| ratio^(m-k)``.

    Returns
    -------
    ndarray of int
        +1, -1, or 0 if every term is round-off.
    """
    n, orders = terms.shape
    signs = np.zeros(n, dtype=int)
    open_ = np.ones(n, dtype=bool)
    magnitude = np.abs(terms)
    for k in range(orders):
        threshold = tolerance.copy()
        for m in range(k + 1, orders):
            threshold = threshold + magnitude[:, m] * ratio ** (m - k)
        hit = open_ & (magnitude[:, k] > threshold)
        signs[hit] = np.sign(terms[hit, k]).astype(int)
        open_ &= ~hit
    return signs


def _optimize():
    import scipy.optimize  # the general path's switch root finder, imported when first needed

    return scipy.optimize


class _ExactRun(_common.Run):
    """One integration: state, cache and collected output."""

    def __init__(self, method: Exact, model, t_end, recording: _common.Recording, progress=None, force=None):
        super().__init__(method, model, t_end, recording)
        self.log.limit = method.max_extrema
        self.progress = _common.Progress(progress, self.t_end)
        self.coordinates = _common.decouple(self.original, model.initial_displacement, force)
        #: the physical load (None: free motion) and the load in internal coordinates
        self.force = force
        self.load = self.coordinates.load
        structure = self.structure = self.coordinates.structure  # internal coordinates
        self.joints = structure.joint_elements()
        self.n = structure.n_dof
        self.nj = self.joints.n_elements
        self.n_signals = recording.n_signals
        # L: element stretches, then the tracked DOFs and modal coordinates
        physical_rows = np.vstack([self.original.joint_elements().connections, recording.signal_rows(self.original.mass)])
        self.rows = physical_rows @ self.coordinates.basis  # acting on internal coordinates
        self.row_offset = physical_rows @ self.coordinates.offset  # constant part of L x (zero for stretches)
        self.n_rows = self.rows.shape[0]
        self.row_norm = np.sum(np.abs(self.rows), axis=1)
        self.mass_factor = np.linalg.cholesky(structure.mass)
        self.inverse_mass = _lazy.linalg().cho_solve((self.mass_factor, True), np.eye(self.n))
        self.cache = {}
        self.n_factorizations = 0
        self.n_fallback_phases = 0
        self.omega_ref = _common.fastest_rate(structure)
        self.tau_ref = 1.0 / self.omega_ref
        # displacement scale of the motion (round-off levels, extrema floor)
        self.x_ref = float(np.max(np.abs(model.initial_displacement), initial=0.0)) or 1.0
        self.amplitude_ref = self.x_ref
        self.equilibrium = _phase.StuckEquilibrium(structure, self.joints)
        self.t_certified = None
        # forced: the harmonic motion of the decoupled directions in the signals (the stretches do not see it),
        # and the all-stuck particular solution (its size sets the displacement scale)
        self.rigid_rows = np.zeros(self.n_rows)
        if self.load is not None:
            if self.coordinates.rigid is not None:
                self.rigid_rows[self.nj:] = physical_rows[self.nj:] @ self.coordinates.rigid
                self.row_offset = self.row_offset + self.rigid_rows
            stuck = _phase.particular_amplitude(self.mass_factor, structure.damping, structure.stuck_stiffness(),
                                                self.load.vector, self.load.omega, "the all-stuck structure")
            scale = max(float(np.max(np.abs(model.initial_displacement), initial=0.0)),
                        float(np.max(np.abs(stuck), initial=0.0)),
                        float(np.max(np.abs(self.coordinates.rigid), initial=0.0)) if self.coordinates.rigid is not None
                        else 0.0)
            self.x_ref = self.amplitude_ref = scale or 1.0
            self.equilibrium.forced(self.load.omega, stuck)

    # -- linear systems ----------------------------------------------------
    def _propagator(self, pattern):
        key = tuple(bool(s == 0) for s in pattern)
        prop = self.cache.get(key)
        if prop is None:
            stiffness, _ = _phase.pattern_matrices(self.structure, self.joints, pattern, np.zeros(self.nj))
            prop = _phase.make_propagator(self.mass_factor, self.structure.damping, stiffness, self.rows)
            if self.load is not None:
                stuck = [self._element_name(e) for e in np.flatnonzero(np.asarray(key))]
                what = "the structure with every joint slipping" if not stuck else (
                    "the all-stuck structure" if len(stuck) == self.nj else f"the structure with {stuck} stuck")
                amplitude = _phase.particular_amplitude(self.mass_factor, self.structure.damping, stiffness,
                                                        self.load.vector, self.load.omega, what)
                harmonic = _phase.HarmonicPart(self.load.omega, self.load.vector, amplitude,
                                               self.rows @ amplitude - self.rigid_rows)
                prop.add_harmonic(harmonic, self.structure.damping)
            self.cache[key] = prop
            self.n_factorizations += 1
        return prop

    def _rigid_terms(self, t, rows):
        """Scaled Taylor terms (k = 0..3) of the decoupled directions' velocity in signal `rows` at `t`."""
        omega = self.load.omega
        c, s = math.cos(omega * t), math.sin(omega * t)
        derivatives = np.array([omega * s, omega**2 * c, -omega**3 * s, -omega**4 * c])
        factors = np.array([self.tau_ref**k / math.factorial(k) for k in range(_TAYLOR_ORDERS)])
        return self.rigid_rows[rows][:, None] * (derivatives * factors)[None, :]

    # -- local analysis at a switch ---------------------------------------
    def _velocity_derivatives(self, x, v, pattern, sliders, t=0.0):
        """``v, a, a', a''`` under `pattern` at time `t`, shape (4, n), and the pattern force."""
        stiffness, force = _phase.pattern_matrices(self.structure, self.joints, pattern, sliders)
        damping = self.structure.damping
        out = np.empty((_TAYLOR_ORDERS, self.n))
        out[0] = v
        if self.load is None:
            out[1] = self.inverse_mass @ (force - stiffness @ x - damping @ v)
            out[2] = self.inverse_mass @ (-stiffness @ v - damping @ out[1])
            out[3] = self.inverse_mass @ (-stiffness @ out[1] - damping @ out[2])
            return out, force
        omega, load = self.load.omega, self.load.vector
        c, s = math.cos(omega * t), math.sin(omega * t)
        out[1] = self.inverse_mass @ (force + c * load - stiffness @ x - damping @ v)
        out[2] = self.inverse_mass @ (-stiffness @ v - damping @ out[1] - omega * s * load)
        out[3] = self.inverse_mass @ (-stiffness @ out[1] - damping @ out[2] - omega**2 * c * load)
        return out, force

    def _scales(self, t, x, v, condition):
        """Round-off scale of velocity-type quantities, and the time ratio."""
        velocity_scale = float(np.max(np.abs(v), initial=0.0)) + self.omega_ref * (
            float(np.max(np.abs(x), initial=0.0)) + self.x_ref
        )
        noise = 1e3 * EPS * max(condition, 1.0) * velocity_scale
        ratio = 16.0 * EPS * max(abs(t) / self.tau_ref, 1.0)
        return noise, ratio

    def _force_noise(self, x, sliders, condition):
        """Round-off level of the joint forces ``k_j (b_j @ x - y_j)`` (force)."""
        joints = self.joints
        displacement = np.abs(joints.connections) @ np.abs(x)
        if self.load is not None:  # a forced state is the sum of its homogeneous and particular parts
            displacement = displacement + np.sum(np.abs(joints.connections), axis=1) * self.x_ref
        return 1e3 * EPS * max(condition, 1.0) * (
            joints.slip_force + joints.stiffness * (displacement + np.abs(sliders))
        )

    def _taylor_terms(self, derivatives, rows):
        """Scaled Taylor terms of ``rows @ v`` (rows shape (m, n)) -> (m, 4)."""
        factors = np.array([self.tau_ref**k / math.factorial(k) for k in range(_TAYLOR_ORDERS)])
        return (rows @ derivatives.T) * factors[None, :]

    def _choose_pattern(self, t, x, v, sliders, condition):
        """Consistent stick/slip pattern at a switch (see :class:`Exact`)."""
        joints = self.joints
        nj = self.nj
        if nj == 0:
            return np.zeros(0, dtype=int)
        force = joints.forces(x, sliders)
        sigma = np.where(force >= 0.0, 1, -1)
        noise, ratio = self._scales(t, x, v, condition)
        # at the slip limit?  phi = muN - sigma f, with its Taylor terms
        b = joints.connections
        derivatives, _ = self._velocity_derivatives(x, v, np.zeros(nj, dtype=int), sliders, t)
        rate_terms = self._taylor_terms(derivatives, b)  # b @ v^(k) tau^k / k!
        phi0 = joints.slip_force - sigma * force
        # phi^(m+1) tau^(m+1) / (m+1)! = -sigma k_j (b @ v^(m)) tau^(m+1) / (m+1)!
        factors = (self.tau_ref / np.arange(1, 4))[None, :]
        phi_terms = -(sigma * joints.stiffness)[:, None] * rate_terms[:, :3] * factors
        force_noise = self._force_noise(x, sliders, condition)
        threshold = force_noise + np.sum(np.abs(phi_terms) * ratio ** np.arange(1, 4)[None, :], axis=1)
        overshoot = phi0 < -np.maximum(threshold, 1e-8 * joints.slip_force)
        if np.any(overshoot):
            j = int(np.flatnonzero(overshoot)[0])
            raise RuntimeError(
                f"exact integration: joint '{self._element_name(j)}' exceeds its slip force by "
                f"{-phi0[j]:.3g} at t = {t:.17g} (a slip event was missed; increase `samples_per_period`)"
            )
        at_limit = phi0 <= threshold
        pattern = np.zeros(nj, dtype=int)
        if not np.any(at_limit):
            return pattern
        tolerance = noise * np.sum(np.abs(b[at_limit]), axis=1)
        # past the limit by more than round-off (a joint whose force crept
        # over it at high order in time, see `_search`): it slips unless its
        # stretch rate resolvably points back
        over = (phi0 < -threshold)[at_limit]
        seen = set()
        for _ in range(nj + 3):
            derivatives, _ = self._velocity_derivatives(x, v, pattern, sliders, t)
            terms = sigma[at_limit, None] * self._taylor_terms(derivatives, b[at_limit])
            signs = _taylor_sign(terms, tolerance, ratio)
            signs = np.where((signs == 0) & over, 1, signs)
            new = np.zeros(nj, dtype=int)
            new[np.flatnonzero(at_limit)[signs > 0]] = sigma[at_limit][signs > 0]
            if np.array_equal(new, pattern):
                return pattern
            key = new.tobytes()
            if key in seen:
                break
            seen.add(key)
            pattern = new
        names = [self._element_name(e) for e in np.flatnonzero(at_limit)]
        raise RuntimeError(
            f"exact integration: no consistent stick/slip pattern for joints {names} at t = {t:.17g}"
        )

    def _element_name(self, e: int) -> str:
        """The joint of element `e`, with the element's number when the joint has several (``"J[3]"``)."""
        owner = int(self.joints.joint[e])
        owned = np.flatnonzero(self.joints.joint == owner)
        name = self.original.joints[owner].name
        return name if owned.size == 1 else f"{name}[{int(np.searchsorted(owned, e))}]"

    def _signal_signs(self, t, x, v, pattern, sliders, condition):
        """Signs of the extremum signals (DOF and modal velocities) just after `t`."""
        derivatives, _ = self._velocity_derivatives(x, v, pattern, sliders, t)
        rows = self.rows[self.nj :]
        terms = self._taylor_terms(derivatives, rows)
        if self.load is not None:
            terms = terms + self._rigid_terms(t, slice(self.nj, None))
        noise, ratio = self._scales(t, x, v, condition)
        return _taylor_sign(terms, noise * self.row_norm[self.nj :], ratio)

    # -- the run -------------------------------------------------------------
    def run(self) -> TimeResponse:
        start_clock = time.perf_counter()
        structure = self.structure
        joints = self.joints
        x = np.array(self.coordinates.x0, dtype=float)
        v = np.zeros(self.n)
        sliders = joints.release(x)
        initial_energy = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        events = []
        viscous = 0.0
        friction = 0.0
        work = 0.0
        t = 0.0
        condition = 1.0
        pattern = self._choose_pattern(t, x, v, sliders, condition)
        for j in np.flatnonzero(pattern):
            events.append(JointEvent(0.0, int(j), "slip", int(pattern[j])))
        carry = self._signal_signs(t, x, v, pattern, sliders, condition)
        rest_position = None
        n_phases = 0
        stalled = 0
        while True:
            n_phases += 1
            if n_phases > self.method.max_events:
                raise RuntimeError(
                    f"exact integration exceeded max_events = {self.method.max_events} phases at "
                    f"t = {t:.17g} of t_end = {self.t_end}"
                )
            prop = self._propagator(pattern)
            if prop.kind == "expm":
                self.n_fallback_phases += 1
            _, force = _phase.pattern_matrices(structure, joints, pattern, sliders)
            phase = prop.start(x, v, force, t)
            certified = None
            if not np.any(pattern):
                certified = self.equilibrium.certify(x, v, sliders, t)
                if certified is not None and self.t_certified is None:
                    self.t_certified = t
            tau, certified, carry = _PhaseScan(self, prop, phase, t, pattern, sliders, x, v).run(carry, certified)
            x1, v1 = prop.state(phase, tau)
            viscous += prop.viscous(phase, tau)
            if self.load is not None:
                work += prop.work(phase, tau)
            slipping = np.flatnonzero(pattern)
            if slipping.size:
                b = joints.connections[slipping]
                friction += float(np.sum(joints.slip_force[slipping] * np.abs(b @ x1 - b @ x)))
                sliders = sliders.copy()
                x_crit = joints.slip_force[slipping] / joints.stiffness[slipping]
                sliders[slipping] = b @ x1 - pattern[slipping] * x_crit
            reached_end = tau >= self.t_end - t
            self._store_history(prop, phase, t, tau, final=reached_end)
            t_next = self.t_end if reached_end else t + tau
            stalled = stalled + 1 if t_next <= t + 4 * EPS * abs(t) else 0
            if stalled > 50:
                raise RuntimeError(f"exact integration makes no progress at t = {t:.17g}")
            t, x, v = t_next, x1, v1
            condition = prop.condition
            self.progress.update(t)
            if t >= self.t_end:
                rest_position = certified
                break
            new = self._choose_pattern(t, x, v, sliders, condition)
            for j in np.flatnonzero(new != pattern):
                if pattern[j] != 0:
                    events.append(JointEvent(t, int(j), "stick", 0))
                if new[j] != 0:
                    events.append(JointEvent(t, int(j), "slip", int(new[j])))
            pattern = new
            signs = self._signal_signs(t, x, v, pattern, sliders, condition)
            flipped = np.flatnonzero((signs != 0) & (carry != 0) & (signs != carry))
            if flipped.size:
                values = self.rows[self.nj + flipped] @ x + self.row_offset[self.nj + flipped]
                if self.load is not None:
                    values = values - self.rigid_rows[self.nj + flipped] * math.cos(self.load.omega * t)
                for i, value in zip(flipped, values):
                    self.log.add(i, t, value)
            carry = np.where(signs != 0, signs, carry)
        remaining = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        if self.load is not None:
            kinetic, rigid_work = self.coordinates.rigid_energy(self.original.mass, self.force.vector, t)
            remaining += kinetic
            work += rigid_work
            rest_position = None  # a forced structure does not come to rest
        energy = EnergyAccount(initial=initial_energy, remaining=remaining, viscous=viscous, friction=friction,
                               work=None if self.load is None else work)
        if rest_position is not None:
            rest_position = self.coordinates.physical(rest_position)
        diagnostics = {"n_factorizations": self.n_factorizations, "n_patterns": len(self.cache),
                       "n_fallback_phases": self.n_fallback_phases}
        if self.load is not None:
            diagnostics["t_certified"] = self.t_certified
        return self.response(events, rest_position, sliders, energy, n_phases, time.perf_counter() - start_clock,
                             diagnostics)

    def _store_history(self, prop, phase, t0, tau, final):
        if self.history is None:
            return
        lo, hi = self.history.pending(t0, t0 + tau, final)
        if hi <= lo:
            return
        local = np.clip(self.history.times[lo:hi] - t0, 0.0, tau)
        x, v = prop.states(phase, local)
        x, v = self.coordinates.physical(x), self.coordinates.basis @ v
        if self.coordinates.rigid is not None:
            x_r, v_r = self.coordinates.rigid_motion(t0 + local)
            x, v = x + x_r, v + v_r
        self.history.fill(lo, hi, x, v)

    # -- sampling and root finding -----------------------------------------
    def _grid(self, prop, tau_max):
        """Blocks of phase-local sample times, the last one ending at `tau_max`."""
        big_n = self.method.samples_per_period
        two_pi = 2.0 * math.pi
        rate = prop.max_rate if prop.max_rate > 0 else self.omega_ref
        h_osc = two_pi / (big_n * prop.max_frequency) if prop.max_frequency > 0 else math.inf
        h = min(h_osc, two_pi / (big_n * rate))
        growth = two_pi / big_n
        geometric = []
        t = 0.0
        while h < h_osc and t < tau_max and len(geometric) < 10_000:
            t = t + h
            geometric.append(min(t, tau_max))
            h = min(h_osc, max(h, growth * t))
        block = 2 * big_n
        if geometric:
            g = np.array(geometric)
            for i in range(0, len(g), block):
                yield g[i : i + block]
            t = g[-1]
        if t >= tau_max:
            return
        base = t
        k = 0
        while True:
            times = base + h_osc * np.arange(k + 1, k + block + 1)
            if times[-1] >= tau_max:
                times = times[times < tau_max]
                yield np.append(times, tau_max)
                return
            yield times
            k += block
            block = min(2 * block, 4096)


class _PhaseScan:
    """The search of one phase for its end (the first stick/slip switch, or `t_end`), recording its extrema.

    What the search shares: the propagator and the phase's start, the switch
    functions ``value = alpha * obs[val] + beta`` (stuck joints:
    ``muN -+ f_j``; slipping joints: ``s_j b_j @ v``) with their round-off
    levels, and the extremum signals (DOF and modal velocities). Observation
    stack: order 0 of the stretch rows, order 1 of all rows, order 2 of all
    rows (:meth:`observe`).
    """

    def __init__(self, owner: "_ExactRun", prop, phase, t0, pattern, sliders, x0, v0):
        self.owner, self.prop, self.phase, self.t0 = owner, prop, phase, t0
        self.pattern, self.sliders = pattern, sliders
        joints = owner.joints
        nj = owner.nj
        n_rows = owner.n_rows
        self.tau_max = owner.t_end - t0
        noise, self.ratio = owner._scales(t0, x0, v0, prop.condition)
        # -- switch functions: value = alpha * obs[idx] + beta ---------------
        stuck = np.flatnonzero(pattern == 0)
        slip = np.flatnonzero(pattern != 0)
        self.sw_row = np.concatenate([stuck, stuck, slip]).astype(int)
        self.sw_order = np.concatenate([np.zeros(2 * stuck.size, dtype=int), np.ones(slip.size, dtype=int)])
        kd = joints.stiffness
        self.sw_alpha = np.concatenate([-kd[stuck], kd[stuck], pattern[slip].astype(float)])
        self.sw_beta = np.concatenate(
            [
                joints.slip_force[stuck] + kd[stuck] * sliders[stuck],
                joints.slip_force[stuck] - kd[stuck] * sliders[stuck],
                np.zeros(slip.size),
            ]
        )
        self.sw_val = np.where(self.sw_order == 0, self.sw_row, nj + self.sw_row)
        self.sw_der = np.where(self.sw_order == 0, nj + self.sw_row, nj + n_rows + self.sw_row)
        self.ex_row = nj + np.arange(owner.n_signals)
        self.ex_val = nj + self.ex_row
        self.ex_der = nj + n_rows + self.ex_row
        self.ex_noise = noise * owner.row_norm[self.ex_row]
        self.sw_noise = np.concatenate(
            [
                np.tile(owner._force_noise(x0, sliders, prop.condition)[stuck], 2),
                noise * owner.row_norm[slip],
            ]
        )
        self.requests = [(0, slice(0, nj)), (1, slice(None)), (2, slice(None))]

    def observe(self, times):
        """The observation stack at phase-local `times` (rows as in the class docstring)."""
        return np.vstack(self.prop.observe_many(self.phase, times, self.requests))

    def run(self, carry, certified):
        """Find the end of the phase; record the extrema in it.

        Parameters
        ----------
        carry : ndarray of int
            Signs of the extremum signals just after the start (0: unknown).
        certified : ndarray or None
            The rest position if the no-slip certificate already holds.

        Returns
        -------
        ``(tau_end, certified, carry)``: the phase length, the rest position
        if the no-slip certificate holds, the extremum signs at the end.
        """
        owner, prop, phase, t0 = self.owner, self.prop, self.phase, self.t0
        tau_max, ratio, sliders = self.tau_max, self.ratio, self.sliders
        sw_beta = self.sw_beta
        first = self.observe(np.array([0.0]))
        prev_t = 0.0
        prev_sw = self.sw_alpha * first[self.sw_val, 0] + sw_beta
        prev_swd = self.sw_alpha * first[self.sw_der, 0]
        # Functions at zero (to round-off) when the phase starts: the pattern
        # choice found that they do not decrease, to the resolution of their
        # Taylor terms. A joint that sits at its slip force with a force rate
        # below that resolution (a released joint far from the load, whose
        # force moves only at high order in time) may still be driven past
        # the limit later. So such a function is shifted to start at its
        # round-off level: the switch is where it falls that far below its
        # start value (and below zero).
        level = self.sw_noise + np.abs(prev_swd) * ratio * owner.tau_ref
        start_ambiguous = prev_sw <= level
        sw_beta = self.sw_beta = sw_beta + np.where(start_ambiguous, np.maximum(-prev_sw, 0.0) + level, 0.0)
        prev_sw = np.where(start_ambiguous, np.maximum(prev_sw, 0.0) + level, prev_sw)
        prev_swd = np.where(start_ambiguous, np.abs(prev_swd), prev_swd)
        prev_ex = carry.astype(float)  # sign at t0+ (0: unknown)
        prev_exd = first[self.ex_der, 0]
        prev_ex_mag = np.abs(first[self.ex_val, 0])
        ex_sign = carry.copy()
        switches_on = certified is None
        extrema_on = True
        all_stuck = not np.any(self.pattern)
        check_certificate = (
            switches_on and all_stuck and owner.equilibrium.available and bool(np.any(owner.structure.damping))
        )
        for times in owner._grid(prop, tau_max):
            owner.progress.update(t0 + prev_t)
            obs = self.observe(times)
            stop_tau = None
            stop_interval = None
            if switches_on and self.sw_row.size:
                values = self.sw_alpha[:, None] * obs[self.sw_val] + sw_beta[:, None]
                derivs = self.sw_alpha[:, None] * obs[self.sw_der]
                left_v = np.column_stack([prev_sw, values[:, :-1]])
                left_d = np.column_stack([prev_swd, derivs[:, :-1]])
                left_t = np.concatenate([[prev_t], times[:-1]])
                cross = (left_v > 0) & (values <= 0)
                tangent = (left_v > 0) & (values > 0) & (left_d < 0) & (derivs > 0)
                tangent[:, 0] &= ~start_ambiguous
                found = self._first_switch(cross, tangent, left_t, times, left_v, values, left_d, derivs)
                if found is not None:
                    stop_tau, stop_interval = found
            if stop_tau is not None:
                end_obs = self.observe(np.array([stop_tau]))
                cut = stop_interval
                times_ex = np.append(times[:cut], stop_tau)
                obs_ex = np.column_stack([obs[:, :cut], end_obs])
                end_value = end_obs[self.ex_val, 0]
                end_slope = end_obs[self.ex_der, 0]
                ambiguous_end = np.abs(end_value) <= self.ex_noise + np.abs(end_slope) * 16 * EPS * max(
                    t0 + stop_tau, owner.tau_ref
                )
            else:
                times_ex, obs_ex = times, obs
                ambiguous_end = None
            if extrema_on:
                ex_sign, prev_ex, prev_exd, prev_ex_mag = self._extrema_block(
                    prev_t, prev_ex, prev_exd, prev_ex_mag, times_ex, obs_ex, ambiguous_end)
            if stop_tau is not None:
                return stop_tau, None, ex_sign
            prev_t = times[-1]
            if switches_on and self.sw_row.size:
                prev_sw = values[:, -1]
                prev_swd = derivs[:, -1]
                start_ambiguous = np.zeros_like(start_ambiguous)
            tau_b = times[-1]
            if tau_b >= tau_max:
                break
            if check_certificate:
                xb, vb = prop.state(phase, tau_b)
                certified = owner.equilibrium.certify(xb, vb, sliders, t0 + tau_b)
                if certified is not None:
                    switches_on = False
                    check_certificate = False
                    if owner.t_certified is None:
                        owner.t_certified = t0 + tau_b
            if not switches_on and extrema_on and certified is not None and owner.load is None:
                if prop.decay_bound(phase, tau_b) < owner.method.extrema_floor * owner.amplitude_ref:
                    extrema_on = False
                    break
        return tau_max, certified, ex_sign


    def _first_switch(self, cross, tangent, left_t, right_t, left_v, right_v, left_d, right_d):
        """Earliest switch in the block, or None: ``(tau, interval index)``.

        `cross` marks sign changes between samples, `tangent` local minima of
        a positive function (derivative from negative to positive). All local
        minima of the block are refined at once (vectorised Newton on the
        derivative); those at or below zero become brackets. The crossings of
        the earliest interval are then located with ``brentq``.
        """
        prop, phase, t0 = self.prop, self.phase, self.t0
        sw_row, sw_order, sw_alpha, sw_beta = self.sw_row, self.sw_order, self.sw_alpha, self.sw_beta
        cross = cross.copy()
        right_end = np.broadcast_to(right_t, cross.shape).copy()
        tangent = tangent & ~cross
        funcs = intervals = np.zeros(0, dtype=int)
        if np.any(tangent):
            funcs, intervals = np.nonzero(tangent)
            # Prefilter: the cubic Hermite interpolant through the end values
            # and slopes estimates the minimum, with an error below
            # h^4 max|f^(4)| / 384 ~ (h rate)^2 |h f'(b) - h f'(a)| / 384.
            # Only minima that may reach zero are refined.
            width = right_t[intervals] - left_t[intervals]
            fa, fb = left_v[funcs, intervals], right_v[funcs, intervals]
            da, db = left_d[funcs, intervals] * width, right_d[funcs, intervals] * width
            sigma = np.linspace(0.05, 0.95, 19)[:, None]
            estimate = np.min(
                (2 * sigma**3 - 3 * sigma**2 + 1) * fa
                + (sigma**3 - 2 * sigma**2 + sigma) * da
                + (-2 * sigma**3 + 3 * sigma**2) * fb
                + (sigma**3 - sigma**2) * db,
                axis=0,
            )
            rate = max(prop.max_rate, self.owner.omega_ref)
            error = 10.0 * (width * rate) ** 2 * np.abs(db - da) / 384.0
            keep = estimate <= 0.5 * np.minimum(fa, fb) + error
            funcs, intervals = funcs[keep], intervals[keep]
        if funcs.size:
            rows = sw_row[funcs]
            orders = sw_order[funcs]
            alpha = sw_alpha[funcs]

            def evaluate(t, index):
                out = np.empty((2, index.size))
                for order in (0, 1):
                    pick = orders[index] == order
                    if np.any(pick):
                        d1, d2 = prop.observe_pairs(phase, t[pick], (order + 1, order + 2), rows[index][pick])
                        out[0, pick], out[1, pick] = d1, d2
                return out[0] * alpha[index], out[1] * alpha[index]

            t_min = _phase.refine_roots(
                evaluate, left_t[intervals], right_t[intervals],
                left_d[funcs, intervals], right_d[funcs, intervals],
                4 * EPS * (t0 + right_t[intervals]) + 1e-300,
            )
            minimum = np.empty(funcs.size)
            for order in (0, 1):
                pick = orders == order
                if np.any(pick):
                    minimum[pick] = alpha[pick] * prop.observe_pairs(phase, t_min[pick], order, rows[pick])
            minimum += sw_beta[funcs]
            dip = minimum <= 0.0
            cross[funcs[dip], intervals[dip]] = True
            right_end[funcs[dip], intervals[dip]] = t_min[dip]
        if not np.any(cross):
            return None
        interval = int(np.flatnonzero(np.any(cross, axis=0))[0])

        def fun(k):
            row, order, alpha, beta = int(sw_row[k]), int(sw_order[k]), sw_alpha[k], sw_beta[k]
            return lambda tau: alpha * prop.observe_scalar(phase, tau, order, row) + beta

        best = math.inf
        for k in np.flatnonzero(cross[:, interval]):
            f = fun(k)
            a, b = left_t[interval], right_end[k, interval]
            fa, fb = f(a), f(b)
            if fa <= 0:  # round-off at the left end: the switch is immediate
                root = a
            elif fb > 0:
                continue
            else:
                root = _optimize().brentq(f, a, b, xtol=4 * EPS * (t0 + b) + 1e-300, rtol=4 * EPS)
            best = min(best, root)
        if best < math.inf:
            return best, interval
        return None

    def _extrema_block(self, prev_t, prev_sign, prev_der, prev_mag, times, obs, ambiguous_end):
        """Locate the extrema in one block; returns the updated left-state."""
        prop, phase, t0 = self.prop, self.phase, self.t0
        ex_row, ex_val, ex_der, ex_noise = self.ex_row, self.ex_val, self.ex_der, self.ex_noise
        values = obs[ex_val]
        derivs = obs[ex_der]
        signs = np.where(values > 0, 1.0, -1.0)
        if ambiguous_end is not None:
            # the phase ends at the last column: keep the previous sign if the value is round-off
            last_left = signs[:, -2] if values.shape[1] > 1 else prev_sign
            signs[:, -1] = np.where(ambiguous_end, np.where(last_left != 0, last_left, signs[:, -1]), signs[:, -1])
        left_sign = np.column_stack([prev_sign, signs[:, :-1]])
        left_der = np.column_stack([prev_der, derivs[:, :-1]])
        left_mag = np.column_stack([prev_mag, np.abs(values[:, :-1])])
        left_t = np.concatenate([[prev_t], times[:-1]])
        magnitude = np.maximum(left_mag, np.abs(values))
        loud = magnitude > ex_noise[:, None]
        change = (left_sign != 0) & (left_sign != signs) & loud
        # a pair of roots inside one interval: |v| decreases then increases
        tangent = (left_sign == signs) & (left_sign * left_der < 0) & (signs * derivs > 0) & loud
        if ambiguous_end is not None:
            change[:, -1] &= ~ambiguous_end
        signal_idx, interval_idx = np.nonzero(change)
        a = left_t[interval_idx]
        b = times[interval_idx]
        if np.any(tangent):
            ts, ti = np.nonzero(tangent)
            t_min = self._refine(ex_row[ts], left_t[ti], times[ti], left_der[ts, ti], derivs[ts, ti], 2)
            v_min = prop.observe_pairs(phase, t_min, 1, ex_row[ts])
            split = (np.sign(v_min) != left_sign[ts, ti]) & (np.abs(v_min) > ex_noise[ts])
            if np.any(split):
                ts, ti, tm = ts[split], ti[split], t_min[split]
                signal_idx = np.concatenate([signal_idx, ts, ts])
                a = np.concatenate([a, left_t[ti], tm])
                b = np.concatenate([b, tm, times[ti]])
        if signal_idx.size:
            fa = prop.observe_pairs(phase, a, 1, ex_row[signal_idx])
            fb = prop.observe_pairs(phase, b, 1, ex_row[signal_idx])
            # round-off at an ambiguous start: use the known sign
            bad = fa * fb > 0
            for k in np.flatnonzero(bad):
                # only at an ambiguous start (value at t0 is round-off): scan for a point with the known sign
                want = -np.sign(fb[k])
                row = int(ex_row[signal_idx[k]])
                for power in range(60, 0, -1):
                    point = a[k] + (b[k] - a[k]) * 2.0**-power
                    value = prop.observe_scalar(phase, point, 1, row)
                    if np.sign(value) == want:
                        a[k], fa[k] = point, value
                        break
            keep = fa * fb <= 0
            signal_idx, a, b, fa, fb = signal_idx[keep], a[keep], b[keep], fa[keep], fb[keep]
            roots = self._refine(ex_row[signal_idx], a, b, fa, fb, 1)
            root_values = (prop.observe_pairs(phase, roots, 0, ex_row[signal_idx])
                           + self.owner.row_offset[ex_row[signal_idx]])
            for i, tau, value in zip(signal_idx, roots, root_values):
                self.owner.log.add(i, t0 + float(tau), value)
        return signs[:, -1], signs[:, -1], derivs[:, -1], np.abs(values[:, -1])

    def _refine(self, rows, a, b, fa, fb, order):
        """Vectorised roots of the ``order``-th derivative of `rows` in ``[a, b]``."""
        prop, phase = self.prop, self.phase

        def evaluate(t, index):
            return prop.observe_pairs(phase, t, (order, order + 1), rows[index])

        return _phase.refine_roots(evaluate, a, b, fa, fb, 4 * EPS * (self.t0 + np.abs(b)) + 1e-300)
