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
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize as scipy_optimize

from jointdyn import _validate, decay
from jointdyn.estimate import _single_dof
from jointdyn.estimate.averaging import linearize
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
    """Default search range of the slip force: ``B0*`` of the joint in ``[1, 1000]``,
    limited to the joint's valid (e.g. measured) amplitude range."""
    joint = structure.joints[index]
    beta = abs(structure.connections[index, 0])
    stretch = beta * amplitude
    scale = joint.slip_force / joint.linear_limit  # slip force per unit linear limit
    low, high = scale * stretch / 1000.0, scale * stretch
    top = getattr(joint, "max_amplitude", None)
    if top is not None:
        # amplitudes scale with the slip force (Coulomb similarity): keep B0 measured
        low = max(low, joint.slip_force * stretch / top)
    return low, high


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
        b0_star=float(abs(structure.connections[index, 0]) * amplitude / tuned.linear_limit),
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
        b0.append(abs(structure.connections[index, 0]) * amplitude / trial.structure.joints[index].linear_limit)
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
