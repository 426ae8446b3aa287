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

    def run(self, x0, t_end, max_swings, energy=True):
        """Extrema, swings, lock-in and rest position from the release at `x0` up to `t_end`.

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
        for _ in range(max_swings):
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
