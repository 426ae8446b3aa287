"""The forced response by harmonic balance with arclength continuation in frequency (method ``"hb"``).

**Balance.** ``M x'' + C x' + K x + sum_j b_j f_j = F cos(omega t)`` with
``x = sum_i psi_i b_i(theta)``, ``theta = omega t``, in the harmonics ``0
.. H`` or the odd ones only (:class:`~jointdyn.backbone.harmonic.HarmonicBasis`);
the joints' steady forces by the AFT of the backbone core
(:mod:`jointdyn.backbone.aft`: event-located and exact for Jenkins elements
by default, so Jenkins and Iwan joints enter at any ``H``; a joint known
only by its describing function at ``H = 1``), with analytic Jacobians
(:mod:`jointdyn.forced._balance`).

**Odd harmonics.** Every joint law of the package is odd about the
unstressed joint (``f(-u, -y) = -f(u, y)``) and the load has no static
part, so the half-wave symmetric motions ``x(theta + pi) = -x(theta)``,
which have odd harmonics only, are an invariant set of the balance: the
odd-harmonic solution solves the full balance exactly, with every even
harmonic and the constant zero (a test checks this to round-off). The
default ``odd=None`` uses them (half the unknowns). It is not the whole
story where a symmetric solution loses stability to an asymmetric one
(Hill's method, :mod:`jointdyn.forced.stability`, sees that: the odd family
holds every Floquet multiplier, so the point is marked unstable, but the
asymmetric branch is not followed), and it would be wrong for a static
preload or a joint whose loop is not symmetric (none yet); ``odd=False``
keeps all harmonics.

**Continuation** (:func:`~jointdyn.backbone.continuation.arclength`) in
the scaled unknowns ``psi / A`` and ``omega / (omega_hi - omega_lo)``,
from the solution at ``omega_lo`` to ``omega_hi``, through folds (reported
as :class:`~jointdyn.results.forced.TurningPoint`). The amplitude scale
``A`` and the step come from a first pass at one harmonic with the
joints' describing functions (cheap): ``A`` is its peak first-harmonic
amplitude and the step its arclength over `n_points`, so the points
spread over the curve whatever the units, more of them where the
corrector needs smaller steps. The first solution is Newton's from the
stuck linear response, or, if that fails, a homotopy in the load from 1e-3
of it (where the joints are stuck). The last point is put on ``omega_hi``
exactly.

**Corners.** Where a slip onset grazes a reversal of a joint's stretch
(the cusp of a superharmonic resonance, say) the curve can turn by more
than a right angle; the continuation steps past such a corner with one
coordinate fixed (:func:`~jointdyn.backbone.continuation.arclength`) and
counts it (:attr:`~jointdyn.results.forced.ResponseCurve.corners`).

**Stability** of every point: by default the Floquet multipliers of the
exact piecewise-linear variational equation along the balance's orbit
(:mod:`jointdyn.forced.floquet`), for joints with force laws; Hill's
method on the corrector's Jacobian (:mod:`jointdyn.forced.stability`) for
a joint known only by its describing function, or on request. Hill's
method treats the sliders' memory as instantaneous, which misplaces the
growth rates of perturbations at frequencies well above the forcing: on a
six-DOF chain with three joints it marks part of the resonance unstable,
where the exact monodromy (and the joints' passivity) show it is not.

**Large models.** `n_modes` projects the structure on a Ritz basis of its
lowest stuck modes and the static responses to the joint forces and the
loads (:mod:`jointdyn.forced._reduction`); the response is reported for
every DOF of the full model.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.backbone import continuation
from jointdyn.backbone.harmonic import HarmonicBasis
from jointdyn.forced import floquet
from jointdyn.forced import stability as hill
from jointdyn.forced._balance import Balance
from jointdyn.forced._reduction import reduce_structure, ritz_basis
from jointdyn.forcing import HarmonicForce
from jointdyn.results.forced import ForcedResponse, ResponseCurve, TurningPoint
from jointdyn.structure import Structure

AFT_METHODS = ("exact", "sampled")

#: Values of :attr:`HarmonicBalance.stability`.
STABILITY_METHODS = ("auto", "monodromy", "hill", None)

#: Points of the first, one-harmonic pass that sets the scales (:class:`HarmonicBalance`).
SCALE_POINTS = 40

#: Phases per harmonic (times ``2H + 1``, at least 128) on which ``max |x|`` is sampled and refined.
MAXIMUM_SAMPLES = 16


class ForcedResponseError(continuation.ContinuationError):
    """The continuation of a forced response failed (a RuntimeError)."""


@dataclass(frozen=True, kw_only=True)
class HarmonicBalance:
    """Options of the harmonic-balance method (``"hb"``; module docstring).

    Parameters
    ----------
    harmonics : int
        Highest harmonic ``H``, >= 1.
    odd : bool or None
        Odd harmonics only (True), all with the constant (False), or None:
        odd, which is exact for the package's symmetric joints without
        static load (module docstring).
    aft : {"exact", "sampled"}
        Joint forces by the exact event-located AFT (default) or the
        sampled one with `n_samples` phases.
    n_samples : int
        Phases of the sampled AFT, >= 8.
    n_points : int
        Points aimed at per curve, >= 10 (the step is the curve's estimated
        arclength over `n_points`; difficult stretches get more).
    stability : {"auto", "monodromy", "hill"} or None
        How the stability of every point is found: ``"monodromy"``, the
        Floquet multipliers of the exact piecewise-linear variational
        equation (:mod:`jointdyn.forced.floquet`; joints with force laws);
        ``"hill"``, Hill's method on the balance's Jacobian
        (:mod:`jointdyn.forced.stability`; any joint, and the only one for
        a joint known by its describing function); ``"auto"`` (default):
        the monodromy when every joint has a force law, else Hill's; None:
        not computed.
    n_modes : int or None
        Reduce the structure to its lowest `n_modes` stuck modes plus the
        static joint and load responses (None: the full structure).
    tolerance : float
        Newton's convergence on the scaled unknowns (-), > 0.
    max_points : int
        Safety limit of points per curve, >= 10.
    """

    harmonics: int = 7
    odd: bool | None = None
    aft: str = "exact"
    n_samples: int = 256
    n_points: int = 200
    stability: str | None = "auto"
    n_modes: int | None = None
    tolerance: float = 1e-10
    max_points: int = 5000
    name = "hb"

    def __post_init__(self):
        _validate.integer("harmonics", self.harmonics, 1)
        _validate.integer("n_samples", self.n_samples, 8)
        _validate.integer("n_points", self.n_points, 10)
        _validate.integer("max_points", self.max_points, 10)
        if self.n_modes is not None:
            _validate.integer("n_modes", self.n_modes, 1)
        object.__setattr__(self, "tolerance", _validate.positive("tolerance", self.tolerance))
        if self.aft not in AFT_METHODS:
            raise ValueError(f"`aft` must be one of {AFT_METHODS}, got {self.aft!r}")
        if self.odd is not None and not isinstance(self.odd, bool):
            raise TypeError(f"`odd` must be True, False or None, got {self.odd!r}")
        if self.stability not in STABILITY_METHODS:
            raise ValueError(f"`stability` must be one of {STABILITY_METHODS}, got {self.stability!r}")

    def compute(self, structure: Structure, forces: tuple, omega_range: tuple, harmonics=None) -> ForcedResponse:
        """The response to every load of `forces` over `omega_range` (checked by :func:`jointdyn.forced.forced_response`)."""
        start_time = time.perf_counter()
        h = self.harmonics if harmonics is None else _validate.integer("harmonics", harmonics, 1)
        odd = True if self.odd is None else self.odd
        loads = np.array([force.vector(structure.dof_names) for force in forces])
        details = {"odd_harmonics": odd, "aft": self.aft, "n_dof": structure.n_dof}
        solved, basis_vectors = structure, None
        if self.n_modes is not None and self.n_modes < structure.n_dof:
            basis_vectors = ritz_basis(structure, loads, self.n_modes)
            solved = reduce_structure(structure, basis_vectors)
            details["reduction"] = {"n_modes": int(self.n_modes), "size": int(basis_vectors.shape[1])}
        basis = HarmonicBasis(h, odd)
        stability = self.stability
        if stability == "auto":
            stability = "monodromy" if all(joint.elements() is not None for joint in structure.joints) else "hill"
        curves = []
        iterations = 0
        for force, load in zip(forces, loads):
            reduced_load = load if basis_vectors is None else basis_vectors.T @ load
            curve = self._curve(solved, basis, force, reduced_load, omega_range, basis_vectors, stability)
            iterations += curve.iterations
            curves.append(curve)
        return ForcedResponse(method=self.name, harmonics=h, curves=tuple(curves), dof_names=structure.dof_names,
                              orders=basis.orders.copy(), is_sine=basis.is_sine.copy(), stability_method=stability,
                              details=details, iterations=iterations, wall_time_s=time.perf_counter() - start_time)

    # -- one curve -------------------------------------------------------------------------------
    def _curve(self, structure: Structure, basis: HarmonicBasis, force: HarmonicForce, load: np.ndarray,
               omega_range: tuple, basis_vectors, stability) -> ResponseCurve:
        start_time = time.perf_counter()
        lo, hi = omega_range
        width = hi - lo
        stuck = structure.stuck_stiffness()
        stiffness_scale = max(float(np.max(np.abs(np.diag(stuck)))), np.finfo(float).tiny)
        # first pass: one harmonic, describing functions, a guess of the amplitude scale
        first = Balance(structure, HarmonicBasis(1, basis.odd), load, describing=True)
        linear_scale = _linear_peak(first, stuck, lo, hi)
        rough = _Scaled(first, linear_scale, width, stiffness_scale)
        start = _start(first, stuck, lo, rough, self.tolerance)
        branch = _continue(rough, start, lo, hi, 1.0 / SCALE_POINTS, self.tolerance, self.max_points)
        amplitudes = [first_harmonic_amplitude(first.basis, rough.unscale(z)).max() for z in branch.z]
        scale = max(max(amplitudes), np.finfo(float).tiny)
        path = np.column_stack([branch.z * (linear_scale / scale), branch.parameter])
        length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) or 1.0
        iterations = first.evaluations
        # the curve
        balance = Balance(structure, basis, load, self.aft, self.n_samples)
        problem = _Scaled(balance, scale, width, stiffness_scale)
        guess = _embed(first.basis, basis, structure.n_dof, rough.unscale(start))
        try:
            start = continuation.newton(problem, problem.scale(guess), lo / width, self.tolerance, 30).z
        except continuation.ContinuationError:
            start = _start(balance, stuck, lo, problem, self.tolerance)
        rates = []
        if stability == "hill":
            operator = hill.Hill(structure.mass, structure.damping, basis)

            def rate(z, omega, jacobian):
                return hill.growth_rate(operator.exponents(problem.jacobian(jacobian), omega))
        elif stability == "monodromy":
            monodromy = floquet.Monodromy(structure, basis)

            def rate(z, omega, jacobian):
                psi = problem.unscale(z).reshape(basis.n, structure.n_dof)
                return floquet.growth_rate(monodromy.multipliers(psi, omega), omega)

        def observe(z, p, jacobian):
            if stability is not None:
                rates.append(rate(z, p * width, jacobian))

        step = length / self.n_points
        branch = _continue(problem, start, lo, hi, step, self.tolerance, self.max_points, observe)
        z, parameter = branch.z.copy(), branch.parameter.copy()
        # put the last point on the end of the range it passed
        edge = hi if branch.end == "end" else lo
        if branch.end in ("end", "start") and parameter[-1] != edge / width:
            fraction = (edge / width - parameter[-2]) / (parameter[-1] - parameter[-2])
            guess = z[-2] + fraction * (z[-1] - z[-2])
            try:
                solved = continuation.newton(problem, guess, edge / width, self.tolerance, 30)
            except continuation.ContinuationError as error:
                raise ForcedResponseError(f"no steady response found at the end of the range, omega = {edge:.6g} "
                                          f"rad/s: {error}") from None
            z[-1], parameter[-1] = solved.z, edge / width
            if stability is not None:
                rates.pop()
                observe(solved.z, edge / width, solved.jacobian)
        iterations += balance.evaluations
        omega = parameter * width
        coefficients = np.array([problem.unscale(point).reshape(basis.n, structure.n_dof) for point in z])
        if basis_vectors is not None:
            coefficients = coefficients @ basis_vectors.T  # (points, n_b, n_dof of the full model)
        first_h = np.hypot(*(coefficients[:, i] for i in basis.first)).T
        maximum = maximum_displacement(basis, coefficients).T
        growth = np.array(rates) if stability is not None else None
        stable = None if growth is None else np.array([hill.is_stable(r, w) for r, w in zip(growth, omega)])
        turning = tuple(TurningPoint(omega=float(p * width), index=int(i))
                        for i, p in zip(branch.folds, branch.fold_parameters))
        return ResponseCurve(force=force.with_omega(None), omega=omega, first_harmonic=first_h, maximum=maximum,
                             stable=stable, growth_rate=growth, coefficients=coefficients, turning_points=turning,
                             iterations=iterations, wall_time_s=time.perf_counter() - start_time,
                             corners=branch.corners)


class _Scaled:
    """A balance in the unknowns ``psi / A`` and ``omega / W``, the residual over ``A k``: O(1) numbers.

    ``A`` an amplitude (length), ``W`` a frequency span (rad/s), ``k`` a stiffness (force/length).
    """

    def __init__(self, balance: Balance, amplitude: float, width: float, stiffness: float):
        self.balance = balance
        self.amplitude = amplitude
        self.width = width
        self.stiffness = stiffness

    def __call__(self, z, p):
        residual, jacobian, d_omega = self.balance(self.amplitude * z, self.width * p)
        factor = 1.0 / (self.amplitude * self.stiffness)
        return residual * factor, jacobian * (self.amplitude * factor), d_omega * (self.width * factor)

    def scale(self, psi):
        return np.asarray(psi) / self.amplitude

    def unscale(self, z):
        return np.asarray(z) * self.amplitude

    def jacobian(self, scaled_jacobian):
        """``dR/dpsi`` (force/length) from the scaled problem's Jacobian."""
        return scaled_jacobian * self.stiffness


def _linear_peak(balance: Balance, stiffness: np.ndarray, lo: float, hi: float, count: int = 101) -> float:
    """Largest first-harmonic amplitude of the stuck linear response over ``[lo, hi]`` (length), finite."""
    best = 0.0
    for omega in np.linspace(lo, hi, count):
        try:
            psi = balance.linear_guess(float(omega), stiffness)
        except np.linalg.LinAlgError:
            continue
        value = float(first_harmonic_amplitude(balance.basis, psi).max())
        if math.isfinite(value):
            best = max(best, value)
    if best <= 0.0:
        raise ValueError("the stuck linear response is zero or singular over the whole `omega` range")
    return best


def _start(balance: Balance, stiffness, omega: float, problem: _Scaled, tolerance: float) -> np.ndarray:
    """The scaled solution at `omega`: Newton from the stuck linear response, else a homotopy in the load."""
    p = omega / problem.width
    guess = problem.scale(balance.linear_guess(omega, stiffness))
    try:
        return continuation.newton(problem, guess, p, tolerance, 30).z
    except continuation.ContinuationError:
        pass
    homotopy = balance.load_homotopy(omega)

    def scaled(z, s):
        residual, jacobian, d_s = homotopy(problem.unscale(z), s)
        factor = 1.0 / (problem.amplitude * problem.stiffness)
        return residual * factor, jacobian / problem.stiffness, d_s * factor

    small = math.log(1e-3)
    try:
        solutions, _ = continuation.sweep(scaled, 1e-3 * guess, np.linspace(small, 0.0, 31), tolerance)
    except continuation.ContinuationError as error:
        raise ForcedResponseError(f"no steady response found at omega = {omega:.6g} rad/s (Newton from the stuck "
                                  f"linear response and a homotopy in the load both failed: {error})") from None
    return solutions[-1]


def _continue(problem, start, lo, hi, step, tolerance, max_points, observe=None):
    width = problem.width
    try:
        branch = continuation.arclength(problem, start, lo / width, hi / width, step, min_step=step * 1e-6,
                                        max_step=step, max_points=max_points, tolerance=tolerance,
                                        target_iterations=4, observe=observe)
    except continuation.ContinuationError as error:
        exceeded = problem.balance.range_exceeded
        hint = (f"; the response reaches stretch amplitudes beyond {exceeded[1]:.6g}, the top of joint "
                f"{exceeded[0]!r}'s known range (a smaller force, or loops at larger amplitudes)" if exceeded
                else "; more `n_points` or fewer harmonics may pass")
        raise ForcedResponseError(f"the frequency response could not be continued: {error}{hint}") from None
    if branch.end == "max_points":
        last = float(branch.parameter[-1] * width)
        amplitude = float(np.max(np.abs(problem.unscale(branch.z[-1]))))
        raise ForcedResponseError(f"the frequency response did not reach the end of the range in {max_points} points: "
                                  f"it stopped at omega = {last:.6g} rad/s with coefficients up to {amplitude:.3g}; "
                                  f"an undamped resonance there grows without bound (add damping, or a narrower "
                                  f"`omega` range)")
    return branch


def _embed(source: HarmonicBasis, target: HarmonicBasis, n_dof: int, psi: np.ndarray) -> np.ndarray:
    """Coefficients in `source` as coefficients in `target` (shared harmonics copied, others zero)."""
    old = np.asarray(psi).reshape(source.n, n_dof)
    new = np.zeros((target.n, n_dof))
    keys = {(int(p), bool(s)): i for i, (p, s) in enumerate(zip(source.orders, source.is_sine))}
    for i, (p, s) in enumerate(zip(target.orders, target.is_sine)):
        j = keys.get((int(p), bool(s)))
        if j is not None:
            new[i] = old[j]
    return new.ravel()


def first_harmonic_amplitude(basis: HarmonicBasis, psi: np.ndarray) -> np.ndarray:
    """``sqrt(c_1^2 + s_1^2)`` per DOF of harmonic-major coefficients `psi` (length)."""
    shape = np.asarray(psi).reshape(basis.n, -1)
    cosine, sine = basis.first
    return np.hypot(shape[cosine], shape[sine])


def maximum_displacement(basis: HarmonicBasis, coefficients: np.ndarray) -> np.ndarray:
    """``max_theta |x_d(theta)|`` per point and DOF of `coefficients` (shape (n_points, n_b, n_dof)), length.

    Sampled at :data:`MAXIMUM_SAMPLES` ``(2H + 1)`` (at least 128) phases,
    then two Newton steps on ``x_d'(theta) = 0`` from the largest sample
    (kept only if they do not lower it): round-off accurate for a smooth
    extremum. Returns shape (n_points, n_dof).
    """
    count = max(128, MAXIMUM_SAMPLES * (2 * basis.harmonics + 1))
    values = basis.values(2.0 * np.pi * np.arange(count) / count)
    magnitude = np.abs(np.einsum("ki,pid->pkd", values, coefficients))  # (points, count, n_dof)
    best = np.max(magnitude, axis=1)
    theta = 2.0 * np.pi * np.argmax(magnitude, axis=1) / count  # (points, n_dof)
    for _ in range(2):
        slope = np.einsum("pdi,pid->pd", basis.derivatives(theta), coefficients)
        curvature = np.einsum("pdi,pid->pd", basis.second_derivatives(theta), coefficients)
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.where(curvature != 0.0, slope / curvature, 0.0)
        theta = theta - np.clip(step, -np.pi / count, np.pi / count)
    refined = np.abs(np.einsum("pdi,pid->pd", basis.values(theta), coefficients))
    return np.maximum(best, refined)
