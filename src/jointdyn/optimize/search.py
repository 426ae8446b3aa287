"""Maximising a criterion over log slip forces: scan and bounded refinement, multi-start Nelder-Mead.

The criteria have kinks (a joint starting or stopping to slip in a mode, the
handover amplitude switching from one joint to another), and optima of
several joints sit on such ridges (on the 5-DOF chain: where two joints
reach the same ``B0*`` in the target mode, so that they all start to slip at
the same modal amplitude). Gradient methods stall on the ridge (L-BFGS-B
with finite differences: up to 5% short with three joints on that chain)
and Powell zig-zags along it (2-4 times the evaluations, one start stuck 1%
short); Nelder-Mead follows it.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize as scipy_optimize

#: Points of the log-spaced scan of one variable.
SCAN_POINTS = 129
#: Points of each coordinate scan that seeds the multi-start (several variables).
COORDINATE_SCAN_POINTS = 33
#: Evaluations of the coarse full-factorial grid (several variables).
GRID_BUDGET = 64
#: Local searches (``scipy.optimize.minimize``, Nelder-Mead) from the best distinct seeds.
LOCAL_STARTS = 2
#: Tolerance of the bounded refinement of one variable (log slip force).
LINE_TOLERANCE = 1e-10


def line_search(value, start: np.ndarray, j: int, low: float, high: float, n_points: int):
    """Best coordinate `j` of ``value(x)`` (the others at `start`): a scan, then a bounded refinement.

    A scan of `n_points` points over ``[low, high]`` and
    ``scipy.optimize.minimize_scalar(method="bounded")`` between the
    neighbours of the best one. Returns ``(x, value(x))``.
    """
    grid = np.linspace(low, high, n_points)

    def at(g):
        x = np.array(start, dtype=float)
        x[j] = g
        return x

    scan = np.array([value(at(g)) for g in grid])
    best = int(np.argmax(scan))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, n_points - 1)]
    result = scipy_optimize.minimize_scalar(lambda g: -value(at(g)), bounds=(lo, hi), method="bounded",
                                            options={"xatol": LINE_TOLERANCE})
    x = at(float(result.x)) if -result.fun >= scan[best] else at(grid[best])
    return x, value(x)


def seed_grid(low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """About :data:`GRID_BUDGET` seed points in the box, shape (n_points, n_variables).

    A full-factorial grid of interior points (``per_axis`` per variable)
    while that stays under ``4 * GRID_BUDGET`` points, else a seeded Latin
    hypercube.
    """
    n = len(low)
    per_axis = max(2, int(np.floor(GRID_BUDGET ** (1.0 / n) + 1e-9)))
    if per_axis**n > 4 * GRID_BUDGET:  # many variables: a seeded Latin hypercube instead
        rng = np.random.default_rng(0)
        strata = rng.permuted(np.tile(np.arange(GRID_BUDGET), (n, 1)), axis=1).T
        unit = (strata + rng.random((GRID_BUDGET, n))) / GRID_BUDGET
        return low + unit * (high - low)
    axes = [np.linspace(lo, hi, per_axis + 2)[1:-1] for lo, hi in zip(low, high)]  # interior points
    return np.array(np.meshgrid(*axes, indexing="ij")).reshape(n, -1).T


def maximise(value, low: np.ndarray, high: np.ndarray, start: np.ndarray):
    """Maximise ``value(x)`` over the box ``[low, high]``; returns ``(x, value)``.

    One variable: :func:`line_search` with :data:`SCAN_POINTS`. Several:
    seeds are `start`, a coordinate scan with bounded refinement of each
    variable alone (the others at `start`; :data:`COORDINATE_SCAN_POINTS`
    points) and :func:`seed_grid`; ``scipy.optimize.minimize(method=
    "Nelder-Mead", bounds=...)``, with an initial simplex of 10% of the box,
    then runs from the :data:`LOCAL_STARTS` best seeds that are apart by more
    than 5% of the box in some coordinate, and the best point found is
    returned.
    """
    if len(low) == 1:
        return line_search(value, start, 0, low[0], high[0], SCAN_POINTS)
    seeds = [(value(start), start)]
    for j in range(len(low)):  # one-variable optima with the others at their start
        x, found = line_search(value, start, j, low[j], high[j], COORDINATE_SCAN_POINTS)
        seeds.append((found, x))
    seeds.extend((value(x), x) for x in seed_grid(low, high))
    seeds.sort(key=lambda item: -item[0])
    width = high - low
    chosen = []
    for found, x in seeds:  # the best seeds that are not near one another
        if all(np.max(np.abs(x - y) / width) > 0.05 for _, y in chosen):
            chosen.append((found, x))
        if len(chosen) == LOCAL_STARTS:
            break
    best_x, best_value = seeds[0][1], seeds[0][0]
    box = list(zip(low, high))
    for found, x in chosen:
        # simplex edges of 10% of the box, pointing inwards
        step = 0.1 * width * np.where(x + 0.1 * width <= high, 1.0, -1.0)
        simplex = np.vstack([x, x + np.diag(step)])
        result = scipy_optimize.minimize(
            lambda g: -value(np.clip(g, low, high)), x, method="Nelder-Mead", bounds=box,
            options={"initial_simplex": simplex, "xatol": 1e-5, "fatol": 1e-9 * max(abs(found), 1e-300),
                     "maxfev": 400 * len(x)},
        )
        candidate = np.clip(result.x, low, high)
        candidate_value = value(candidate)
        if candidate_value > best_value:
            best_x, best_value = candidate, candidate_value
    return best_x, best_value
