"""Choosing a joint's slip force (normal load) for damping, and ranking joints.

Criteria, for the release amplitude ``B0`` of a single-DOF model (the
joint's force scale is the variable; other joints are held):

``"average-damping"``
    the averaged nondimensional friction damping ``cbar_e*`` over
    ``[B_lin, B0]`` (paper Eq. 26-27; one Jenkins joint: maximum at
    ``B0* = 3.1626``). For any joint, ``cbar_e* = mean(-F_s(B)/B) / (2 k_s)``
    with ``k_s`` the joints' stuck stiffness, which is Eq. (26) for Jenkins.
``"average-damping-ratio"``
    the total averaged damping ratio ``zeta = (c + cbar_e) / (2 sqrt(m kbar))``
    of the AA system. Depends on ``k/k_d`` and ``c`` as well (NOTES.md §2).
``"first-swing"``
    the instantaneous ``c_e*`` at ``B0`` (point D of Fig. 3, ``B0* = 2``).
``"range"``
    ``cbar_e*`` averaged over a chosen amplitude range ``[A_low, A_high]``
    (the stuck part of the range counts with zero damping).

:func:`verify` integrates the exact response over a sweep of slip forces and
measures the same quantity from the exact extrema (:mod:`jointdyn.decay`).

Multi-DOF structures (paper, MDF section, Figs. 6-8): :func:`optimize_modal`
chooses the slip forces of one or several joints for the modal Amplitude
Averaging damping of one mode, or of a weighted sum over modes, and reports
what that does to every other mode ("the optimization of one mode results in
a detrimental or nonoptimizing shift of the other mode"). Its criteria
(:data:`MODAL_CRITERIA`) are modal damping *ratios*, not ``cbar_e*`` (see
:func:`optimize_modal`). :func:`verify_modal` checks one mode against exact
integration projected on the converged modes.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize as scipy_optimize

from jointdyn import _validate, decay
from jointdyn.estimate import _single_dof
from jointdyn.estimate.averaging import linearize
from jointdyn.estimate.modal import ModalAmplitudeAveraging, modal_structure
from jointdyn.structure import Model, Structure

CRITERIA = ("average-damping", "average-damping-ratio", "first-swing", "range")


@dataclass(frozen=True)
class JointOptimum:
    """The slip force that maximises a damping criterion.

    Attributes
    ----------
    criterion : str
    joint : str
        Name of the joint whose slip force was chosen.
    slip_force : float
        Optimal slip force (force).
    normal_load : float or None
        ``slip_force / friction_coefficient`` when the joint has one (force).
    b0_star : float
        ``B0* = |beta| B0 / x_crit`` of that joint at the optimum (-).
    objective : float
        Value of the criterion there (-).
    amplitude_range : tuple of float
        Amplitude range the criterion averages over (length).
    model : Model
        The model with the optimal joint.
    """

    criterion: str
    joint: str
    slip_force: float
    normal_load: float | None
    b0_star: float
    objective: float
    amplitude_range: tuple
    model: Model


def _check_criterion(criterion: str, amplitude_range):
    if criterion not in CRITERIA:
        raise ValueError(f"`criterion` must be one of {CRITERIA}, got {criterion!r}")
    if criterion == "range":
        if amplitude_range is None:
            raise ValueError("`amplitude_range` (A_low, A_high) is required for criterion 'range'")
        low, high = (_validate.non_negative("amplitude_range[0]", amplitude_range[0]),
                     _validate.positive("amplitude_range[1]", amplitude_range[1]))
        if not low < high:
            raise ValueError(f"`amplitude_range` must satisfy A_low < A_high, got {amplitude_range}")
        return (low, high)
    return None


def _reference_stiffness(structure: Structure) -> float:
    factors = structure.connections[:, 0]
    return float(sum(beta**2 * joint.stuck_stiffness for joint, beta in zip(structure.joints, factors)))


def objective(structure: Structure, amplitude: float, criterion: str, amplitude_range=None) -> float:
    """The value of `criterion` for `structure` released from `amplitude`.

    Parameters
    ----------
    structure : Structure
        Single-DOF structure.
    amplitude : float
        Release displacement ``B0`` (length).
    criterion : str
        One of :data:`CRITERIA`.
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` for ``"range"`` (length).

    Returns
    -------
    float
        Nondimensional damping (``cbar_e*``, ``c_e*``) or damping ratio.
    """
    _single_dof.require_single_dof(structure, "optimize")
    span = _check_criterion(criterion, amplitude_range)
    amplitude = abs(amplitude)
    k_s = _reference_stiffness(structure)
    if criterion == "average-damping-ratio":
        return linearize(structure, amplitude).zeta
    if criterion == "first-swing":
        return _single_dof.joint_terms(structure, amplitude)[1] / (2.0 * k_s)
    if criterion == "range":
        low, high = span
    else:
        low, high = _single_dof.linear_limit(structure), amplitude
        if high <= low:
            return 0.0
    return _single_dof.mean_joint_terms(structure, low, high)[1] / (2.0 * k_s)


def _slip_bounds(structure: Structure, index: int, amplitude: float) -> tuple[float, float]:
    """Default search range of the slip force of joint `index`.

    A Jenkins joint: ``B0*`` from 1 to 1000. A joint known over a measured
    amplitude range ``(lo, hi)`` scales that range with its slip force
    (Coulomb similarity), so the slip force is kept where the release
    stretch stays measured and above the joint's linear limit (or ``lo``).
    """
    joint = structure.joints[index]
    stretch = abs(structure.connections[index, 0]) * amplitude
    measured = getattr(joint, "amplitude_range", None)
    if measured is None:
        scale = joint.slip_force / joint.linear_limit  # slip force per unit linear limit
        return scale * stretch / 1000.0, scale * stretch
    lo, hi = measured
    floor = joint.linear_limit if joint.linear_limit > 0 else lo
    return joint.slip_force * stretch / hi, joint.slip_force * stretch / floor


def _b0_star(stretch: float, joint) -> float:
    """``stretch / linear_limit``; inf for a joint that dissipates at any amplitude."""
    return float(stretch / joint.linear_limit) if joint.linear_limit > 0 else float("inf")


def optimize_joint(model: Model, joint: str, criterion: str = "average-damping", amplitude_range=None,
                   bounds=None) -> JointOptimum:
    """The slip force of joint `joint` that maximises `criterion`.

    A log-spaced scan of 256 slip forces inside `bounds` followed by a
    bounded scalar search (``scipy.optimize.minimize_scalar``) around the
    best scan point.

    Parameters
    ----------
    model : Model
        Single-DOF model; its initial displacement is ``B0``.
    joint : str
        Name of the joint to tune.
    criterion : str
        One of :data:`CRITERIA`.
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` (length), for ``criterion="range"``.
    bounds : (float, float) or None
        Slip force search range (force). Default: ``B0*`` from 1 to 1000.

    Returns
    -------
    JointOptimum
    """
    structure = model.structure
    _single_dof.require_single_dof(structure, "optimize")
    _check_criterion(criterion, amplitude_range)
    index = structure.joint_index(joint)
    amplitude = abs(float(model.initial_displacement[0]))
    if amplitude == 0.0:
        raise ValueError("`initial_displacement` must be non-zero to optimise a joint for its decay")
    if bounds is None:
        low, high = _slip_bounds(structure, index, amplitude)
    else:
        low, high = _validate.positive("bounds[0]", bounds[0]), _validate.positive("bounds[1]", bounds[1])
        if not low < high:
            raise ValueError(f"`bounds` must satisfy low < high, got {bounds}")
    base = structure.joints[index]

    def value(log_slip):
        trial = structure.with_joint(joint, base.with_slip_force(float(np.exp(log_slip))))
        return objective(trial, amplitude, criterion, amplitude_range)

    grid = np.linspace(np.log(low), np.log(high), 256)
    scan = np.array([value(g) for g in grid])
    best = int(np.argmax(scan))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    result = scipy_optimize.minimize_scalar(lambda g: -value(g), bounds=(lo, hi), method="bounded",
                                            options={"xatol": 1e-10})
    log_slip = float(result.x) if -result.fun >= scan[best] else float(grid[best])
    slip_force = float(np.exp(log_slip))
    tuned = base.with_slip_force(slip_force)
    tuned_structure = structure.with_joint(joint, tuned)
    normal_load = getattr(tuned, "normal_load", None)
    return JointOptimum(
        criterion=criterion,
        joint=joint,
        slip_force=slip_force,
        normal_load=normal_load,
        b0_star=_b0_star(abs(structure.connections[index, 0]) * amplitude, tuned),
        objective=float(value(log_slip)),
        amplitude_range=tuple(_check_criterion(criterion, amplitude_range) or
                              (_single_dof.linear_limit(tuned_structure), amplitude)),
        model=replace(model, structure=tuned_structure),
    )


@dataclass(frozen=True)
class Verification:
    """A slip-force sweep: the AA criterion against the same quantity measured by exact integration.

    Attributes
    ----------
    criterion : str
    joint : str
    slip_force : ndarray, shape (n,)
        Swept slip forces (force).
    b0_star : ndarray, shape (n,)
        The joint's ``B0*`` for each (-).
    predicted : ndarray, shape (n,)
        The criterion from the AA describing-function averages.
    measured : ndarray, shape (n,)
        The same quantity measured on the exact response (see :func:`measured_objective`).
    best_predicted, best_measured : float
        Slip forces of the sweep maxima (force), refined by a parabola in
        ``log(slip_force)`` through the three best points.
    wall_time_s : float
    """

    criterion: str
    joint: str
    slip_force: np.ndarray
    b0_star: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray
    best_predicted: float
    best_measured: float
    wall_time_s: float = 0.0

    def plot(self, ax=None):
        from jointdyn.plot import figures

        return figures.plot_verification(self, ax=ax)


def measured_objective(model: Model, response, criterion: str, amplitude_range=None) -> float:
    """The criterion measured on an exact response (a TimeResponse of `model`).

    From the exact extrema, :func:`jointdyn.decay.decay_rate` gives the mean
    decay rate ``sigma`` and frequency ``omega`` while the swing amplitude
    falls over the criterion's range (``[B_lin, B0]``; the first half swing
    for ``"first-swing"``; ``[A_low, A_high]`` for ``"range"``). The
    equivalent linear damping is ``2 m sigma`` (viscous ``c`` included), so

    - ``"average-damping"``, ``"first-swing"``, ``"range"``:
      ``c* = (2 m sigma - c) omega* / c_o`` with ``c_o = 2 sqrt(m k_s)`` and
      ``omega* = omega / sqrt(k_s / m)`` (the inverse of Eq. 20),
    - ``"average-damping-ratio"``: ``zeta = sigma / omega``.
    """
    structure = model.structure
    span = _check_criterion(criterion, amplitude_range)
    mass = float(structure.mass[0, 0])
    c = float(structure.damping[0, 0])
    k_s = _reference_stiffness(structure)
    x0 = float(model.initial_displacement[0])
    extrema = response.extrema[0]
    if criterion == "first-swing":
        if len(extrema) == 0:
            raise ValueError("the exact response has no extremum: no first swing to measure")
        a_1 = abs(x0 - extrema.values[0]) / 2.0
        sigma = np.log(abs(x0) / a_1) / (extrema.times[0] / 2.0)
        omega = np.pi / extrema.times[0]
    else:
        upper, lower = span[::-1] if criterion == "range" else (abs(x0), _single_dof.linear_limit(structure))
        if lower <= 0.0:
            raise ValueError(f"criterion {criterion!r} needs joints with a linear limit > 0 to measure the decay "
                             "down to it; use criterion 'range' with A_low > 0")
        sigma, omega = decay.decay_rate(extrema, x0, min(upper, abs(x0)), lower)
    if criterion == "average-damping-ratio":
        return float(sigma / omega)
    c_o = 2.0 * np.sqrt(mass * k_s)
    omega_star = omega / np.sqrt(k_s / mass)
    return float((2.0 * mass * sigma - c) * omega_star / c_o)


def _parabola_peak(x: np.ndarray, y: np.ndarray) -> float:
    k = int(np.argmax(y))
    if 0 < k < len(x) - 1:
        x3, y3 = x[k - 1:k + 2], y[k - 1:k + 2]
        a, b, _ = np.polyfit(x3, y3, 2)
        if a < 0:
            return float(-b / (2 * a))
    return float(x[k])


def verify(model: Model, joint: str, criterion: str, slip_forces, t_end: float, amplitude_range=None,
           progress=None) -> Verification:
    """Sweep `slip_forces`, integrate each exactly to `t_end`, and measure the criterion.

    Parameters
    ----------
    model : Model
    joint : str
    criterion : str
    slip_forces : array_like
        Slip forces to sweep (force), > 0, increasing.
    t_end : float
        Integration time per point (time); long enough for the response to
        decay over the criterion's range.
    amplitude_range : (float, float) or None
    progress : callable or None
        Called with no argument after each point (e.g. a tqdm ``update``).
    """
    import time

    from jointdyn.simulate import simulate

    start = time.perf_counter()
    structure = model.structure
    _single_dof.require_single_dof(structure, "verify")
    index = structure.joint_index(joint)
    forces = _validate.finite_array("slip_forces", slip_forces, ndim=1)
    if len(forces) < 3 or np.any(forces <= 0) or np.any(np.diff(forces) <= 0):
        raise ValueError("`slip_forces` must hold at least 3 positive, increasing values")
    base = structure.joints[index]
    amplitude = abs(float(model.initial_displacement[0]))
    predicted, measured, b0 = [], [], []
    for force in forces:
        trial = replace(model, structure=structure.with_joint(joint, base.with_slip_force(float(force))))
        predicted.append(objective(trial.structure, amplitude, criterion, amplitude_range))
        response = simulate(trial, t_end)
        measured.append(measured_objective(trial, response, criterion, amplitude_range))
        b0.append(_b0_star(abs(structure.connections[index, 0]) * amplitude, trial.structure.joints[index]))
        if progress is not None:
            progress()
    predicted, measured = np.array(predicted), np.array(measured)
    log_f = np.log(forces)
    return Verification(
        criterion=criterion,
        joint=joint,
        slip_force=forces,
        b0_star=np.array(b0),
        predicted=predicted,
        measured=measured,
        best_predicted=float(np.exp(_parabola_peak(log_f, predicted))),
        best_measured=float(np.exp(_parabola_peak(log_f, measured))),
        wall_time_s=time.perf_counter() - start,
    )


@dataclass(frozen=True)
class JointRanking:
    """Candidate joints ordered by averaged damping over an amplitude range.

    Attributes
    ----------
    names : tuple of str
        Candidate names, best first.
    average_damping : ndarray
        ``cbar_e*`` of each over the range (-), same order.
    zeta : ndarray
        Averaged damping ratio of the AA system with that joint (-).
    amplitude_range : tuple of float
    """

    names: tuple
    average_damping: np.ndarray
    zeta: np.ndarray
    amplitude_range: tuple


def rank_joints(model: Model, joint: str, candidates, amplitude_range=None) -> JointRanking:
    """Rank candidate joints for the place of `joint` by averaged damping (paper, Conclusion).

    Parameters
    ----------
    model : Model
        Single-DOF model.
    joint : str
        The joint to replace.
    candidates : sequence of Joint
        Candidate designs (Jenkins or measured).
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` (length); default ``(0, B0)``.
    """
    structure = model.structure
    _single_dof.require_single_dof(structure, "rank_joints")
    amplitude = abs(float(model.initial_displacement[0]))
    span = amplitude_range if amplitude_range is not None else (0.0, amplitude)
    span = _check_criterion("range", span)
    rows = []
    for candidate in candidates:
        trial = structure.with_joint(joint, replace(candidate, name=joint))
        damping = objective(trial, amplitude, "range", span)
        zeta = linearize(trial, span[1], lower=span[0]).zeta
        rows.append((damping, zeta, candidate.name))
    rows.sort(key=lambda row: -row[0])
    return JointRanking(
        names=tuple(row[2] for row in rows),
        average_damping=np.array([row[0] for row in rows]),
        zeta=np.array([row[1] for row in rows]),
        amplitude_range=span,
    )


# ---------------------------------------------------------------------------
# Modal optimisation of multi-DOF structures (paper, MDF section, Figs. 6-8)
# ---------------------------------------------------------------------------

MODAL_CRITERIA = ("average-damping", "average-damping-ratio", "first-swing")

#: Points of the log-spaced scan of a single slip force (one joint).
MODAL_SCAN_POINTS = 129
#: Points of each coordinate scan that seeds the multi-start (several joints).
COORDINATE_SCAN_POINTS = 33
#: Evaluations of the coarse full-factorial grid (several joints).
GRID_BUDGET = 64
#: Local searches (``scipy.optimize.minimize``, Nelder-Mead) from the best distinct seeds.
LOCAL_STARTS = 2

# B0* range of the default bounds: 1000 down to just above the onset of slip. Exactly
# B0* = 1 is left out: there the modal averaging range [y_lin, |y_0|] can have zero
# width after rounding (the appendix variant hits it: its shapes do not move), and
# the Jenkins means divide by that width.
_B0_STAR_RANGE = (1.001, 1000.0)


def _modal_solver(variant) -> ModalAmplitudeAveraging:
    if isinstance(variant, ModalAmplitudeAveraging):
        return variant
    if isinstance(variant, str):
        return ModalAmplitudeAveraging(variant=variant)
    raise TypeError(f"`variant` must be a variant name or a ModalAmplitudeAveraging, got {type(variant).__name__}")


def _mode_count(solver: ModalAmplitudeAveraging, structure: Structure) -> int:
    if solver.n_modes is not None and solver.n_modes > structure.n_dof:
        raise ValueError(f"`variant.n_modes` must be at most n_dof = {structure.n_dof}, got {solver.n_modes}")
    return structure.n_dof if solver.n_modes is None else int(solver.n_modes)


def modal_objective(structure: Structure, modes, criterion: str = "average-damping") -> np.ndarray:
    """The modal criterion of every mode of `modes`, shape (n_modes,) (-).

    Parameters
    ----------
    structure : Structure
        The structure `modes` were linearised from.
    modes : sequence of LinearizedMode
        From :meth:`ModalAmplitudeAveraging.linearize` (lowest first).
    criterion : str
        One of :data:`MODAL_CRITERIA`; see :func:`optimize_modal`.

    Returns
    -------
    ndarray, shape (n_modes,)
        Damping ratios (-).
    """
    if criterion not in MODAL_CRITERIA:
        raise ValueError(f"`criterion` must be one of {MODAL_CRITERIA}, got {criterion!r}")
    values = []
    for mode in modes:
        if criterion == "average-damping":
            values.append(mode.zeta - mode.viscous_zeta)
        elif criterion == "average-damping-ratio":
            values.append(mode.zeta)
        else:
            amplitude = abs(mode.modal_initial_displacement)
            if not amplitude > mode.handover_amplitude:
                values.append(0.0)
                continue
            sdf = modal_structure(structure, mode.shape)
            stiffness, dissipation = _single_dof.joint_terms(sdf, amplitude)
            values.append(dissipation / (2.0 * (float(sdf.stiffness[0, 0]) + stiffness)))
    return np.array(values, dtype=float)


def _with_slip_forces(structure: Structure, indices, slip_forces) -> Structure:
    joints = list(structure.joints)
    for index, force in zip(indices, slip_forces):
        joints[index] = joints[index].with_slip_force(float(force))
    return replace(structure, joints=tuple(joints))


class _ModalProblem:
    """``log(slip forces) -> weighted modal criterion``, with a cache and a counter."""

    def __init__(self, structure, x0, indices, solver, criterion, weights):
        self.structure, self.x0, self.indices = structure, x0, indices
        self.solver, self.criterion, self.weights = solver, criterion, weights
        self.cache = {}
        self.n_evaluations = 0

    def modes(self, log_slips):
        trial = _with_slip_forces(self.structure, self.indices, np.exp(log_slips))
        self.n_evaluations += 1
        return trial, self.solver.linearize(trial, self.x0)

    def value(self, log_slips) -> float:
        key = tuple(float(g) for g in np.atleast_1d(log_slips))
        if key not in self.cache:
            trial, modes = self.modes(np.array(key))
            value = float(self.weights @ modal_objective(trial, modes, self.criterion))
            if not np.isfinite(value):
                raise FloatingPointError(
                    f"modal amplitude averaging gave a non-finite {self.criterion!r} at slip forces "
                    f"{np.exp(key).tolist()}"
                )
            self.cache[key] = value
        return self.cache[key]


def _check_joints(structure: Structure, joints, label: str = "joints") -> list[int]:
    if isinstance(joints, str):
        joints = [joints]
    try:
        names = list(joints)
    except TypeError:
        raise TypeError(f"`{label}` must be a sequence of joint names, got {type(joints).__name__}") from None
    if not names:
        raise ValueError(f"`{label}` must name at least one joint")
    known = [joint.name for joint in structure.joints]
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"`{label}` must hold joint names (str), got {type(name).__name__} {name!r}")
        if name not in known:
            raise ValueError(f"`{label}`: unknown joint {name!r}; joints are {known}")
    if len(set(names)) != len(names):
        raise ValueError(f"`{label}` must not repeat a joint, got {names}")
    return [structure.joint_index(name) for name in names]


def _check_targets(mode, weights, n_modes: int) -> tuple[np.ndarray, int | None]:
    """The weight vector over modes, and the target mode (None for a weighted sum)."""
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
        raise TypeError(f"`mode` must be an integer (0 = lowest mode), got {type(mode).__name__} {mode!r}")
    if not 0 <= mode < n_modes:
        raise ValueError(f"`mode` must be in 0 .. {n_modes - 1} (0 = lowest), got {mode}")
    w = np.zeros(n_modes)
    w[int(mode)] = 1.0
    return w, int(mode)


def _modal_stretches(modes, name: str, targets) -> list[float]:
    """``|phi_ij y_i0|``: the stretch amplitude mode ``i`` alone gives joint `name`."""
    return [abs(modes[i].participation[name] * modes[i].modal_initial_displacement) for i in targets]


def _default_modal_bounds(structure: Structure, index: int, modes, targets) -> tuple[float, float]:
    """Slip forces putting the joint's ``B0*`` in the target modes in ``[1, 1000]``.

    Upper end: ``B0* = 1.001`` (just above the onset of slip) in the target
    mode that stretches the joint most; lower end: ``B0* = 1000`` in the one
    that stretches it least (only modes that stretch it at all). The ``B0*`` are those of the current model's
    modes; in the ``"physical"`` variant the shapes move with the slip
    forces, so at the ends the ``B0*`` differ slightly from 1 and 1000.
    """
    joint = structure.joints[index]
    active = [s for s in _modal_stretches(modes, joint.name, targets) if s > 0.0]
    if not active:
        raise ValueError(
            f"`joints`: joint {joint.name!r} is not stretched by the target mode(s) at the current slip "
            "forces (zero participation or zero modal release), so its slip force cannot damp them"
        )
    scale = joint.slip_force / joint.linear_limit  # slip force per unit linear limit (k_d for Jenkins)
    low, high = scale * min(active) / _B0_STAR_RANGE[1], scale * max(active) / _B0_STAR_RANGE[0]
    measured = getattr(joint, "amplitude_range", None)
    if measured is not None:
        # amplitudes scale with the slip force (Coulomb similarity): keep the stretch measured
        low = max(low, joint.slip_force * max(active) / measured[1])
    if not low < high:
        raise ValueError(f"`bounds`: no slip force of joint {joint.name!r} keeps its stretch inside its data")
    return float(low), float(high)


def _check_modal_bounds(bounds, n_joints: int) -> list:
    if bounds is None:
        return [None] * n_joints
    try:
        pairs = list(bounds)
    except TypeError:
        raise TypeError(f"`bounds` must be a sequence of (low, high) pairs, got {type(bounds).__name__}") from None
    if n_joints == 1 and len(pairs) == 2 and all(b is not None and np.ndim(b) == 0 for b in pairs):
        pairs = [tuple(pairs)]  # one joint: a plain (low, high)
    if len(pairs) != n_joints:
        raise ValueError(f"`bounds` must hold one (low, high) pair (or None) per joint ({n_joints}), got {len(pairs)}")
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


def _line_search(problem: _ModalProblem, start: np.ndarray, j: int, low: float, high: float, n_points: int):
    """Best ``log`` slip force of coordinate `j` (others at `start`): scan, then bounded refinement."""
    grid = np.linspace(low, high, n_points)

    def at(g):
        x = np.array(start, dtype=float)
        x[j] = g
        return x

    scan = np.array([problem.value(at(g)) for g in grid])
    best = int(np.argmax(scan))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, n_points - 1)]
    result = scipy_optimize.minimize_scalar(lambda g: -problem.value(at(g)), bounds=(lo, hi), method="bounded",
                                            options={"xatol": 1e-9})
    x = at(float(result.x)) if -result.fun >= scan[best] else at(grid[best])
    return x, problem.value(x)


def _seed_grid(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """About :data:`GRID_BUDGET` seed points in the log box, shape (n_points, n_joints).

    A full-factorial grid of interior points (``per_axis`` per joint) while
    that stays under ``4 * GRID_BUDGET`` points, else a seeded Latin hypercube.
    """
    n = len(low)
    per_axis = max(2, int(np.floor(GRID_BUDGET ** (1.0 / n) + 1e-9)))
    if per_axis**n > 4 * GRID_BUDGET:  # many joints: a seeded Latin hypercube instead
        rng = np.random.default_rng(0)
        strata = rng.permuted(np.tile(np.arange(GRID_BUDGET), (n, 1)), axis=1).T
        unit = (strata + rng.random((GRID_BUDGET, n))) / GRID_BUDGET
        return low + unit * (high - low)
    axes = [np.linspace(lo, hi, per_axis + 2)[1:-1] for lo, hi in zip(low, high)]  # interior points
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(n, -1).T


def _maximise(problem: _ModalProblem, low: np.ndarray, high: np.ndarray, start: np.ndarray):
    """Maximise over the log box ``[low, high]``; returns ``(log slip forces, value)``."""
    if len(low) == 1:
        return _line_search(problem, start, 0, low[0], high[0], MODAL_SCAN_POINTS)
    seeds = [(problem.value(start), start)]
    for j in range(len(low)):  # one-joint optima with the others at their current slip forces
        x, value = _line_search(problem, start, j, low[j], high[j], COORDINATE_SCAN_POINTS)
        seeds.append((value, x))
    seeds.extend((problem.value(x), x) for x in _seed_grid(low, high))
    seeds.sort(key=lambda item: -item[0])
    width = high - low
    chosen = []
    for value, x in seeds:  # the best seeds that are not near one another
        if all(np.max(np.abs(x - y) / width) > 0.05 for _, y in chosen):
            chosen.append((value, x))
        if len(chosen) == LOCAL_STARTS:
            break
    best_x, best_value = seeds[0][1], seeds[0][0]
    box = list(zip(low, high))
    for value, x in chosen:
        # simplex edges of 10% of the box, pointing inwards
        step = 0.1 * width * np.where(x + 0.1 * width <= high, 1.0, -1.0)
        simplex = np.vstack([x, x + np.diag(step)])
        result = scipy_optimize.minimize(
            lambda g: -problem.value(np.clip(g, low, high)), x, method="Nelder-Mead", bounds=box,
            options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-9 * max(abs(value), 1e-300),
                     "maxfev": 400 * len(x)},
        )
        candidate = np.clip(result.x, low, high)
        value = problem.value(candidate)
        if value > best_value:
            best_x, best_value = candidate, value
    return best_x, best_value


@dataclass(frozen=True)
class ModalOptimum:
    """Slip forces that maximise a modal damping criterion, and what they do to every mode.

    Modes are numbered from 0 (lowest frequency) in the arrays; their labels
    in :meth:`summary` are ``"mode 1"``, ``"mode 2"``, ... as in
    :class:`~jointdyn.results.LinearizedMode`.

    Attributes
    ----------
    criterion : str
        One of :data:`MODAL_CRITERIA`.
    variant : str
        Modal AA variant used (``"physical"`` or ``"appendix"``).
    joints : tuple of str
        The joints whose slip forces were chosen.
    slip_forces : ndarray, shape (n_joints,)
        Optimal slip forces, in the order of `joints` (force).
    slip_forces_before : ndarray, shape (n_joints,)
        The model's slip forces before (force).
    normal_loads : tuple of float or None
        ``slip_force / friction_coefficient`` per joint, None without one (force).
    mode : int or None
        Target mode (0 = lowest); None when `weights` define the objective.
    weights : ndarray or None, shape (n_modes,)
        Weights of the weighted sum over modes, if given.
    objective : float
        The (weighted) criterion at the optimum (-).
    bounds : tuple of (float, float)
        Slip force search range per joint (force).
    omega_before, omega_after : ndarray, shape (n_modes,)
        Linearised modal frequencies before and after (rad/s).
    zeta_before, zeta_after : ndarray, shape (n_modes,)
        Total averaged modal damping ratios (viscous plus friction) (-).
    friction_zeta_before, friction_zeta_after : ndarray, shape (n_modes,)
        Friction share ``cbar_e,i / (2 omega_i)`` (-).
    b0_star_before, b0_star_after : tuple of dict
        Per mode (index 0 = lowest): joint name -> ``B0*`` of that joint in
        that mode (-).
    model : Model
        The model with the optimal slip forces.
    n_evaluations : int
        Modal AA linearisations made.
    wall_time_s : float
    """

    criterion: str
    variant: str
    joints: tuple
    slip_forces: np.ndarray
    slip_forces_before: np.ndarray
    normal_loads: tuple
    mode: int | None
    weights: np.ndarray | None
    objective: float
    bounds: tuple
    omega_before: np.ndarray
    omega_after: np.ndarray
    zeta_before: np.ndarray
    zeta_after: np.ndarray
    friction_zeta_before: np.ndarray
    friction_zeta_after: np.ndarray
    b0_star_before: tuple
    b0_star_after: tuple
    model: Model
    n_evaluations: int = 0
    wall_time_s: float = 0.0

    def as_dict(self) -> dict:
        """JSON-ready plain floats, lists and dicts.

        Keys: ``criterion``, ``variant``, ``joints``, ``slip_force`` and
        ``slip_force_before`` (name -> force), ``normal_load`` (name -> force
        or None), ``mode`` (0-based, None for weights), ``weights``,
        ``objective``, ``bounds`` (name -> [low, high]) and ``modes``: one
        dict per mode, lowest first, with ``omega_before/after``,
        ``zeta_before/after``, ``friction_zeta_before/after`` and ``B0_star``
        (joint name -> B0* after).
        """
        return {
            "criterion": self.criterion,
            "variant": self.variant,
            "joints": list(self.joints),
            "slip_force": {name: float(f) for name, f in zip(self.joints, self.slip_forces)},
            "slip_force_before": {name: float(f) for name, f in zip(self.joints, self.slip_forces_before)},
            "normal_load": {name: (None if n is None else float(n)) for name, n in zip(self.joints, self.normal_loads)},
            "mode": self.mode,
            "weights": None if self.weights is None else [float(w) for w in self.weights],
            "objective": float(self.objective),
            "bounds": {name: [float(lo), float(hi)] for name, (lo, hi) in zip(self.joints, self.bounds)},
            "modes": [
                {
                    "omega_before": float(self.omega_before[i]),
                    "omega_after": float(self.omega_after[i]),
                    "zeta_before": float(self.zeta_before[i]),
                    "zeta_after": float(self.zeta_after[i]),
                    "friction_zeta_before": float(self.friction_zeta_before[i]),
                    "friction_zeta_after": float(self.friction_zeta_after[i]),
                    "B0_star": {name: float(b) for name, b in self.b0_star_after[i].items()},
                }
                for i in range(len(self.zeta_after))
            ],
        }

    def summary(self) -> str:
        """A few lines: the optimum and its effect on every mode."""
        if self.mode is None:
            target = "weighted sum over modes, weights " + ", ".join(f"{w:g}" for w in self.weights)
        else:
            target = f"mode {self.mode + 1}"
        lines = [f"{self.criterion} of {target} ({self.variant} modal AA): objective {self.objective:.5g}"]
        for name, old, force, load in zip(self.joints, self.slip_forces_before, self.slip_forces, self.normal_loads):
            text = f"  {name}: slip force {old:.5g} -> {force:.5g}"
            if load is not None:
                text += f" (normal load {load:.5g})"
            lines.append(text)
        for i in range(len(self.zeta_after)):
            z0, z1 = self.zeta_before[i], self.zeta_after[i]
            change = f" ({100.0 * (z1 - z0) / z0:+.0f}%)" if z0 > 0 else ""
            b0 = ", ".join(f"{name} {self.b0_star_after[i][name]:.3g}" for name in self.joints)
            lines.append(
                f"  mode {i + 1}: zeta {z0:.4g} -> {z1:.4g}{change}, friction zeta "
                f"{self.friction_zeta_before[i]:.4g} -> {self.friction_zeta_after[i]:.4g}, "
                f"omega {self.omega_before[i]:.4g} -> {self.omega_after[i]:.4g} rad/s, B0* {b0}"
            )
        return "\n".join(lines)


class _SharedProblem:
    """One common factor on several joints' slip forces: ``g -> log(base) + g``."""

    def __init__(self, problem: _ModalProblem, base_log: np.ndarray):
        self.problem, self.base_log = problem, base_log

    def value(self, g) -> float:
        return self.problem.value(self.base_log + float(np.atleast_1d(g)[0]))


def optimize_modal(model: Model, joints, mode: int = 0, criterion: str = "average-damping", weights=None,
                   bounds=None, variant="physical", shared: bool = False) -> ModalOptimum:
    """Slip forces of `joints` that maximise the averaged damping of one mode, or a weighted sum over modes.

    The modal Amplitude Averaging (:class:`~jointdyn.estimate.modal.ModalAmplitudeAveraging`)
    is redone at every trial: the modes, their releases ``y_i0 = u_i^T M x0``
    and the joints' ``B0*`` all move with the slip forces (paper, MDF
    section: "the correct manipulation of the normal load shifts the
    nondimensional modal initial condition").

    Parameters
    ----------
    model : Model
        Any number of DOF (one DOF is the single-mode case); released from
        its initial displacement ``x0`` (length).
    joints : sequence of str
        Names of the joints whose slip forces are the variables (a single
        name is accepted). The other joints keep their slip forces.
    mode : int
        Target mode, 0 = lowest frequency (``"mode 1"``). Ignored when
        `weights` is given.
    criterion : str
        One of :data:`MODAL_CRITERIA` (see Notes).
    weights : array_like or None, shape (n_modes,)
        Non-negative weights: the objective is ``sum_i weights[i] z_i``
        instead of ``z_mode``.
    bounds : None, (low, high), or sequence of (low, high) or None per joint
        Slip force search range of each joint (force), ``0 < low < high``.
        Default (also for a None entry): from ``B0* = 1000`` in the target
        mode that stretches the joint least to ``B0* = 1.001`` (just above the
        onset of slip) in the one that stretches it most, with the ``B0*`` of
        the modes of `model` as given (target modes: `mode`, or those with
        positive weight). A plain pair is allowed for one joint.
    variant : {"physical", "appendix"} or ModalAmplitudeAveraging
        How the modes are found (see :mod:`jointdyn.estimate.modal`), or a
        configured method object.
    shared : bool
        One common factor on the slip forces of all `joints` (their ratios
        kept), e.g. one normal load for every jointed member of a truss: a
        one-variable search whatever the number of joints. Its range is the
        intersection of the joints' ranges (their union if that is empty).

    Returns
    -------
    ModalOptimum
        With the per-mode table before (the model as given) and after.

    Raises
    ------
    ValueError
        Naming the argument: unknown or repeated joint, a joint the target
        modes do not stretch, `mode` out of range, bad `weights` or
        `bounds`, unknown `criterion`.

    Notes
    -----
    Each mode ``i`` (unit modal mass) is the modal SDF
    ``y'' + c_i y' + k_i y = -sum_j phi_ij f_j(phi_ij y)`` averaged over
    ``[y_lin,i, |y_i0|]`` (:mod:`jointdyn.estimate.modal`), giving
    ``kbar_e,i``, ``cbar_e,i`` and ``omegabar_i = sqrt(k_i + kbar_e,i)``.
    The criterion ``z_i`` of mode ``i``:

    ``"average-damping"``
        the averaged *friction* damping ratio
        ``zeta_f,i = cbar_e,i / (2 omegabar_i)``
        (``LinearizedMode.zeta - LinearizedMode.viscous_zeta``). For one
        Jenkins joint of stiffness ``k_d`` this is (Eqs. 19-27, NOTES.md §2)
        ``cbar_e*(B0*_i) / (k_i / (k_d phi_i^2) + kbar_e*(B0*_i))`` with
        ``B0*_i = k_d |phi_i y_i0| / slip_force``.
    ``"average-damping-ratio"``
        the total averaged damping ratio
        ``zeta_i = (c_i + cbar_e,i) / (2 omegabar_i)``; it adds the viscous
        share, which moves with ``omegabar_i``.
    ``"first-swing"``
        the instantaneous friction damping ratio at the release amplitude
        (the modal analogue of point D of Fig. 3)::

            zeta_1,i = sum_j phi_ij^2 (-F_s,j(A_ij) / A_ij)
                       / (2 (k_i + sum_j phi_ij^2 F_c,j(A_ij) / A_ij)),
            A_ij = |phi_ij y_i0|

        and 0 if no joint slips in the mode.

    Why a damping *ratio* and not the single-DOF ``cbar_e*``: ``cbar_e*``
    is made nondimensional with ``c_o = 2 sqrt(k_d phi_i^2)``, a scale that
    changes with the participation ``phi_i`` (hence with the slip forces in
    the ``"physical"`` variant) and is not defined for several joints with
    different ``k_d``. The modal friction damping ratio is the design
    quantity: it sets the mode's decay rate ``sigma_i = zeta_i omegabar_i``,
    adds to the viscous ratio, and compares across modes, so a weighted sum
    over modes means something. Consequence: for one DOF and one Jenkins
    joint, ``"average-damping"`` here is *not* :func:`optimize_joint`'s
    ``cbar_e*`` (optimum ``B0* = 3.16``) but its friction share of the
    damping ratio (optimum ``B0* = 4.57`` for ``k = k_d``, NOTES.md §2).

    Search, over ``log(slip force)``: for one joint a scan of
    :data:`MODAL_SCAN_POINTS` log-spaced points, then
    ``scipy.optimize.minimize_scalar(method="bounded")`` between the
    neighbours of the best. For several joints, seeds are the model's own
    slip forces (clipped to the bounds), a coordinate scan with bounded
    refinement of each joint alone (the others at the model's slip forces;
    :data:`COORDINATE_SCAN_POINTS` points) and a full-factorial grid of
    about :data:`GRID_BUDGET` points (a seeded Latin hypercube for many
    joints); ``scipy.optimize.minimize(method="Nelder-Mead", bounds=...)``,
    with an initial simplex of 10% of the box, then runs from the
    :data:`LOCAL_STARTS` best seeds that are apart by more than 5% of the
    box in some coordinate, and the best point found is returned. The
    criterion has kinks (a joint starting or stopping to slip in a mode, the
    handover amplitude switching from one joint to another), and optima of
    several joints sit on such ridges (on the 5-DOF chain: where two joints
    reach the same ``B0*`` in the target mode, so that they all start to
    slip at the same modal amplitude). Gradient methods stall on the ridge
    (L-BFGS-B with finite differences: up to 5% short with three joints on
    that chain) and Powell zig-zags along it (2-4 times the evaluations,
    one start stuck 1% short); Nelder-Mead follows it.

    Modes are identified by their order in frequency at each trial; where
    two linearised frequencies cross within the bounds, "mode k" changes
    identity there.
    """
    import time

    start_time = time.perf_counter()
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    if criterion not in MODAL_CRITERIA:
        raise ValueError(f"`criterion` must be one of {MODAL_CRITERIA}, got {criterion!r}")
    solver = _modal_solver(variant)
    structure = model.structure
    x0 = np.asarray(model.initial_displacement, dtype=float)
    if not np.any(x0 != 0.0):
        raise ValueError("`initial_displacement` must be non-zero to optimise the joints for its decay")
    indices = _check_joints(structure, joints)
    names = tuple(structure.joints[j].name for j in indices)
    n_modes = _mode_count(solver, structure)
    w, target_mode = _check_targets(mode, weights, n_modes)
    user_bounds = _check_modal_bounds(bounds, len(indices))
    modes_before = solver.linearize(structure, x0)
    targets = [i for i in range(n_modes) if w[i] > 0.0]
    box = tuple(
        pair if pair is not None else _default_modal_bounds(structure, j, modes_before, targets)
        for j, pair in zip(indices, user_bounds)
    )
    low = np.log([pair[0] for pair in box])
    high = np.log([pair[1] for pair in box])
    forces_before = np.array([structure.joints[j].slip_force for j in indices], dtype=float)
    problem = _ModalProblem(structure, x0, indices, solver, criterion, w)
    if shared:
        base = np.log(forces_before)
        g_low, g_high = float(np.max(low - base)), float(np.min(high - base))
        if not g_low < g_high:
            g_low, g_high = float(np.min(low - base)), float(np.max(high - base))
        g, value = _line_search(_SharedProblem(problem, base), np.array([0.0]), 0, g_low, g_high, MODAL_SCAN_POINTS)
        log_slips = base + float(g[0])
        box = tuple((float(np.exp(b + g_low)), float(np.exp(b + g_high))) for b in base)
    else:
        log_slips, value = _maximise(problem, low, high, np.clip(np.log(forces_before), low, high))
    slip_forces = np.exp(np.asarray(log_slips, dtype=float))
    tuned, modes_after = problem.modes(np.log(slip_forces))
    normal_loads = tuple(getattr(tuned.joints[j], "normal_load", None) for j in indices)

    def table(modes):
        friction = np.array([m.zeta - m.viscous_zeta for m in modes])
        return (np.array([m.omega for m in modes]), np.array([m.zeta for m in modes]), friction,
                tuple(dict(m.b0_star) for m in modes))

    omega_0, zeta_0, friction_0, b0_0 = table(modes_before)
    omega_1, zeta_1, friction_1, b0_1 = table(modes_after)
    return ModalOptimum(
        criterion=criterion,
        variant=solver.variant,
        joints=names,
        slip_forces=_readonly(slip_forces),
        slip_forces_before=_readonly(forces_before),
        normal_loads=normal_loads,
        mode=target_mode,
        weights=None if target_mode is not None else _readonly(w),
        objective=float(value),
        bounds=tuple((float(lo), float(hi)) for lo, hi in box),
        omega_before=_readonly(omega_0),
        omega_after=_readonly(omega_1),
        zeta_before=_readonly(zeta_0),
        zeta_after=_readonly(zeta_1),
        friction_zeta_before=_readonly(friction_0),
        friction_zeta_after=_readonly(friction_1),
        b0_star_before=b0_0,
        b0_star_after=b0_1,
        model=replace(model, structure=tuned),
        n_evaluations=problem.n_evaluations,
        wall_time_s=time.perf_counter() - start_time,
    )


def _readonly(array) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


#: Measurement range end for a mode predicted not to slip (handover >= release):
#: from ``|y_i0|`` down to this fraction of it.
UNSLIPPING_FRACTION = 0.5


def measured_modal_damping(mode, extrema) -> tuple[float, tuple[float, float]]:
    """The friction damping ratio of `mode` measured on exact modal extrema.

    Parameters
    ----------
    mode : LinearizedMode
        The converged mode (its shape projected the exact response).
    extrema : Extrema
        Extrema of the exact modal coordinate ``y_i = u_i^T M x`` (modal coordinate).

    Returns
    -------
    friction_zeta : float
        ``(sigma - c_i / 2) / omega_n`` (-).
    amplitude_range : (float, float)
        ``(upper, lower)`` modal amplitudes measured over.

    Notes
    -----
    :func:`jointdyn.decay.decay_rate` gives the mean decay rate ``sigma``
    and damped frequency ``omega_d`` while the swing amplitude of ``y_i``
    (half peak-to-peak) falls from ``upper = |y_i0|`` to ``lower``: the
    mode's handover amplitude ``min_j linear_limit_j / |phi_ij|`` (the range
    the AA averages over), or, if that is not below ``|y_i0|`` (the mode is
    predicted not to slip, friction damping 0), ``lower =``
    :data:`UNSLIPPING_FRACTION` ``* |y_i0|``. With ``omega_n =
    sqrt(sigma^2 + omega_d^2)`` and the modal viscous damping
    ``c_i = u_i^T C u_i`` (unit modal mass), a linear oscillator with
    damping ``c_i + c_f`` gives back ``c_f / (2 omega_n)``, the quantity
    AA predicts as ``cbar_e,i / (2 omegabar_i)``.
    """
    y0 = float(mode.modal_initial_displacement)
    upper = abs(y0)
    if upper == 0.0:
        raise ValueError(f"{mode.label} is not excited (modal release 0): nothing to measure")
    lower = mode.handover_amplitude if mode.handover_amplitude < upper else UNSLIPPING_FRACTION * upper
    sigma, omega_d = decay.decay_rate(extrema, y0, upper, lower)
    viscous = mode.linearized.damping - mode.friction_damping  # c_i
    omega_n = float(np.hypot(sigma, omega_d))
    return float((sigma - 0.5 * viscous) / omega_n), (upper, float(lower))


@dataclass(frozen=True)
class ModalVerification(Verification):
    """A slip-force sweep of one joint: a mode's AA friction damping ratio against the exact one.

    ``criterion`` is ``"average-damping"`` (the friction damping ratio of
    :func:`optimize_modal`); ``b0_star`` is the joint's ``B0*`` in the mode.

    Attributes
    ----------
    mode : int
        The mode (0 = lowest).
    variant : str
        Modal AA variant.
    amplitude_range : ndarray, shape (n, 2)
        ``(upper, lower)`` modal amplitudes each measurement spans (modal coordinate).
    """

    mode: int = 0
    variant: str = "physical"
    amplitude_range: np.ndarray | None = None


def verify_modal(model: Model, joint: str, mode: int, slip_forces, t_end: float, variant="physical",
                 progress=None) -> ModalVerification:
    """Sweep the slip force of `joint`; for each, a mode's friction damping ratio from AA and from exact integration.

    For each slip force the modal AA gives the converged modes and the
    predicted friction damping ratio ``cbar_e,i / (2 omegabar_i)`` of mode
    `mode`; the exact response (``jointdyn.simulate.simulate(...,
    method="exact", modes=U)``, ``U`` the converged mass-normalised shapes of
    that model) is projected on them, and :func:`measured_modal_damping`
    reads the same ratio off the extrema of ``y_mode``.

    Parameters
    ----------
    model : Model
    joint : str
        The joint whose slip force is swept.
    mode : int
        Mode, 0 = lowest.
    slip_forces : array_like, shape (n,)
        At least 3 positive, increasing slip forces (force).
    t_end : float
        Integration time per point (time): long enough for the mode to decay
        to its handover amplitude.
    variant : {"physical", "appendix"} or ModalAmplitudeAveraging
    progress : callable or None
        Called with no argument after each point.

    Returns
    -------
    ModalVerification
        ``best_predicted`` / ``best_measured``: sweep maxima refined by a
        parabola in ``log(slip_force)`` through the three best points.
    """
    import time

    from jointdyn.simulate import simulate

    start = time.perf_counter()
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    solver = _modal_solver(variant)
    structure = model.structure
    index = _check_joints(structure, [joint], "joint")[0]
    _check_targets(mode, None, _mode_count(solver, structure))
    t_end = _validate.positive("t_end", t_end)
    forces = _validate.finite_array("slip_forces", slip_forces, ndim=1)
    if len(forces) < 3 or np.any(forces <= 0) or np.any(np.diff(forces) <= 0):
        raise ValueError("`slip_forces` must hold at least 3 positive, increasing values")
    x0 = np.asarray(model.initial_displacement, dtype=float)
    predicted, measured, b0, spans = [], [], [], []
    for force in forces:
        trial = replace(model, structure=_with_slip_forces(structure, [index], [force]))
        modes = solver.linearize(trial.structure, x0)
        shapes = np.column_stack([m.shape for m in modes])
        response = simulate(trial, t_end, method="exact", modes=shapes)
        target = modes[mode]
        predicted.append(target.zeta - target.viscous_zeta)
        value, span = measured_modal_damping(target, response.modal_extrema[mode])
        measured.append(value)
        spans.append(span)
        b0.append(target.b0_star[joint])
        if progress is not None:
            progress()
    predicted, measured = np.array(predicted), np.array(measured)
    log_f = np.log(forces)
    return ModalVerification(
        criterion="average-damping",
        joint=joint,
        slip_force=forces,
        b0_star=np.array(b0),
        predicted=predicted,
        measured=measured,
        best_predicted=float(np.exp(_parabola_peak(log_f, predicted))),
        best_measured=float(np.exp(_parabola_peak(log_f, measured))),
        wall_time_s=time.perf_counter() - start,
        mode=int(mode),
        variant=solver.variant,
        amplitude_range=np.array(spans).reshape(len(forces), 2),
    )
