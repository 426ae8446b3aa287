"""Quasi-static modal analysis (route ``"qsma"``; Lacayo & Allen, MSSP 2019).

The structure is loaded statically along its mass-weighted stuck mode,
``K_o x + sum_j b_j f_j = lambda M phi``, and followed in the modal
coordinate ``q = phi^T M x`` (``phi`` the mass-normalised stuck mode,
``omega_s^2`` its eigenvalue), with every joint element's slider history:

- **backbone** (virgin loading from the unloaded state, ``q`` from 0 up):
  the secant frequency ``omega^2(q) = lambda(q) / q``;
- **dissipation**, with ``damping="loop"`` (default): the loop itself is
  simulated from the tip of the backbone, unloading to ``-q`` and reloading
  to ``+q`` (repeated until the sliders' state at ``+q`` repeats), and
  ``D`` is the friction work of the last cycle, ``sum_e F_e |slider travel_e|``
  (which equals ``∮ lambda dq`` once the loop closes); with
  ``damping="masing"``: Masing's rule on the virgin backbone,
  ``D(q) = 8 integral_0^q lambda dq - 4 q lambda(q)``. The two agree when
  no element stops slipping during the virgin loading (then Masing's rule
  is exact for any network of Jenkins elements); they differ where the
  load redistributes and an element unloads, which only the loop sees. The
  loop's frequency is the secant of the steady loop,
  ``(lambda(+q) - lambda(-q)) / (2 q)``, the same as the backbone's when
  Masing holds;
- **damping ratio** ``zeta = E_d / (2 pi omega^2 q^2)`` with
  ``E_d = D + pi omega q^2 phi^T C phi`` (the viscous damping of the stuck
  mode at the secant frequency added, so that the routes compare).

**The static solution is exact** (event-driven, like the truss's push in
:mod:`jointdyn.truss`): the joint laws are elastic-perfectly-plastic, so
the path is piecewise linear in ``q``. With the stuck stiffness
``K_s = K_o + sum_e k_e b_e b_e^T`` factored once, everything happens in
the joints' stretches: ``u = lambda g + F s``, ``g = B K_s^-1 M phi =
B phi / omega_s^2``, ``F = B K_s^-1 B^T`` (one row per joint; a joint's
elements share its stretch), ``s_j = sum_(e in j) k_e y_e``, and
``q = (lambda + (B phi) . s) / omega_s^2``. In a segment where the set of
slipping elements is fixed, a slipping element's slider moves with its
joint's stretch, so with ``kappa_j`` the slipping stiffness of joint ``j``::

    (I - F diag(kappa)) u' = lambda' g,     lambda' (1 + (B phi) . (kappa u') / lambda') = +-omega_s^2

(per unit ``q``); a segment ends when a stuck element reaches its slip
force (it starts to slip), or when a slipping one would move against its
force (it sticks: the set is made consistent first), or at the target
``q``. The cost is one Cholesky factorisation of ``K_s`` and one small
solve (joints x joints) per event.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from jointdyn.backbone import _common
from jointdyn.results.backbone import Backbone
from jointdyn.structure import Structure

DAMPING_MODELS = ("loop", "masing")

#: Relative tolerance of simultaneous events (elements reaching their slip force together).
_EVENT_TOLERANCE = 1e-12


@dataclass(frozen=True, kw_only=True)
class QSMA:
    """Options of the quasi-static route (``"qsma"``).

    Parameters
    ----------
    damping : {"loop", "masing"}
        Dissipation from the simulated loop with the slider history
        (default) or from the virgin backbone by Masing's rule.
    max_cycles : int
        ``"loop"``: cycles simulated at most until the state at ``+q``
        repeats (relative change below 1e-9 of the smallest slip
        displacement), >= 1.
    """

    damping: str = "loop"
    max_cycles: int = 4
    name = "qsma"

    def __post_init__(self):
        if self.damping not in DAMPING_MODELS:
            raise ValueError(f"`damping` must be one of {DAMPING_MODELS}, got {self.damping!r}")
        value = self.max_cycles
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"`max_cycles` must be an integer >= 1, got {value!r}")

    def compute(self, structure: Structure, mode: int, amplitudes: np.ndarray, release=None,
                harmonics=None) -> Backbone:
        """The backbone of `mode` at `amplitudes` (checked by :func:`jointdyn.backbone.backbone`)."""
        if harmonics is not None:
            raise ValueError(f"the quasi-static route has no harmonics; `harmonics` must be None, got {harmonics!r}")
        start_time = time.perf_counter()
        path = _StaticPath(structure, mode, release)
        n_points = amplitudes.size
        omega = np.empty(n_points)
        energy = np.empty(n_points)
        viscous_energy = np.empty(n_points)
        masing = np.empty(n_points)
        loop_energy = np.full(n_points, np.nan)
        closure = np.zeros(n_points)
        cycles = np.zeros(n_points, dtype=int)
        shapes = np.empty((structure.n_dof, n_points))
        state = path.initial_state()
        viscous = float(path.shape @ structure.damping @ path.shape)
        for i, q in enumerate(amplitudes.tolist()):
            state = path.move(state, q)
            lam = state.load
            masing[i] = 8.0 * state.load_integral - 4.0 * q * lam
            shapes[:, i] = path.displacement(state) / q
            if self.damping == "masing":
                omega2 = lam / q
                dissipated = masing[i]
            else:
                loop = state.copy()
                start_sliders = loop.sliders.copy()
                for cycle in range(1, self.max_cycles + 1):
                    loop.reset_counters()
                    loop = path.move(loop, -q)
                    bottom = loop.load
                    loop = path.move(loop, q)
                    change = float(np.max(np.abs(loop.sliders - start_sliders), initial=0.0))
                    start_sliders = loop.sliders.copy()
                    if change <= 1e-9 * path.smallest_slip:
                        break
                closure[i], cycles[i] = change / path.smallest_slip, cycle
                omega2 = (loop.load - bottom) / (2.0 * q)
                dissipated = loop.friction_work
                loop_energy[i] = dissipated
            omega[i] = math.sqrt(max(omega2, 0.0))
            viscous_energy[i] = math.pi * omega[i] * q**2 * viscous
            energy[i] = dissipated + viscous_energy[i]
        zeta = energy / (2.0 * math.pi * omega**2 * amplitudes**2)
        details = {"masing_dissipation": masing.tolist(), "stuck_omega": math.sqrt(path.omega2)}
        if self.damping == "loop":
            details.update({"loop_dissipation": loop_energy.tolist(), "loop_cycles": cycles.tolist(),
                            "loop_closure": closure.tolist()})
        return Backbone(method=self.name, mode=mode, harmonics=None, amplitude=amplitudes, omega=omega, zeta=zeta,
                        dissipated_energy=energy, first_harmonic=np.abs(shapes) * amplitudes,
                        extremum_shape=shapes, dof_names=structure.dof_names, viscous_energy=viscous_energy,
                        damping_model=self.damping, details=details, iterations=path.events, wall_time_s=time.perf_counter() - start_time)


class _State:
    """Where the static path is: load factor, sliders, slip state, and what was accumulated."""

    def __init__(self, n_elements: int, n_joints: int):
        self.load = 0.0
        self.q = 0.0
        self.sliders = np.zeros(n_elements)
        self.slider_load = np.zeros(n_joints)  # s_j = sum_(e in j) k_e y_e
        self.load_integral = 0.0  # integral of lambda dq along the path
        self.friction_work = 0.0

    def copy(self) -> "_State":
        other = _State(0, 0)
        other.load, other.q = self.load, self.q
        other.sliders, other.slider_load = self.sliders.copy(), self.slider_load.copy()
        other.load_integral, other.friction_work = self.load_integral, self.friction_work
        return other

    def reset_counters(self) -> None:
        self.friction_work = 0.0


class _StaticPath:
    """The event-driven static solution along one mode (module docstring)."""

    def __init__(self, structure: Structure, mode: int, release):
        elements = structure.joint_elements()  # TypeError for a joint without a force law
        self.structure = structure
        self.k = elements.stiffness
        self.slip = elements.slip_force
        self.owner = elements.joint
        n_joints = structure.n_joints
        total = np.bincount(self.owner, weights=self.k, minlength=n_joints)
        b = structure.connections
        stuck = structure.stiffness + (b.T * total) @ b
        self.omega2, self.shape = _common.stuck_mode(structure, mode, release, stuck)
        factor = linalg.cho_factor(stuck, lower=True)
        self.response = linalg.cho_solve(factor, b.T)  # K_s^-1 B^T, (n_dof, n_joints)
        self.flexibility = b @ self.response
        self.participation = b @ self.shape  # B phi
        self.load_stretch = self.participation / self.omega2  # g
        self.smallest_slip = float(np.min(self.slip / self.k)) if self.k.size else 1.0
        self.events = 0
        self.n_joints = n_joints

    def initial_state(self) -> _State:
        return _State(self.k.size, self.n_joints)

    def displacement(self, state: _State) -> np.ndarray:
        """``x = lambda phi / omega_s^2 + K_s^-1 B^T s`` (length)."""
        return state.load * self.shape / self.omega2 + self.response @ state.slider_load

    def stretch(self, state: _State) -> np.ndarray:
        return state.load * self.load_stretch + self.flexibility @ state.slider_load

    def move(self, state: _State, target: float) -> _State:
        """Follow the path monotonically from `state` to ``q = target``; `state` is updated and returned."""
        k, slip, owner = self.k, self.slip, self.owner
        direction = 1.0 if target > state.q else -1.0
        if target == state.q:
            return state
        u = self.stretch(state)
        force = k * (u[owner] - state.sliders)
        slipping = np.abs(force) >= slip * (1.0 - 1e-12)
        # at the start of a branch only the elements loaded in its direction can go on slipping
        sign = np.sign(force)
        limit = 4 * k.size + 8
        for _ in range(limit):
            remaining = abs(target - state.q)
            for _ in range(k.size + 1):  # stick the slipping elements that would move against their force
                kappa = np.bincount(owner[slipping], weights=k[slipping], minlength=self.n_joints)
                system = np.eye(self.n_joints) - self.flexibility * kappa[None, :]
                g = np.linalg.solve(system, self.load_stretch) if self.n_joints else np.zeros(0)
                gain = 1.0 + self.participation @ (kappa * g)
                rate_load = direction * self.omega2 / gain
                rate_u = rate_load * g
                against = slipping & (sign * rate_u[owner] < 0.0)
                if not np.any(against):
                    break
                slipping &= ~against
            else:
                raise RuntimeError("qsma: no consistent set of slipping joint elements was found")
            rate_force = np.where(slipping, 0.0, k * rate_u[owner])
            with np.errstate(divide="ignore", invalid="ignore"):
                to_slip = np.where(~slipping & (rate_force != 0.0),
                                   (np.sign(rate_force) * slip - force) / rate_force, np.inf)
            to_slip = np.maximum(to_slip, 0.0)
            step = min(float(np.min(to_slip, initial=np.inf)), remaining)
            new_load = state.load + rate_load * step
            state.load_integral += direction * step * 0.5 * (state.load + new_load)
            state.load = new_load
            moving = rate_u * step
            kappa = np.bincount(owner[slipping], weights=k[slipping], minlength=self.n_joints)
            state.slider_load = state.slider_load + kappa * moving
            state.sliders = np.where(slipping, state.sliders + moving[owner], state.sliders)
            state.friction_work += float(np.sum(np.where(slipping, slip * np.abs(moving[owner]), 0.0)))
            state.q = target if step >= remaining else state.q + direction * step
            u = self.stretch(state)
            force = k * (u[owner] - state.sliders)
            force = np.where(slipping, sign * slip, force)
            if step >= remaining:
                return state
            self.events += 1
            starting = ~slipping & (to_slip <= step + _EVENT_TOLERANCE * max(step, abs(state.q), 1e-300))
            sign = np.where(starting, np.sign(rate_force), sign)
            slipping |= starting
            force = np.where(slipping, sign * slip, force)
        raise RuntimeError(f"qsma: more than {limit} stick/slip events on one branch")
