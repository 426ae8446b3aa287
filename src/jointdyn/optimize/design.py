"""Choosing joints' slip forces (normal loads) for damping, checking the choice, ranking joint designs."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from jointdyn import _validate
from jointdyn._progress import Steps
from jointdyn.estimate import AmplitudeAveraging, _single_dof
from jointdyn.estimate.modal import ModalLinearization
from jointdyn.joints.base import Joint
from jointdyn.modes import default_t_end, modal_structure
from jointdyn.optimize import criteria, search
from jointdyn.results import JointRanking, Optimum, Verification
from jointdyn.structure import Model, Structure

# B0* range of the default bounds: 1000 down to just above the onset of slip. Exactly
# B0* = 1 is left out: there the averaging range [a_lin, a0] can have zero width after
# rounding (the appendix variant hits it: its shapes do not move).
_B0_STAR_RANGE = (1.001, 1000.0)


def _linearization(method) -> ModalLinearization:
    if isinstance(method, ModalLinearization):
        return method
    if isinstance(method, str):
        return AmplitudeAveraging(variant=method)
    raise TypeError(f"`method` must be an AmplitudeAveraging (or HalfCycle) object or a variant name, got "
                    f"{type(method).__name__}")


def mode_systems(model: Model, linearization: ModalLinearization):
    """The linearised modes of `model` and each mode's single-DOF system and release.

    Returns ``(modes, systems)``: ``modes`` from
    :meth:`~jointdyn.estimate.modal.ModalLinearization.modes` (lowest
    first) and ``systems[i] = (structure, release)``: for a single-DOF model
    the model's own structure and ``x0`` (the one mode is the DOF), else the
    modal SDF of mode ``i`` (:func:`jointdyn.modes.modal_structure`) and
    ``y_i0``. The criteria are computed on these systems.
    """
    structure = model.structure
    modes = linearization.modes(structure, model.initial_displacement)
    if structure.n_dof == 1:
        return modes, [(structure, float(model.initial_displacement[0]))]
    return modes, [(modal_structure(structure, mode.shape), float(mode.modal_initial_displacement)) for mode in modes]


def _variables(structure: Structure, joints, label: str = "joints"):
    """Groups of joint indices, one per variable: a name alone, or a sequence of names sharing one factor."""
    if joints is None:
        joints = [joint.name for joint in structure.joints]
    if isinstance(joints, str):
        joints = [joints]
    try:
        items = list(joints)
    except TypeError:
        raise TypeError(f"`{label}` must be joint names (or groups of names), got {type(joints).__name__}") from None
    if not items:
        raise ValueError(f"`{label}` must name at least one joint")
    groups = [structure.joint_indices(item, label) for item in items]
    structure.joint_indices([structure.joints[j].name for group in groups for j in group], label)  # no repeats
    return groups


def _targets(mode, weights, n_modes: int) -> tuple[np.ndarray, int | None]:
    """The weight vector over modes, and the target mode (1 = lowest; None for a weighted sum)."""
    if weights is not None:
        w = _validate.finite_array("weights", weights, ndim=1)
        if w.shape != (n_modes,):
            raise ValueError(f"`weights` must have one entry per mode ({n_modes}), got {w.shape[0]}")
        if np.any(w < 0.0):
            raise ValueError(f"`weights` must be non-negative, got {w.tolist()}")
        if not np.any(w > 0.0):
            raise ValueError("`weights` must have at least one positive entry")
        return np.array(w, dtype=float), None
    if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)):
        raise TypeError(f"`mode` must be an integer (1 = lowest mode), got {type(mode).__name__} {mode!r}")
    if not 1 <= mode <= n_modes:
        raise ValueError(f"`mode` must be in 1 .. {n_modes} (modes are numbered from 1, the lowest), got {mode}")
    w = np.zeros(n_modes)
    w[int(mode) - 1] = 1.0
    return w, int(mode)


def _default_bounds(joint: Joint, stretches) -> tuple[float, float]:
    """Slip forces putting the joint's ``B0*`` in the target modes in ``[1.001, 1000]``.

    Upper end: ``B0* = 1.001`` (just above the onset of slip) in the target
    mode that stretches the joint most; lower end: ``B0* = 1000`` in the one
    that stretches it least (only modes that stretch it at all). For a joint
    known over a limited amplitude range (a measured joint), its
    :attr:`~jointdyn.joints.base.Joint.amplitude_range` scales with the slip
    force (Coulomb similarity), so the range is also cut where the largest
    stretch leaves the data. The ``B0*`` are those of the model's modes as
    given; in the ``"physical"`` variant the shapes move with the slip
    forces, so at the ends the ``B0*`` differ slightly from 1.001 and 1000.
    """
    active = [s for s in stretches if s > 0.0]
    if not active:
        raise ValueError(
            f"`joints`: joint {joint.name!r} is not stretched by the target mode(s) at the current slip "
            "forces (zero participation or zero release), so its slip force cannot damp them"
        )
    force, limit, known = joint.slip_force, joint.linear_limit, joint.amplitude_range
    if limit > 0.0:
        low = force * min(active) / (limit * _B0_STAR_RANGE[1])
        high = force * max(active) / (limit * _B0_STAR_RANGE[0])
    elif known is not None:  # dissipates at any amplitude: keep the stretch inside the data
        low, high = force * max(active) / known[1], force * min(active) / known[0]
    else:
        raise ValueError(f"`bounds`: joint {joint.name!r} has no linear limit and no amplitude range to set a "
                         "default search range by; give `bounds`")
    if known is not None:
        low = max(low, force * max(active) / known[1])
    if not low < high:
        raise ValueError(f"`bounds`: no slip force of joint {joint.name!r} keeps its stretch inside its data")
    return float(low), float(high)


def _user_bounds(bounds, n_variables: int) -> list:
    if bounds is None:
        return [None] * n_variables
    try:
        pairs = list(bounds)
    except TypeError:
        raise TypeError(f"`bounds` must be a (low, high) pair or a sequence of them, got {type(bounds).__name__}") \
            from None
    if n_variables == 1 and len(pairs) == 2 and all(b is not None and np.ndim(b) == 0 for b in pairs):
        pairs = [tuple(pairs)]  # one variable: a plain (low, high)
    if len(pairs) != n_variables:
        raise ValueError(f"`bounds` must hold one (low, high) pair (or None) per variable ({n_variables}), "
                         f"got {len(pairs)}")
    checked = []
    for j, pair in enumerate(pairs):
        if pair is None:
            checked.append(None)
            continue
        if np.ndim(pair) != 1 or len(pair) != 2:
            raise ValueError(f"`bounds[{j}]` must be a (low, high) pair of slip forces, got {pair!r}")
        low, high = _validate.positive(f"bounds[{j}][0]", pair[0]), _validate.positive(f"bounds[{j}][1]", pair[1])
        if not low < high:
            raise ValueError(f"`bounds[{j}]` must satisfy low < high, got {tuple(pair)}")
        checked.append((low, high))
    return checked


def with_slip_forces(structure: Structure, indices, slip_forces) -> Structure:
    """`structure` with joints `indices` given `slip_forces` (force)."""
    joints = list(structure.joints)
    for index, force in zip(indices, slip_forces):
        joints[index] = joints[index].with_slip_force(float(force))
    return replace(structure, joints=tuple(joints))


class _Problem:
    """``log factors on the variables' slip forces -> weighted criterion``, with a cache and a counter."""

    def __init__(self, model, groups, base, linearization, criterion, weights, amplitude_range):
        self.model, self.groups, self.base = model, groups, base
        self.linearization, self.criterion, self.weights = linearization, criterion, weights
        self.amplitude_range = amplitude_range
        self.indices = [j for group in groups for j in group]
        self.cache = {}
        self.n_evaluations = 0

    def model_at(self, log_factors) -> Model:
        factors = np.exp(np.asarray(log_factors, dtype=float))
        forces = [self.base[j] * factors[g] for g, group in enumerate(self.groups) for j in group]
        return replace(self.model, structure=with_slip_forces(self.model.structure, self.indices, forces))

    def systems(self, log_factors):
        self.n_evaluations += 1
        trial = self.model_at(log_factors)
        structure = trial.structure
        if structure.n_dof == 1:  # the one mode is the DOF itself: no linearisation needed for the criterion
            return [(structure, float(trial.initial_displacement[0]))]
        return mode_systems(trial, self.linearization)[1]

    def value(self, log_factors) -> float:
        key = tuple(float(g) for g in np.atleast_1d(log_factors))
        if key not in self.cache:
            values = np.zeros(len(self.weights))
            for i, (sdf, release) in enumerate(self.systems(np.array(key))):
                if self.weights[i] > 0.0:
                    values[i] = criteria.predicted(self.criterion, sdf, release, self.amplitude_range,
                                                   self.linearization.frequency)
            value = float(self.weights @ values)
            if not np.isfinite(value):
                raise FloatingPointError(f"the linearisation gave a non-finite {self.criterion!r} at slip force "
                                         f"factors {np.exp(key).tolist()}")
            self.cache[key] = value
        return self.cache[key]


def optimize(model: Model, joints=None, criterion: str = "average-damping", mode: int = 1, weights=None,
             amplitude_range=None, bounds=None, method=None) -> Optimum:
    """Slip forces of `joints` that maximise a damping criterion of one mode, or a weighted sum over modes.

    The linearisation is redone at every trial: the modes, their releases
    ``y_i0 = u_i^T M x0`` and the joints' ``B0*`` all move with the slip
    forces (paper, MDF section: "the correct manipulation of the normal load
    shifts the nondimensional modal initial condition"). A single-DOF model
    is the one-mode case (``mode=1``).

    Parameters
    ----------
    model : Model
        Released from its initial displacement ``x0`` (length), non-zero.
    joints : str, sequence, or None
        The variables: each entry a joint name, or a sequence of names whose
        slip forces share one factor (their ratios kept: one normal load for
        several joints, whatever their number). None: every joint, each its
        own variable. Other joints keep their slip forces.
    criterion : str
        One of :data:`jointdyn.optimize.CRITERIA` (formulas in
        :mod:`jointdyn.optimize.criteria`).
    mode : int
        Target mode, 1 = lowest frequency. Ignored when `weights` is given.
    weights : array_like or None, shape (n_modes,)
        Non-negative weights: the objective is ``sum_i weights[i] z_i``.
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` for criterion ``"range"``, in the mode's
        coordinate (length for a single DOF).
    bounds : None, (low, high), or sequence of (low, high) or None per variable
        Slip force search range (force), ``0 < low < high``; for a group,
        the range of every member (the factor's range is their
        intersection, their union if that is empty). Default (also for a
        None entry): ``B0*`` from 1000 to 1.001 in the target modes
        (see :func:`_default_bounds`).
    method : AmplitudeAveraging, HalfCycle, str or None
        The linearisation (its variant, modes and frequency options); a
        variant name; None for ``AmplitudeAveraging()`` (physical variant).

    Returns
    -------
    Optimum
        With the per-mode table before (the model as given) and after.

    Raises
    ------
    ValueError
        Naming the argument: unknown or repeated joint, a joint the target
        modes do not stretch, `mode` out of range, bad `weights`, `bounds`
        or `amplitude_range`, unknown `criterion`.

    Notes
    -----
    Search over the log of each variable's factor
    (:func:`jointdyn.optimize.search.maximise`): one variable, a scan of
    :data:`~jointdyn.optimize.search.SCAN_POINTS` points and a bounded
    refinement; several, a multi-start Nelder-Mead. Modes are identified by
    their order in frequency at each trial; where two linearised
    frequencies cross within the bounds, "mode k" changes identity there.
    """
    start_time = time.perf_counter()
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    span = criteria.check(criterion, amplitude_range)
    linearization = _linearization(AmplitudeAveraging() if method is None else method)
    structure = model.structure
    x0 = np.asarray(model.initial_displacement, dtype=float)
    if not np.any(x0 != 0.0):
        raise ValueError("`initial_displacement` must be non-zero to optimise the joints for its decay")
    groups = _variables(structure, joints)
    n_modes = linearization.mode_count(structure)
    w, target = _targets(mode, weights, n_modes)
    user = _user_bounds(bounds, len(groups))
    modes_before, _ = mode_systems(model, linearization)
    targets = np.flatnonzero(w > 0.0)
    base = np.array([joint.slip_force for joint in structure.joints], dtype=float)
    low, high, box = [], [], []
    for group, pair in zip(groups, user):
        ranges = []
        for j in group:
            joint = structure.joints[j]
            if pair is None:
                stretches = [abs(modes_before[i].participation[joint.name] * modes_before[i].modal_initial_displacement)
                             for i in targets]
                ranges.append(_default_bounds(joint, stretches))
            else:
                ranges.append(pair)
        lows = np.log([r[0] for r in ranges]) - np.log(base[group])
        highs = np.log([r[1] for r in ranges]) - np.log(base[group])
        g_low, g_high = float(np.max(lows)), float(np.min(highs))
        if not g_low < g_high:
            g_low, g_high = float(np.min(lows)), float(np.max(highs))
        low.append(g_low)
        high.append(g_high)
        if len(group) == 1:
            box.append(tuple(float(r) for r in ranges[0]))
        else:
            box.extend((float(base[j] * np.exp(g_low)), float(base[j] * np.exp(g_high))) for j in group)
    low, high = np.array(low), np.array(high)
    problem = _Problem(model, groups, base, linearization, criterion, w, span)
    log_factors, value = search.maximise(problem.value, low, high, np.clip(np.zeros(len(groups)), low, high))
    tuned = problem.model_at(log_factors)
    modes_after, systems = mode_systems(tuned, linearization)
    indices = problem.indices
    target_index = int(targets[0])
    sdf, release = systems[target_index]
    if span is not None:
        averaged = span
    else:
        averaged = (min(_single_dof.SingleDof.of(sdf).linear_limit(), abs(release)), abs(release))
    return Optimum(
        criterion=criterion,
        variant=linearization.variant,
        joints=tuple(structure.joints[j].name for j in indices),
        groups=tuple(tuple(structure.joints[j].name for j in group) for group in groups),
        slip_forces=_readonly([tuned.structure.joints[j].slip_force for j in indices]),
        slip_forces_before=_readonly(base[indices]),
        normal_loads=tuple(tuned.structure.joints[j].normal_load for j in indices),
        mode=target,
        weights=None if target is not None else _readonly(w),
        objective=float(value),
        bounds=tuple(box),
        amplitude_range=tuple(float(a) for a in averaged),
        modes_before=modes_before,
        modes_after=modes_after,
        model=tuned,
        n_evaluations=problem.n_evaluations,
        wall_time_s=time.perf_counter() - start_time,
    )


def _readonly(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


def _parabola_peak(x: np.ndarray, y: np.ndarray) -> float:
    k = int(np.argmax(y))
    if 0 < k < len(x) - 1:
        x3, y3 = x[k - 1:k + 2], y[k - 1:k + 2]
        a, b, _ = np.polyfit(x3, y3, 2)
        if a < 0:
            return float(-b / (2 * a))
    return float(x[k])


#: Periods of the lowest stuck mode integrated per point of :func:`verify` by default.
VERIFY_PERIODS = 120

#: Default span of the slip forces of :func:`verify` given a number of points: factors on the joint's slip force.
VERIFY_SPAN = (0.25, 4.0)

#: Most points :func:`verify` takes (each one is a full time integration).
VERIFY_MAX_POINTS = 1000


def verify(model: Model, joint: str, slip_forces=25, t_end: float | None = None, criterion: str = "average-damping",
           mode: int = 1, amplitude_range=None, method=None, integrator="exact", progress=None) -> Verification:
    """Sweep the slip force of `joint`; for each, the criterion predicted and measured on time integration.

    For each slip force the linearisation gives the modes and the predicted
    criterion of mode `mode` (:func:`jointdyn.optimize.criteria.predicted`);
    the response (:func:`jointdyn.simulate.simulate`, projected on that
    mode's converged shape for a multi-DOF model) gives the same quantity
    measured (:func:`jointdyn.optimize.criteria.measured`).

    Parameters
    ----------
    model : Model
    joint : str
        The joint whose slip force is swept.
    slip_forces : array_like, shape (n,), or int
        At least 3 positive, increasing slip forces (force); an int ``n``
        gives ``n`` log-spaced slip forces over :data:`VERIFY_SPAN` times the
        joint's slip force in `model`.
    t_end : float or None
        Integration time per point (time): long enough for the mode to decay
        over the criterion's range. None: :data:`VERIFY_PERIODS` periods of
        the lowest stuck mode.
    criterion : str
        One of :data:`jointdyn.optimize.CRITERIA`.
    mode : int
        Mode, 1 = lowest (the DOF itself for one DOF).
    amplitude_range : (float, float) or None
        For criterion ``"range"``.
    method : AmplitudeAveraging, HalfCycle, str or None
        The linearisation, as for :func:`optimize`.
    integrator : str or method object
        Time integration (:data:`jointdyn.simulate.METHODS`), ``"exact"``
        by default.
    progress : callable or None
        ``progress(done, total)`` after each point (:mod:`jointdyn._progress`).

    Returns
    -------
    Verification
    """
    from jointdyn.simulate import METHODS as INTEGRATORS
    from jointdyn.simulate import simulate

    start = time.perf_counter()
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    span = criteria.check(criterion, amplitude_range)
    linearization = _linearization(AmplitudeAveraging() if method is None else method)
    structure = model.structure
    if not isinstance(joint, str):
        raise TypeError(f"`joint` must be a joint name, got {type(joint).__name__} {joint!r}")
    index = _variables(structure, [joint], "joint")[0][0]
    _targets(mode, None, linearization.mode_count(structure))
    t_end = default_t_end(structure, VERIFY_PERIODS) if t_end is None else _validate.positive("t_end", t_end)
    solver = _validate.method("integrator", integrator, INTEGRATORS, "time integration")
    if isinstance(slip_forces, (int, np.integer)) and not isinstance(slip_forces, bool):
        if not 3 <= slip_forces <= VERIFY_MAX_POINTS:
            raise ValueError(f"`slip_forces` must be 3 to {VERIFY_MAX_POINTS} points (each is a full time "
                             f"integration), got {slip_forces}")
        slip_forces = structure.joints[index].slip_force * np.geomspace(*VERIFY_SPAN, int(slip_forces))
    forces = _validate.finite_array("slip_forces", slip_forces, ndim=1)
    if len(forces) < 3 or np.any(forces <= 0) or np.any(np.diff(forces) <= 0):
        raise ValueError("`slip_forces` must hold at least 3 positive, increasing values")
    if len(forces) > VERIFY_MAX_POINTS:
        raise ValueError(f"`slip_forces` must hold at most {VERIFY_MAX_POINTS} points (each is a full time "
                         f"integration), got {len(forces)}")
    step = Steps(len(forces), progress)
    predicted, measured, b0, spans = [], [], [], []
    for force in forces:
        trial = replace(model, structure=with_slip_forces(structure, [index], [force]))
        modes, systems = mode_systems(trial, linearization)
        sdf, release = systems[mode - 1]
        predicted.append(criteria.predicted(criterion, sdf, release, span, linearization.frequency))
        if structure.n_dof == 1:
            response = simulate(trial, t_end, method=solver)
            extrema = response.extrema[0]
        else:
            response = simulate(trial, t_end, method=solver, modes=modes[mode - 1].shape[:, None])
            extrema = response.modal_extrema[0]
        measured.append(criteria.measured(criterion, sdf, release, extrema, span))
        spans.append(criteria.measurement_range(criterion, sdf, release, span)
                     if criterion not in ("first-swing", "first-swing-damping-ratio")
                     else (abs(release), abs(release - float(extrema.values[0])) / 2.0))
        b0.append(modes[mode - 1].b0_star[structure.joints[index].name])
        step()
    predicted, measured = np.array(predicted), np.array(measured)
    log_f = np.log(forces)
    return Verification(
        criterion=criterion,
        joint=structure.joints[index].name,
        mode=int(mode),
        variant=linearization.variant,
        slip_force=_readonly(forces),
        b0_star=_readonly(b0),
        predicted=_readonly(predicted),
        measured=_readonly(measured),
        amplitude_range=_readonly(spans).reshape(len(forces), 2),
        best_predicted=float(np.exp(_parabola_peak(log_f, predicted))),
        best_measured=float(np.exp(_parabola_peak(log_f, measured))),
        integrator=solver.name,
        wall_time_s=time.perf_counter() - start,
    )


def rank_joints(model: Model, joint: str, candidates, amplitude_range=None, mode: int = 1,
                method=None) -> JointRanking:
    """Rank candidate joints for the place of `joint` by averaged damping over an amplitude range (paper, Conclusion).

    Each candidate replaces `joint` (keeping its name); criterion
    ``"range"`` (``cbar_e*`` over the range) of mode `mode` ranks them, and
    the averaged total damping ratio over the same range is reported.

    Parameters
    ----------
    model : Model
    joint : str
        The joint to replace.
    candidates : sequence of Joint
        Candidate designs (any joint type).
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` in the mode's coordinate (length for one DOF);
        default ``(0, a0)``, the whole decay from the release.
    mode : int
        The mode, 1 = lowest.
    method : AmplitudeAveraging, HalfCycle, str or None
        The linearisation, as for :func:`optimize`.

    Returns
    -------
    JointRanking
    """
    from jointdyn.estimate.averaging import linearize

    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    linearization = _linearization(AmplitudeAveraging() if method is None else method)
    structure = model.structure
    structure.joint_index(joint)
    _targets(mode, None, linearization.mode_count(structure))
    rows = []
    span = None
    for candidate in candidates:
        if not isinstance(candidate, Joint):
            raise TypeError(f"`candidates` must hold joints, got {type(candidate).__name__}")
        trial = replace(model, structure=structure.with_joint(joint, replace(candidate, name=joint)))
        sdf, release = mode_systems(trial, linearization)[1][mode - 1]
        span = criteria.check("range", amplitude_range if amplitude_range is not None else (0.0, abs(release)))
        damping = criteria.predicted("range", sdf, release, span)
        zeta = linearize(sdf, span[1], lower=span[0]).zeta
        rows.append((damping, zeta, candidate.name))
    rows.sort(key=lambda row: -row[0])
    return JointRanking(
        names=tuple(row[2] for row in rows),
        average_damping=np.array([row[0] for row in rows]),
        zeta=np.array([row[1] for row in rows]),
        amplitude_range=span,
        mode=int(mode),
    )
