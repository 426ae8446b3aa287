"""The single-DOF swing map: turning point to turning point along the stick/slip path, exactly.

A single-DOF structure ``m x'' + c x' + k x = -sum_e beta_e f_e`` with Jenkins
elements ``f_e = k_e (beta_e x - y_e)``, ``|f_e| <= F_e`` (stretch
``beta_e x``; ``beta_e = 1`` for a joint to ground, ``phi_ij`` in a modal
SDF). At a turning point every element is stuck (its stretch rate reverses).
The mass then moves in the direction ``d = -sign(k x + sum beta_e f_e)`` of
the net restoring force, monotonically until the next turning point, so
every element's stretch is monotone during the half-swing: element ``e``
stays stuck until its force reaches ``s_e F_e`` (``s_e = sign(beta_e d)``),
at ``x_e = (y_e + s_e F_e / k_e) / beta_e``, and slips from there to the end
of the half-swing. The half-swing is therefore a sequence of linear phases
(:class:`~jointdyn.estimate._oscillator.Phase`) whose stiffness drops by
``beta_e^2 k_e`` at each slip onset, the onsets taken in the order of their
distance from the turning point. The last phase ends where the velocity
vanishes (closed form); the slipped sliders are then
``y_e = beta_e x_b - s_e F_e / k_e``: the slider state carried to the next
half-swing.

Every step is a closed form or the root of a monotone function located to
round-off, so the map reproduces the exact response for any viscous
damping ``c`` (the undamped case is the work-energy balance of the
piecewise-linear path). A half-swing in which no element slips is a linear
stuck half-swing, and then every later one is too (*lock-in*): the force
of each element is linear in ``x`` and, with amplitudes about the offset
``x_off = sum_e beta_e k_e y_e / K_s`` decreasing, stays between its values
at the two ends of the first stuck half-swing. From the lock-in on, the
extrema are those of the stuck linear oscillator about ``x_off`` in closed
form (:func:`jointdyn.estimate._decay.linear_extrema`).
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn.estimate import _decay
from jointdyn.estimate._oscillator import Phase

_EPS = 2.220446049250313e-16

#: Stiffness below this fraction of the stuck stiffness counts as zero (an element-free mechanism phase).
_ZERO_STIFFNESS = 1e-13


class SdfSwing(tuple):
    """``(time, amplitude, slipping, friction, viscous)`` of one half-swing (see :class:`SdfMap`)."""

    __slots__ = ()


class SdfMap:
    """The swing map of one single-DOF system (plain floats, read once).

    Parameters
    ----------
    mass, stiffness, damping : float
        ``m`` (mass), ``k`` without the joints (force/length), ``c``
        (force*time/length).
    beta, element_stiffness, element_slip : sequence of float
        Connection factor ``beta_e`` (-), stiffness ``k_e`` (force/length) and
        slip force ``F_e`` (force) of each Jenkins element.
    owner : sequence of int
        Joint index of each element (for counting slipping joints).
    """

    def __init__(self, mass, stiffness, damping, beta, element_stiffness, element_slip, owner):
        self.m = float(mass)
        self.k = float(stiffness)
        self.c = float(damping)
        self.beta = [float(b) for b in beta]
        self.ke = [float(k) for k in element_stiffness]
        self.fe = [float(f) for f in element_slip]
        self.owner = [int(j) for j in owner]
        self.n = len(self.beta)
        self.stuck_stiffness = self.k + sum(b * b * k for b, k in zip(self.beta, self.ke))
        if not self.stuck_stiffness > 0.0:
            raise ValueError("the swing map needs a positive stiffness with the joints stuck, got "
                             f"{self.stuck_stiffness}")
        self.zero = _ZERO_STIFFNESS * self.stuck_stiffness
        sigma = 0.5 * self.c / self.m
        omega_n = math.sqrt(self.stuck_stiffness / self.m)
        self.stuck_sigma = sigma
        self.stuck_omega_d = _decay.damped_frequency(omega_n, sigma / omega_n)

    def release(self, x0):
        """Sliders after the quasi-static push to `x0` (NOTES.md §1), stretch units (length)."""
        out = []
        for b, k, f in zip(self.beta, self.ke, self.fe):
            e = b * x0
            excess = abs(e) - f / k
            out.append(math.copysign(excess, e) if excess > 0.0 else 0.0)
        return out

    def offset(self, sliders):
        """``x_off = sum_e beta_e k_e y_e / K_s`` (length): the stuck equilibrium."""
        return sum(b * k * y for b, k, y in zip(self.beta, self.ke, sliders)) / self.stuck_stiffness

    def half_swing(self, x, sliders, energy=True):
        """One half-swing from the turning point `x` with `sliders` (all stuck).

        Returns ``(duration, x_end, new_sliders, n_slipped_joints, friction, viscous)``,
        or None if the state is an equilibrium (no motion); ``duration`` inf
        if the motion creeps to an equilibrium without turning (then
        ``x_end`` is that equilibrium).
        """
        beta, ke, fe = self.beta, self.ke, self.fe
        forces = [k * (b * x - y) for b, k, y in zip(beta, ke, sliders)]
        restoring = self.k * x + sum(b * f for b, f in zip(beta, forces))
        if restoring == 0.0:
            return None
        d = -1.0 if restoring > 0.0 else 1.0
        onsets = []
        for e in range(self.n):
            b = beta[e]
            if b == 0.0:
                continue
            s = 1.0 if b * d > 0.0 else -1.0
            x_on = (sliders[e] + s * fe[e] / ke[e]) / b
            onsets.append((d * (x_on - x), x_on, e, s))
        onsets.sort()
        stiffness = self.stuck_stiffness
        force = sum(b * k * y for b, k, y in zip(beta, ke, sliders))
        t = 0.0
        v = 0.0
        viscous = 0.0
        slipped = []
        position = x
        next_onset = 0
        while True:
            phase = Phase(self.m, self.c, stiffness, force, position, v, self.zero)
            t_turn = phase.turning_time()
            if next_onset < len(onsets):
                _, x_on, e, s = onsets[next_onset]
                if d * (x_on - position) <= 0.0:  # onset at the phase start (ties, zero slip force)
                    reached, tau = True, 0.0
                else:
                    if math.isfinite(t_turn):
                        reached = d * (phase.state(t_turn)[0] - x_on) >= 0.0
                    elif phase.free:
                        reached = True
                    else:
                        reached = d * (phase.xp - x_on) > 0.0
                    tau = phase.crossing_time(x_on, t_turn) if reached else 0.0
                if reached:
                    if tau > 0.0:
                        _, v = phase.state(tau)
                        if energy:
                            viscous += phase.viscous_loss(tau)
                        t += tau
                    position = x_on
                    stiffness -= beta[e] * beta[e] * ke[e]
                    force += -beta[e] * ke[e] * sliders[e] - beta[e] * s * fe[e]
                    slipped.append((e, s))
                    next_onset += 1
                    continue
            if energy:
                viscous += phase.viscous_loss(t_turn) if math.isfinite(t_turn) else 0.0
            if math.isfinite(t_turn):
                x_end, _ = phase.state(t_turn)
            else:
                x_end = phase.xp
            break
        new = list(sliders)
        friction = 0.0
        for e, s in slipped:
            y = beta[e] * x_end - s * fe[e] / ke[e]
            friction += fe[e] * abs(y - sliders[e])
            new[e] = y
        joints = len({self.owner[e] for e, _ in slipped})
        return t + t_turn, x_end, new, joints, friction, viscous

    def energy(self, x, sliders):
        """Stored energy at rest at `x`: ``k x^2 / 2 + sum f_e^2 / (2 k_e)`` (energy)."""
        stored = 0.5 * self.k * x * x
        for b, k, y in zip(self.beta, self.ke, sliders):
            f = k * (b * x - y)
            stored += 0.5 * f * f / k
        return stored

    def _fast_half_swing(self, x, y):
        """:meth:`half_swing` for one element with both phases under-damped, inlined (the common case).

        Same closed forms as :class:`~jointdyn.estimate._oscillator.Phase`:
        the stuck phase starts at rest, so ``x - x_s = u0 e^(-sigma t)
        (cos(w t) + (sigma / w) sin(w t))`` and its turning point is at
        ``t = pi / w``; the slip onset is located by Newton's method from the
        undamped crossing. Returns ``(duration, x_end, slider, slipped,
        friction, viscous)``, None at an equilibrium; ``False`` if a case
        needs the general path.
        """
        b, kd, fs = self.beta[0], self.ke[0], self.fe[0]
        k, sigma = self.k, self.stuck_sigma
        force = kd * (b * x - y)
        restoring = k * x + b * force
        if restoring == 0.0:
            return None
        d = -1.0 if restoring > 0.0 else 1.0
        s = 1.0 if b * d > 0.0 else -1.0
        x_on = (y + s * fs / kd) / b
        centre = b * kd * y / self.stuck_stiffness
        u0 = x - centre
        w, ratio = self._fast_stuck
        x_turn = centre - u0 * ratio
        if d * (x_turn - x_on) < 0.0:  # no slip: the half-swing is linear and stuck
            return math.pi / w, x_turn, y, 0, 0.0, None
        target = (x_on - centre) / u0
        if target >= 1.0:  # the onset at the start (zero slip force)
            tau = 0.0
            v = 0.0
        else:
            # u / u0 = e^(-sigma t) r cos(w t - phase), r = sqrt(1 + (sigma / w)^2): one fixed-point step
            # from the undamped crossing, then Newton (quadratic) to round-off
            phase_shift, radius, rate = self._fast_newton
            tau = (phase_shift + math.acos(max(-1.0, min(1.0, target / radius)))) / w
            if sigma:
                tau = (phase_shift + math.acos(max(-1.0, min(1.0, target * math.exp(sigma * tau) / radius)))) / w
            hi = math.pi / w
            for _ in range(8):
                decay = math.exp(-sigma * tau)
                c, sn = math.cos(w * tau), math.sin(w * tau)
                g = decay * (c + (sigma / w) * sn) - target
                slope = -decay * rate * sn
                if slope == 0.0:
                    break
                step = g / slope
                tau -= step
                if abs(step) <= 4.0 * _EPS * hi:
                    break
            else:
                return False  # not converged: the general path brackets the root
            if not 0.0 <= tau <= hi:
                return False
            v = -u0 * math.exp(-sigma * tau) * rate * math.sin(w * tau)
        soft = self.stuck_stiffness - b * b * kd
        if soft <= self.zero or self._fast_slip is None:
            return False
        w2, w02sq = self._fast_slip
        centre2 = -b * s * fs / soft
        u2 = x_on - centre2
        q = w02sq * u2 + sigma * v
        if v == 0.0:
            theta = math.pi
        elif q == 0.0:
            theta = 0.5 * math.pi
        else:
            theta = math.atan(w2 * v / q)
            if theta <= 0.0:
                theta += math.pi
        t2 = theta / w2
        decay = math.exp(-sigma * t2)
        x_end = centre2 + decay * (u2 * math.cos(theta) + (v + sigma * u2) / w2 * math.sin(theta))
        slider = b * x_end - s * fs / kd
        return tau + t2, x_end, slider, 1, fs * abs(slider - y), None

    def _fast_path(self):
        """Constants of :meth:`_fast_half_swing`, or False if it does not apply."""
        if self.n != 1 or self.beta[0] == 0.0:
            return False
        sigma = self.stuck_sigma
        wsq = self.stuck_stiffness / self.m - sigma * sigma
        if not wsq > 0.0:
            return False
        w = math.sqrt(wsq)
        self._fast_stuck = (w, math.exp(-sigma * math.pi / w))
        self._fast_newton = (math.atan(sigma / w), math.sqrt(1.0 + (sigma / w) ** 2), self.stuck_stiffness / self.m / w)
        soft = self.stuck_stiffness - self.beta[0] ** 2 * self.ke[0]
        slip_wsq = soft / self.m - sigma * sigma
        self._fast_slip = (math.sqrt(slip_wsq), soft / self.m) if soft > self.zero and slip_wsq > 0.0 else None
        return self._fast_slip is not None

    def run(self, x0, t_end, max_swings, energy=True):
        """Extrema, swings, lock-in and rest position from the release at `x0` up to `t_end`.

        One element with under-damped phases (the paper's system, a modal
        SDF with one joint) takes the inlined :meth:`_fast_half_swing`; its
        viscous loss is the stored energy lost minus the friction work (its
        phases are exact), where :meth:`half_swing` integrates it in closed
        form (the tests hold the two to each other).

        Returns a dict: ``times``, ``values`` (extrema, ``0 < t <= t_end``),
        ``swings`` (list of :class:`SdfSwing` up to the lock-in, the first
        stuck half-swing included), ``lock_in_time`` (None if the joints
        still slip at ``t_end``), ``rest_position`` (``x_off`` after the
        lock-in, else None), ``sliders`` (at the last turning point computed).
        """
        sliders = self.release(x0)
        times, values, swings = [], [], []
        t, x = 0.0, float(x0)
        lock_in = None
        creeping = False
        fast = self._fast_path()
        if fast:
            b0, ke0, k0 = self.beta[0], self.ke[0], self.k
        for _ in range(max_swings):
            step = False
            if fast:
                step = self._fast_half_swing(x, sliders[0])
                if step:
                    duration, x_end, slider, slipping, friction, _ = step
                    if energy:
                        f_a = ke0 * (b0 * x - sliders[0])
                        f_b = ke0 * (b0 * x_end - slider)
                        viscous = 0.5 * (k0 * (x * x - x_end * x_end) + (f_a * f_a - f_b * f_b) / ke0) - friction
                    else:
                        viscous = 0.0
                    step = (duration, x_end, [slider], slipping, friction, viscous)
            if step is False:
                step = self.half_swing(x, sliders, energy)
            if step is None:  # released at rest at an equilibrium
                lock_in = t
                break
            duration, x_end, new, slipping, friction, viscous = step
            if not math.isfinite(duration):  # creeps to an equilibrium (over-damped): no more extrema
                lock_in = t
                x, sliders = x_end, new
                creeping = True
                break
            if slipping == 0:
                lock_in = t
                if t + duration <= t_end:
                    swings.append(SdfSwing((t + duration, 0.5 * abs(x_end - x), 0, 0.0, viscous)))
                break
            if t + duration > t_end:
                break
            t += duration
            times.append(t)
            values.append(x_end)
            swings.append(SdfSwing((t, 0.5 * abs(x_end - x), slipping, friction, viscous)))
            x, sliders = x_end, new
        else:
            raise RuntimeError(f"swing map: more than {max_swings} slipping half-swings before t_end = {t_end}; "
                               "raise `max_swings`")
        rest = None
        if creeping:
            rest = x
        elif lock_in is not None:
            rest = self.offset(sliders)
            tail_t, tail_x = _decay.linear_extrema(t, x - rest, self.stuck_sigma, self.stuck_omega_d, t_end)
            times = np.concatenate([times, tail_t])
            values = np.concatenate([values, tail_x + rest])
        return {"times": np.asarray(times, dtype=float), "values": np.asarray(values, dtype=float),
                "swings": swings, "lock_in_time": lock_in, "rest_position": rest, "sliders": sliders,
                "last_turning": (t, x)}
