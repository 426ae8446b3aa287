"""Joint forces in the harmonic balance: the alternating frequency-time (AFT) scheme.

Given the Fourier coefficients ``q`` of a joint's periodic stretch
``u(theta) = sum_i q_i b_i(theta)`` (:class:`~jointdyn.backbone.harmonic.HarmonicBasis`),
the AFT goes to the time (phase) domain, applies the hysteretic force law
in its steady periodic state, and comes back with the Fourier coefficients
``F`` of the force and their Jacobian ``dF/dq``. For parallel Jenkins
elements (:class:`~jointdyn.joints.base.JenkinsElements`: Jenkins joints,
discretised Iwan joints) two versions are given:

:func:`exact_forces` (the default of every solver)
    The force of a Jenkins element between two reversals of the stretch is
    piecewise simple: stuck, ``f = k (u(theta) - y)`` with a constant slider
    ``y``; slipping, ``f = +-F``. The reversals (roots of ``u'``) and the
    slip onsets (roots of ``u(theta) = y -+ F/k`` on a monotone stretch) are
    located to round-off (bracketed, safeguarded Newton), and the Fourier
    integrals of every piece are evaluated in closed form (products of
    trigonometric functions, :meth:`~jointdyn.backbone.harmonic.HarmonicBasis.product_integrals`).
    The result is the exact harmonic balance of the truncated motion: at one
    harmonic it is the describing function (paper, Eqs. 4-6) to round-off,
    and no sampling error enters a convergence study in ``H``.
:func:`sampled_forces`
    The classical AFT: ``n_samples`` equally spaced phases, the elements'
    return mapping sample by sample, the discrete Fourier transform back.
    Its error is ``O(n_samples^-2)`` (the force has kinks between samples);
    kept as an independent check of the exact version.

**Steady state.** A Jenkins element of slip displacement ``phi = F/k``
slips somewhere in the period if and only if ``max u - min u > 2 phi``;
then at the global maximum of ``u`` it slips forward (``y = max u - phi``,
``f = +F``), whatever happened before: its slider is at most
``min u + phi < max u - phi`` at the global minimum and can only be pushed
up to ``u - phi <= max u - phi`` on the way. Walking the period from the
global maximum with that state gives the periodic force at once. An element
that never slips keeps a slider the motion does not determine; it is taken
as close to 0 as the motion allows, ``y = clip(0, max u - phi, min u + phi)``
(the joint was assembled unstressed).

**Jacobian**, analytic in both versions. The force is continuous in the
phase, so the breakpoints' motion adds nothing and ``dF/dq`` is the Fourier
transform of ``df/dq``: zero while slipping; ``k (b(theta) - b(theta_a))``
while stuck, ``theta_a`` the reversal at which the element last stopped
slipping (its slider is ``u(theta_a) -+ phi`` there, and ``u'(theta_a) = 0``
so the reversal's own motion does not count); ``k b(theta)`` for an element
that never slips and whose slider is not clipped.

**Joints without a force law** (a measured joint, known by its describing
function only) at one harmonic: :func:`describing_forces` writes
``F_c(B) cos + F_s(B) sin`` in the basis, with the Jacobian from
:meth:`~jointdyn.joints.base.Joint.fourier_derivatives`; a constant stretch
acts through the stuck stiffness.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jointdyn.backbone.harmonic import HarmonicBasis
from jointdyn.joints.base import JenkinsElements

#: Phases sampled per period (times the highest harmonic, at least 64) to bracket the reversals.
REVERSAL_SAMPLES_PER_HARMONIC = 16

_ROOT_ITERATIONS = 60


def _bracketed_roots(function, derivative, low, high, f_low, guess, noise):
    """Roots of ``function`` in ``[low, high]`` (vectorised), where it changes sign.

    Newton steps from `guess`, replaced by bisection whenever they leave the
    bracket; the bracket shrinks by the sign at every iterate. Stops when
    every step is below ``6e-15`` (radians) or every value is within the
    round-off level `noise` of zero (a root at a bracket's end may sit just
    outside it by round-off).
    """
    low = np.array(low, dtype=float)
    high = np.array(high, dtype=float)
    sign_low = np.sign(f_low)
    x = np.clip(np.array(guess, dtype=float), low, high)
    for _ in range(_ROOT_ITERATIONS):
        value = function(x)
        if np.max(np.abs(value)) <= noise:
            return x
        same = np.sign(value) == sign_low
        low = np.where(same, x, low)
        high = np.where(same, high, x)
        step = derivative(x)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = x - value / step
        bad = ~((new > low) & (new < high))
        new[bad] = 0.5 * (low[bad] + high[bad])
        new[value == 0.0] = x[value == 0.0]
        if np.max(np.abs(new - x)) <= 6e-15:
            return new
        x = new
    return x


#: Up to this many roots, Newton's method runs on plain floats (numpy's per-call cost dominates small arrays).
_SCALAR_ROOTS = 6


def _scalar_newton(scalar, low, high, guess, noise, max_steps):
    """:func:`_newton_roots` root by root with plain floats; None where a root needs the safe search."""
    out = []
    for i, (lo, hi, x) in enumerate(zip(low.tolist(), high.tolist(), guess.tolist())):
        x = min(max(x, lo), hi)
        step = math.inf
        for _ in range(max_steps):
            value, slope = scalar(x, i)
            new = x - value / slope if slope != 0.0 else x
            new = min(max(new, lo), hi)
            step, x = abs(new - x), new
            if step <= 1e-7:
                break
        if step > 1e-7 or ((x == lo or x == hi) and abs(value) > 1e6 * noise):
            return None
        out.append(x)
    return np.array(out)


def _newton_roots(evaluate, low, high, guess, noise, max_steps: int = 8, scalar=None):
    """Roots of a function in ``[low, high]`` (vectorised) from good guesses, falling back to a safe search.

    `evaluate(x, which) -> (f, f')` for the roots selected by `which` (a
    boolean mask, or a full slice). Newton steps from `guess`, each kept
    inside its bracket, until every step is below ``1e-7`` (quadratic
    convergence then leaves an error of order ``1e-14``); roots that have
    not got there in `max_steps` steps, or whose value is not within
    ``1e6`` times the round-off level `noise`, are found again by the
    safeguarded :func:`_bracketed_roots`.
    """
    if scalar is not None and np.size(guess) <= _SCALAR_ROOTS:
        roots = _scalar_newton(scalar, np.asarray(low, float), np.asarray(high, float), np.asarray(guess, float),
                               noise, max_steps)
        if roots is not None:
            return roots
    every = slice(None)
    x = np.clip(np.asarray(guess, dtype=float), low, high)
    for _ in range(max_steps):
        value, slope = evaluate(x, every)
        with np.errstate(divide="ignore", invalid="ignore"):
            new = np.clip(np.where(slope != 0.0, x - value / slope, x), low, high)
        step = np.abs(new - x)
        x = new
        if np.max(step) <= 1e-7:
            break
    pinned = ((x == low) | (x == high)) & (np.abs(value) > 1e6 * noise)  # stuck at a bracket end, not a root
    poor = (step > 1e-7) | pinned
    if np.any(poor):
        sign_low = np.sign(evaluate(low[poor], poor)[0])
        x[poor] = _bracketed_roots(lambda t: evaluate(t, poor)[0], lambda t: evaluate(t, poor)[1], low[poor],
                                   high[poor], sign_low, x[poor], noise)
    return x


def _reversals(basis: HarmonicBasis, q: np.ndarray):
    """Reversal phases of ``u = q . b`` in ``[theta_max, theta_max + 2 pi)``, from the global maximum.

    Sign changes of ``u'`` on :data:`REVERSAL_SAMPLES_PER_HARMONIC` ``* H``
    (at least 64) phases bracket the reversals; they are refined to
    round-off from the zero of the secant. Maxima and minima alternate; a
    repeated kind (a double root seen twice) keeps the extreme one.

    Returns ``(theta, u)`` with ``theta[0]`` the global maximum, an even
    number of reversals, or None if ``u`` has none (a constant stretch).
    """
    grid, _, grid_derivatives = basis.sampling_grid(max(64, REVERSAL_SAMPLES_PER_HARMONIC * basis.harmonics))
    slope = grid_derivatives @ q
    a = slope
    b = np.concatenate((slope[1:], slope[:1]))  # each phase with the next one, round the period
    maxima = (a > 0.0) & (b <= 0.0)
    minima = (a < 0.0) & (b >= 0.0)
    where = np.flatnonzero(maxima | minima)
    if where.size < 2:
        return None
    low = grid[where]
    high = low + (grid[1] - grid[0])
    sa, sb = a[where], b[where]
    guess = low + (high - low) * sa / (sa - sb)

    def slope_and_curvature(theta, which):
        return basis.evaluate(theta, q, 2)[1:]

    coefficients = q.tolist()

    def scalar(theta, i):
        return basis.evaluate_scalar(theta, coefficients, 2)[1:]

    theta = _newton_roots(slope_and_curvature, low, high, guess, 1e-14 * float(np.sum(np.abs(q) * basis.orders)),
                          scalar=scalar)
    is_max = maxima[where]
    u = basis.values(theta) @ q
    kinds_alternate = bool((is_max[1:] != is_max[:-1]).all()) and is_max[0] != is_max[-1]
    if not kinds_alternate:
        keep = [0]
        for r in range(1, theta.size):
            if is_max[r] == is_max[keep[-1]]:
                if (u[r] > u[keep[-1]]) if is_max[r] else (u[r] < u[keep[-1]]):
                    keep[-1] = r
            else:
                keep.append(r)
        if len(keep) > 1 and is_max[keep[0]] == is_max[keep[-1]]:  # the same kind across the wrap
            first, last = keep[0], keep[-1]
            better = (u[last] > u[first]) if is_max[first] else (u[last] < u[first])
            keep = keep[1:] if better else keep[:-1]
        if len(keep) < 2:
            return None
        theta, u, is_max = theta[keep], u[keep], is_max[keep]
    start = int(np.where(is_max, u, -np.inf).argmax())
    if start:
        theta = np.concatenate((theta[start:], theta[:start] + 2.0 * np.pi))
        u = np.concatenate((u[start:], u[:start]))
    return theta, u


def exact_forces(elements: JenkinsElements, basis: HarmonicBasis, q) -> tuple[np.ndarray, np.ndarray]:
    """Fourier coefficients of the steady force of parallel Jenkins elements and their Jacobian, exactly.

    Parameters
    ----------
    elements : JenkinsElements
        The joint's force law.
    basis : HarmonicBasis
    q : array_like, shape (n,)
        Fourier coefficients of the stretch (length).

    Returns
    -------
    forces : ndarray, shape (n,)
        Fourier coefficients of the joint force (force).
    jacobian : ndarray, shape (n, n)
        ``dF/dq`` (force/length).

    Notes
    -----
    See the module docstring. Whether an element slips on a monotone stretch,
    and its slider after it, follow from the stretch at the reversals alone,
    so the walk over the stretches needs no onset; all slip onsets are then
    found in one vectorised root search, and every piece's integral is a
    difference of the closed-form primitives
    (:meth:`~jointdyn.backbone.harmonic.HarmonicBasis.primitives`). The stuck
    pieces enter the Jacobian summed in the extended basis before the
    product-to-sum contraction, so the cost is linear in the number of
    elements.
    """
    q = np.asarray(q, dtype=float)
    k = elements.stiffness
    slip = elements.slip_force
    phi = slip / k
    reversals = _reversals(basis, q)
    if reversals is not None and k.size == 1:
        return _one_element_forces(float(k[0]), float(slip[0]), basis, q, reversals)
    if reversals is None:  # constant stretch: every element is a spring with a clipped slider
        u0 = float(basis.values(0.0) @ q)
        slider = np.clip(0.0, u0 - phi, u0 + phi)
        full = basis.primitives(2.0 * np.pi) - basis.primitives(0.0)
        jacobian = np.sum(k) * basis.product_integrals(full)
        forces = jacobian @ q - np.sum(k * slider) * basis.basis_integrals(full)
        return basis.weights * forces, basis.weights[:, None] * jacobian
    theta_r, u_r = reversals
    n_rev = theta_r.size
    u_max = u_r[0]
    index_min = int(np.argmin(u_r))
    u_min = u_r[index_min]
    ends = np.append(theta_r[1:], theta_r[0] + 2.0 * np.pi)
    corners = basis.primitives(np.append(theta_r, ends[-1]))  # primitive at every reversal, and one period on
    corner_basis = basis.basis_integrals(corners)
    anchored = np.zeros((n_rev, basis.n))  # sum_e k_e P_e per anchor reversal
    stuck_integrals = np.zeros(corners.shape[1])
    constant = np.zeros(basis.n)

    slipping = (u_max - u_min) > 2.0 * phi
    if not slipping.all():  # elements that never slip: stuck over the whole period
        never = ~slipping
        kn, pn = k[never], phi[never]
        slider = np.minimum(np.maximum(0.0, u_max - pn), u_min + pn)
        full = corners[-1] - corners[0]
        stuck_integrals += np.sum(kn) * full
        full_basis = basis.basis_integrals(full)
        constant -= np.sum(kn * slider) * full_basis
        at_max = u_max - pn > 0.0
        at_min = (u_min + pn < 0.0) & ~at_max
        anchored[0] += np.sum(kn[at_max]) * full_basis
        anchored[index_min] += np.sum(kn[at_min]) * full_basis

    if slipping.any():
        ka, fa, pa = k[slipping], slip[slipping], phi[slipping]
        n_a = ka.size
        direction = np.tile([-1.0, 1.0], n_rev // 2)  # falling after a maximum
        u_stop = np.append(u_r[1:], u_r[0])
        sliders = np.empty((n_rev, n_a))
        anchors = np.empty((n_rev, n_a), dtype=int)
        slips = np.empty((n_rev, n_a), dtype=bool)
        slider = u_max - pa
        anchor = np.zeros(n_a, dtype=int)
        for r in range(n_rev):  # the walk: sliders and anchors from the reversal values alone
            sliders[r], anchors[r] = slider, anchor
            slips[r] = (u_stop[r] - slider - direction[r] * pa) * direction[r] > 0.0
            slider = np.where(slips[r], u_stop[r] - direction[r] * pa, slider)
            anchor = np.where(slips[r], (r + 1) % n_rev, anchor)
        rows, cols = np.nonzero(slips)
        end_primitive = np.repeat(corners[1:, None, :], n_a, axis=1)
        if rows.size:
            target = sliders[rows, cols] + direction[rows] * pa[cols]

            def gap(theta, which, target=target):
                value, slope = basis.evaluate(theta, q, 1)
                return value - target[which], slope

            low, high = theta_r[rows], ends[rows]
            # guess: the stretch taken as half a cosine between its reversals (exact at one harmonic)
            centre = 0.5 * (u_r[rows] + u_stop[rows])
            half = 0.5 * (u_r[rows] - u_stop[rows])
            guess = low + (high - low) / np.pi * np.arccos(np.minimum(np.maximum((target - centre) / half, -1.0),
                                                                        1.0))
            noise = 1e-14 * (float(np.abs(q).sum()) + float(np.abs(target).max()))
            coefficients = q.tolist()
            targets = target.tolist()

            def scalar(theta, i):
                value, slope = basis.evaluate_scalar(theta, coefficients, 1)
                return value - targets[i], slope

            onset = _newton_roots(gap, low, high, guess, noise, scalar=scalar)
            onset_primitive = basis.primitives(onset)
            end_primitive[rows, cols] = onset_primitive
            slip_pieces = corner_basis[rows + 1] - basis.basis_integrals(onset_primitive)
            constant += (direction[rows] * fa[cols]) @ slip_pieces
        stuck = end_primitive - corners[:-1, None, :]  # (n_rev, n_a, n_ext)
        stuck_integrals += ka @ stuck.sum(axis=0)
        pieces = basis.basis_integrals(stuck)  # (n_rev, n_a, n)
        weighted = (ka[None, :, None] * pieces).reshape(-1, basis.n)
        constant -= sliders.ravel() @ weighted
        onehot = anchors.reshape(-1, 1) == np.arange(n_rev)  # which reversal anchors each stuck piece
        anchored += onehot.T @ weighted
    product = basis.product_integrals(stuck_integrals)
    jacobian = product - anchored.T @ basis.values(theta_r)
    forces = product @ q + constant
    return basis.weights * forces, basis.weights[:, None] * jacobian


def _one_element_forces(k: float, slip: float, basis: HarmonicBasis, q: np.ndarray, reversals):
    """:func:`exact_forces` of one Jenkins element (a Jenkins joint), the walk in plain floats.

    The same pieces as the general version (module docstring): a stuck
    piece ``[a, b]`` with slider ``y`` anchored at reversal ``r`` adds
    ``k (P q - y I)`` to the force and ``k (P - I b(theta_r)^T)`` to the
    Jacobian (``P`` its product integrals, ``I`` its basis integrals); a
    slipping one ``+-F I``. Numpy's cost per call dominates for one element,
    so the walk and the onset roots use floats, and numpy only the few
    array operations at the end.
    """
    theta_r, u_r = reversals
    phi = slip / k
    times, values = theta_r.tolist(), u_r.tolist()
    n_rev = len(times)
    u_max, u_min = values[0], min(values)
    if u_max - u_min <= 2.0 * phi:  # stuck over the whole period: a spring with its slider clipped
        slider = min(max(0.0, u_max - phi), u_min + phi)
        constant = np.where(basis.orders == 0, 1.0, 0.0)
        forces = k * (q - slider * constant)
        jacobian = k * np.eye(basis.n)
        if slider != 0.0:
            anchor = times[0] if u_max - phi > 0.0 else times[values.index(u_min)]
            jacobian -= k * np.outer(constant, basis.values(anchor))
        return forces, jacobian
    coefficients = q.tolist()
    ends = times[1:] + [times[0] + 2.0 * np.pi]
    stops = values[1:] + values[:1]
    breaks = list(times) + [ends[-1]]  # phases whose primitives are needed: reversals, then onsets
    stuck = []  # (start break, end break, slider, anchor reversal)
    slips = []  # (onset break, end break, direction)
    slider, anchor = u_max - phi, 0
    for r in range(n_rev):
        direction = -1.0 if r % 2 == 0 else 1.0  # falling after a maximum
        target = slider + direction * phi
        if (stops[r] - target) * direction <= 0.0:
            stuck.append((r, r + 1, slider, anchor))
            continue
        low, high = times[r], ends[r]
        centre, half = 0.5 * (values[r] + stops[r]), 0.5 * (values[r] - stops[r])
        guess = low + (high - low) / np.pi * math.acos(min(max((target - centre) / half, -1.0), 1.0))
        noise = 1e-14 * (float(np.abs(q).sum()) + abs(target))

        def scalar(theta, i, target=target):
            value, slope = basis.evaluate_scalar(theta, coefficients, 1)
            return value - target, slope

        onset = _scalar_newton(scalar, np.array([low]), np.array([high]), np.array([guess]), noise, 8)
        if onset is None:
            def gap(theta, which, target=target):
                value, slope = basis.evaluate(theta, q, 1)
                return value - target, slope

            onset = _newton_roots(gap, np.array([low]), np.array([high]), np.array([guess]), noise)
        breaks.append(float(onset[0]))
        stuck.append((r, len(breaks) - 1, slider, anchor))
        slips.append((len(breaks) - 1, r + 1, direction))
        slider, anchor = stops[r] - direction * phi, (r + 1) % n_rev
    primitives = basis.primitives(np.array(breaks))
    start = np.array([piece[0] for piece in stuck])
    stop = np.array([piece[1] for piece in stuck])
    pieces = primitives[stop] - primitives[start]  # (n_stuck, 4H + 1)
    product = basis.product_integrals(pieces.sum(axis=0))
    integrals = basis.basis_integrals(pieces)  # (n_stuck, n)
    sliders = np.array([piece[2] for piece in stuck])
    anchors = np.zeros((n_rev, basis.n))
    np.add.at(anchors, np.array([piece[3] for piece in stuck]), integrals)
    constant = -k * (sliders @ integrals)
    if slips:
        onsets = np.array([piece[0] for piece in slips])
        finals = np.array([piece[1] for piece in slips])
        directions = np.array([piece[2] for piece in slips])
        constant += slip * (directions @ basis.basis_integrals(primitives[finals] - primitives[onsets]))
    forces = k * (product @ q) + constant
    jacobian = k * (product - anchors.T @ basis.values(theta_r))
    return basis.weights * forces, basis.weights[:, None] * jacobian


@dataclass(frozen=True)
class SlipSchedule:
    """When each Jenkins element of a joint slips in the steady periodic state (:func:`slip_schedule`).

    Attributes
    ----------
    start : float
        Phase of the global maximum of the stretch, where the period is
        taken to start (radians).
    slipping : ndarray of bool, shape (n_elements,)
        Whether the element slips somewhere in the period.
    onsets, ends : tuple of ndarray, one per element
        Phases (radians, in ``[start, start + 2 pi]``) at which each slip of
        the element starts (its force reaches ``+-F``) and ends (the
        stretch reverses). Empty for an element that never slips.
    """

    start: float
    slipping: np.ndarray
    onsets: tuple
    ends: tuple


def slip_schedule(elements: JenkinsElements, basis: HarmonicBasis, q) -> SlipSchedule:
    """The stick/slip phases of each element for the periodic stretch ``u = q @ b`` (length).

    The walk of :func:`exact_forces` from the global maximum (module
    docstring, steady state), reporting the intervals instead of their
    integrals: an element that slips starts a slip where the stretch has
    moved ``2 F / k`` from where it last stopped slipping, and the slip ends
    at the next reversal. Used for the exact monodromy of the variational
    equation (:mod:`jointdyn.forced.floquet`).
    """
    q = np.asarray(q, dtype=float)
    k, slip = elements.stiffness, elements.slip_force
    phi = slip / k
    n_e = k.size
    reversals = _reversals(basis, q)
    if reversals is None:
        empty = tuple(np.zeros(0) for _ in range(n_e))
        return SlipSchedule(0.0, np.zeros(n_e, dtype=bool), empty, empty)
    theta_r, u_r = reversals
    n_rev = theta_r.size
    ends = np.append(theta_r[1:], theta_r[0] + 2.0 * np.pi)
    u_stop = np.append(u_r[1:], u_r[0])
    slipping = (u_r[0] - np.min(u_r)) > 2.0 * phi
    onsets = [[] for _ in range(n_e)]
    finals = [[] for _ in range(n_e)]
    slider = np.where(slipping, u_r[0] - phi, 0.0)
    pending = []  # (reversal, element, target)
    for r in range(n_rev):
        direction = -1.0 if r % 2 == 0 else 1.0
        target = slider + direction * phi
        slips = slipping & ((u_stop[r] - target) * direction > 0.0)
        for e in np.flatnonzero(slips):
            pending.append((r, int(e), float(target[e])))
        slider = np.where(slips, u_stop[r] - direction * phi, slider)
    if pending:
        rows = np.array([item[0] for item in pending])
        targets = np.array([item[2] for item in pending])

        def gap(theta, which):
            value, slope = basis.evaluate(theta, q, 1)
            return value - targets[which], slope

        coefficients = q.tolist()

        def scalar(theta, i):
            value, slope = basis.evaluate_scalar(theta, coefficients, 1)
            return value - targets[i], slope

        centre = 0.5 * (u_r[rows] + u_stop[rows])
        half = 0.5 * (u_r[rows] - u_stop[rows])
        low, high = theta_r[rows], ends[rows]
        guess = low + (high - low) / np.pi * np.arccos(np.clip((targets - centre) / half, -1.0, 1.0))
        noise = 1e-14 * (float(np.abs(q).sum()) + float(np.abs(targets).max()))
        phases = _newton_roots(gap, low, high, guess, noise, scalar=scalar)
        for (r, e, _), phase in zip(pending, phases.tolist()):
            onsets[e].append(phase)
            finals[e].append(float(ends[r]))
    return SlipSchedule(float(theta_r[0]), slipping, tuple(np.array(x) for x in onsets),
                        tuple(np.array(x) for x in finals))


def sampled_forces(elements: JenkinsElements, basis: HarmonicBasis, q, n_samples: int = 256):
    """The classical sampled AFT of parallel Jenkins elements (same returns as :func:`exact_forces`).

    ``n_samples`` phases ``theta_k = 2 pi k / n_samples``; each element's
    slider follows the return mapping ``y_k = clip(y_(k-1), u_k - phi, u_k + phi)``
    from the sample of the largest stretch (steady state as in the module
    docstring), the force ``f_k = sum_e k_e (u_k - y_e,k)``, and its
    coefficients by the trapezoidal rule ``F_i = w_i (2 pi / N) sum_k f_k b_i(theta_k)``.
    Jacobian: ``df_k/du_j = sum_e k_e (delta_kj - delta_(a_e(k) j))`` over the
    elements stuck at sample ``k``, ``a_e(k)`` the last sample at which
    element ``e`` slipped (no second term for an unclipped never-slipping
    element).
    """
    q = np.asarray(q, dtype=float)
    n = int(n_samples)
    theta = 2.0 * np.pi * np.arange(n) / n
    values = basis.values(theta)  # (n, n_basis)
    u = values @ q
    k, phi = elements.stiffness, elements.slip_force / elements.stiffness
    top = int(np.argmax(u))
    order = np.r_[np.arange(top, n), np.arange(0, top)]
    u_max, u_min = float(u.max()), float(u.min())
    slipping = (u_max - u_min) > 2.0 * phi
    slider = np.where(slipping, u_max - phi, np.clip(0.0, u_max - phi, u_min + phi))
    last = np.where(slipping | (u_max - phi > 0.0), top, np.where(u_min + phi < 0.0, int(np.argmin(u)), -1))
    force = np.zeros(n)
    derivative = np.zeros((n, n))
    for sample in order:
        new = np.clip(slider, u[sample] - phi, u[sample] + phi)
        moved = new != slider
        if sample == top:
            moved = moved | slipping
        slider = new
        last = np.where(moved, sample, last)
        force[sample] = np.sum(k * (u[sample] - slider))
        stuck = ~moved
        derivative[sample, sample] += np.sum(k[stuck])
        anchored = stuck & (last >= 0)
        np.add.at(derivative[sample], last[anchored], -k[anchored])
    scale = basis.weights * (2.0 * np.pi / n)
    forces = scale * (values.T @ force)
    jacobian = scale[:, None] * (values.T @ derivative @ values)
    return forces, jacobian


def describing_forces(joint, basis: HarmonicBasis, q) -> tuple[np.ndarray, np.ndarray]:
    """One harmonic of a joint known by its describing function (same returns as :func:`exact_forces`).

    With ``(c, s)`` the first-harmonic coefficients of the stretch and
    ``B = sqrt(c^2 + s^2)``, the first harmonic of the force is
    ``(F_c/B) (c, s) + (F_s/B) (-s, c)`` (paper, Eq. 3, in the basis); the
    constant, if the basis has one, goes through the stuck stiffness.

    Raises
    ------
    ValueError
        If the basis has more than one harmonic.
    """
    if basis.harmonics != 1:
        raise ValueError(f"joint {joint.name!r} has no force law, only a describing function, so it can enter "
                         f"a harmonic balance with one harmonic only, got harmonics = {basis.harmonics}")
    q = np.asarray(q, dtype=float)
    ic, is_ = basis.first
    c, s = float(q[ic]), float(q[is_])
    amplitude = float(np.hypot(c, s))
    forces = np.zeros(basis.n)
    jacobian = np.zeros((basis.n, basis.n))
    k0 = joint.stuck_stiffness
    if not basis.odd:
        forces[0] = k0 * q[0]
        jacobian[0, 0] = k0
    if amplitude == 0.0:
        jacobian[ic, ic] = jacobian[is_, is_] = k0
        return forces, jacobian
    f_c, f_s = joint.fourier_coefficients(amplitude)
    d_c, d_s = joint.fourier_derivatives(amplitude)
    kc, ks = f_c / amplitude, f_s / amplitude
    forces[ic] = kc * c - ks * s
    forces[is_] = kc * s + ks * c
    # d(F/B)/dB = (F' - F/B) / B; dB/d(c, s) = (c, s) / B
    dkc, dks = (d_c - kc) / amplitude, (d_s - ks) / amplitude
    grad = np.array([c, s]) / amplitude
    local = np.array([[kc, -ks], [ks, kc]]) + np.outer([c * dkc - s * dks, s * dkc + c * dks], grad)
    jacobian[np.ix_([ic, is_], [ic, is_])] = local
    return forces, jacobian
