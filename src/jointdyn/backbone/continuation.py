"""Newton's method and predictor-corrector continuation, for any residual with an analytic Jacobian.

Shared by the backbone routes (continuation in amplitude) and the forced
response (continuation in frequency, through folds). A problem is a
function ``fun(z, p) -> (R, dR/dz, dR/dp)`` of the unknowns ``z`` (shape
``(n,)``) and one parameter ``p``, with ``R`` of shape ``(n,)`` and
``dR/dz`` a dense array or a scipy sparse matrix (:func:`solve`).

- :func:`newton`: the corrector at a fixed parameter.
- :func:`sweep`: natural-parameter continuation through given parameter
  values, with the tangent predictor ``dz/dp = -(dR/dz)^-1 dR/dp`` from the
  last converged Jacobian and step halving when the corrector fails. The
  backbone routes use it: a backbone in amplitude has no fold, and the
  results are wanted at the amplitudes the user gives.
- :func:`arclength`: pseudo-arclength continuation of the branch
  ``R(z, p) = 0`` in the arclength ``s`` of ``(z, p)`` (scaled by
  `weights`), with the tangent predictor, the corrector on
  ``R = 0, t . (w - w_pred) = 0``, step control by the corrector's
  iteration count, and the folds (sign changes of ``dp/ds``) reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse import linalg as sparse_linalg


class ContinuationError(RuntimeError):
    """The corrector did not converge (even after the allowed step halvings)."""


def solve(jacobian, rhs) -> np.ndarray:
    """``jacobian^-1 rhs`` for a dense array (LAPACK) or a scipy sparse matrix (SuperLU, single-threaded).

    Large structured problems (the describing-function route on hundreds of
    DOF) pass sparse Jacobians: besides being cheaper, SuperLU does not
    start BLAS threads, which on a loaded machine with few cores can slow a
    dense solve of a few hundred unknowns by an order of magnitude.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the matrix is singular.
    """
    if sparse.issparse(jacobian):
        try:
            return sparse_linalg.splu(sparse.csc_matrix(jacobian)).solve(rhs)
        except RuntimeError as error:  # SuperLU: "Factor is exactly singular"
            raise np.linalg.LinAlgError(str(error)) from None
    return np.linalg.solve(jacobian, rhs)


@dataclass(frozen=True)
class NewtonResult:
    """A converged Newton solve.

    Attributes
    ----------
    z : ndarray, shape (n,)
    iterations : int
        Jacobian evaluations (-).
    jacobian : ndarray or scipy sparse matrix, shape (n, n)
        ``dR/dz`` at the last iterate, a step below the tolerance from `z`
        (for the next predictor).
    d_parameter : ndarray, shape (n,)
        ``dR/dp`` there.
    """

    z: np.ndarray
    iterations: int
    jacobian: np.ndarray
    d_parameter: np.ndarray

    def tangent(self) -> np.ndarray:
        """``dz/dp = -(dR/dz)^-1 dR/dp``; zero where the Jacobian is singular (no predictor then)."""
        try:
            tangent = -solve(self.jacobian, self.d_parameter)
        except np.linalg.LinAlgError:
            return np.zeros_like(self.d_parameter)
        return tangent if np.all(np.isfinite(tangent)) else np.zeros_like(tangent)


#: Step halvings Newton's method tries when a full step does not reduce the residual.
MAX_BACKTRACKS = 6


def newton(fun, z0, parameter: float, tolerance: float = 1e-11, max_iterations: int = 30,
           scale=None, residual_tolerance: float = 0.0) -> NewtonResult:
    """Solve ``R(z, parameter) = 0`` by Newton's method from `z0`, with backtracking.

    Converged when the step satisfies ``max_i |dz_i| / scale_i <= tolerance``
    (`scale` defaults to ``max(1, |z|)``), or at once when
    ``max_i |R_i| <= residual_tolerance`` (a point that already solves the
    problem to round-off, where the Jacobian may be singular: a repeated
    eigenvalue of a linear mode); the Jacobian of the last iterate is
    returned for the caller's predictor. A step that does not reduce
    ``|R|`` (2-norm) is halved, up to :data:`MAX_BACKTRACKS` times: the
    joint forces are only piecewise smooth (a slip onset is a kink), and a
    full Newton step across a kink can cycle.

    Raises
    ------
    ContinuationError
        After `max_iterations` steps, or on a singular Jacobian or a
        non-finite residual.
    """
    z = np.array(z0, dtype=float)
    residual, jacobian, d_parameter = fun(z, parameter)
    evaluations = 1
    for _ in range(max_iterations):
        if not np.all(np.isfinite(residual)):
            raise ContinuationError(f"the residual is not finite at parameter {parameter:.6g}")
        if np.max(np.abs(residual)) <= residual_tolerance:
            return NewtonResult(z, evaluations, jacobian, d_parameter)
        try:
            step = solve(jacobian, residual)
        except np.linalg.LinAlgError:
            raise ContinuationError(f"singular Jacobian at parameter {parameter:.6g}") from None
        if not np.all(np.isfinite(step)):
            raise ContinuationError(f"singular Jacobian at parameter {parameter:.6g}")
        reference = np.maximum(np.abs(z - step), 1.0) if scale is None else scale
        if np.max(np.abs(step) / reference) <= tolerance:
            # the Jacobian of the last iterate, a step below `tolerance` away, serves the predictor
            return NewtonResult(z - step, evaluations, jacobian, d_parameter)
        norm = float(np.linalg.norm(residual))
        factor = 1.0
        for backtrack in range(MAX_BACKTRACKS + 1):
            trial = z - factor * step
            trial_residual, trial_jacobian, trial_parameter = fun(trial, parameter)
            evaluations += 1
            if (np.all(np.isfinite(trial_residual)) and np.linalg.norm(trial_residual) < norm) or \
                    backtrack == MAX_BACKTRACKS:
                break
            factor *= 0.5
        z, residual, jacobian, d_parameter = trial, trial_residual, trial_jacobian, trial_parameter
    raise ContinuationError(f"Newton did not converge in {max_iterations} iterations at parameter {parameter:.6g} "
                            f"(last step {np.max(np.abs(step)):.3e})")


def sweep(fun, z0, parameters, tolerance: float = 1e-11, max_iterations: int = 30, max_halvings: int = 12,
          start: float | None = None, residual_tolerance: float = 0.0):
    """Natural-parameter continuation of ``R(z, p) = 0`` through the values `parameters`.

    Parameters
    ----------
    fun : callable
        ``fun(z, p) -> (R, dR/dz, dR/dp)``.
    z0 : array_like, shape (n,)
        A solution (or a good guess) at `start`.
    parameters : array_like, shape (m,)
        Monotonic parameter values at which solutions are returned.
    start : float or None
        Parameter of `z0`; None: ``parameters[0]``.
    residual_tolerance : float
        See :func:`newton`.

    Returns
    -------
    solutions : ndarray, shape (m, n)
    iterations : int
        Jacobian evaluations in all (-).

    Raises
    ------
    ContinuationError
        If a step fails after `max_halvings` halvings.

    Notes
    -----
    From a converged point ``(z, p)`` the predictor to ``p'`` is
    ``z + (p' - p) dz/dp`` with ``dz/dp = -(dR/dz)^-1 dR/dp`` (one solve with
    the last Jacobian; none where it is singular); if the corrector fails,
    the step is halved and the intermediate point solved first.
    """
    targets = np.asarray(parameters, dtype=float)
    p = float(targets[0] if start is None else start)
    current = newton(fun, z0, p, tolerance, max_iterations, residual_tolerance=residual_tolerance)
    total = current.iterations
    solutions = np.empty((targets.size, current.z.size))
    for index, target in enumerate(targets.tolist()):
        while p != target:
            h = target - p
            tangent = current.tangent()
            for _ in range(max_halvings + 1):
                try:
                    trial = newton(fun, current.z + h * tangent, p + h, tolerance, max_iterations,
                                   residual_tolerance=residual_tolerance)
                    break
                except ContinuationError:
                    h *= 0.5
            else:
                raise ContinuationError(f"continuation failed between parameters {p:.6g} and {target:.6g} "
                                        f"after {max_halvings} step halvings (the joint forces are only piecewise "
                                        f"smooth: where an element starts to slip the branch can have a kink or "
                                        f"turn back; try other parameter values or, for a harmonic balance, "
                                        f"fewer harmonics)")
            total += trial.iterations
            current = trial
            p = target if h == target - p else p + h
        solutions[index] = current.z
    return solutions, total


@dataclass(frozen=True)
class Branch:
    """A branch traced by :func:`arclength`.

    Attributes
    ----------
    z : ndarray, shape (m, n)
        Unknowns along the branch.
    parameter : ndarray, shape (m,)
    folds : tuple of int
        Indices ``i`` such that ``dp/ds`` changes sign between points ``i`` and ``i + 1``
        (a turning point in the parameter between them).
    fold_parameters : tuple of float
        The parameter at each fold, from the cubic Hermite interpolant of
        ``p(s)`` through the two points and their tangents' ``dp/ds``
        (error ``O(h^3)`` in the step ``h``).
    iterations : int
        Jacobian evaluations in all (-).
    end : str
        Why the branch stopped: ``"end"`` (the parameter passed `p_end`),
        ``"start"`` (it turned back and passed `p0`) or ``"max_points"``.
    corners : int
        Corners of the branch passed by the fixed-coordinate step of
        :func:`arclength` (-).
    """

    z: np.ndarray
    parameter: np.ndarray
    folds: tuple
    fold_parameters: tuple
    iterations: int
    end: str = "end"
    corners: int = 0


def _tangent(jacobian, d_parameter, weights, previous=None):
    """Unit tangent (in the weighted norm) of ``R(z, p) = 0``: the null vector of ``[dR/dz, dR/dp]``."""
    n = jacobian.shape[0]
    augmented = np.column_stack([jacobian, d_parameter])
    bordered = np.vstack([augmented, previous if previous is not None else np.r_[np.zeros(n), 1.0]])
    rhs = np.r_[np.zeros(n), 1.0]
    tangent = np.linalg.solve(bordered, rhs)
    tangent /= np.linalg.norm(tangent * weights)
    if previous is not None and tangent @ previous < 0.0:
        tangent = -tangent
    return tangent


def arclength(fun, z0, p0: float, p_end: float, step: float, weights=None, min_step: float | None = None,
              max_step: float | None = None, max_points: int = 10_000, tolerance: float = 1e-11,
              max_iterations: int = 12, target_iterations: int = 4, observe=None) -> Branch:
    """Pseudo-arclength continuation of ``R(z, p) = 0`` from ``(z0, p0)`` until ``p`` passes `p_end`.

    Parameters
    ----------
    fun : callable
        ``fun(z, p) -> (R, dR/dz, dR/dp)``.
    z0 : array_like, shape (n,)
        A solution (or a guess, corrected first) at `p0`.
    p0, p_end : float
        Start and end of the parameter range; the branch starts towards `p_end`.
    step : float
        First arclength step (in the weighted norm).
    weights : array_like, shape (n + 1,) or None
        Scale of each unknown and of the parameter in the arclength: the
        norm is that of ``weights * (z, p)``, and a correction has converged
        when ``max |weights * dw| <= tolerance``. None: ones, and the
        convergence is relative to ``max(1, |w|)``.
    min_step, max_step : float or None
        Step limits; defaults ``step / 1024`` and ``4 step``.
    max_points : int
        Safety limit on the number of points.
    target_iterations : int
        Corrector iterations aimed at: fewer lengthen the step (up to twice), more shorten it.
    observe : callable or None
        ``observe(z, p, jacobian)`` at every accepted point (the first one
        included), with ``dR/dz`` of the corrector's last iterate (a
        converged step away from the point): for a stability analysis
        without a further evaluation of `fun`.

    Returns
    -------
    Branch
        It stops when ``p`` passes `p_end`, or when the branch turns back
        and passes `p0` (:attr:`Branch.end` says which).

    Raises
    ------
    ContinuationError
        If the corrector fails at the smallest step.

    Notes
    -----
    With ``w = (z, p)`` and the unit tangent ``t`` (weighted norm, the
    orientation kept from one point to the next), the predictor is
    ``w + h t + h^2 a / 2``, ``a`` the curvature of the parabola through the
    last point with the tangent at the new one (second order; ``a = 0``
    after a failed step or a corner), and the corrector solves ``R(w) = 0``,
    ``(t * weights^2) . (w - w_pred) = 0`` by Newton's method; folds in
    ``p`` need no special treatment. The tangent at a new point is the null
    vector of ``[dR/dz, dR/dp]`` from the corrector's last Jacobian.
    """
    scaled = weights is not None
    weights = np.ones(np.size(z0) + 1) if weights is None else np.asarray(weights, dtype=float)
    min_step = step / 1024.0 if min_step is None else min_step
    max_step = 4.0 * step if max_step is None else max_step
    first = newton(fun, z0, p0, tolerance, 30, scale=(1.0 / weights[:-1]) if scaled else None)
    total = first.iterations
    w = np.r_[first.z, p0]
    tangent = _tangent(first.jacobian, first.d_parameter, weights)
    if (tangent[-1] > 0.0) != (p_end > p0):
        tangent = -tangent
    if observe is not None:
        observe(first.z, p0, first.jacobian)
    points, params, slopes, lengths = [first.z], [p0], [tangent[-1]], []
    h = step
    end = "max_points"
    corners = 0
    curvature = None  # d^2 w / ds^2 from the last two points, for the predictor
    while len(points) < max_points:
        predicted = w + h * tangent
        if curvature is not None:
            predicted = predicted + 0.5 * h * h * curvature
        normal = tangent * weights**2
        converged, trial, values, evaluations, iteration = _correct(fun, predicted, normal, normal @ predicted,
                                                                    tolerance, max_iterations, weights, scaled)
        total += evaluations
        if not converged and h < CORNER_FRACTION * step:
            converged, trial, values, evaluations = _corner(fun, w, tangent, step, weights, tolerance,
                                                            max_iterations, scaled)
            total += evaluations
            iteration = max_iterations
            corners += converged
        if not converged:
            h *= 0.5
            curvature = None
            if h < min_step:
                raise ContinuationError(f"arclength continuation failed at parameter {w[-1]:.6g} with the "
                                        f"smallest step {min_step:.3g}")
            continue
        _, jacobian, d_parameter = values
        try:
            new_tangent = _tangent(jacobian, d_parameter, weights, tangent * weights**2)
        except np.linalg.LinAlgError:
            raise ContinuationError(f"arclength continuation: no tangent at parameter {trial[-1]:.6g}") from None
        if iteration == max_iterations:  # past a corner: orient the tangent away from the last point
            new_tangent = new_tangent if new_tangent @ ((trial - w) * weights**2) >= 0.0 else -new_tangent
            h = min(h, step)
        length = float(np.linalg.norm((trial - w) * weights))
        # the parabola through w with the new point's tangent: w = trial - t s + a s^2 / 2 at s = length
        curvature = (2.0 * (w - trial + new_tangent * length) / length**2 if length > 0.0 and
                     iteration < max_iterations else None)
        tangent = new_tangent
        lengths.append(length)
        w = trial
        points.append(w[:-1].copy())
        params.append(w[-1])
        slopes.append(tangent[-1])
        if observe is not None:
            observe(points[-1], params[-1], jacobian)
        if (w[-1] - p_end) * (p_end - p0) >= 0.0:
            end = "end"
            break
        if (w[-1] - p0) * (p_end - p0) < 0.0:
            end = "start"
            break
        h = min(max_step, h * 2.0) if iteration < target_iterations else (
            max(min_step, h * 0.5) if iteration > target_iterations + 2 else h)
    slopes = np.array(slopes)
    folds = tuple(int(i) for i in np.flatnonzero(np.sign(slopes[1:]) != np.sign(slopes[:-1])))
    fold_parameters = tuple(_hermite_turning_point(params[i], params[i + 1], slopes[i], slopes[i + 1], lengths[i])
                            for i in folds)
    return Branch(np.array(points), np.array(params), folds, fold_parameters, total, end, corners)


#: Below this fraction of the first step, a failing corrector is taken to be at a corner of the branch.
CORNER_FRACTION = 1.0 / 64.0

#: A step past a corner is refused if it points within this angle of straight back (radians).
CORNER_BACK_ANGLE = math.radians(20.0)


def _correct(fun, trial, normal, value, tolerance, max_iterations, weights, scaled):
    """Newton's method on ``R(w) = 0``, ``normal . w = value`` from `trial`, a step that does not reduce the residual halved.

    Returns ``(converged, w, (R, dR/dz, dR/dp) at the last iterate, evaluations, iterations)``.
    """
    trial = np.array(trial, dtype=float)
    values = fun(trial[:-1], trial[-1])
    evaluations = 1
    for iteration in range(1, max_iterations + 1):
        residual, jacobian, d_parameter = values
        if not np.all(np.isfinite(residual)):
            break
        system = np.empty((trial.size, trial.size))
        system[:-1, :-1] = jacobian
        system[:-1, -1] = d_parameter
        system[-1] = normal
        rhs = np.append(residual, normal @ trial - value)
        try:
            correction = np.linalg.solve(system, rhs)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(correction)):
            break
        size = np.abs(correction) * weights if scaled else np.abs(correction) / np.maximum(
            np.abs(trial - correction), 1.0)
        if np.max(size) <= tolerance:
            return True, trial - correction, values, evaluations, iteration
        # a full step that does not reduce the residual is halved (the joint forces have kinks)
        norm = float(np.linalg.norm(rhs))
        factor = 1.0
        for backtrack in range(MAX_BACKTRACKS + 1):
            candidate = trial - factor * correction
            values = fun(candidate[:-1], candidate[-1])
            evaluations += 1
            reduced = np.linalg.norm(np.append(values[0], normal @ candidate - value))
            if (np.isfinite(reduced) and reduced < norm) or backtrack == MAX_BACKTRACKS:
                break
            factor *= 0.5
        trial = candidate
    return False, trial, values, evaluations, max_iterations


def _corner(fun, w, tangent, step, weights, tolerance, max_iterations, scaled):
    """A point one `step` past a corner of the branch at `w`, where the pseudo-arclength corrector fails.

    Where the branch turns by more than a right angle at a kink of ``R``
    (a slip onset grazing a reversal of a joint's stretch, say), the
    hyperplane normal to the old tangent does not meet it again. The step
    instead fixes one coordinate at ``w_c +- step / weights_c`` (the
    parameter onward, then the unknown of largest weighted tangent
    component either way, then the parameter backward: a branch that turns
    back at the corner) and keeps the first solution that does not lead
    straight back (within :data:`CORNER_BACK_ANGLE` of ``-tangent``).

    Returns ``(converged, w, values, evaluations)``.
    """
    scaled_tangent = tangent * weights
    forward = 1.0 if tangent[-1] >= 0.0 else -1.0
    largest = int(np.argmax(np.abs(scaled_tangent[:-1])))
    candidates = ((w.size - 1, forward), (largest, 1.0), (largest, -1.0), (w.size - 1, -forward))
    evaluations = 0
    values = None
    for coordinate, sign in candidates:
        normal = np.zeros(w.size)
        normal[coordinate] = 1.0
        target = w[coordinate] + sign * step / weights[coordinate]
        guess = w.copy()
        guess[coordinate] = target
        converged, trial, values, count, _ = _correct(fun, guess, normal, target, tolerance, max_iterations,
                                                      weights, scaled)
        evaluations += count
        if not converged:
            continue
        direction = (trial - w) * weights
        length = float(np.linalg.norm(direction))
        if length > 0.0 and -(direction @ scaled_tangent) / length < math.cos(CORNER_BACK_ANGLE):
            return True, trial, values, evaluations
    return False, w, values, evaluations


def _hermite_turning_point(p0, p1, d0, d1, h):
    """Extremum of the cubic Hermite interpolant of ``p(s)`` on ``[0, h]`` with slopes `d0`, `d1` of opposite sign."""
    # p(s) = p0 + d0 s + c2 s^2 + c3 s^3
    c2 = (3.0 * (p1 - p0) / h - 2.0 * d0 - d1) / h
    c3 = (d0 + d1 - 2.0 * (p1 - p0) / h) / h**2
    roots = np.roots([3.0 * c3, 2.0 * c2, d0]) if c3 != 0.0 else np.array([-d0 / (2.0 * c2)])
    real = [float(r.real) for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and -1e-9 <= r.real <= h * (1 + 1e-9)]
    s = real[0] if real else 0.5 * h
    return float(p0 + d0 * s + c2 * s**2 + c3 * s**3)
