"""The swing map (method ``"swing-map"``): half-swing by half-swing with the sliders' state carried over.

A structure whose damping comes from friction joints does not decay like an
averaged linear system: the first, strongly nonlinear swings lose a large
part of the amplitude, the sliders end displaced, and once no joint slips the
stuck structure rings linearly about the offset the frozen sliders fix. The
swing map follows that sequence directly.

**Routes** (``SwingMapEstimate.route``), chosen in this order:

``"single-dof"``
    One DOF: the exact map of :mod:`jointdyn.estimate._sdf_map`: turning
    point to turning point along the piecewise-linear stick/slip path, each
    phase a damped harmonic motion in closed form, then the stuck linear
    decay about the rest position in closed form. Exact to round-off for any
    viscous damping.
``"stuck"``
    Several DOF, and no joint can slip at all (the modal certificate of
    :mod:`jointdyn.estimate._ringing` holds at the release, or no joint is at
    its slip force at the release and the sampled search of the stuck
    response finds none reaching it up to ``t_end``): the stuck modes ring
    from the release in closed form. Exact, up to the off-diagonal modal
    damping that the modal decoupling leaves out.
``"map"``
    Several DOF with joints slipping at the release: each mode that holds at
    least `energy_share` of the release's modal energy is pushed
    quasi-statically by its own inertial load pattern, event-driven with the
    return mapping at every joint, its coordinate following the single-DOF
    law of that path (:mod:`jointdyn.estimate._pushover`), until a half-swing
    in which no joint slips (the lock-in). The velocity left over at each
    switch of the path rings in the faster modes (residual vibration, its
    kinetic energy taken from the mapped mode). At the lock-in of the most
    energetic mode's map the stuck modes ring about ``x_off``: that mode from
    the map's turning point, every other from its quasi-static content plus
    its vibration (the release's ringing and the residual vibration). This
    lock-in is accepted only if no joint can slip again in that multi-mode
    ringing by more than :data:`SLIP_TOLERANCE` of its ``x_crit``: the modal
    certificate of :mod:`jointdyn.estimate._ringing`, else its sampled slip
    search up to the certified time or ``t_end`` (the joints that end the
    last slipping half-swing at their slip force are left out for the first
    quarter period: their micro-slips under the residual vibration are not a
    new slip). The rest position and the swings are those of the most
    energetic mode's map; a mode with its own map takes its extrema from it,
    the others ring from the release (with the residual vibration added)
    until the lock-in and from the lock-in state after it.
``"reference"``
    Several DOF where the map does not hold: a joint reaches its slip force
    in a multi-mode ringing (dynamic slip, at the release or after the
    map's lock-in), which a quasi-static single-mode path cannot produce.
    The reference integrator (``Exact`` up to :data:`EXACT_DOF_LIMIT` DOF,
    else ``StuckModal``) runs from the release to two stuck periods past the
    detected slip (doubled until the state at its end passes the same test),
    then the stuck modes ring in closed form. Exact up to that time, so as
    accurate as the reference and only as fast as its run to the lock-in.

``route="map"`` forces the map (with a warning where dynamic slip was
detected), ``route="reference"`` the reference route; the result's
``variant`` then names the forced route (tables show ``"swing-map (map)"``).

**Why these routes.** For one DOF the map is exact, so it always runs. For
several DOF the quasi-static map is fast (joint-space work per switch) and
holds when one mode carries the motion and the lock-in is clean; where the
stuck structure's multi-mode ringing can still make a joint slip, no
single-mode path can follow it, and correctness comes first: the reference
runs, but only to the certified lock-in, after which the closed form is
exact (up to the off-diagonal modal damping the modal decoupling leaves
out).

**What limits the map** (measured, see the benchmark's ``swing-map``
section): a multi-DOF turning point of one mode is not a state of zero
kinetic energy (at the first turning point of the 20-bay truss's reference
1% of the release energy is in other modes, against the map's 2%
quasi-static), and on the trusses the dynamic swing slips more than the
quasi-static one (the reference dissipates about 20% more in the first
half-swing), so the map's first-swing drop is smaller than the reference's
and its lock-in can come a half-swing late. Modes with their own maps see
the joints independently of each other (the paper's modal assumption),
which limits the accuracy of the weaker modes of a release that excites
several.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from jointdyn import _validate
from jointdyn.estimate import _ringing
from jointdyn.estimate._pushover import ModePushover
from jointdyn.estimate._sdf_map import SdfMap
from jointdyn.joints.base import b0_star
from jointdyn.modes import align_repeated, eigenmodes
from jointdyn.results import Extrema, LinearizedMode, LinearizedSystem, Swing, SwingMapEstimate
from jointdyn.results.response import mode_label
from jointdyn.structure import Model

ROUTES = ("auto", "map", "reference")

#: Largest model (DOF) on which the reference route integrates with ``Exact``; above, ``StuckModal``.
EXACT_DOF_LIMIT = 60
#: Structures up to this many DOF keep every mode by default (``n_modes="auto"``), larger ones the lowest 10.
AUTO_ALL_MODES_LIMIT = 50
#: Up to this many DOF every stuck mode enters the ringing; above, the lowest :data:`RINGING_MODES`.
FULL_BASIS_LIMIT = 600
RINGING_MODES = 60
#: A slip found in a stuck ringing counts (sends the estimate to the reference route) if the joint's force would
#: exceed its slip force by more than this fraction of it: a slip of more than this fraction of x_crit.
SLIP_TOLERANCE = 0.05
#: A joint whose force is within this fraction of its slip force counts as at the limit.
_AT_LIMIT = 1e-9


@dataclass(frozen=True, kw_only=True)
class SwingMap:
    """Swing map options (method ``"swing-map"``; see the module docstring).

    Parameters
    ----------
    n_modes : int, None or "auto"
        Modes reported as rows for a multi-DOF model (the lowest `n_modes`
        stuck modes); ``"auto"`` (default): all up to
        :data:`AUTO_ALL_MODES_LIMIT` DOF, else 10; None: all.
    dofs : "all", sequence of str or int, or None
        DOFs whose extrema are also located (multi-DOF; names or indices);
        None (default): none; a single DOF is always tracked.
    route : str
        ``"auto"`` (default), ``"map"`` or ``"reference"``.
    energy_share : float
        Fraction of the release's modal energy, in (0, 1], from which a mode
        gets its own pushover map (the most energetic mode always does).
    energy_correction : bool
        Take the kinetic energy of the residual vibration launched at each
        switch of a pushover path from the mapped mode (default True; see
        :class:`~jointdyn.estimate._pushover.ModePushover`).
    max_swings : int
        Safety limit on the mapped half-swings, >= 1.

    Notes
    -----
    Equation of motion (NOTES.md §1; paper Eq. 1 for one DOF)::

        M x'' + C x' + K x = - sum_j b_j f_j,   f_j = k_j (b_j @ x - y_j),   |f_j| <= muN_j

    One DOF: every phase of a half-swing is ``m x'' + c x' + K_P x = f_P``
    with ``K_P = k + sum_stuck beta^2 k_e`` (exact closed form,
    :mod:`jointdyn.estimate._oscillator`). Several DOF: mode ``u`` follows
    the quasi-static path ``K x + sum_j b_j f_j = lambda M u + r_perp`` with
    ``q'' + (u^T C u) q' + lambda(q) = 0``, ``q = u^T M x``
    (:mod:`jointdyn.estimate._pushover`). After the lock-in::

        x(t) = x_off + sum_k u_k a_k(t),   K_s x_off = sum_j k_j b_j y_j

    each ``a_k`` a damped oscillator with the modal damping ``u_k^T C u_k``
    (:mod:`jointdyn.estimate._ringing`).
    """

    n_modes: int | str | None = "auto"
    dofs: object = None
    route: str = "auto"
    energy_share: float = 0.05
    energy_correction: bool = True
    max_swings: int = 100_000
    name = "swing-map"

    def __post_init__(self):
        if self.n_modes is not None and self.n_modes != "auto" and (
                isinstance(self.n_modes, bool) or not isinstance(self.n_modes, (int, np.integer)) or self.n_modes < 1):
            raise ValueError(f"`n_modes` must be None, 'auto' or an integer >= 1, got {self.n_modes!r}")
        if not isinstance(self.route, str):
            raise TypeError(f"`route` must be a string, got {type(self.route).__name__}")
        if self.route not in ROUTES:
            raise ValueError(f"`route` must be one of {list(ROUTES)}, got {self.route!r}")
        share = _validate.positive("energy_share", self.energy_share)
        if share > 1.0:
            raise ValueError(f"`energy_share` must be at most 1, got {share}")
        if not isinstance(self.energy_correction, bool):
            raise TypeError(f"`energy_correction` must be True or False, got {self.energy_correction!r}")
        if isinstance(self.max_swings, bool) or not isinstance(self.max_swings, (int, np.integer)) or self.max_swings < 1:
            raise ValueError(f"`max_swings` must be an integer >= 1, got {self.max_swings!r}")
        if self.dofs is not None and not isinstance(self.dofs, str):
            try:
                object.__setattr__(self, "dofs", tuple(self.dofs))
            except TypeError:
                raise TypeError(f"`dofs` must be 'all', a sequence of DOF names or indices, or None, got "
                                f"{type(self.dofs).__name__}") from None

    def estimate(self, model: Model, t_end: float) -> SwingMapEstimate:
        """Predicted extrema, rest position, lock-in and swings up to `t_end` (time).

        Raises
        ------
        TypeError
            If a joint has no force law (a measured joint), naming it.
        ValueError
            If the structure with its joints stuck is not positive definite.
        """
        if not isinstance(model, Model):
            raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
        t_end = _validate.positive("t_end", t_end)
        start = time.perf_counter()
        if model.structure.n_dof == 1:
            result = self._single_dof(model, t_end)
        else:
            elements = model.structure.joint_elements()  # TypeError for a joint without a force law
            result = _MultiDof(self, model, t_end, elements).run()
        if self.route != "auto":
            object.__setattr__(result, "variant", self.route)  # tables tell a forced route apart: "swing-map (map)"
        object.__setattr__(result, "wall_time_s", time.perf_counter() - start)
        return result

    # -- one DOF ---------------------------------------------------------------------
    def _single_dof(self, model, t_end) -> SwingMapEstimate:
        structure = model.structure
        x0 = float(model.initial_displacement[0])
        beta, stiffness, slip, owner = [], [], [], []
        for index, (joint, row) in enumerate(zip(structure.joints, structure.connections[:, 0].tolist())):
            elements = joint.elements()
            if elements is None:
                raise TypeError(f"the swing map needs a force law; joint {joint.name!r} ({type(joint).__name__}) "
                                "has only a describing function")
            count = elements.n_elements
            beta += [row] * count
            stiffness += elements.stiffness.tolist()
            slip += elements.slip_force.tolist()
            owner += [index] * count
        sdf = SdfMap(structure.mass[0, 0], structure.stiffness[0, 0], structure.damping[0, 0], beta, stiffness, slip,
                     owner)
        out = sdf.run(x0, t_end, self.max_swings)
        extrema = Extrema(out["times"], out["values"])
        rest = None if out["rest_position"] is None else np.array([out["rest_position"]])
        envelope_time, envelope = _swing_polyline(extrema, x0, 0.0 if rest is None else float(rest[0]))
        swings = tuple(map(Swing._make, out["swings"]))
        return SwingMapEstimate(
            method=self.name, labels=structure.dof_names, t_end=float(t_end), extrema=(extrema,),
            envelope_time=envelope_time, envelope=envelope[np.newaxis, :], dof_names=structure.dof_names,
            rest_position=rest, lock_in_time=out["lock_in_time"], swings=swings, route="single-dof",
            route_reason="one DOF: exact map", dof_extrema=(extrema,), row_rest=() if rest is None else (float(rest[0]),))


def _swing_polyline(extrema: Extrema, initial: float, rest: float = 0.0):
    """Half-swing amplitudes of `extrema` as a polyline from ``(0, |initial - rest|)``: ``(times, amplitudes)``.

    The start is the release's distance from the rest position, so that the
    envelope drawn about the rest position starts at the release.
    """
    n = len(extrema.times)
    times = np.empty(n + 1)
    amplitudes = np.empty(n + 1)
    times[0], amplitudes[0] = 0.0, abs(initial - rest)
    if n:
        times[1] = 0.5 * extrema.times[0]
        times[2:] = 0.5 * (extrema.times[1:] + extrema.times[:-1])
        amplitudes[1] = 0.5 * abs(extrema.values[0] - initial)
        amplitudes[2:] = 0.5 * np.abs(extrema.values[1:] - extrema.values[:-1])
    return times, amplitudes


def _tracked(structure, dofs) -> np.ndarray:
    if dofs is None:
        return np.zeros(0, dtype=int)
    from jointdyn.simulate._common import _extrema_dofs

    try:
        return _extrema_dofs(structure, dofs)
    except (TypeError, ValueError) as error:  # the same rules as simulate's extrema_dofs, named as this option
        raise type(error)(str(error).replace("`extrema_dofs`", "`dofs`")) from None


class _MultiDof:
    """One multi-DOF swing-map estimate: modes, routes and the assembled result."""

    def __init__(self, method: SwingMap, model: Model, t_end: float, elements):
        self.method = method
        self.model = model
        self.structure = structure = model.structure
        self.t_end = t_end
        self.elements = elements
        self.x0 = np.array(model.initial_displacement, dtype=float)
        n = structure.n_dof
        stuck = structure.stuck_stiffness()
        try:
            self.factor = scipy.linalg.cho_factor(stuck)
        except np.linalg.LinAlgError:
            raise ValueError("the swing map needs a positive definite stiffness with the joints stuck (no "
                             "rigid-body motion)") from None
        count = n if n <= FULL_BASIS_LIMIT else RINGING_MODES
        values, shapes = eigenmodes(stuck, structure.mass, count)
        if not values[0] > 0.0:
            raise ValueError("the swing map needs a positive definite stiffness with the joints stuck")
        shapes = align_repeated(values, shapes, structure.mass, self.x0)
        self.values, self.shapes = values, shapes
        rows = method.n_modes
        if rows == "auto":
            rows = n if n <= AUTO_ALL_MODES_LIMIT else 10
        elif rows is None:
            rows = n
        if rows > n:
            raise ValueError(f"`n_modes` must be at most n_dof = {n}, got {rows}")
        self.n_rows = min(rows, count)
        self.modes = _ringing.StuckModes(structure, elements, values, shapes, self.factor)
        self.tracked = _tracked(structure, method.dofs)
        self.sliders0 = elements.release(self.x0)

    # -- the routes ---------------------------------------------------------------------
    def run(self) -> SwingMapEstimate:
        modes, elements = self.modes, self.elements
        ring0 = modes.ringing(0.0, self.x0, np.zeros_like(self.x0), self.sliders0)
        forces = elements.stiffness * (elements.connections @ self.x0 - self.sliders0)
        at_limit = np.abs(forces) >= elements.slip_force * (1.0 - _AT_LIMIT)
        forced = self.method.route
        if forced != "reference":
            if modes.certified_after(ring0, 0.0) == 0.0:
                return self._stuck(ring0, "no joint can slip: the modal certificate holds at the release")
            if not np.any(at_limit):
                slip = modes.first_slip(ring0, self.t_end, SLIP_TOLERANCE)
                if slip is None:
                    return self._stuck(ring0, "no joint slips at the release and the stuck response reaches no "
                                              "slip force up to t_end")
                reason = f"dynamic slip: no joint slips at the release, one reaches its slip force at t = {slip:.6g}"
                if forced == "auto":
                    return self._reference(reason, slip)
                warnings.warn(f"swing map forced although {reason}; the map does not see it", stacklevel=4)
            result = self._map(ring0)
            if result is not None:
                return result
            return self._reference(self._late_slip_reason, self._late_slip_time)
        return self._reference("route 'reference' asked for", 0.0)

    def _rows_info(self):
        return self.values[: self.n_rows], self.shapes[:, : self.n_rows]

    def _stuck(self, ring, reason):
        rows = [self.modes.mode_extrema(k, ring, self.t_end) for k in range(self.n_rows)]
        dof = [None] * self.structure.n_dof
        for i, (times, values) in zip(self.tracked, self.modes.dof_extrema(self.tracked, ring, self.t_end)):
            dof[i] = Extrema(times, values)
        return self._result("stuck", reason, rows, tuple(dof), ring.offset, 0.0, ())

    # -- the map ----------------------------------------------------------------------------
    def _map(self, ring0):
        """The map route; None if a joint may slip again after the lock-in (then the reference runs)."""
        method, modes = self.method, self.modes
        energy = 0.5 * self.values * ring0.a**2
        total = float(np.sum(energy))
        order = np.argsort(-energy)
        dominant = int(order[0])
        stretching = np.any(modes.participation != 0.0, axis=0)
        mapped = [int(k) for k in order if energy[k] >= method.energy_share * total and stretching[k]]
        if dominant not in mapped:
            mapped.insert(0, dominant)
        runs = {k: self._mode_map(k) for k in mapped}
        main = runs[dominant]
        if main["lock_in_time"] is not None:
            ring = self._lock_in_ringing(ring0, main, dominant)
            certified = modes.certified_after(ring, self.t_end)
            if certified != ring.t0:
                # the joints that end the last slipping half-swing at their slip force go on slipping a little
                # under the residual vibration while the mode swings back (micro-slips the map does not follow):
                # they are left out of the search for the first quarter period
                elements = self.elements
                force = elements.stiffness * (elements.connections @ main["lock_x"] - main["lock_y"])
                waived = np.flatnonzero(np.abs(force) >= elements.slip_force * (1.0 - 1e-9))
                quarter = 0.5 * math.pi / math.sqrt(self.values[dominant])
                horizon = self.t_end if certified is None else certified
                slip = modes.first_slip(ring, horizon, SLIP_TOLERANCE, grace=(waived, quarter))
                if slip is not None:
                    reason = (f"dynamic slip after the lock-in: the stuck ringing from the map's lock-in state at "
                              f"t = {ring.t0:.6g} reaches a slip force at t = {slip:.6g}")
                    if method.route == "auto":
                        self._late_slip_reason, self._late_slip_time = reason, slip
                        return None
                    warnings.warn(f"swing map forced although {reason}", stacklevel=5)
        else:
            ring = None
        rows = []
        for k in range(self.n_rows):
            if k in runs:
                run = runs[k]
                times, values = run["times"], run["values"]
                if run["lock_in_time"] is not None:
                    own = modes.ringing(run["lock_in_time"], run["lock_x"], np.zeros_like(self.x0), run["lock_y"])
                    more_t, more_x = modes.mode_extrema(k, own, self.t_end)
                    times, values = np.concatenate([times, more_t]), np.concatenate([values, more_x])
            else:
                t_switch = self.t_end if ring is None else ring.t0
                times, values = self._vibration_extrema(k, ring0, main["kicks"], t_switch)
                if ring is not None:
                    more_t, more_x = modes.mode_extrema(k, ring, self.t_end)
                    times, values = np.concatenate([times, more_t]), np.concatenate([values, more_x])
            rows.append((times, values))
        dof = self._map_dof_extrema(main, ring)
        rest = None if ring is None else ring.offset
        reason = (f"joints slip at the release; mode(s) {', '.join(str(k + 1) for k in mapped)} mapped "
                  f"(energy share >= {method.energy_share:g})")
        return self._result("map", reason, rows, dof, rest, main["lock_in_time"], main["swings"],
                            tuple(k + 1 for k in mapped))

    def _lock_in_ringing(self, ring0, main, dominant):
        """The stuck motion after the lock-in of the dominant mode's map.

        The dominant mode starts at rest from the map's turning point. Every
        other mode ``k`` has the map's quasi-static content at the lock-in,
        ``u_k^T M x_lock``, plus its vibration: the stuck ringing from the
        release (the map held that mode at its release value ``y_k0``, so the
        ringing about the release offset minus ``y_k0`` is added) and the
        residual vibration the map's switches launched
        (:class:`~jointdyn.estimate._pushover.ModePushover`, *Notes*). These
        remaining modal amplitudes and phases are what the no-slip
        certificate and the slip search are applied to.
        """
        modes = self.modes
        t_lock = main["lock_in_time"]
        ring = modes.ringing(t_lock, main["lock_x"], np.zeros_like(self.x0), main["lock_y"])
        a, v = self._vibration_state(ring0, main["kicks"], t_lock)
        held = self.shapes.T @ self.structure.mass @ self.x0  # y_k0
        correction = ring0.modal_offset + a - held
        others = np.arange(len(self.values)) != dominant
        ring.a[others] += correction[others]
        ring.adot[others] = v[others]
        return ring

    def _vibration_state(self, ring0, kicks, t):
        """Modal displacement (about the release offset) and velocity of the release ringing plus the kicks at `t`."""
        modes = self.modes
        every = np.arange(len(self.values))
        state = _ringing.Ringing(0.0, ring0.offset, ring0.modal_offset, ring0.a.copy(), ring0.adot.copy(), 0.0,
                                 ring0.sliders)
        for t_kick, kick in kicks:
            if t_kick > t:
                break
            a, v = _ringing.modal_history(modes, every, state, [t_kick - state.t0])
            state = _ringing.Ringing(t_kick, ring0.offset, ring0.modal_offset, a[:, 0], v[:, 0] + kick, 0.0,
                                     ring0.sliders)
        a, v = _ringing.modal_history(modes, every, state, [t - state.t0])
        return a[:, 0], v[:, 0]

    def _vibration_extrema(self, k, ring0, kicks, t_stop):
        """Extrema of mode `k` up to `t_stop`: its release ringing with the map's kicks added as they come."""
        modes = self.modes
        one = np.array([k])
        state = _ringing.Ringing(0.0, ring0.offset, ring0.modal_offset, ring0.a.copy(), ring0.adot.copy(), 0.0,
                                 ring0.sliders)
        times, values = [], []
        for t_kick, kick in kicks + [(t_stop, None)]:
            t_kick = min(t_kick, t_stop)
            piece_t, piece_x = modes.mode_extrema(k, state, t_kick)
            times.append(piece_t)
            values.append(piece_x)
            if kick is None or t_kick >= t_stop:
                break
            a, v = _ringing.modal_history(modes, one, state, [t_kick - state.t0])
            new_a, new_v = state.a.copy(), state.adot.copy()
            new_a[k], new_v[k] = a[0, 0], v[0, 0] + kick[k]
            state = _ringing.Ringing(t_kick, ring0.offset, ring0.modal_offset, new_a, new_v, 0.0, ring0.sliders)
        return np.concatenate(times), np.concatenate(values)

    def _mode_map(self, k: int) -> dict:
        """The pushover map of mode `k` from the release: extrema, swings, lock-in state."""
        push = ModePushover(self.structure, self.elements, self.shapes[:, k], self.values[k], self.modes.flexibility,
                            self.modes.participation, self.values, k, self.method.energy_correction)
        state = push.start(self.x0, self.sliders0.copy())
        times, values, swings, states, kicks = [], [], [], [], []
        t = 0.0
        lock = None
        for _ in range(self.method.max_swings):
            before = _copy(state)
            step = push.half_swing(state)
            if step is None:
                lock = t
                state = before
                break
            duration, slipping, friction, viscous = step
            if slipping == 0 or not math.isfinite(duration):
                lock = t
                if math.isfinite(duration) and t + duration <= self.t_end:
                    swings.append(Swing(t + duration, 0.5 * abs(state["q"] - before["q"]), 0, 0.0, viscous))
                state = before if slipping == 0 else state
                break
            if t + duration > self.t_end:
                state = before
                break
            kicks += [(t + local, kick) for local, kick in push.kicks]
            t += duration
            times.append(t)
            values.append(state["q"])
            states.append(push.displacement(state) if self.tracked.size else None)
            swings.append(Swing(t, 0.5 * abs(state["q"] - before["q"]), slipping, friction, viscous))
        else:
            raise RuntimeError(f"swing map: more than {self.method.max_swings} slipping half-swings of mode {k + 1} "
                               f"before t_end = {self.t_end}; raise `max_swings`")
        return {"times": np.array(times), "values": np.array(values), "swings": tuple(swings), "lock_in_time": lock,
                "lock_x": push.displacement(state), "lock_y": state["y"].copy(), "turning_states": states,
                "kicks": kicks}

    def _map_dof_extrema(self, main, ring):
        """Tracked DOFs: their values at the map's turning points, then the extrema of the stuck ringing."""
        out = [None] * self.structure.n_dof
        if self.tracked.size == 0:
            return tuple(out)
        t_turn = np.asarray(main["times"], dtype=float)
        x_turn = np.array(main["turning_states"], dtype=float).reshape(len(t_turn), self.structure.n_dof)
        after = self.modes.dof_extrema(self.tracked, ring, self.t_end) if ring is not None else None
        for n_track, i in enumerate(self.tracked):
            times, values = t_turn, x_turn[:, i]
            if after is not None:
                times = np.concatenate([times, after[n_track][0]])
                values = np.concatenate([values, after[n_track][1]])
            out[i] = Extrema(times, values)
        return tuple(out)

    # -- the reference route -------------------------------------------------------------------
    def _reference(self, reason, hint):
        """The reference route: the reference integrator up to a certified time, then the stuck ringing.

        The first span is two stuck periods past `hint` (the time of the slip
        that sent the estimate here), doubled until the state at its end
        passes the no-slip test (certificate, else the slip search).
        """
        from jointdyn.modes import lowest_stuck_period
        from jointdyn.simulate import Exact, StuckModal, simulate

        structure = self.structure
        n = structure.n_dof
        integrator = Exact() if n <= EXACT_DOF_LIMIT else StuckModal(n_modes=None if n <= 300 else 40)
        shapes = self.shapes[:, : self.n_rows]
        t_stop = min(self.t_end, hint + 2.0 * lowest_stuck_period(structure))
        while True:
            response = simulate(self.model, t_stop, method=integrator, output_times=[t_stop], modes=shapes,
                                extrema_dofs=[int(i) for i in self.tracked])
            x, v = response.displacement[:, -1], response.velocity[:, -1]
            sliders = np.array(response.final_sliders)
            ring = self.modes.ringing(t_stop, x, v, sliders)
            done = t_stop >= self.t_end
            if not done:
                certified = self.modes.certified_after(ring, self.t_end)
                horizon = self.t_end if certified is None else certified
                done = self.modes.first_slip(ring, horizon, SLIP_TOLERANCE) is None
            if done:
                break
            t_stop = min(2.0 * t_stop, self.t_end)
        slips = [event.time for event in response.events if event.kind == "slip"]
        lock = (max(slips) if slips else 0.0) if t_stop < self.t_end or response.rest_position is not None else None
        rows = []
        for k in range(self.n_rows):
            e = response.modal_extrema[k]
            more_t, more_x = self.modes.mode_extrema(k, ring, self.t_end)
            rows.append((np.concatenate([e.times, more_t]), np.concatenate([e.values, more_x])))
        dof = [None] * n
        if self.tracked.size:
            after = self.modes.dof_extrema(self.tracked, ring, self.t_end)
            for n_track, i in enumerate(self.tracked):
                e = response.extrema[i]
                dof[i] = Extrema(np.concatenate([e.times, after[n_track][0]]),
                                 np.concatenate([e.values, after[n_track][1]]))
        rest = ring.offset if lock is not None else None
        reason = f"{reason}; {integrator.name} up to t = {t_stop:.6g}, then the stuck modes"
        return self._result("reference", reason, rows, tuple(dof), rest, lock, ())

    # -- the result ------------------------------------------------------------------------------
    def _result(self, route, reason, rows, dof, rest, lock, swings, mapped=()):
        values, shapes = self._rows_info()
        extrema = [Extrema(np.asarray(t, dtype=float), np.asarray(x, dtype=float)) for t, x in rows]
        y0 = self.shapes.T @ self.structure.mass @ self.x0
        dof_extrema = tuple(dof)  # one entry per DOF: Extrema for a tracked one, None otherwise
        row_rest = ()
        if rest is not None:
            rest = np.array(rest, dtype=float)
            rest.setflags(write=False)
            row_rest = tuple(float(v) for v in shapes.T @ self.structure.mass @ rest)
        lines = [_swing_polyline(e, float(y0[k]), row_rest[k] if row_rest else 0.0) for k, e in enumerate(extrema)]
        grid = np.unique(np.concatenate([line[0] for line in lines] + [[self.t_end]]))
        envelope = np.array([np.interp(grid, t, a) for t, a in lines]).reshape(len(lines), grid.size)
        return SwingMapEstimate(
            method=self.method.name, labels=tuple(mode_label(k + 1) for k in range(self.n_rows)), t_end=float(self.t_end),
            extrema=tuple(extrema), envelope_time=grid, envelope=envelope,
            modes=tuple(self._mode(k, float(y0[k])) for k in range(self.n_rows)), dof_names=self.structure.dof_names,
            rest_position=rest, lock_in_time=None if lock is None else float(lock), swings=tuple(swings), route=route,
            route_reason=reason, dof_extrema=dof_extrema, mapped_modes=tuple(mapped), row_rest=row_rest)

    def _mode(self, k: int, y0: float) -> LinearizedMode:
        """Stuck mode `k` as a :class:`LinearizedMode` (the linearisation at zero amplitude)."""
        structure = self.structure
        omega = math.sqrt(self.values[k])
        damping = float(self.modes.damping[k])
        zeta = damping / (2.0 * omega)
        participation, stars, limits = {}, {}, []
        for j, joint in enumerate(structure.joints):
            value = float(structure.connections[j] @ self.shapes[:, k])
            participation[joint.name] = value
            stars[joint.name] = b0_star(joint, abs(value * y0)) if value != 0.0 else 0.0
            if value != 0.0 and joint.linear_limit > 0:
                limits.append(joint.linear_limit / abs(value))
        stuck = LinearizedSystem(1.0, float(self.values[k]), damping, 0.0, 0.0, omega, zeta, stars, (0.0, 0.0))
        return LinearizedMode(index=k + 1, omega=omega, zeta=zeta, viscous_zeta=zeta, shape=self.shapes[:, k].copy(),
                              modal_initial_displacement=y0, b0_star=stars, participation=participation,
                              friction_stiffness=0.0, friction_damping=0.0, iterations=0, linearized=stuck,
                              stuck=stuck, handover_amplitude=min(limits, default=math.inf))


def _copy(state: dict) -> dict:
    return {key: (value.copy() if isinstance(value, np.ndarray) and key != "x0" else value)
            for key, value in state.items()}
