"""The exact integrator on a single DOF: every phase, switch and extremum in closed form.

With one DOF and the stick/slip pattern fixed, a phase is the damped
oscillator (NOTES.md §4, :mod:`jointdyn.simulate._phase`)::

    m x'' + c x' + K_p x = f_p,   u = x - f_p / K_p
    u(t) = exp(-sigma t) (A cos(w t) + B sin(w t)),     sigma = c / (2 m)
    v(t) = exp(-sigma t) (C cos(w t) + D sin(w t)) = R exp(-sigma t) cos(w t - theta)

with ``w = sqrt(K_p / m - sigma^2)``, ``A = u0``, ``B = (v0 + sigma u0) / w``,
``C = v0``, ``D = -(K_p u0 / m + sigma v0) / w`` and ``theta = atan2(D, C)``.
So the extrema (velocity zeros) are at ``t_n = (theta + pi/2 + n pi) / w``,
exactly, and ``u`` is monotone between them:

- a slipping joint sticks at the first velocity zero;
- a stuck joint slips where ``u`` leaves the interval in which its force is
  below its slip force. ``|u|`` at the turning points shrinks by
  ``exp(-sigma pi / w)`` each half cycle, so only the segments up to the
  first two turning points can leave it: the crossing is found on a
  monotone segment by a safeguarded Newton iteration (to ``4 eps t``);
- a phase in which no joint can switch again (the energy certificate of
  :class:`~jointdyn.simulate._phase.StuckEquilibrium`, or no crossing in those
  two segments) has all its extrema in one vectorised pass.

The decisions at a switch (which joints slip, the signs of the extremum
signals just after it) are those of the general path,
:class:`~jointdyn.simulate.exact._ExactRun`, written for scalars: the
Taylor terms of the stretch rate and of the velocity, with the same
round-off levels. Results agree with the general path to round-off
(``tests/test_simulate_closed_form.py``).

Applies to a structure of one DOF whose phases are all underdamped with
a positive stiffness (``zeta < 0.9`` with every joint slipping, and the
general path would use its eigen propagator for every phase); otherwise
:func:`run` returns None and the general path runs.
"""

from __future__ import annotations

import math
import time

import numpy as np

from jointdyn.results import EnergyAccount, JointEvent
from jointdyn.simulate import _common, _phase
from jointdyn.simulate._phase import EPS, StuckEquilibrium

#: Largest damping ratio of a phase handled here (with every joint slipping); above it the general path.
MAX_ZETA = 0.9

_TAYLOR_FACTORS = (1.0, 1.0, 0.5, 1.0 / 6.0)  # 1 / k!, k = 0..3
_HALF_PI = 0.5 * math.pi


def _taylor_sign(t0, t1, t2, t3, tolerance, ratio):
    """:func:`jointdyn.simulate.exact._taylor_sign` of one function with terms ``t0..t3``: +1, -1 or 0 (round-off)."""
    m1, m2, m3 = abs(t1), abs(t2), abs(t3)
    if abs(t0) > tolerance + ratio * (m1 + ratio * (m2 + ratio * m3)):
        return 1 if t0 > 0.0 else -1
    if m1 > tolerance + ratio * (m2 + ratio * m3):
        return 1 if t1 > 0.0 else -1
    if m2 > tolerance + ratio * m3:
        return 1 if t2 > 0.0 else -1
    if m3 > tolerance:
        return 1 if t3 > 0.0 else -1
    return 0


class _Pattern:
    """The oscillator of one set of stuck joints (cached per set)."""

    __slots__ = ("stiffness", "omega_squared", "omega_d", "condition", "decay")

    def __init__(self, stiffness, mass, sigma):
        self.stiffness = stiffness
        self.omega_squared = stiffness / mass
        self.omega_d = math.sqrt(self.omega_squared - sigma * sigma)
        zeta = sigma / math.sqrt(self.omega_squared)
        #: condition number of the eigenvector matrix in balanced coordinates, as the general path's
        self.condition = math.sqrt((1.0 + zeta) / (1.0 - zeta))
        #: factor on |u| per half cycle
        self.decay = math.exp(-sigma * math.pi / self.omega_d)


def applies(structure, recording) -> bool:
    """Whether :func:`run` handles `structure` (one DOF, every phase underdamped with positive stiffness)."""
    if structure.n_dof != 1:
        return False
    mass = float(structure.mass[0, 0])
    stiffness = float(structure.stiffness[0, 0])
    damping = float(structure.damping[0, 0])
    if not stiffness > 0.0:
        return False
    sigma = 0.5 * damping / mass
    if not sigma * sigma < MAX_ZETA**2 * stiffness / mass:
        return False
    # where the general path would take the matrix-exponential path (its condition limit), so do we
    zeta = sigma / math.sqrt(stiffness / mass)
    return math.sqrt((1.0 + zeta) / (1.0 - zeta)) <= _phase.CONDITION_LIMIT


def run(method, model, t_end: float, recording, progress=None):
    """The exact integration of a single-DOF `model` (see the module docstring), or None if it does not apply."""
    structure = model.structure
    if not applies(structure, recording):
        return None
    return _SingleDofRun(method, model, t_end, recording).run()


class _SingleDofRun:
    """One run; state as Python floats."""

    def __init__(self, method, model, t_end, recording):
        self.method = method
        self.model = model
        self.t_end = float(t_end)
        self.recording = recording
        structure = model.structure
        self.structure = structure
        self.m = float(structure.mass[0, 0])
        self.k = float(structure.stiffness[0, 0])
        self.c = float(structure.damping[0, 0])
        self.sigma = 0.5 * self.c / self.m
        joints = structure.joint_elements()
        self.joints = joints
        self.beta = joints.connections[:, 0].tolist()
        self.kd = joints.stiffness.tolist()
        self.mun = joints.slip_force.tolist()
        self.nj = len(self.kd)
        # element names in messages: the joint's, with the element's number when it has several ("J[3]")
        owners = joints.joint.tolist()
        self.names = [structure.joints[owner].name if owners.count(owner) == 1
                      else f"{structure.joints[owner].name}[{owners[:e].count(owner)}]" for e, owner in enumerate(owners)]
        stuck = self.k + sum(b * b * kd for b, kd in zip(self.beta, self.kd))
        self.stuck_stiffness = stuck
        self.omega_ref = math.sqrt(stuck / self.m)
        self.tau_ref = 1.0 / self.omega_ref
        self.x_ref = abs(float(model.initial_displacement[0])) or 1.0
        # the signals: the DOF (if tracked), then the modal coordinates w_i x
        weights = [1.0] * recording.n_tracked
        if recording.modes is not None:
            weights += (recording.modes[0] * self.m).tolist()
        self.weights = weights
        self.times = [[] for _ in weights]
        self.values = [[] for _ in weights]
        self.n_extrema = 0
        self.max_extrema = getattr(method, "max_extrema", None)
        self.patterns = {}  # pattern -> _Pattern
        self.stuck_sets = {}  # stuck set -> _Pattern
        self.all_stuck = (0,) * self.nj
        self.history = None if recording.times is None else _common.History(recording.times, 1)

    # -- joints --------------------------------------------------------------
    def _pattern(self, pattern):
        """The :class:`_Pattern` of `pattern` (a tuple: 0 stuck, +1 / -1 slipping), cached."""
        data = self.patterns.get(pattern)
        if data is None:
            key = tuple(s == 0 for s in pattern)
            data = self.stuck_sets.get(key)
            if data is None:
                stiffness = self.k + sum(b * b * kd for b, kd, stuck in zip(self.beta, self.kd, key) if stuck)
                data = self.stuck_sets[key] = _Pattern(stiffness, self.m, self.sigma)
            self.patterns[pattern] = data
        return data

    def _force(self, pattern, sliders):
        """``f_p`` of the pattern (force)."""
        total = 0.0
        for b, kd, mun, s, y in zip(self.beta, self.kd, self.mun, pattern, sliders):
            total += kd * b * y if s == 0 else -s * mun * b
        return total

    def _taylor(self, x, v, pattern, sliders):
        """Scaled Taylor terms ``x^(k+1) tau^k / k!`` (k = 0..3) of the velocity under `pattern`."""
        m, c, tau = self.m, self.c, self.tau_ref
        stiffness = self._pattern(pattern).stiffness
        a = (self._force(pattern, sliders) - stiffness * x - c * v) / m
        jerk = (-stiffness * v - c * a) / m
        snap = (-stiffness * a - c * jerk) / m
        return v, a * tau, jerk * (0.5 * tau * tau), snap * (tau * tau * tau / 6.0)

    def _scales(self, t, x, v, condition):
        velocity_scale = abs(v) + self.omega_ref * (abs(x) + self.x_ref)
        noise = 1e3 * EPS * max(condition, 1.0) * velocity_scale
        ratio = 16.0 * EPS * max(abs(t) / self.tau_ref, 1.0)
        return noise, ratio

    def _force_noise(self, j, x, y, condition):
        return 1e3 * EPS * max(condition, 1.0) * (self.mun[j] + self.kd[j] * (abs(self.beta[j]) * abs(x) + abs(y)))

    def _switch(self, t, x, v, sliders, condition):
        """``(pattern, velocity sign just after t)`` at a switch.

        :meth:`jointdyn.simulate.exact._ExactRun._choose_pattern` and
        ``_signal_signs`` for one DOF (the same Taylor tests and round-off
        levels).
        """
        nj = self.nj
        noise, ratio = self._scales(t, x, v, condition)
        stuck = self.all_stuck
        if nj == 0:
            return stuck, _taylor_sign(*self._taylor(x, v, stuck, sliders), noise, ratio)
        r0, r1, r2, r3 = self._taylor(x, v, stuck, sliders)  # x^(k+1) tau^k / k!
        tau = self.tau_ref
        limit = []
        for j in range(nj):
            b, kd, mun, y = self.beta[j], self.kd[j], self.mun[j], sliders[j]
            force = kd * (b * x - y)
            s = 1 if force >= 0.0 else -1
            phi0 = mun - s * force
            scale = abs(kd * b) * tau
            threshold = self._force_noise(j, x, y, condition) + scale * ratio * (
                abs(r0) + ratio * (abs(r1) / 2.0 + ratio * abs(r2) / 3.0))
            if phi0 < -max(threshold, 1e-8 * mun):
                raise RuntimeError(
                    f"exact integration: joint '{self.names[j]}' exceeds its slip force by {-phi0:.3g} at "
                    f"t = {t:.17g} (a slip event was missed; increase `samples_per_period`)"
                )
            if phi0 <= threshold:
                limit.append((j, s, noise * abs(b), phi0 < -threshold, s * b))
        if not limit:
            return stuck, _taylor_sign(r0, r1, r2, r3, noise, ratio)
        pattern = stuck
        seen = set()
        for _ in range(nj + 3):
            new = [0] * nj
            for j, s, tolerance, past, factor in limit:
                sign = _taylor_sign(factor * r0, factor * r1, factor * r2, factor * r3, tolerance, ratio)
                if sign > 0 or (sign == 0 and past):
                    new[j] = s
            new = tuple(new)
            if new == pattern:
                return pattern, _taylor_sign(r0, r1, r2, r3, noise, ratio)
            if new in seen:
                break
            seen.add(new)
            pattern = new
            r0, r1, r2, r3 = self._taylor(x, v, pattern, sliders)
        names = [self.names[item[0]] for item in limit]
        raise RuntimeError(f"exact integration: no consistent stick/slip pattern for joints {names} at t = {t:.17g}")

    def _certify(self, x, v, sliders):
        """The stuck equilibrium if no joint can slip again (:meth:`StuckEquilibrium.certify`), else None."""
        stiffness = self.stuck_stiffness
        x_p = sum(kd * b * y for kd, b, y in zip(self.kd, self.beta, sliders)) / stiffness
        u = x - x_p
        energy = 0.5 * u * stiffness * u + 0.5 * v * self.m * v
        bound = math.inf
        for b, kd, mun, y in zip(self.beta, self.kd, self.mun, sliders):
            margin = mun - abs(kd * (b * x_p - y))
            if margin < 0.0:
                return None
            bound = min(bound, margin**2 / (2.0 * kd**2 * (b * b / stiffness)))
        return x_p if energy <= bound * (1.0 + StuckEquilibrium.SLACK) else None

    def _energy(self, x, v, sliders):
        joint = sum(0.5 * (kd * (b * x - y)) ** 2 / kd for b, kd, y in zip(self.beta, self.kd, sliders))
        return 0.5 * self.k * x * x + 0.5 * self.m * v * v + joint

    # -- output ----------------------------------------------------------------
    def _log(self, time_, value):
        for i, w in enumerate(self.weights):
            if w != 0.0:
                self.times[i].append(time_)
                self.values[i].append(w * value)
        self._count(1)

    def _count(self, n):
        self.n_extrema += n * sum(1 for w in self.weights if w != 0.0)
        if self.max_extrema is not None and self.n_extrema > self.max_extrema:
            raise RuntimeError(
                f"exact integration: more than max_extrema = {self.max_extrema} extrema recorded "
                f"(raise `max_extrema` on the method, CLI --max-extrema)"
            )

    # -- the run ---------------------------------------------------------------
    def run(self):
        start_clock = time.perf_counter()
        sigma = self.sigma
        t_end = self.t_end
        nj = self.nj
        beta, kd, mun = self.beta, self.kd, self.mun
        x = float(self.model.initial_displacement[0])
        v = 0.0
        sliders = []
        for b, k, f in zip(beta, kd, mun):
            stretch = b * x
            sliders.append(math.copysign(max(abs(stretch) - f / k, 0.0), stretch) if stretch != 0.0 else 0.0)
        initial_energy = self._energy(x, v, sliders)
        events = []
        viscous = friction = 0.0
        t = 0.0
        condition = 1.0
        pattern, carry = self._switch(t, x, v, sliders, condition)
        for j in range(nj):
            if pattern[j]:
                events.append(JointEvent(0.0, j, "slip", pattern[j]))
        rest_position = None
        n_phases = 0
        stalled = 0
        floor = self.method.extrema_floor * self.x_ref
        while True:
            n_phases += 1
            if n_phases > self.method.max_events:
                raise RuntimeError(
                    f"exact integration exceeded max_events = {self.method.max_events} phases at "
                    f"t = {t:.17g} of t_end = {t_end}"
                )
            data = self._pattern(pattern)
            w, w2 = data.omega_d, data.omega_squared
            x_e = self._force(pattern, sliders) / data.stiffness
            u0 = x - x_e
            coef_a, coef_b = u0, (v + sigma * u0) / w
            coef_c, coef_d = v, -(w2 * u0 + sigma * v) / w
            theta = math.atan2(coef_d, coef_c)
            noise, ratio = self._scales(t, x, v, data.condition)
            tau_max = t_end - t
            # velocity zeros: tau_n = pi (n + base) / w; the first after the start
            base = (theta + _HALF_PI) / math.pi
            first = math.floor(-base) + 1 if abs(v) > noise else round(-base) + 1
            half = math.pi / w

            def root(n):
                return (n + base) * half

            def state(tau):
                e = math.exp(-sigma * tau)
                cos, sin = math.cos(w * tau), math.sin(w * tau)
                return e * (coef_a * cos + coef_b * sin), e * (coef_c * cos + coef_d * sin)

            certified = self._certify(x, v, sliders) if not any(pattern) else None
            tau_end = tau_max
            switched = False
            if certified is None and nj:
                tau_end, switched = self._phase_end(t, x, v, x_e, u0, pattern, sliders, data, first, root, state,
                                                    ratio, tau_max, math.hypot(coef_a, coef_b),
                                                    math.atan2(coef_b, coef_a))
            # extrema inside the phase
            u1, v1 = state(tau_end)
            if switched:
                ambiguous = abs(v1) <= noise + abs(w2 * u1 + 2.0 * sigma * v1) * 16 * EPS * max(t + tau_end, self.tau_ref)
                last = round(tau_end / half - base) if ambiguous else math.ceil(tau_end / half - base) - 1
                if not ambiguous and root(last) >= tau_end:
                    last -= 1
            else:
                last = math.floor(tau_end / half - base)
                while root(last) > tau_end:
                    last -= 1
                while root(last + 1) <= tau_end:
                    last += 1
            count = last - first + 1
            if count > 0 and carry != 0:
                amplitude = math.hypot(coef_c, coef_d)
                logged = count
                if sigma > 0.0:
                    # extrema whose velocity swing is round-off are not resolved (the general path's
                    # `loud` test), and once no joint can slip again the search stops where the motion
                    # about the rest position is round-off (`extrema_floor`)
                    reach = math.log(amplitude / noise) / sigma if amplitude > noise else -math.inf
                    if certified is not None:
                        size = math.hypot(coef_a, coef_b)
                        reach = min(reach, math.log(size / floor) / sigma if size > floor else -math.inf)
                    if reach < root(first + count - 1):
                        logged = max(0, min(count, math.floor(reach / half - base) - first + 1))
                elif not amplitude > noise:
                    logged = 0
                if logged:
                    self._extrema(t, x_e, first, logged, base, half, coef_a, coef_b, sigma, w)
                if count % 2:
                    carry = -carry
            x1, v1 = x_e + u1, v1
            viscous += self._viscous(coef_c, coef_d, sigma, w, tau_end)
            if any(pattern):
                sliders = list(sliders)
                for j in range(nj):
                    if pattern[j]:
                        friction += mun[j] * abs(beta[j] * x1 - beta[j] * x)
                        sliders[j] = beta[j] * x1 - pattern[j] * (mun[j] / kd[j])
            reached_end = tau_end >= t_end - t
            if self.history is not None:
                self._store_history(t, tau_end, x_e, coef_a, coef_b, coef_c, coef_d, sigma, w, reached_end)
            t_next = t_end if reached_end else t + tau_end
            stalled = stalled + 1 if t_next <= t + 4 * EPS * abs(t) else 0
            if stalled > 50:
                raise RuntimeError(f"exact integration makes no progress at t = {t:.17g}")
            t, x, v = t_next, x1, v1
            condition = data.condition
            if t >= t_end:
                if certified is None and not any(pattern):
                    certified = self._certify(x, v, sliders)
                rest_position = certified
                break
            new, sign = self._switch(t, x, v, sliders, condition)
            if new != pattern:
                for j in range(nj):
                    if new[j] != pattern[j]:
                        if pattern[j] != 0:
                            events.append(JointEvent(t, j, "stick", 0))
                        if new[j] != 0:
                            events.append(JointEvent(t, j, "slip", new[j]))
            pattern = new
            if sign != 0 and carry != 0 and sign != carry:
                self._log(t, x)
            carry = sign if sign != 0 else carry
        remaining = self._energy(x, v, sliders)
        energy = EnergyAccount(initial=initial_energy, remaining=remaining, viscous=viscous, friction=friction)
        log = _common.ExtremaLog(len(self.weights))
        log.times, log.values = self.times, self.values
        diagnostics = {"n_factorizations": len(self.stuck_sets), "n_patterns": len(self.stuck_sets),
                       "n_fallback_phases": 0, "kernel": "closed-form"}
        return _common.time_response(
            self.method.name, self.model, t_end, self.recording, log, events,
            None if rest_position is None else np.array([rest_position]), np.array(sliders, dtype=float), energy,
            self.history, n_phases, time.perf_counter() - start_clock, diagnostics)

    def _phase_end(self, t, x, v, x_e, u0, pattern, sliders, data, first, root, state, ratio, tau_max, size, phase):
        """``(tau, switched)``: the end of a phase (first switch, or `tau_max`).

        ``u = size exp(-sigma tau) cos(omega_d tau - phase)`` in the phase.
        """
        nj = self.nj
        beta, kd, mun = self.beta, self.kd, self.mun
        tau_end = tau_max
        if any(pattern):
            stop = root(first)  # a slipping joint sticks at the first velocity zero
            if stop <= tau_max:
                tau_end = stop
        # the interval of u in which every stuck joint stays below its slip force
        low, high = -math.inf, math.inf
        low_shift = high_shift = 0.0
        for j in range(nj):
            if pattern[j] != 0:
                continue
            b, y = beta[j], sliders[j]
            reach = mun[j] / kd[j]
            ends = sorted(((y - reach) / b - x_e, (y + reach) / b - x_e))
            # a joint at its limit at the start (within round-off): the switch is where it passes it by that level
            shift = (self._force_noise(j, x, y, data.condition) + abs(kd[j] * b * v) * ratio * self.tau_ref) / (kd[j] * abs(b))
            if ends[0] > low:
                low, low_shift = ends[0], (shift if u0 - ends[0] <= shift else 0.0)
            if ends[1] < high:
                high, high_shift = ends[1], (shift if ends[1] - u0 <= shift else 0.0)
        if low == -math.inf and high == math.inf:
            return tau_end, tau_end < tau_max
        low -= low_shift
        high += high_shift
        # monotone segments [0, t_first], [t_first, t_first + 1]: the only ones that can leave [low, high]
        left, u_left = 0.0, u0
        for n in (first, first + 1):
            right = min(root(n), tau_end)
            u_right, _ = state(right)
            target = high if u_right >= high else (low if u_right <= low else None)
            if target is not None:
                return self._crossing(t, left, right, u_left, u_right, target, state, size, phase, data.omega_d, self.sigma), True
            if right >= tau_end:
                break
            left, u_left = right, u_right
        return tau_end, tau_end < tau_max

    @staticmethod
    def _crossing(t0, a, b, ua, ub, target, state, size, phase, w, sigma):
        """Root of ``u(tau) = target`` on ``[a, b]`` where `u` is monotone.

        ``u = size exp(-sigma tau) cos(w tau - phase)``: the start is the
        arccos of the level against the envelope at the secant point, then
        Newton's method kept in the bracket (bisection otherwise), to
        ``4 eps t`` or until ``u - target`` is round-off.
        """
        fa, fb = ua - target, ub - target
        if fb == 0.0:
            return b
        if fa == 0.0 or fa * fb > 0.0:  # at the level at the start (round-off): immediate
            return a
        xtol = 4 * EPS * (t0 + b) + 1e-300
        ftol = 4 * EPS * (abs(target) + size)
        lo, hi = a, b
        negative_lo = fa < 0.0
        tau = a + (b - a) * fa / (fa - fb)
        level = target / (size * math.exp(-sigma * tau))
        if -1.0 < level < 1.0:
            angle = math.acos(level)
            center = w * tau - phase
            best = None
            for psi in (angle, -angle):
                candidate = (psi + 2.0 * math.pi * round((center - psi) / (2.0 * math.pi)) + phase) / w
                if a < candidate < b and (best is None or abs(candidate - tau) < abs(best - tau)):
                    best = candidate
            if best is not None:
                tau = best
        for _ in range(100):
            u, du = state(tau)
            f = u - target
            if abs(f) <= ftol:
                return tau
            if (f < 0.0) == negative_lo:
                lo = tau
            else:
                hi = tau
            newton = tau - f / du if du != 0.0 else math.nan
            if not (min(lo, hi) < newton < max(lo, hi)):
                newton = 0.5 * (lo + hi)
            if abs(newton - tau) <= xtol or abs(hi - lo) <= xtol:
                return newton
            tau = newton
        return tau

    def _extrema(self, t0, x_e, first, count, base, half, a, b, sigma, w):
        """Log `count` extrema from the velocity zero `first` on."""
        self._count(count)
        if count <= 8:
            for n in range(first, first + count):
                tau = (n + base) * half
                e = math.exp(-sigma * tau)
                value = x_e + e * (a * math.cos(w * tau) + b * math.sin(w * tau))
                for i, weight in enumerate(self.weights):
                    if weight != 0.0:
                        self.times[i].append(t0 + tau)
                        self.values[i].append(weight * value)
            return
        tau = (np.arange(first, first + count) + base) * half
        values = x_e + np.exp(-sigma * tau) * (a * np.cos(w * tau) + b * np.sin(w * tau))
        times = (t0 + tau).tolist()
        for i, weight in enumerate(self.weights):
            if weight != 0.0:
                self.times[i].extend(times)
                self.values[i].extend((weight * values).tolist())

    def _viscous(self, c_, d_, sigma, w, tau):
        """``integral_0^tau c v^2 dt`` (energy), closed form."""
        if sigma == 0.0 or tau <= 0.0:
            return 0.0
        i0 = -math.expm1(-2.0 * sigma * tau) / (2.0 * sigma)
        # integral of exp(z t) = expm1(z tau) / z, z = -2 sigma + 2 i w, expm1 written out accurately
        angle = 2.0 * w * tau
        expm1 = complex(math.expm1(-2.0 * sigma * tau) * math.cos(angle) - 2.0 * math.sin(0.5 * angle) ** 2,
                        math.exp(-2.0 * sigma * tau) * math.sin(angle))
        j = expm1 / complex(-2.0 * sigma, 2.0 * w)
        return self.c * (0.5 * (c_ * c_ + d_ * d_) * i0 + 0.5 * (c_ * c_ - d_ * d_) * j.real + c_ * d_ * j.imag)

    def _store_history(self, t0, tau, x_e, a, b, c_, d_, sigma, w, final):
        history = self.history
        lo, hi = history.pending(t0, t0 + tau, final)
        if hi <= lo:
            return
        local = np.clip(history.times[lo:hi] - t0, 0.0, tau)
        e = np.exp(-sigma * local)
        cos, sin = np.cos(w * local), np.sin(w * local)
        history.fill(lo, hi, (x_e + e * (a * cos + b * sin))[None, :], (e * (c_ * cos + d_ * sin))[None, :])
