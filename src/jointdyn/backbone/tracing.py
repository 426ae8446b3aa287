"""Following a piecewise-smooth branch through its folds and corners to the first passage of a parameter.

The harmonic balance of Jenkins elements is only piecewise smooth in the
motion (an element's steady slider changes its law where its stretch range
reaches ``2 x_crit``, or where the stretch gains a reversal), and a branch
``R(z, p) = 0`` continued in the parameter ``p`` (the EPMC's ``ln a``) can
turn back: at a smooth fold, or at a corner where the branch changes
direction abruptly (a non-smooth fold). Natural-parameter continuation
(:func:`~jointdyn.backbone.continuation.sweep`) stops there.
:func:`first_passage` follows the branch in its arclength instead, until
``p`` first reaches a target beyond everything the branch has reached so
far, and returns the solution there: the value a sweep of increasing
targets is after, with the turning points it met on the way.

The problem is the same ``fun(z, p) -> (R, dR/dz, dR/dp)`` as in
:mod:`jointdyn.backbone.continuation`, with dense Jacobians.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn.backbone.continuation import ContinuationError, _hermite_turning_point, newton


@dataclass(frozen=True)
class Passage:
    """The result of :func:`first_passage`.

    Attributes
    ----------
    z : ndarray, shape (n,)
        The solution at the target parameter.
    folds : tuple of float
        Parameters at which the branch turned on the way, in order (to the
        step length; a smooth fold or a corner alike).
    corners : int
        Turns that the corrector on the sphere had to take (-).
    points : int
        Branch points computed (-).
    iterations : int
        Jacobian evaluations in all (-).
    """

    z: np.ndarray
    folds: tuple
    corners: int
    points: int
    iterations: int


def _unit_tangent(jacobian, d_parameter, orientation):
    """The null vector of ``[dR/dz, dR/dp]``, unit length, with a positive component along `orientation`."""
    n = jacobian.shape[0]
    bordered = np.vstack([np.column_stack([jacobian, d_parameter]), orientation])
    try:
        tangent = np.linalg.solve(bordered, np.r_[np.zeros(n), 1.0])
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(tangent)):
        return None
    tangent /= np.linalg.norm(tangent)
    return tangent if tangent @ orientation >= 0.0 else -tangent


def _correct(fun, guess, constraint, tolerance, max_iterations):
    """Newton's method on ``R(w) = 0`` and one scalar `constraint(w) -> (value, gradient)``; the point or None."""
    w = guess.copy()
    evaluations = 0
    for iteration in range(1, max_iterations + 1):
        residual, jacobian, d_parameter = fun(w[:-1], w[-1])
        evaluations += 1
        value, gradient = constraint(w)
        system = np.vstack([np.column_stack([jacobian, d_parameter]), gradient])
        try:
            step = np.linalg.solve(system, np.r_[residual, value])
        except np.linalg.LinAlgError:
            return None, evaluations, iteration
        w = w - step
        if not np.all(np.isfinite(w)):
            return None, evaluations, iteration
        if np.max(np.abs(step) / np.maximum(np.abs(w), 1.0)) <= tolerance:
            return w, evaluations, iteration
    return None, evaluations, max_iterations


def first_passage(fun, z0, p0: float, target: float, step: float, tolerance: float = 1e-11,
                  max_iterations: int = 12, max_points: int = 5000, min_step: float | None = None,
                  slope=None, lowest: float = -np.inf) -> Passage:
    """Follow ``R(z, p) = 0`` from ``(z0, p0)`` by arclength until ``p`` first reaches `target` (> `p0`).

    Parameters
    ----------
    fun : callable
        ``fun(z, p) -> (R, dR/dz, dR/dp)``, dense Jacobians.
    z0 : array_like, shape (n,)
        A solution at `p0`.
    p0, target : float
        Start and target of the parameter, ``target > p0``; the branch
        starts towards increasing ``p``.
    step : float
        First arclength step (Euclidean norm of the change of ``(z, p)``).
    tolerance, max_iterations : float, int
        The corrector's convergence (step relative to ``max(1, |w|)``) and
        its iterations per point.
    max_points : int
        Branch points allowed before giving up.
    min_step : float or None
        Smallest arclength step of the ordinary corrector before the corner
        treatment (default ``step / 64``).
    slope : array_like, shape (n,) or None
        ``dz/dp`` at the start (the natural continuation's tangent), to
        orient the branch; None: the branch's own tangent with ``dp > 0``.
    lowest : float
        Give up (ContinuationError) if the branch goes below this parameter.

    Returns
    -------
    Passage

    Raises
    ------
    ContinuationError
        If the branch cannot be followed (no point on the sphere of the
        smallest step but the way back), goes below `lowest`, or
        `max_points` are used up.

    Notes
    -----
    With ``w = (z, p)`` and the unit tangent ``t`` (null vector of
    ``[dR/dz, dR/dp]``, oriented as the step before), the predictor is
    ``w + h t`` and the corrector solves ``R = 0``, ``t . (w' - w - h t) = 0``
    (pseudo-arclength); a corrector that fails halves ``h``, one that
    converges in few iterations lets it grow. A *corner* (a non-smooth
    turn: the hyperplane through the predictor misses the branch's new
    piece whatever ``h``) is passed on the sphere: ``R = 0``,
    ``|w' - w|^2 = h^2``, from the predictor and from the new piece's own
    tangent (the Jacobian just beyond the corner), both ways; of the
    points found, the one back along the old piece (within ``h / 2`` of
    ``w - h t``) is refused, and the most forward other one taken. Folds are
    the sign changes of the tangent's ``dp/ds`` between accepted points,
    located by the cubic Hermite interpolant of ``p(s)`` (error ``O(h^3)``)
    or, at a corner, as the more extreme of the two points. The target's point
    is corrected at fixed ``p = target`` from the linear interpolation of
    the two points that bracket its first passage.
    """
    z0 = np.asarray(z0, dtype=float)
    if not target > p0:
        raise ValueError(f"`target` must exceed `p0`, got {target!r} <= {p0!r}")
    min_step = step / 64.0 if min_step is None else min_step
    max_step = 8.0 * step
    residual, jacobian, d_parameter = fun(z0, p0)
    evaluations = 1
    orientation = np.r_[np.zeros(z0.size), 1.0] if slope is None else np.r_[np.asarray(slope, dtype=float), 1.0]
    tangent = _unit_tangent(jacobian, d_parameter, orientation / np.linalg.norm(orientation))
    if tangent is None:
        raise ContinuationError(f"no branch tangent at parameter {p0:.6g} (singular)")
    w = np.r_[z0, p0]
    h = step
    folds, corners, points = [], 0, 0
    last_direction = 1.0
    while points < max_points:
        predicted = w + h * tangent

        def hyperplane(x, predicted=predicted, tangent=tangent):
            return tangent @ (x - predicted), tangent

        new, used, iterations = _correct(fun, predicted, hyperplane, tolerance, max_iterations)
        evaluations += used
        turned = False
        if new is not None and np.linalg.norm(new - w) > 2.0 * h:
            new = None  # jumped to another piece of the solution set: shorter steps
        if new is None:
            if h > min_step:
                h *= 0.5
                continue
            new, used = _corner(fun, w, tangent, h, tolerance, max_iterations)
            evaluations += used
            if new is None:
                raise ContinuationError(f"the branch could not be followed beyond parameter {w[-1]:.6g}: no point "
                                        f"at distance {h:.3g} but the way back")
            corners += 1
            turned = True
        residual, jacobian, d_parameter = fun(new[:-1], new[-1])
        evaluations += 1
        secant = new - w
        next_tangent = _unit_tangent(jacobian, d_parameter, secant / np.linalg.norm(secant) if turned else tangent)
        if next_tangent is None:
            next_tangent = secant / np.linalg.norm(secant)
        direction = np.sign(next_tangent[-1]) or last_direction
        if direction != last_direction:
            if turned:  # a corner: the turning point is the extreme of the two points
                folds.append(float(max(w[-1], new[-1]) if last_direction > 0 else min(w[-1], new[-1])))
            else:  # a smooth fold: the extremum of the cubic Hermite interpolant of p(s)
                folds.append(_hermite_turning_point(float(w[-1]), float(new[-1]), float(tangent[-1]),
                                                    float(next_tangent[-1]), float(np.linalg.norm(secant))))
            last_direction = direction
        points += 1
        if new[-1] < lowest:
            raise ContinuationError(f"the branch turned back below parameter {lowest:.6g} (turning points "
                                    f"{', '.join(f'{f:.6g}' for f in folds)})")
        if new[-1] >= target:  # the first passage: the branch has not been beyond `target` before
            fraction = (target - w[-1]) / (new[-1] - w[-1])
            guess = w[:-1] + fraction * (new[:-1] - w[:-1])
            try:
                solved = newton(fun, guess, target, tolerance, 30)
            except ContinuationError:
                solved = newton(fun, new[:-1] if fraction > 0.5 else w[:-1], target, tolerance, 30)
            return Passage(solved.z, tuple(folds), corners, points, evaluations + solved.iterations)
        w, tangent = new, next_tangent
        if turned:
            h = max(h, min_step)
        elif iterations <= 3:
            h = min(max_step, 2.0 * h)
        elif iterations > 6:
            h = max(min_step, 0.5 * h)
    raise ContinuationError(f"the branch did not reach parameter {target:.6g} in {max_points} points (last "
                            f"{w[-1]:.6g}, turning points {', '.join(f'{f:.6g}' for f in folds) or 'none'})")


def _corner(fun, w, tangent, h, tolerance, max_iterations):
    """A point of the branch at distance ``h`` from `w` beyond a corner, or None (:func:`first_passage`)."""
    predicted = w + h * tangent
    guesses = [predicted]
    _, jacobian, d_parameter = fun(predicted[:-1], predicted[-1])
    used = 1
    other = _unit_tangent(jacobian, d_parameter, tangent)
    if other is not None:
        guesses += [w + h * other, w - h * other]
    best, best_cos = None, -np.inf
    for radius in (h, 4.0 * h):

        def sphere(x, radius=radius):
            offset = x - w
            return 0.5 * (offset @ offset - radius * radius), offset

        for guess in guesses:
            guess = w + radius * (guess - w) / h
            x, evaluations, _ = _correct(fun, guess, sphere, tolerance, max_iterations)
            used += evaluations
            if x is None or np.linalg.norm(x - (w - radius * tangent)) < 0.5 * radius:
                continue
            cosine = float((x - w) @ tangent) / radius
            if cosine > best_cos:
                best, best_cos = x, cosine
        if best is not None:
            return best, used
    return None, used
