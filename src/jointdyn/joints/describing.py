"""Describing functions of joints: one entry point, closed form or quadrature.

For a joint stretched as ``x = B cos(theta)`` the steady periodic force is
replaced by its first harmonic (paper, Eq. 3)::

    f(theta) ~ F_c(B) cos(theta) + F_s(B) sin(theta),
    F_c = (1/pi) ∮ f cos(theta) dtheta,   F_s = (1/pi) ∮ f sin(theta) dtheta.

From the two coefficients follow the equivalent linear joint (paper, Eq. 7,
with the erratum of NOTES.md §2)::

    k_eq = F_c / B,   c_eq = -F_s / (omega B),   energy per cycle = -pi B F_s.

:func:`fourier_coefficients` is the single entry point: ``method="model"``
asks the joint model (closed form for a Jenkins joint, the interpolated table
of a measured joint); ``method="loop"`` (or a configured :class:`LoopQuadrature`)
integrates a steady loop simulated with the joint's force law, the numerical
path the paper mentions for measured joints (its §"Generalisations", NOTES §4).
:func:`loop_fourier_coefficients` is the quadrature of one given loop.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.joints.base import Joint

#: Fewest samples a stored loop may have, the closing point included: the
#: maximum, one point on each branch, the minimum and the repeated first point.
MIN_LOOP_POINTS = 5

#: Largest allowed gap between the first and the last sample of a stored loop,
#: as a fraction of the loop's peak-to-peak displacement (for the displacement)
#: and of its peak-to-peak force (for the force).
CLOSURE_TOLERANCE = 0.01

#: Largest allowed difference between a loop's stated amplitude and half its
#: peak-to-peak displacement, as a fraction of the stated amplitude. Sampling
#: uniformly in phase with N points misses a turning point by at most
#: ``(pi/N)^2 / 2`` of B, which is below 1 % for N >= 23.
AMPLITUDE_TOLERANCE = 0.01


# -- one loop ----------------------------------------------------------------
def loop_amplitude(displacement) -> float:
    """Half the peak-to-peak displacement of a loop, ``B = (max - min) / 2`` (length)."""
    x = _validate.finite_array("displacement", displacement, ndim=1)
    if x.size == 0:
        raise ValueError("`displacement` must not be empty")
    return 0.5 * float(np.max(x) - np.min(x))


def check_loop(displacement, force, amplitude=None) -> tuple[np.ndarray, np.ndarray]:
    """Validate one stored hysteresis loop and return it as read-only arrays.

    A stored loop is a closed curve sampled once around: at least
    :data:`MIN_LOOP_POINTS` samples, the last one repeating the first within
    :data:`CLOSURE_TOLERANCE` (relative to the loop's peak-to-peak
    displacement and force), and, if `amplitude` is given, half its
    peak-to-peak displacement equal to `amplitude` within
    :data:`AMPLITUDE_TOLERANCE` (relative).

    Parameters
    ----------
    displacement, force : array_like, shape (n,)
        Samples of the loop (length, force), in the order they were taken.
    amplitude : float or None
        The amplitude the loop is labelled with (length), > 0.

    Returns
    -------
    displacement, force : ndarray, shape (n,)

    Raises
    ------
    ValueError
        Naming the requirement that fails.
    """
    x = _validate.finite_array("displacement", displacement, ndim=1)
    f = _validate.finite_array("force", force, ndim=1)
    if x.shape != f.shape:
        raise ValueError(f"`displacement` and `force` must have the same length, got {x.size} and {f.size}")
    if x.size < MIN_LOOP_POINTS:
        raise ValueError(
            f"a loop needs at least {MIN_LOOP_POINTS} points (closing point included), got {x.size}"
        )
    span_x = float(np.ptp(x))
    if span_x <= 0.0:
        raise ValueError("the loop's displacement must vary (its peak-to-peak displacement is 0)")
    span_f = float(np.ptp(f))
    gap_x = abs(float(x[-1] - x[0]))
    gap_f = abs(float(f[-1] - f[0]))
    if gap_x > CLOSURE_TOLERANCE * span_x or gap_f > CLOSURE_TOLERANCE * span_f:
        raise ValueError(
            f"the loop is not closed: its first point ({x[0]:.6g}, {f[0]:.6g}) and last point "
            f"({x[-1]:.6g}, {f[-1]:.6g}) differ by more than {CLOSURE_TOLERANCE:.0%} of its "
            f"peak-to-peak displacement ({span_x:.6g}) or force ({span_f:.6g}); "
            "end the loop with its first sample"
        )
    if amplitude is not None:
        label = _validate.positive("amplitude", amplitude)
        half_span = 0.5 * span_x
        if abs(half_span - label) > AMPLITUDE_TOLERANCE * label:
            raise ValueError(
                f"the loop's amplitude {label:.6g} does not match half its peak-to-peak "
                f"displacement {half_span:.6g} (tolerance {AMPLITUDE_TOLERANCE:.0%})"
            )
    return x, f


def _half_angle_defect(t):
    """``(t - sin t) / 2`` without cancellation for small ``|t|``."""
    t = np.asarray(t, dtype=float)
    small = np.abs(t) < 0.1
    t2 = t * t
    series = t * t2 / 12.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
    return np.where(small, series, 0.5 * (t - np.sin(t)))


def loop_fourier_coefficients(displacement, force) -> tuple[float, float]:
    """First Fourier coefficients ``(F_c, F_s)`` of one sampled hysteresis loop.

    Parameters
    ----------
    displacement, force : array_like, shape (n,)
        Samples (length, force) going once around a closed loop, in the order
        they were taken (for a passive joint the loop then runs the way that
        dissipates energy). The loop is closed by joining the last sample to
        the first, so repeating the first sample at the end is optional.
        At least 3 samples.

    Returns
    -------
    in_phase, quadrature : float
        ``F_c`` and ``F_s`` (force) for ``B = (max - min) / 2`` of the
        displacement.

    Notes
    -----
    The loop's displacement is read as ``x = c + B cos(theta)`` with
    ``c = (max + min) / 2``: on the branch from the maximum down to the
    minimum ``theta = arccos((x - c) / B)`` in ``[0, pi]``, on the branch back
    up ``theta = 2 pi - arccos((x - c) / B)`` in ``[pi, 2 pi]`` (the phase of
    the describing function, not the time of the samples). Between two
    samples the force is taken linear in ``x`` (the piecewise-linear
    interpolant of each branch ``f(x)``) and both integrals are evaluated
    exactly for it:

    - ``F_s = (1/pi) ∮ f sin(theta) dtheta = -(1/(pi B)) ∮ f dx``, i.e. minus the
      enclosed area, the energy per cycle, over ``pi B`` (NOTES §4): this is
      the trapezoid rule in ``x`` and needs no phase;
    - ``F_c = (1/pi) ∮ f cos(theta) dtheta``: on a segment from ``theta_0`` to
      ``theta_1``, with ``m`` the mid-phase and ``h`` the half-width,
      ``∫ f cos(theta) dtheta = (f_0 + f_1) cos(m) sin(h)
      + (f_0 - f_1) (h - sin(2h)/2) / (2 sin(m) sin(h))``, a form without
      cancellation.

    Accuracy: exact for loops whose branches are piecewise linear in ``x``
    with their corners at samples (a stuck Jenkins joint, or a Jenkins loop
    whose slip onsets are sampled); otherwise the error is ``O(dtheta^2)``,
    ``dtheta`` the largest phase step, i.e. ``O(N^-2)`` for ``N`` samples
    uniform in phase. That holds for smooth branches (interpolation error
    ``O(dx^2)`` with ``dx <= B dtheta``), for corners between samples (each
    corner costs one segment, ``O(dtheta^2)``), and for turning points between
    samples (``B`` is then short by ``O(dtheta^2)``). A higher-order rule would
    not pay: corners and turning points keep the error at second order.
    """
    x = _validate.finite_array("displacement", displacement, ndim=1)
    f = _validate.finite_array("force", force, ndim=1)
    if x.shape != f.shape:
        raise ValueError(f"`displacement` and `force` must have the same length, got {x.size} and {f.size}")
    if x.size < 3:
        raise ValueError(f"a loop needs at least 3 points, got {x.size}")
    top = int(np.argmax(x))
    x_max, x_min = float(x[top]), float(np.min(x))
    amplitude = 0.5 * (x_max - x_min)
    if amplitude <= 0.0:
        raise ValueError("the loop's displacement must vary (its peak-to-peak displacement is 0)")
    centre = 0.5 * (x_max + x_min)
    # Start at the maximum and close the loop there.
    order = np.r_[np.arange(top, x.size), np.arange(0, top + 1)]
    x, f = x[order], f[order]
    bottom = int(np.argmin(x))
    u = np.clip((x - centre) / amplitude, -1.0, 1.0)
    theta = np.arccos(u)
    theta[bottom + 1 :] = 2.0 * np.pi - theta[bottom + 1 :]
    theta[bottom] = np.pi
    theta[0], theta[-1] = 0.0, 2.0 * np.pi
    # F_s: trapezoid rule of f dx (exact for the piecewise-linear interpolant).
    work = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))
    quadrature = -work / (np.pi * amplitude)
    # F_c: exact integral of the same interpolant against cos(theta) dtheta.
    mid = 0.5 * (theta[1:] + theta[:-1])
    half = 0.5 * (theta[1:] - theta[:-1])
    sin_half = np.sin(half)
    denominator = 2.0 * np.sin(mid) * sin_half
    moving = denominator != 0.0
    correction = np.zeros_like(half)
    correction[moving] = _half_angle_defect(2.0 * half[moving]) / denominator[moving]
    segments = (f[:-1] + f[1:]) * np.cos(mid) * sin_half + (f[:-1] - f[1:]) * correction
    in_phase = float(np.sum(segments)) / np.pi
    return in_phase, quadrature


# -- the entry point -----------------------------------------------------------
@dataclass(frozen=True)
class LoopQuadrature:
    """Describing function by quadrature of a simulated steady loop.

    For joints with a force law (:meth:`~jointdyn.joints.base.Joint.elements`):
    each amplitude's loop is made by :func:`steady_loop` and integrated by
    :func:`loop_fourier_coefficients`. Error ``O(n_points^-2)``.

    Parameters
    ----------
    n_points : int
        Samples per loop, closing point included, >= :data:`MIN_LOOP_POINTS`.
    """

    n_points: int = 2001

    def __post_init__(self):
        _check_n_points(self.n_points)


#: Method names accepted by :func:`fourier_coefficients`.
METHODS = ("model", "loop")


def _check_n_points(n_points) -> int:
    if isinstance(n_points, bool) or not isinstance(n_points, numbers.Integral):
        raise TypeError(f"`n_points` must be an integer, got {type(n_points).__name__} {n_points!r}")
    if n_points < MIN_LOOP_POINTS:
        raise ValueError(f"`n_points` must be at least {MIN_LOOP_POINTS}, got {n_points}")
    return int(n_points)


def _amplitudes(amplitude) -> np.ndarray:
    b = np.asarray(amplitude, dtype=float)
    if np.any(~np.isfinite(b)) or np.any(b < 0):
        raise ValueError("`amplitude` must be finite and non-negative")
    return b


def _scalar_or_array(value: np.ndarray):
    return float(value) if value.ndim == 0 else value


def fourier_coefficients(joint, amplitude, method="model"):
    """``(F_c(B), F_s(B))`` of `joint` at stretch amplitudes `amplitude`.

    Parameters
    ----------
    joint : Joint
        Any joint model (:class:`jointdyn.joints.base.Joint`).
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.
    method : {"model", "loop"} or LoopQuadrature
        ``"model"``: the joint's own ``fourier_coefficients`` (closed form for
        a Jenkins joint, interpolated table for a measured one, the sum of
        the elements' closed forms for a joint given by its force law).
        ``"loop"`` or a :class:`LoopQuadrature`: quadrature of a steady loop
        simulated with the joint's force law (an independent cross-check).

    Returns
    -------
    in_phase, quadrature : float or ndarray
        ``F_c`` and ``F_s`` (force), shaped like `amplitude`.
    """
    if isinstance(method, str):
        if method not in METHODS:
            raise ValueError(f"`method` must be one of {METHODS} or a LoopQuadrature, got {method!r}")
        if method == "model":
            return joint.fourier_coefficients(amplitude)
        method = LoopQuadrature()
    if not isinstance(method, LoopQuadrature):
        raise TypeError(f"`method` must be a name or a LoopQuadrature, got {type(method).__name__}")
    b = _amplitudes(amplitude)
    in_phase = np.zeros(b.shape)
    quadrature = np.zeros(b.shape)
    for index in np.ndindex(b.shape):
        if b[index] > 0.0:
            in_phase[index], quadrature[index] = loop_fourier_coefficients(
                *steady_loop(joint, float(b[index]), method.n_points)
            )
    return _scalar_or_array(in_phase), _scalar_or_array(quadrature)


def _check_omega(omega) -> np.ndarray:
    w = np.asarray(omega, dtype=float)
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("`omega` must be finite and positive")
    return w


def dissipated_energy(joint, amplitude, method="model"):
    """Energy the joint dissipates per cycle at stretch amplitude `amplitude`.

    Parameters
    ----------
    joint : Joint
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.
    method : see :func:`fourier_coefficients`

    Returns
    -------
    float or ndarray
        ``-pi B F_s(B)`` (energy = force*length), shaped like `amplitude`.
        For a Jenkins joint ``4 slip_force (B - x_crit)`` above ``x_crit``.
    """
    b = _amplitudes(amplitude)
    _, quadrature = fourier_coefficients(joint, b, method)
    return _scalar_or_array(-np.pi * b * np.asarray(quadrature))


def equivalent_stiffness(joint, amplitude, method="model"):
    """Equivalent stiffness ``k_eq(B) = F_c(B) / B`` (paper, Eq. 7).

    Parameters
    ----------
    joint : Joint
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.
    method : see :func:`fourier_coefficients`

    Returns
    -------
    float or ndarray
        Stiffness (force/length), shaped like `amplitude`;
        ``joint.stuck_stiffness`` at ``B = 0``.
    """
    b = _amplitudes(amplitude)
    in_phase, _ = fourier_coefficients(joint, b, method)
    moving = b > 0
    value = np.where(moving, np.asarray(in_phase) / np.where(moving, b, 1.0), joint.stuck_stiffness)
    return _scalar_or_array(value)


def equivalent_damping(joint, amplitude, omega, method="model"):
    """Equivalent viscous damping ``c_eq(B) = -F_s(B) / (omega B)`` (paper, Eq. 7 corrected).

    Parameters
    ----------
    joint : Joint
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.
    omega : float or array_like
        Angular frequency of the motion (rad/s), > 0; broadcast with `amplitude`.
    method : see :func:`fourier_coefficients`

    Returns
    -------
    float or ndarray
        Damping (force*time/length); 0 at ``B = 0``.

    Notes
    -----
    ``x = B cos(theta)`` gives ``sin(theta) = -x' / (omega B)``, so the
    quadrature term ``F_s sin(theta)`` is a damper ``-F_s / (omega B)``
    (NOTES.md §2: the printed Eq. 7 has ``F_c`` here).
    """
    b = _amplitudes(amplitude)
    w = _check_omega(omega)
    _, quadrature = fourier_coefficients(joint, b, method)
    moving = b > 0
    value = np.where(moving, -np.asarray(quadrature) / (w * np.where(moving, b, 1.0)), 0.0)
    return _scalar_or_array(value)


# -- steady loops from a force law --------------------------------------------
def steady_loop(joint, amplitude, n_points) -> tuple[np.ndarray, np.ndarray]:
    """One steady hysteresis loop of a joint driven by ``x = B cos(theta)``.

    The joint starts unloaded (sliders 0), is pushed to ``+B``, taken through
    one full preceding cycle ``+B -> -B -> +B`` to settle its sliders, and
    then sampled once around the loop at ``theta_k = 2 pi k / (n_points - 1)``,
    ``k = 0 .. n_points - 1``. The first and last samples are both at
    ``x = +B`` (a closed loop); the turning point ``x = -B`` is a sample when
    `n_points` is odd, and is passed through in any case (the force law is
    applied there), so the loop is the exact one at the samples.

    Parameters
    ----------
    joint : Joint
        A joint with a force law (:meth:`~jointdyn.joints.base.Joint.elements`
        not None); its return mapping is exact for an increment that does not
        reverse.
    amplitude : float
        Stretch amplitude ``B`` (length), > 0.
    n_points : int
        Samples, closing point included, >= :data:`MIN_LOOP_POINTS`.

    Returns
    -------
    displacement, force : ndarray, shape (n_points,)
        Stretch (length) and joint force (force), in the order of the drive.
    """
    if not isinstance(joint, Joint):
        raise TypeError(f"`joint` must be a Joint, got {type(joint).__name__}")
    elements = joint.elements()
    if elements is None:
        raise TypeError(f"joint {joint.name!r} ({type(joint).__name__}) has no force law to simulate a loop with")
    b = _validate.positive("amplitude", amplitude)
    n = _check_n_points(n_points)
    theta = np.linspace(0.0, 2.0 * np.pi, n)
    x = b * np.cos(theta)
    x[0] = x[-1] = b
    sliders = np.zeros(elements.n_elements)
    for target in (b, -b, b):
        _, sliders = elements.force(target, sliders)
    force = np.empty(n)
    for k in range(n):
        if k > 0 and theta[k - 1] < np.pi < theta[k]:
            _, sliders = elements.force(-b, sliders)
        force[k], sliders = elements.force(x[k], sliders)
    return x, force


# -- averaged coefficients by quadrature ------------------------------------------
_GAUSS_NODES, _GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(16)
_GRADING_LEVELS = 20


def _quadrature_mesh(lower: float, upper: float, breakpoints) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of a composite 16-point Gauss-Legendre rule on ``[lower, upper]``.

    Intervals end at every breakpoint inside the range; each interval that
    starts or ends at a breakpoint (where the describing function has a
    kink, e.g. ``(B - x_crit)^1.5`` at the slip onset) is graded
    geometrically towards it (ratio 2, 20 levels), which keeps the rule
    accurate to about 1e-12 relative for such algebraic end behaviour.
    """
    points = sorted({lower, upper, *[p for p in breakpoints if lower < p < upper]})
    fractions = 0.5 ** np.arange(_GRADING_LEVELS, 0, -1)  # 2^-20 ... 1/2
    edges = np.unique(np.concatenate([
        np.concatenate([[a, b], a + (b - a) * fractions, b - (b - a) * fractions])
        for a, b in zip(points[:-1], points[1:])
    ]))
    left, right = edges[:-1], edges[1:]
    half = 0.5 * (right - left)
    nodes = (0.5 * (left + right))[:, None] + half[:, None] * _GAUSS_NODES[None, :]
    weights = half[:, None] * _GAUSS_WEIGHTS[None, :]
    return nodes.ravel(), weights.ravel()


def mean_coefficients_by_quadrature(joint, lower: float, upper: float) -> tuple[float, float]:
    """Means of ``F_c(A)/A`` and ``-F_s(A)/A`` over ``[lower, upper]`` for any joint.

    The default of :meth:`jointdyn.joints.base.Joint.mean_coefficients`: one
    vectorised call of ``joint.fourier_coefficients`` on a composite
    Gauss-Legendre mesh (:func:`_quadrature_mesh`) with breaks at
    ``joint.quadrature_breakpoints()``. An empty range gives the values at
    `upper` (the stuck stiffness and 0 at ``upper = 0``).
    """
    width = upper - lower
    if width <= 1e-12 * max(upper, 1e-300):
        if upper <= 0.0:
            return float(joint.stuck_stiffness), 0.0
        f_c, f_s = joint.fourier_coefficients(float(upper))
        return float(f_c) / upper, -float(f_s) / upper
    nodes, weights = _quadrature_mesh(lower, upper, joint.quadrature_breakpoints())
    nodes = np.maximum(nodes, np.finfo(float).tiny)
    f_c, f_s = joint.fourier_coefficients(nodes)
    return float(weights @ (np.asarray(f_c) / nodes)) / width, float(weights @ (-np.asarray(f_s) / nodes)) / width
