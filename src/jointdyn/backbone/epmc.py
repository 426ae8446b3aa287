"""The Extended Periodic Motion Concept (route ``"epmc"``; Krack, Computers & Structures 154, 2015).

A nonlinear mode of a damped structure is not periodic; the EPMC makes it
so by adding the negative mass-proportional damping ``-xi M x'`` that
balances what the structure dissipates::

    M x'' + (C - xi M) x' + K_o x + sum_j b_j f_j(b_j . x) = 0

and seeks the periodic solutions ``x(theta)``, ``theta = omega t``, of given
modal amplitude. The damping ratio of the mode is ``zeta = xi / (2 omega)``.

**Harmonic balance.** ``x = a sum_i psi_i b_i(theta)`` in the odd harmonics
``1, 3, .. H`` (:class:`~jointdyn.backbone.harmonic.HarmonicBasis`; the
joint laws are odd and there is no static load, so the mode is half-wave
symmetric and the even harmonics and the constant vanish; ``odd=False``
keeps them). Unknowns ``psi`` (the shape's Fourier coefficients, per unit
amplitude), ``omega`` and ``xi``; equations: the balance of every harmonic
(:func:`~jointdyn.backbone.harmonic.linear_matrix` plus the joint forces by
the AFT, :mod:`jointdyn.backbone.aft`, divided by ``a``), the amplitude
normalisation and a phase condition::

    psi_c1^T M psi_c1 + psi_s1^T M psi_s1 = 1,      phi^T M psi_s1 = 0

(``phi`` the stuck mode the route starts from). The Jacobian is analytic:
the linear part's, the AFT's ``dF/dq`` (exact for Jenkins elements; from
the describing function's slopes for a joint without a force law, which is
then limited to one harmonic), and ``d/d ln a`` for the continuation.

**Continuation** in ``ln a`` from the stuck mode at a small amplitude,
natural-parameter with the tangent predictor; where the branch turns back
in amplitude the route passes the turn (:func:`_follow`): a short turn (an
S in the backbone, a kink where a slider starts to slip) by
pseudo-arclength through its folds and corners
(:func:`~jointdyn.backbone.tracing.first_passage`; the points are then the
branch's first passage through each amplitude), a long one by continuing
the remaining amplitudes down from the largest, whose point is found from
the one-harmonic mode. Either way a warning names the amplitudes and
``details`` lists them (``"turning_points"``, ``"jumps"``): there the
backbone has several solutions, and the reported one jumps between them.

**Internal resonances.** With ``H >= 3`` a harmonic ``p omega`` of the
mode can meet another mode's frequency, and the branch then turns back
along a tongue on which that harmonic carries the other mode. On the
five-DOF chain of :func:`jointdyn.examples.chain` (mode 1; near ``a = 5.2``
for ``H >= 7``, ``6.35`` at ``H = 3``) the third harmonic meets mode 2
(``3 omega_1 ~ 0.90 ~ omega_2``; on the tongue the third harmonic's shape
is mode 2 to a MAC of 0.99), and the tongue runs back to ``a = 1.5`` at
``H = 3`` and further down at higher ``H``: the route goes on past it from
the top, and the reported ``omega`` jumps by about 1.5 % across the gap.

**Convergence in H.** With ``check=True`` every point is solved again with
``H + 2`` harmonics from the ``H`` solution and the relative changes of
``omega`` and ``zeta`` are reported (:attr:`~jointdyn.results.backbone.Backbone.convergence`);
``harmonics="auto"`` raises ``H`` per point (1, 3, 5, ..) until that change
is at most `tolerance` in both, and reports the smallest such ``H``.

**Dissipated energy** per cycle, the work of the ``xi`` term::

    E_d = xi integral_0^T x'^T M x' dt = pi xi omega a^2 sum_p p^2 (psi_cp^T M psi_cp + psi_sp^T M psi_sp)

which is ``2 pi omega^2 a^2 zeta`` at one harmonic.
"""

from __future__ import annotations

import math
import numbers
import time
import warnings
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.backbone import _common, aft, continuation, tracing
from jointdyn.backbone.harmonic import HarmonicBasis, velocity_operator
from jointdyn.results.backbone import Backbone
from jointdyn.structure import Structure

AFT_METHODS = ("exact", "sampled")

#: Phases on which the extremum of the periodic motion is located (:attr:`Backbone.extremum_shape`).
_EXTREMUM_SAMPLES = 256


@dataclass(frozen=True, kw_only=True)
class EPMC:
    """Options of the EPMC route (``"epmc"``).

    Parameters
    ----------
    harmonics : int or "auto"
        Highest harmonic ``H`` (>= 1; odd harmonics up to it), or ``"auto"``
        (chosen per point for `tolerance`).
    tolerance : float
        ``"auto"``: the largest relative change of ``omega`` and of ``zeta``
        from ``H`` to ``H + 2`` accepted (-), > 0.
    max_harmonics : int
        ``"auto"``: highest ``H`` tried, >= 1; beyond it a warning, and the
        point keeps ``max_harmonics``.
    check : bool
        Report the change from ``H`` to ``H + 2`` at every point (costs a
        second solve per point); always done with ``"auto"``.
    aft : {"exact", "sampled"}
        Joint forces by :func:`~jointdyn.backbone.aft.exact_forces` (default)
        or the classical sampled AFT with `n_samples` phases.
    n_samples : int
        Phases of the sampled AFT, >= 8.
    odd : bool
        Odd harmonics only (default), or all with the constant.
    newton_tolerance : float
        Newton's convergence on the step, relative to ``max(1, |value|)`` (-).
    max_iterations : int
        Newton iterations per point, >= 1.
    """

    harmonics: int | str = 7
    tolerance: float = 1e-4
    max_harmonics: int = 31
    check: bool = True
    aft: str = "exact"
    n_samples: int = 256
    odd: bool = True
    newton_tolerance: float = 1e-11
    max_iterations: int = 30
    name = "epmc"

    def __post_init__(self):
        _check_harmonics("harmonics", self.harmonics)
        object.__setattr__(self, "tolerance", _validate.positive("tolerance", self.tolerance))
        _check_integer("max_harmonics", self.max_harmonics, 1)
        _check_integer("n_samples", self.n_samples, 8)
        _check_integer("max_iterations", self.max_iterations, 1)
        object.__setattr__(self, "newton_tolerance", _validate.positive("newton_tolerance", self.newton_tolerance))
        if self.aft not in AFT_METHODS:
            raise ValueError(f"`aft` must be one of {AFT_METHODS}, got {self.aft!r}")
        for flag in ("check", "odd"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"`{flag}` must be True or False, got {getattr(self, flag)!r}")

    def compute(self, structure: Structure, mode: int, amplitudes: np.ndarray, release=None,
                harmonics=None) -> Backbone:
        """The backbone of `mode` at `amplitudes` (checked by :func:`jointdyn.backbone.backbone`)."""
        harmonics = self.harmonics if harmonics is None else _check_harmonics("harmonics", harmonics)
        start_time = time.perf_counter()
        omega2, shape = _common.stuck_mode(structure, mode, release)
        auto = harmonics == "auto"
        first_h = 1 if auto else int(harmonics)
        problem = _Problem(structure, HarmonicBasis(first_h, self.odd), shape, self)
        start = _common.start_amplitude(structure, shape, float(amplitudes[0]))
        z0 = problem.linear_guess(shape, omega2, structure)
        log_a = np.log(amplitudes)
        solutions, iterations, folds, jumps = _follow(problem, z0, log_a, math.log(start), self.newton_tolerance,
                                                      self.max_iterations, _JumpGuess(problem, structure, shape,
                                                                                      omega2, start, self))
        if folds or jumps:
            parts = []
            if folds:
                parts.append("turns back and forward again at a = " + ", ".join(f"{math.exp(p):.4g}" for p in folds)
                             + " (followed; the points are its first passage)")
            if jumps:
                parts.append("goes far back between a = " + ", ".join(
                    f"{math.exp(low):.4g} and {math.exp(high):.4g}" for low, high in jumps)
                    + " (e.g. an internal resonance with another mode through a higher harmonic; the points above "
                    "are continued down from the largest amplitude)")
            warnings.warn(f"epmc: the branch of mode {mode} at H = {first_h} " + "; it ".join(parts) + ": the "
                          "backbone has several solutions there and the reported one jumps between them "
                          "(details['turning_points'], details['jumps'])", stacklevel=3)
        n_points = amplitudes.size
        used = np.full(n_points, first_h, dtype=int)
        convergence = None
        results = [(problem, z) for z in solutions]
        if auto or self.check:
            compare_h = np.empty(n_points, dtype=int)
            d_omega, d_zeta = np.empty(n_points), np.empty(n_points)
            problems = {first_h: problem}
            for i in range(n_points):
                current, z = problem, solutions[i]
                h = first_h
                while True:
                    higher_h = h + 2
                    if higher_h not in problems:
                        problems[higher_h] = _Problem(structure, HarmonicBasis(higher_h, self.odd), shape, self)
                    higher = problems[higher_h]
                    guess = higher.resize(z, current)
                    solved = continuation.newton(higher, guess, float(log_a[i]), self.newton_tolerance,
                                                 self.max_iterations)
                    iterations += solved.iterations
                    w0, x0 = current.frequency_damping(z)
                    w1, x1 = higher.frequency_damping(solved.z)
                    change_omega = abs(w1 / w0 - 1.0)
                    change_zeta = abs(x1 / x0 - 1.0) if x0 != 0.0 else abs(x1 - x0)
                    if not auto or (change_omega <= self.tolerance and change_zeta <= self.tolerance):
                        break
                    if higher_h + 2 > self.max_harmonics:
                        warnings.warn(f"epmc: at amplitude {amplitudes[i]:.6g} the backbone changes by "
                                      f"{max(change_omega, change_zeta):.2e} from H = {h} to {higher_h}, above the "
                                      f"tolerance {self.tolerance:g}, and max_harmonics = {self.max_harmonics} is "
                                      f"reached; H = {higher_h} is reported", stacklevel=3)
                        current, z, h = higher, solved.z, higher_h
                        break
                    current, z, h = higher, solved.z, higher_h
                results[i] = (current, z)
                used[i] = h
                compare_h[i] = higher_h
                d_omega[i], d_zeta[i] = change_omega, change_zeta
            convergence = {"harmonics": compare_h, "omega": d_omega, "zeta": d_zeta}
        omega = np.empty(n_points)
        zeta = np.empty(n_points)
        energy = np.empty(n_points)
        viscous = np.empty(n_points)
        first = np.empty((structure.n_dof, n_points))
        extremum = np.empty((structure.n_dof, n_points))
        for i, (prob, z) in enumerate(results):
            a = float(amplitudes[i])
            omega[i], zeta[i] = prob.frequency_damping(z)
            energy[i] = prob.dissipated_energy(z, a)
            viscous[i] = prob.viscous_energy(z, a)
            first[:, i] = a * prob.first_harmonic(z)
            extremum[:, i] = prob.extremum(z)
        return Backbone(method=self.name, mode=mode, harmonics=int(used.max()), amplitude=amplitudes, omega=omega,
                        zeta=zeta, dissipated_energy=energy, first_harmonic=first, extremum_shape=extremum,
                        dof_names=structure.dof_names, viscous_energy=viscous, harmonics_used=used,
                        convergence=convergence,
                        details={"aft": self.aft, "odd_harmonics": self.odd,
                                 "harmonics": "auto" if auto else int(harmonics),
                                 "turning_points": [math.exp(p) for p in folds],
                                 "jumps": [[math.exp(low), math.exp(high)] for low, high in jumps]},
                        iterations=iterations, wall_time_s=time.perf_counter() - start_time)


#: Step halvings of the natural continuation in amplitude before the branch is followed by arclength,
#: and Newton iterations per attempt (a converging step takes 3-6).
NATURAL_HALVINGS = 4
NATURAL_ITERATIONS = 12

#: Branch points the arclength continuation may use to pass one turning point, and how far below it (in
#: ``ln a``) the branch may go, before the continuation jumps instead (:func:`_follow`).
TRACE_POINTS = 40
TRACE_DEPTH = math.log(10.0)


def _determinant_sign(jacobian) -> float:
    return float(np.linalg.slogdet(jacobian)[0])


def _follow(problem, z0, targets, start: float, tolerance: float, max_iterations: int, jump_guess=None):
    """The branch at each of the increasing `targets` (``ln a``); its turning points and jumps.

    1. Natural continuation up in ``ln a`` with the tangent predictor (as
       :func:`~jointdyn.backbone.continuation.sweep`).
    2. Where a step fails after :data:`NATURAL_HALVINGS` halvings, or lands
       where the sign of ``det dR/dz`` has changed (across a fold, on a
       piece of the branch that goes back), the branch is followed by
       arclength to the target (:func:`~jointdyn.backbone.tracing.first_passage`),
       within :data:`TRACE_POINTS` points and :data:`TRACE_DEPTH` below the
       fold: a short turn back (an S in the backbone) is passed so, and the
       target's point is the branch's first passage.
    3. A branch that goes further back (an internal-resonance tongue, which
       can run down to vanishing amplitude along another mode) is left: the
       remaining targets are solved from the top, the largest target's
       point by Newton's method from ``jump_guess`` (the one-harmonic mode
       there; at large amplitude the joints slip through most of the cycle
       and the motion is close to it), then natural continuation down to
       the first unsolved target; a failure on the way down jumps again at
       the target it failed at. The points must have the orientation (sign
       of ``det``) of the branch at the start.

    Returns ``(solutions (m, n), Jacobian evaluations, turning points, jumps)``:
    turning points as ``ln a``, jumps as pairs ``(ln a reached, ln a of the next point)``.
    """
    targets = np.asarray(targets, dtype=float).tolist()
    current = continuation.newton(problem, z0, float(start), tolerance, max_iterations)
    total = current.iterations
    sign = _determinant_sign(current.jacobian)
    solutions = np.empty((len(targets), current.z.size))
    folds, jumps = [], []
    p = float(start)
    index = 0
    for index, target in enumerate(targets):
        reached, cost, p = _advance(problem, current, p, target, sign, tolerance, max_iterations)
        total += cost
        if reached is None:
            reached, cost, turns = _trace(problem, current, p, target, tolerance, max_iterations)
            total += cost
            if reached is None:
                break
            folds += turns
            p = target
        current = reached
        solutions[index] = current.z
    else:
        return solutions, total, folds, jumps
    # the rest from the top, down to `index`
    first = index
    gap = p
    index = len(targets) - 1
    current, cost = _jump(problem, targets[index], sign, tolerance, max_iterations, jump_guess, gap)
    total += cost
    solutions[index] = current.z
    p = targets[index]
    for index in range(len(targets) - 2, first - 1, -1):
        reached, cost, p_reached = _advance(problem, current, p, targets[index], sign, tolerance, max_iterations)
        total += cost
        if reached is None:
            jumps.append((targets[index], p_reached))
            reached, cost = _jump(problem, targets[index], sign, tolerance, max_iterations, jump_guess, p_reached)
            total += cost
        current, p = reached, targets[index]
        solutions[index] = current.z
    jumps.append((gap, targets[first]))
    return solutions, total, folds, sorted(jumps)


def _advance(problem, current, p: float, target: float, sign: float, tolerance: float, max_iterations: int):
    """Natural continuation from ``(current, p)`` to `target` (up or down); ``(result or None, cost, p reached)``."""
    total = 0
    while p != target:
        h = target - p
        tangent = current.tangent()
        trial = None
        for _ in range(NATURAL_HALVINGS + 1):
            try:
                trial = continuation.newton(problem, current.z + h * tangent, p + h, tolerance,
                                            min(max_iterations, NATURAL_ITERATIONS))
                total += trial.iterations
                break
            except continuation.ContinuationError:
                h *= 0.5
        if trial is None or _determinant_sign(trial.jacobian) != sign:
            return None, total, p  # across a fold if the sign changed: that point is on the way back
        current = trial
        p = target if h == target - p else p + h
    return current, total, p


def _trace(problem, current, p: float, target: float, tolerance: float, max_iterations: int):
    """Past a short turn back by arclength (:func:`_follow`, step 2); ``(result or None, cost, turning points)``."""
    tangent = current.tangent()
    step = min(0.05, max(1e-3, 0.25 * (target - p) * math.sqrt(1.0 + float(tangent @ tangent))))
    try:
        passage = tracing.first_passage(problem, current.z, p, target, step, tolerance, slope=tangent,
                                        max_points=TRACE_POINTS, lowest=p - TRACE_DEPTH)
        solved = continuation.newton(problem, passage.z, target, tolerance, max_iterations)
    except continuation.ContinuationError:
        return None, 0, []
    return solved, passage.iterations + solved.iterations, list(passage.folds)


def _jump(problem, target: float, sign: float, tolerance: float, max_iterations: int, jump_guess, reached: float):
    """The point at `target` by Newton's method from the one-harmonic mode (:func:`_follow`, step 3)."""
    guess = None if jump_guess is None else jump_guess(target)
    if guess is not None:
        try:
            solved = continuation.newton(problem, guess, target, tolerance, max_iterations)
            if _determinant_sign(solved.jacobian) == sign:
                return solved, solved.iterations
        except continuation.ContinuationError:
            pass
    raise continuation.ContinuationError(
        f"continuation failed between a = {math.exp(reached):.6g} and {math.exp(target):.6g}: the branch turns back "
        f"in amplitude and goes far back, and no point of the same orientation was found at a = "
        f"{math.exp(target):.6g} from the one-harmonic mode; try other amplitudes or fewer harmonics")


def _check_integer(name, value, lowest):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer, got {type(value).__name__} {value!r}")
    if value < lowest:
        raise ValueError(f"`{name}` must be at least {lowest}, got {value}")


def _check_harmonics(name, value):
    if isinstance(value, str):
        if value != "auto":
            raise ValueError(f"`{name}` must be an integer >= 1 or 'auto', got {value!r}")
        return value
    _check_integer(name, value, 1)
    return int(value)


class _JumpGuess:
    """``guess(ln a)``: the one-harmonic EPMC mode at ``ln a`` (continued lazily), as a guess in `problem`'s basis.

    None for a problem at one harmonic (nothing to jump from) or where the
    one-harmonic continuation itself fails.
    """

    def __init__(self, problem, structure, shape, omega2, start, options):
        self.problem = problem
        self.lower = None
        if problem.basis.harmonics > 1:
            self.lower = _Problem(structure, HarmonicBasis(1, problem.basis.odd), shape, options)
            self.z = self.lower.linear_guess(shape, omega2, structure)
            self.p = math.log(start)
            self.options = options

    def __call__(self, target: float):
        if self.lower is None:
            return None
        try:
            solutions, _ = continuation.sweep(self.lower, self.z, [target], self.options.newton_tolerance,
                                              self.options.max_iterations, start=self.p)
        except continuation.ContinuationError:
            return None
        self.z, self.p = solutions[0], target
        return self.problem.resize(self.z, self.lower)


class _Problem:
    """The EPMC's residual and Jacobian at one harmonic basis, in ``z = (psi, omega, xi)`` and ``s = ln a``."""

    def __init__(self, structure: Structure, basis: HarmonicBasis, reference: np.ndarray, options: EPMC):
        self.basis = basis
        self.n_dof = n = structure.n_dof
        self.size = basis.n * n
        self.mass = structure.mass
        self.damping = structure.damping
        velocity = velocity_operator(basis)
        square = np.diag(basis.orders.astype(float) ** 2)
        self.static = np.kron(np.eye(basis.n), structure.stiffness)
        self.inertia = np.kron(square, structure.mass)
        self.viscous = np.kron(velocity, structure.damping)
        self.negative = np.kron(velocity, structure.mass)
        self.ic, self.is_ = basis.first
        self.reference_mass = structure.mass @ reference
        self.joints = []
        for joint, row in zip(structure.joints, structure.connections):
            elements = joint.elements()
            if elements is None and basis.harmonics > 1:
                raise TypeError(f"joint {joint.name!r} ({type(joint).__name__}) has no force law, only a "
                                f"describing function, so the EPMC can use it with harmonics = 1 only")
            dofs = np.flatnonzero(row)
            rows = (np.arange(basis.n)[:, None] * n + dofs[None, :]).ravel()
            self.joints.append((joint, elements, row, dofs, row[dofs], rows))
        self.aft = options.aft
        self.n_samples = options.n_samples
        self.powers = basis.orders.astype(float) ** 2

    def linear_guess(self, shape: np.ndarray, omega2: float, structure: Structure) -> np.ndarray:
        """The stuck mode as a starting point: ``psi_c1 = shape``, ``omega``, ``xi = shape^T C shape``."""
        psi = np.zeros((self.basis.n, self.n_dof))
        psi[self.ic] = shape
        return np.r_[psi.ravel(), math.sqrt(omega2), float(shape @ structure.damping @ shape)]

    def joint_forces(self, joint, elements, q):
        if elements is None:
            return aft.describing_forces(joint, self.basis, q)
        if self.aft == "exact":
            return aft.exact_forces(elements, self.basis, q)
        return aft.sampled_forces(elements, self.basis, q, self.n_samples)

    def __call__(self, z: np.ndarray, s: float):
        size, n_b, n = self.size, self.basis.n, self.n_dof
        a = math.exp(s)
        psi = z[:size]
        omega, xi = z[size], z[size + 1]
        matrix = self.static - omega**2 * self.inertia + omega * (self.viscous - xi * self.negative)
        residual = np.empty(size + 2)
        residual[:size] = matrix @ psi
        jacobian = np.zeros((size + 2, size + 2))
        jacobian[:size, :size] = matrix
        jacobian[:size, size] = (-2.0 * omega * self.inertia + self.viscous - xi * self.negative) @ psi
        jacobian[:size, size + 1] = -omega * (self.negative @ psi)
        d_s = np.zeros(size + 2)
        shape = psi.reshape(n_b, n)
        for joint, elements, row, dofs, b, rows in self.joints:
            q = a * (shape[:, dofs] @ b)
            forces, local = self.joint_forces(joint, elements, q)
            if b.size == 1:  # one DOF (or a joint to ground): no Kronecker products needed
                factor = float(b[0])
                residual[rows] += (factor / a) * forces
                jacobian[np.ix_(rows, rows)] += (factor * factor) * local
                d_s[rows] += (factor / a) * (local @ q - forces)
                continue
            residual[rows] += np.outer(forces, b).ravel() / a
            block = (local[:, None, :, None] * np.outer(b, b)[None, :, None, :]).reshape(rows.size, rows.size)
            jacobian[np.ix_(rows, rows)] += block
            d_s[rows] += np.outer(local @ q - forces, b).ravel() / a
        c1, s1 = shape[self.ic], shape[self.is_]
        mass_c1, mass_s1 = self.mass @ c1, self.mass @ s1
        residual[size] = c1 @ mass_c1 + s1 @ mass_s1 - 1.0
        residual[size + 1] = self.reference_mass @ s1
        jacobian[size, self.ic * n:(self.ic + 1) * n] = 2.0 * mass_c1
        jacobian[size, self.is_ * n:(self.is_ + 1) * n] = 2.0 * mass_s1
        jacobian[size + 1, self.is_ * n:(self.is_ + 1) * n] = self.reference_mass
        return residual, jacobian, d_s

    def resize(self, z: np.ndarray, other: "_Problem") -> np.ndarray:
        """`z` of `other` (another basis) as a starting point in this basis: shared harmonics copied, others 0."""
        mine, theirs = self.basis, other.basis
        psi = np.zeros((mine.n, self.n_dof))
        old = z[:other.size].reshape(theirs.n, self.n_dof)
        keys = {(int(p), bool(sine)): i for i, (p, sine) in enumerate(zip(theirs.orders, theirs.is_sine))}
        for i, (p, sine) in enumerate(zip(mine.orders, mine.is_sine)):
            j = keys.get((int(p), bool(sine)))
            if j is not None:
                psi[i] = old[j]
        return np.r_[psi.ravel(), z[other.size:]]

    def frequency_damping(self, z: np.ndarray) -> tuple[float, float]:
        """``(omega, zeta = xi / (2 omega))``."""
        omega, xi = float(z[self.size]), float(z[self.size + 1])
        return omega, xi / (2.0 * omega)

    def dissipated_energy(self, z: np.ndarray, amplitude: float) -> float:
        """The work of the ``xi`` term per cycle (module docstring)."""
        shape = z[:self.size].reshape(self.basis.n, self.n_dof)
        kinetic = np.einsum("i,id,de,ie->", self.powers, shape, self.mass, shape)
        omega, xi = float(z[self.size]), float(z[self.size + 1])
        return math.pi * xi * omega * amplitude**2 * float(kinetic)

    def viscous_energy(self, z: np.ndarray, amplitude: float) -> float:
        """The viscous damping's work per cycle, ``pi omega a^2 sum_p p^2 (psi_cp^T C psi_cp + psi_sp^T C psi_sp)``."""
        shape = z[:self.size].reshape(self.basis.n, self.n_dof)
        work = np.einsum("i,id,de,ie->", self.powers, shape, self.damping, shape)
        return math.pi * float(z[self.size]) * amplitude**2 * float(work)

    def first_harmonic(self, z: np.ndarray) -> np.ndarray:
        """Per DOF, the amplitude of the first harmonic per unit modal amplitude."""
        shape = z[:self.size].reshape(self.basis.n, self.n_dof)
        return np.hypot(shape[self.ic], shape[self.is_])

    def extremum(self, z: np.ndarray) -> np.ndarray:
        """``x(theta*) / a`` at the phase ``theta*`` of the largest reference modal coordinate ``phi^T M x``."""
        shape = z[:self.size].reshape(self.basis.n, self.n_dof)
        theta = np.linspace(0.0, 2.0 * np.pi, _EXTREMUM_SAMPLES, endpoint=False)
        values = self.basis.values(theta)  # (m, n_b)
        modal = values @ (shape @ self.reference_mass)
        k = int(np.argmax(modal))
        # refine the maximum by a parabola through the neighbours
        left, middle, right = modal[k - 1], modal[k], modal[(k + 1) % theta.size]
        curvature = left - 2.0 * middle + right
        offset = 0.5 * (left - right) / curvature if curvature < 0.0 else 0.0
        best = theta[k] + offset * (theta[1] - theta[0])
        return self.basis.values(best) @ shape
