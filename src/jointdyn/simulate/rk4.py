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

from jointdyn import _lazy, _validate
from jointdyn.results import EnergyAccount, JointEvent, TimeResponse
from jointdyn.simulate import _common, _phase
from jointdyn.simulate._phase import EPS
from jointdyn.simulate.base import Integrator


#: RK4 is stable on the undamped oscillator for ``omega dt <= 2 sqrt(2)`` (the imaginary-axis
#: extent of its stability region); a step beyond it for the highest stuck frequency is refused.
STABILITY_LIMIT = 2.0 * math.sqrt(2.0)

#: Default of :attr:`RK4.max_steps`.
MAX_STEPS = 10_000_000


@dataclass(frozen=True)
class RK4(Integrator):
    """Fixed-step classical 4th-order Runge-Kutta on ``(x, v)``.

    Parameters
    ----------
    dt : float or None
        Time step (time), > 0. None: 1/200 of the shortest period of the
        all-stuck structure. The step actually used is ``t_end / n`` with
        ``n = ceil(t_end / dt)``, so that the last step ends at `t_end`.
    max_steps : int
        Bound on the number of steps ``ceil(t_end / dt)`` (-); a run that
        needs more is refused before it starts (``ValueError`` naming this
        option; CLI ``--max-steps``). Default :data:`MAX_STEPS`.
    batched : bool
        True (default): steps in affine blocks between changes of joint
        state (see *Notes*). False: every step one at a time (the reference
        of the blocks; the same result to round-off, about 50 times slower).

    Notes
    -----
    Each stage evaluates the joint forces by the return mapping of
    :meth:`~jointdyn.joints.jenkins.JenkinsJoint.force` from the slider
    positions at the start of the step,
    ``f = clip(k_j (b_j @ x - y_j), -muN_j, muN_j)``; the sliders are updated
    at the end of the step from the step's final stretch.

    *Stability*: the step must satisfy ``omega_max dt <= 2 sqrt(2)``
    (:data:`STABILITY_LIMIT`) for the highest stuck frequency
    ``omega_max``, RK4's stability limit on the undamped oscillator;
    a larger step is refused (``ValueError``), since its result would be
    silently unbounded.

    *Batched steps*: while every joint stays in one state (stuck: the
    clip inactive in all four stages and at the step end; slipping in one
    direction: the clip active), a step is the affine map
    ``z_(k+1) = P z_k + q`` of the RK4 polynomial
    ``P = I + hQ + (hQ)^2/2 + (hQ)^3/6 + (hQ)^4/24`` of the phase's linear
    system ``z' = Q z + r``. Blocks of such steps are computed at once (by
    doubling, ``P^(2^j)`` cached per set of stuck joints) and checked step
    by step against the states' own conditions; the first step that
    leaves them, and every step at a change of state, is taken one at a
    time as written above. The states agree with stepping one by one to
    round-off.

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

    *Harmonic forcing* (``force`` of :func:`~jointdyn.simulate.simulate`):
    the load ``F cos(omega t)`` is evaluated at each stage's time. In the
    affine blocks the state carries ``(cos(omega t_k), sin(omega t_k))``,
    rotated by ``omega h`` per step, so a block stays one affine map of
    the augmented state (the stage loads are linear in it). The work of
    the load is integrated by the stages like the viscous dissipation.
    The default step also resolves the forcing period (1/200 of it);
    ``rest_position`` is None.

    *Events*: a slip event at the end of the first step in which a slider
    moves, a stick event at the end of the first step in which it stays.

    *rest_position*: the equilibrium of the all-stuck structure if no slider
    moved in the last step and the energy certificate of
    :class:`~jointdyn.simulate._phase.StuckEquilibrium` holds at `t_end`;
    None otherwise.
    """

    dt: float | None = None
    max_steps: int = MAX_STEPS
    batched: bool = True

    name: ClassVar[str] = "rk4"

    def __post_init__(self):
        if self.dt is not None:
            object.__setattr__(self, "dt", _validate.positive("dt", self.dt))
        _validate.integer("max_steps", self.max_steps, 1)
        if not isinstance(self.batched, bool):
            raise TypeError(f"`batched` must be True or False, got {self.batched!r}")

    def default_dt(self, structure, force=None) -> float:
        """1/200 of the shortest stuck period of `structure` (time); without stiffness 1/200 of the fastest damping time.

        With a harmonic load `force` (:class:`~jointdyn.simulate._common.HarmonicLoad`),
        at most 1/200 of its period.
        """
        stuck = structure.stuck_stiffness()
        top = float(np.max(_lazy.linalg().eigvalsh(stuck, structure.mass)))
        if top > 0:
            dt = 2.0 * math.pi / math.sqrt(top) / 200.0
        else:
            rates = np.abs(_lazy.linalg().eigvals(structure.damping, structure.mass))
            rate = float(np.max(rates))
            dt = 1.0 / (200.0 * rate) if rate > 0 else math.inf
        if force is not None:
            dt = min(dt, 2.0 * math.pi / force.omega / 200.0)
        return dt

    def steps(self, structure, t_end: float, force=None) -> tuple[int, float]:
        """``(n, h)``: the number of steps and the step of a run to `t_end`, checked.

        Raises
        ------
        ValueError
            If ``t_end / dt`` exceeds :attr:`max_steps`, or the step is beyond
            RK4's stability limit for the highest stuck frequency.
        """
        dt = self.dt if self.dt is not None else self.default_dt(structure, force)
        if not math.isfinite(dt):
            return 1000, t_end / 1000
        ratio = t_end / dt
        if ratio > self.max_steps:
            raise ValueError(
                f"rk4: t_end / dt = {t_end:.6g} / {dt:.6g} = {ratio:.3g} steps, more than max_steps = "
                f"{self.max_steps}; raise `max_steps` on the method (CLI --max-steps), use a larger `dt` "
                f"or a shorter `t_end`"
            )
        n = max(1, int(math.ceil(ratio)))
        h = t_end / n
        squares = _lazy.linalg().eigvalsh(structure.stuck_stiffness(), structure.mass)
        omega = math.sqrt(max(float(np.max(squares)), 0.0))
        if omega * h > STABILITY_LIMIT:
            raise ValueError(
                f"rk4: the step {h:.6g} is beyond RK4's stability limit 2 sqrt(2) / omega_max = "
                f"{STABILITY_LIMIT / omega:.6g} (highest stuck frequency omega_max = {omega:.6g} rad/time); "
                f"use a smaller `dt` (CLI --dt)"
            )
        return n, h

    def integrate(self, model, t_end: float, recording, progress=None, force=None) -> TimeResponse:
        """Integrate `model` from release to `t_end` (see :class:`~jointdyn.simulate.base.Integrator`)."""
        start_clock = time.perf_counter()
        n_steps, h = self.steps(model.structure, float(t_end), force)
        return _RK4Run(self, model, float(t_end), recording, n_steps, h, progress, force).run(start_clock)


class _Regime:
    """The affine RK4 step of one set of stuck joints: ``z_new = P z + T r``, and the stage stretches.

    ``r = [0; F_y y + F_p pattern]`` is the forcing of ``z' = Q z + r``
    (stuck sliders `y`, slip directions `pattern`). The stretches at the
    four stages of a step from ``z`` are ``G z + O r`` (rows stage by stage).
    """

    def __init__(self, structure, joints, inverse_mass, stuck, h, load=None):
        n = structure.n_dof
        b = joints.connections
        nj = b.shape[0]
        kd_stuck = np.where(stuck, joints.stiffness, 0.0)
        k_stuck = structure.stiffness + (b.T * kd_stuck) @ b
        q_matrix = np.block([[np.zeros((n, n)), np.eye(n)], [-inverse_mass @ k_stuck, -inverse_mass @ structure.damping]])
        self.q_matrix = q_matrix
        self.load_sliders = (inverse_mass @ b.T) * kd_stuck  # F_y
        self.load_slip = -(inverse_mass @ b.T) * joints.slip_force  # F_p
        size = 2 * n
        eye = np.eye(size)
        hq = h * q_matrix
        hq2 = hq @ hq
        hq3 = hq2 @ hq
        self.powers = [eye + hq + hq2 / 2.0 + hq3 / 6.0 + hq3 @ hq / 24.0]  # P^(2^j)
        self.forcing = h * (eye + hq / 2.0 + hq2 / 6.0 + hq3 / 24.0)  # T
        stages = (  # z_i = S_i z + O_i r, i = 1..4
            (eye, 0.0 * eye),
            (eye + hq / 2.0, h / 2.0 * eye),
            (eye + hq / 2.0 + hq2 / 4.0, h / 2.0 * eye + h / 4.0 * hq),
            (eye + hq + hq2 / 2.0 + hq3 / 4.0, h * eye + h / 2.0 * hq + h / 4.0 * hq2),
        )
        rows = np.hstack([b, np.zeros((nj, n))])
        self.stage_stretch = np.vstack([rows @ s for s, _ in stages])  # G, (4 nj, 2n)
        self.stage_stretch_forcing = np.vstack([rows @ o for _, o in stages])[:, n:]  # O (velocity part of r)
        self.stage_velocity = np.vstack([s[n:] for s, _ in stages])  # (4 n, 2n)
        self.stage_velocity_forcing = np.vstack([o[n:, n:] for _, o in stages])
        self.n, self.nj = n, nj
        if load is not None:
            self._harmonic(q_matrix, inverse_mass @ load.vector, load.omega, h, rows)

    def _harmonic(self, q_matrix, acceleration, omega, h, rows):
        """The affine step of the augmented state ``[z; cos(omega t_k); sin(omega t_k)]``.

        The load at a stage time ``t_k + c h`` is ``g (cos(omega c h) C - sin(omega c h) S)``
        (``g = M^-1 F``, ``(C, S)`` the phase at the step start), linear in the phase: the
        stage states' load parts ``Z_i`` (2n x 2) follow the RK4 stages, and the step is
        ``[[P, A], [0, R]]`` with ``A = h/6 (K_1 + 2 K_2 + 2 K_3 + K_4)`` and ``R`` the
        rotation by ``omega h``.
        """
        n = self.n
        size = 2 * n

        def load_at(c):
            out = np.zeros((size, 2))
            out[n:, 0] = acceleration * math.cos(omega * c * h)
            out[n:, 1] = -acceleration * math.sin(omega * c * h)
            return out

        k1 = load_at(0.0)
        z2 = 0.5 * h * k1
        k2 = q_matrix @ z2 + load_at(0.5)
        z3 = 0.5 * h * k2
        k3 = q_matrix @ z3 + load_at(0.5)
        z4 = h * k3
        k4 = q_matrix @ z4 + load_at(1.0)
        forced = h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        rotation = np.array([[math.cos(omega * h), -math.sin(omega * h)], [math.sin(omega * h), math.cos(omega * h)]])
        step = np.zeros((size + 2, size + 2))
        step[:size, :size] = self.powers[0]
        step[:size, size:] = forced
        step[size:, size:] = rotation
        self.forced_powers = [step]
        stages = (np.zeros((size, 2)), z2, z3, z4)
        self.stage_stretch_forced = np.vstack([rows @ z for z in stages])  # (4 nj, 2)
        self.stage_velocity_forced = np.vstack([z[n:] for z in stages])  # (4 n, 2)
        #: the load's phase factors at the stage times: cos(omega (t_k + c h)) = [C, S] @ stage_phase[i]
        self.stage_phase = np.array([[math.cos(omega * c * h), -math.sin(omega * c * h)] for c in (0.0, 0.5, 0.5, 1.0)])
        self.acceleration_load = acceleration

    def power(self, j):
        while len(self.powers) <= j:
            self.powers.append(self.powers[-1] @ self.powers[-1])
        return self.powers[j]

    def forced_power(self, j):
        """``[[P, A], [0, R]]^(2^j)``: `j` doublings of the augmented step."""
        while len(self.forced_powers) <= j:
            self.forced_powers.append(self.forced_powers[-1] @ self.forced_powers[-1])
        return self.forced_powers[j]


class _RK4Run(_common.Run):
    """One RK4 run: steps one at a time at changes of state, in affine blocks in between."""

    FIRST_BLOCK = 32
    MAX_BLOCK = 4096

    def __init__(self, method, model, t_end, recording, n_steps, h, progress, force=None):
        super().__init__(method, model, t_end, recording)
        self.load = force
        self.n_steps, self.h = n_steps, h
        self.progress = _common.Progress(progress, n_steps)
        structure = model.structure
        self.structure = structure
        self.joints = joints = structure.joint_elements()
        n = self.n = structure.n_dof
        self.nj = joints.n_elements
        mass, damping, stiffness = structure.mass, structure.damping, structure.stiffness
        self.damping = damping
        inverse_mass = _lazy.linalg().cho_solve(_lazy.linalg().cho_factor(mass), np.eye(n))
        self.inverse_mass = inverse_mass
        self.linear = np.hstack([inverse_mass @ stiffness, inverse_mass @ damping])  # a = -linear @ [x; v] - ...
        self.joint_load = inverse_mass @ joints.connections.T
        self.damped = bool(np.any(damping))
        if force is not None:
            self.load_acceleration = inverse_mass @ force.vector  # M^-1 F
        self.signal_rows = recording.signal_rows(mass)
        self.regimes = {}
        self.brackets = []
        self.outputs = []

    def _acceleration(self, x, v, sliders, t=0.0):
        j = self.joints
        force = np.clip(j.stiffness * (j.connections @ x - sliders), -j.slip_force, j.slip_force)
        if self.load is None:
            return -(self.linear @ np.concatenate([x, v])) - self.joint_load @ force
        return (-(self.linear @ np.concatenate([x, v])) - self.joint_load @ force
                + self.load_acceleration * math.cos(self.load.omega * t))

    def _single_step(self, x, v, a, sliders, moving, t1, events):
        """One step as written in :class:`RK4` (stages with the return mapping); ends at `t1`."""
        h = self.h
        half = 0.5 * h
        sixth = h / 6.0
        t0 = t1 - h
        acceleration = self._acceleration
        v2 = v + half * a
        x2 = x + half * v
        a2 = acceleration(x2, v2, sliders, t0 + half)
        v3 = v + half * a2
        x3 = x + half * v2
        a3 = acceleration(x3, v3, sliders, t0 + half)
        v4 = v + h * a3
        x4 = x + h * v3
        a4 = acceleration(x4, v4, sliders, t1)
        x_new = x + sixth * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v_new = v + sixth * (a + 2.0 * a2 + 2.0 * a3 + a4)
        viscous = friction = work = 0.0
        if self.damped:
            damping = self.damping
            power = v @ damping @ v + 2.0 * (v2 @ damping @ v2 + v3 @ damping @ v3) + v4 @ damping @ v4
            viscous = sixth * power
        if self.load is not None:
            load, omega = self.load.vector, self.load.omega
            mid = math.cos(omega * (t0 + half))
            work = sixth * (load @ v * math.cos(omega * t0) + 2.0 * mid * (load @ v2 + load @ v3)
                            + load @ v4 * math.cos(omega * t1))
        if self.nj:
            joints = self.joints
            kd, slip_force = joints.stiffness, joints.slip_force
            stretch = joints.connections @ x_new
            trial = kd * (stretch - sliders)
            force = np.clip(trial, -slip_force, slip_force)
            new_sliders = np.where(np.abs(trial) > slip_force, stretch - force / kd, sliders)
            step_travel = np.abs(new_sliders - sliders)
            friction = float(slip_force @ step_travel)
            now_moving = step_travel > 0.0
            if np.any(now_moving != moving):
                for j in np.flatnonzero(now_moving & ~moving):
                    events.append(JointEvent(t1, int(j), "slip", int(np.sign(force[j]))))
                for j in np.flatnonzero(~now_moving & moving):
                    events.append(JointEvent(t1, int(j), "stick", 0))
            moving = now_moving
            sliders = new_sliders
        a_new = acceleration(x_new, v_new, sliders, t1)
        return x_new, v_new, a_new, sliders, moving, viscous, friction, work

    def _regime(self, stuck):
        key = stuck.tobytes()
        regime = self.regimes.get(key)
        if regime is None:
            regime = self.regimes[key] = _Regime(self.structure, self.joints, self.inverse_mass, stuck, self.h,
                                                 self.load)
        return regime

    def _block(self, z0, sliders, pattern, count, k0=0):
        """Up to `count` affine steps of `pattern` (0 stuck, +-1 slipping) from `z0` at step `k0`.

        Returns ``(Z, A, sliders, viscous, friction, work)`` for the steps that
        keep the pattern (``Z`` shape (2n, m + 1) with the start, ``A`` the
        accelerations there), or None if the first does not.
        """
        n, nj, joints = self.n, self.nj, self.joints
        kd, slip_force = joints.stiffness, joints.slip_force
        stuck = pattern == 0
        regime = self._regime(stuck)
        load = regime.load_sliders @ sliders + regime.load_slip @ pattern  # velocity part of r
        q = regime.forcing[:, n:] @ load
        forced = self.load is not None
        if forced:  # the augmented state [z; cos(omega t_k); sin(omega t_k)]
            angle = self.load.omega * k0 * self.h
            z0 = np.concatenate([z0, [math.cos(angle), math.sin(angle)]])
            q = np.concatenate([q, [0.0, 0.0]])
        states = np.empty((z0.size, count + 1))
        states[:, 0] = z0
        filled, level, shift = 1, 0, q
        while filled < count + 1:
            width = min(filled, count + 1 - filled)
            power = regime.forced_power(level) if forced else regime.power(level)
            states[:, filled:filled + width] = power @ states[:, :width] + shift[:, None]
            shift = power @ shift + shift
            filled += width
            level += 1
        if forced:
            phases, states = states[2 * n:], states[:2 * n]
        stretch = joints.connections @ states[:n]  # (nj, count + 1) at the step ends
        # sliders at each step start: stuck ones held, slipping ones from the previous step end
        reach = np.where(stuck, 0.0, pattern * slip_force / kd)[:, None]
        held = np.where(stuck[:, None], sliders[:, None], np.column_stack([sliders, stretch[:, 1:count] - reach]))
        stages = (regime.stage_stretch @ states[:, :count] + (regime.stage_stretch_forcing @ load)[:, None])
        if forced:
            stages = stages + regime.stage_stretch_forced @ phases[:, :count]
        stages = np.concatenate([stages.reshape(4, nj, count), stretch[None, :, 1:]])  # 4 stages and the end
        trial = kd[:, None] * (stages - held)
        limit = slip_force[:, None]
        # stuck: the clip inactive at every stage and the end; slipping: active (round-off allowed at the start
        # of a step, where the force is the slip force), and the slider moving at the end
        tolerance = 16 * EPS * (limit + kd[:, None] * (np.abs(stages) + np.abs(held)))
        tolerance[4] = 0.0
        outward = pattern[:, None] * trial - limit
        ok = np.where(stuck[:, None], np.abs(trial) <= limit, outward + tolerance >= 0.0)
        ok[4] &= stuck[:, None] | (outward[4] > 0.0)
        ok = np.all(ok, axis=(0, 1))
        good = count if ok.all() else int(np.argmin(ok))
        if good == 0:
            return None
        states = states[:, :good + 1]
        accelerations = regime.q_matrix[n:] @ states + load[:, None]
        viscous = work = 0.0
        if forced:
            phases = phases[:, :good + 1]
            accelerations = accelerations + regime.acceleration_load[:, None] * phases[0][None, :]
        if self.damped or forced:
            velocities = regime.stage_velocity @ states[:, :good] + (regime.stage_velocity_forcing @ load)[:, None]
            if forced:
                velocities = velocities + regime.stage_velocity_forced @ phases[:, :good]
            velocities = velocities.reshape(4, n, good)
            weights = np.array([1.0, 2.0, 2.0, 1.0])
        if self.damped:
            power = np.einsum("sik,ij,sjk->s", velocities, self.damping, velocities)
            viscous = self.h / 6.0 * float(weights @ power)
        if forced:
            cosines = regime.stage_phase @ phases[:, :good]  # (4, good): cos(omega t) at the stages
            power = np.einsum("i,sik,sk->s", self.load.vector, velocities, cosines)
            work = self.h / 6.0 * float(weights @ power)
        new_sliders = np.where(stuck, sliders, stretch[:, good] - reach[:, 0])
        friction = 0.0
        if not np.all(stuck):
            path = np.column_stack([sliders, stretch[:, 1:good + 1] - reach])
            friction = float(np.where(stuck, 0.0, slip_force) @ np.sum(np.abs(np.diff(path, axis=1)), axis=1))
        return states, accelerations, new_sliders, viscous, friction, work

    def run(self, start_clock: float) -> TimeResponse:
        structure, joints, n = self.structure, self.joints, self.n
        h, n_steps = self.h, self.n_steps
        x = np.array(self.model.initial_displacement, dtype=float)
        v = np.zeros(n)
        sliders = joints.release(x)
        initial_energy = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        a = self._acceleration(x, v, sliders, 0.0)
        signal_rows = self.signal_rows
        stuck_squares = _lazy.linalg().eigvalsh(structure.stuck_stiffness(), structure.mass)
        omega = math.sqrt(max(float(np.max(stuck_squares)), 0.0)) or 1.0
        x_ref = max(float(np.max(np.abs(x), initial=0.0)), float(np.max(joints.slip_force / joints.stiffness, initial=0.0))) or 1.0
        self.noise = 1e3 * EPS * omega * x_ref * np.sum(np.abs(signal_rows), axis=1)
        self.last_sign = np.sign(signal_rows @ a)
        out = self.recording.times
        self.next_out = 0
        if out is not None:
            while self.next_out < out.size and out[self.next_out] <= 0.0:
                self.outputs.append((np.array([self.next_out]), np.zeros(1), x[:, None], v[:, None], a[:, None],
                                     x[:, None], v[:, None], a[:, None]))
                self.next_out += 1
        moving = np.zeros(joints.n_elements, dtype=bool)
        force_sign = np.zeros(joints.n_elements, dtype=int)
        events = []
        viscous = friction = work = 0.0
        k = 0
        single = not self.method.batched
        lengths = {}  # pattern -> how long it lasted last time (steps), the first block size when it comes back
        run_length = 0  # steps of the current pattern so far
        size = self.FIRST_BLOCK
        while k < n_steps:
            result = None
            if n_steps - k > 1 and not single:
                pattern = np.where(moving, force_sign, 0)
                key = pattern.tobytes()
                if run_length == 0:
                    size = lengths.get(key, self.FIRST_BLOCK)
                size = min(size, n_steps - k - 1)
                result = self._block(np.concatenate([x, v]), sliders, pattern, size, k)
            if result is not None:
                states, accelerations, sliders, dv, df, dw = result
                done = states.shape[1] - 1
                run_length += done
                if done == size:  # the pattern goes on: a longer block next
                    size = min(2 * size, self.MAX_BLOCK)
                else:  # the next step leaves the pattern: take it one at a time
                    lengths[key] = min(max(self.FIRST_BLOCK, run_length + run_length // 4 + 1), self.MAX_BLOCK)
                    run_length = 0
                    single = True
                xs, vs = states[:n], states[n:]
            else:
                t1 = (k + 1) * h
                x1, v1, a1, sliders, moving, dv, df, dw = self._single_step(x, v, a, sliders, moving, t1, events)
                if self.nj:
                    force = joints.stiffness * (joints.connections @ x1 - sliders)
                    force_sign = np.where(force >= 0.0, 1, -1)
                xs, vs = np.column_stack([x, x1]), np.column_stack([v, v1])
                accelerations = np.column_stack([a, a1])
                single = not self.method.batched
                run_length = 0
            viscous += dv
            friction += df
            work += dw
            steps = xs.shape[1] - 1
            self._record(k, xs, vs, accelerations, last=k + steps == n_steps)
            k += steps
            x, v, a = xs[:, -1].copy(), vs[:, -1].copy(), accelerations[:, -1].copy()
            self.progress.update(k)
        _locate_extrema(self.brackets, h, self.log)
        _fill_history(self.history, self.outputs, n, h)
        remaining = _phase.stored_energy(structure, joints, x, v, joints.forces(x, sliders))
        energy = EnergyAccount(initial=initial_energy, remaining=remaining, viscous=viscous, friction=friction,
                               work=None if self.load is None else work)
        rest_position = None
        if not np.any(moving) and self.load is None:
            rest_position = _phase.StuckEquilibrium(structure, joints).certify(x, v, sliders)
        return self.response(events, rest_position, sliders, energy, n_steps, time.perf_counter() - start_clock)

    def _record(self, k0, xs, vs, accelerations, last):
        """Extremum brackets and history of the steps ``k0 .. k0 + m - 1`` (states at their ends, start included)."""
        h = self.h
        rows = self.signal_rows
        signal_v = rows @ vs
        sign = np.sign(signal_v[:, 1:])
        steps = sign.shape[1]
        previous = np.empty_like(sign)
        last_sign = self.last_sign
        for i in range(steps):  # the last non-zero sign before each step end
            previous[:, i] = last_sign
            last_sign = np.where(sign[:, i] != 0, sign[:, i], last_sign)
            if i == 0 and np.all(sign != 0):
                previous[:, 1:] = sign[:, :-1]
                last_sign = sign[:, -1]
                break
        self.last_sign = last_sign
        flips = (sign != 0) & (sign != previous) & (previous != 0)
        if np.any(flips):
            loud = np.maximum(np.abs(signal_v[:, :-1]), np.abs(signal_v[:, 1:])) > self.noise[:, None]
            signal, step = np.nonzero(flips & loud)
            if signal.size:
                signal_x, signal_a = rows @ xs, rows @ accelerations
                self.brackets.append(np.column_stack([
                    (k0 + step) * h, signal, signal_x[signal, step], signal_x[signal, step + 1],
                    signal_v[signal, step], signal_v[signal, step + 1], signal_a[signal, step],
                    signal_a[signal, step + 1]]))
        out = self.recording.times
        if out is None or self.next_out >= out.size:
            return
        ends = (k0 + np.arange(1, steps + 1)) * h
        if last:
            ends[-1] = self.t_end
        hi = int(np.searchsorted(out, ends[-1], side="right"))
        if hi <= self.next_out:
            return
        index = np.arange(self.next_out, hi)
        step = np.searchsorted(ends, out[index], side="left")
        self.outputs.append((index, (k0 + step) * h, xs[:, step], vs[:, step], accelerations[:, step],
                             xs[:, step + 1], vs[:, step + 1], accelerations[:, step + 1]))
        self.next_out = hi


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
    """Critical points of the quintic interpolants inside the bracketing steps, added to `log`.

    `brackets`: arrays of rows ``(t0, signal, s0, s1, d0, d1, dd0, dd1)``.
    """
    if not brackets:
        return
    data = np.vstack(brackets)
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


def _fill_history(history: _common.History | None, outputs, n, h) -> None:
    """The time history at the output times on each step's quintic Hermite interpolant.

    `outputs`: tuples ``(index, t0, x0, v0, a0, x1, v1, a1)``, the states of shape (n, m).
    """
    if history is None or not outputs:
        return
    index = np.concatenate([o[0] for o in outputs])
    t0 = np.concatenate([o[1] for o in outputs])
    x0, v0, a0, x1, v1, a1 = (np.hstack([o[m] for o in outputs]) for m in range(2, 8))
    sigma = (history.times[index] - t0) / h
    for dof in range(n):
        c = _quintic(h, x0[dof], x1[dof], v0[dof], v1[dof], a0[dof], a1[dof])
        history.displacement[dof, index] = _poly(c, sigma)
        history.velocity[dof, index] = _poly(c, sigma, 1) / h
