"""Fixed-step classical Runge-Kutta integration (the paper's reference).

The Jenkins force law is non-smooth at stick/slip switches, so the order of
RK4 drops there; :class:`~jointdyn.simulate.exact.Exact` is the better
reference. This method is kept to reproduce the paper's comparisons and as
an independent check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import scipy.linalg

from jointdyn import _validate
from jointdyn.results import EnergyAccount, JointEvent, TimeResponse
from jointdyn.simulate import _common, _phase
from jointdyn.simulate._phase import EPS
from jointdyn.simulate.base import Integrator


@dataclass(frozen=True)
class RK4(Integrator):
    """Fixed-step classical 4th-order Runge-Kutta on ``(x, v)``.

    Parameters
    ----------
    dt : float or None
        Time step (time), > 0. None: 1/200 of the shortest period of the
        all-stuck structure. The step actually used is ``t_end / n`` with
        ``n = ceil(t_end / dt)``, so that the last step ends at `t_end`.

    Notes
    -----
    Each stage evaluates the joint forces by the return mapping of
    :meth:`~jointdyn.joints.jenkins.JenkinsJoint.force` from the slider
    positions at the start of the step,
    ``f = clip(k_j (b_j @ x - y_j), -muN_j, muN_j)``; the sliders are updated
    at the end of the step from the step's final stretch.

    *Extrema*: a sign change of a velocity between two steps is located on
    the quintic Hermite interpolant of the displacement through ``x, v, a``
    at both step ends (its derivative is the cubic-in-spirit Hermite
    velocity matching ``v`` and ``a`` at both ends); the value is that of the
    interpolant. The time history at `output_times` uses the same
    interpolant.

    *Energy*: the viscous dissipation ``integral v^T C v dt`` is integrated
    by the RK stages (the power as an extra RK4 state), so it is
    approximate, with the method's error; friction is
    ``sum_j muN_j |slider increment|`` per step.

    *Events*: a slip event at the end of the first step in which a slider
    moves, a stick event at the end of the first step in which it stays.

    *rest_position*: the equilibrium of the all-stuck structure if no slider
    moved in the last step and the energy certificate of
    :class:`~jointdyn.simulate._phase.StuckEquilibrium` holds at `t_end`;
    None otherwise.
    """

    dt: float | None = None

    name: ClassVar[str] = "rk4"

    def __post_init__(self):
        if self.dt is not None:
            object.__setattr__(self, "dt", _validate.positive("dt", self.dt))

    def default_dt(self, structure) -> float:
        """1/200 of the shortest stuck period of `structure` (time); without stiffness 1/200 of the fastest damping time."""
        stuck = structure.stuck_stiffness()
        top = float(np.max(scipy.linalg.eigvalsh(stuck, structure.mass)))
        if top > 0:
            return 2.0 * math.pi / math.sqrt(top) / 200.0
        rates = np.abs(scipy.linalg.eigvals(structure.damping, structure.mass))
        rate = float(np.max(rates))
        return 1.0 / (200.0 * rate) if rate > 0 else math.inf

    def integrate(self, model, t_end: float, recording) -> TimeResponse:
        """Integrate `model` from release to `t_end` (see :class:`~jointdyn.simulate.base.Integrator`)."""
        start_clock = time.perf_counter()
        structure = model.structure
        joints = structure.joint_elements()
        t_end = float(t_end)
        dt = self.dt if self.dt is not None else self.default_dt(structure)
        n_steps = max(1, int(math.ceil(t_end / dt))) if math.isfinite(dt) else 1000
        h = t_end / n_steps
        n = structure.n_dof
        mass, damping, stiffness = structure.mass, structure.damping, structure.stiffness
        inverse_mass = scipy.linalg.cho_solve(scipy.linalg.cho_factor(mass), np.eye(n))
        linear = np.hstack([inverse_mass @ stiffness, inverse_mass @ damping])  # a = -linear @ [x; v] - ...
        b = joints.connections
        joint_load = inverse_mass @ b.T
        kd, slip_force = joints.stiffness, joints.slip_force
        damped = bool(np.any(damping))

        def acceleration(x, v, sliders):
            force = np.clip(kd * (b @ x - sliders), -slip_force, slip_force)
            return -(linear @ np.concatenate([x, v])) - joint_load @ force

        signal_rows = recording.signal_rows(mass)
        x = np.array(model.initial_displacement, dtype=float)
        v = np.zeros(n)
        sliders = joints.release(x)
        initial_energy = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        a = acceleration(x, v, sliders)
        stuck_squares = scipy.linalg.eigvalsh(structure.stuck_stiffness(), mass)
        omega = math.sqrt(max(float(np.max(stuck_squares)), 0.0)) or 1.0
        x_ref = max(float(np.max(np.abs(x), initial=0.0)), float(np.max(slip_force / kd, initial=0.0))) or 1.0
        noise = 1e3 * EPS * omega * x_ref * np.sum(np.abs(signal_rows), axis=1)
        last_sign = np.sign(signal_rows @ a)
        brackets = []  # (t0, signal, s0, s1, d0, d1, dd0, dd1)
        outputs = []
        out = recording.times
        next_out = 0
        if out is not None:
            while next_out < out.size and out[next_out] <= 0.0:
                outputs.append((next_out, 0.0, h, x, v, a, x, v, a))
                next_out += 1
        moving = np.zeros(joints.n_elements, dtype=bool)
        events = []
        viscous = 0.0
        friction = 0.0
        half = 0.5 * h
        sixth = h / 6.0
        for k in range(n_steps):
            t0 = k * h
            v2 = v + half * a
            x2 = x + half * v
            a2 = acceleration(x2, v2, sliders)
            v3 = v + half * a2
            x3 = x + half * v2
            a3 = acceleration(x3, v3, sliders)
            v4 = v + h * a3
            x4 = x + h * v3
            a4 = acceleration(x4, v4, sliders)
            x_new = x + sixth * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v_new = v + sixth * (a + 2.0 * a2 + 2.0 * a3 + a4)
            if damped:
                power = v @ damping @ v + 2.0 * (v2 @ damping @ v2 + v3 @ damping @ v3) + v4 @ damping @ v4
                viscous += sixth * power
            if joints.n_elements:
                stretch = b @ x_new
                trial = kd * (stretch - sliders)
                force = np.clip(trial, -slip_force, slip_force)
                new_sliders = np.where(np.abs(trial) > slip_force, stretch - force / kd, sliders)
                step_travel = np.abs(new_sliders - sliders)
                friction += float(slip_force @ step_travel)
                now_moving = step_travel > 0.0
                if np.any(now_moving != moving):
                    t1 = (k + 1) * h
                    for j in np.flatnonzero(now_moving & ~moving):
                        events.append(JointEvent(t1, int(j), "slip", int(np.sign(force[j]))))
                    for j in np.flatnonzero(~now_moving & moving):
                        events.append(JointEvent(t1, int(j), "stick", 0))
                moving = now_moving
                sliders = new_sliders
            a_new = acceleration(x_new, v_new, sliders)
            signal_v = signal_rows @ v_new
            sign = np.sign(signal_v)
            flips = (sign != 0) & (sign != last_sign) & (last_sign != 0)
            if np.any(flips):
                old_v = signal_rows @ v
                loud = np.maximum(np.abs(old_v), np.abs(signal_v)) > noise
                for i in np.flatnonzero(flips & loud):
                    row = signal_rows[i]
                    brackets.append((t0, i, row @ x, row @ x_new, old_v[i], signal_v[i], row @ a, row @ a_new))
            last_sign = np.where(sign != 0, sign, last_sign)
            if out is not None:
                t1 = (k + 1) * h if k + 1 < n_steps else t_end
                while next_out < out.size and out[next_out] <= t1:
                    outputs.append((next_out, t0, h, x, v, a, x_new, v_new, a_new))
                    next_out += 1
            x, v, a = x_new, v_new, a_new
        run = _common.Run(self, model, t_end, recording)
        _locate_extrema(brackets, h, run.log)
        _fill_history(run.history, outputs, n)
        remaining = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        energy = EnergyAccount(initial=initial_energy, remaining=remaining, viscous=viscous, friction=friction)
        rest_position = None
        if not np.any(moving):
            rest_position = _phase.StuckEquilibrium(structure, joints).certify(x, v, sliders)
        return run.response(events, rest_position, sliders, energy, n_steps, time.perf_counter() - start_clock)


def _quintic(h, s0, s1, d0, d1, dd0, dd1):
    """Coefficients (6, m) in ``sigma = (t - t0) / h`` of the quintic Hermite interpolant."""
    c0, c1, c2 = s0, h * d0, 0.5 * h * h * dd0
    r0 = s1 - c0 - c1 - c2
    r1 = h * d1 - c1 - 2.0 * c2
    r2 = h * h * dd1 - 2.0 * c2
    c3 = 10.0 * r0 - 4.0 * r1 + 0.5 * r2
    c4 = -15.0 * r0 + 7.0 * r1 - r2
    c5 = 6.0 * r0 - 3.0 * r1 + 0.5 * r2
    return np.array([c0, c1, c2, c3, c4, c5])


def _poly(c, sigma, derivative=0):
    """Value (or derivative w.r.t. sigma) of the polynomial with coefficients `c` (6, m)."""
    powers = np.arange(6)
    if derivative == 0:
        return np.sum(c * sigma[None, :] ** powers[:, None], axis=0)
    if derivative == 1:
        return np.sum((powers[1:, None] * c[1:]) * sigma[None, :] ** (powers[1:, None] - 1), axis=0)
    factor = (powers[2:] * (powers[2:] - 1))[:, None]
    return np.sum(factor * c[2:] * sigma[None, :] ** (powers[2:, None] - 2), axis=0)


def _locate_extrema(brackets, h, log: _common.ExtremaLog) -> None:
    """Critical points of the quintic interpolants inside the bracketing steps, added to `log`."""
    if not brackets:
        return
    data = np.array(brackets, dtype=float)
    t0, signal = data[:, 0], data[:, 1].astype(int)
    c = _quintic(h, *data[:, 2:].T)
    ones = np.ones(len(data))

    def evaluate(sigma, index):
        return _poly(c[:, index], sigma, 1), _poly(c[:, index], sigma, 2)

    fa = c[1]
    fb = _poly(c, ones, 1)
    sigma = _phase.refine_roots(evaluate, np.zeros(len(data)), ones, fa, fb, 4 * EPS)
    value = _poly(c, sigma)
    for i, t, x in zip(signal, t0 + sigma * h, value):
        log.add(i, t, x)


def _fill_history(history: _common.History | None, outputs, n) -> None:
    """The time history at the output times on each step's quintic Hermite interpolant."""
    if history is None or not outputs:
        return
    index = np.array([o[0] for o in outputs])
    t0 = np.array([o[1] for o in outputs])
    h = outputs[0][2]
    sigma = (history.times[index] - t0) / h
    for dof in range(n):
        c = _quintic(h, *(np.array([o[3 + m][dof] for o in outputs]) for m in (0, 3, 1, 4, 2, 5)))
        history.displacement[dof, index] = _poly(c, sigma)
        history.velocity[dof, index] = _poly(c, sigma, 1) / h
