"""Stepping in the modes of the stuck structure, the sliders as inputs: a reference that scales.

With every joint's series spring kept in the stiffness, the equation of
motion is linear with *one* constant coefficient matrix, and the joints act
only through their slider positions ``y``::

    M x'' + C x' + K_s x = B^T Kd y(t),      K_s = K + B^T Kd B,
    f_j = k_j (b_j @ x - y_j),               |f_j| <= muN_j

(``B`` has rows ``b_j``, ``Kd = diag(k_j)``). ``y`` changes only while a
joint slips. The linear part is propagated exactly in the complex modes of
the stuck system, decomposed once; ``y`` is approximated within each step by
a polynomial, and the joint law is imposed at the step ends. Cost per step:
``O(n_modes * (n_joints + n_signals))``, no factorisation per stick/slip
pattern. :class:`~jointdyn.simulate.exact.Exact` costs one eigen-decomposition
of a ``2 n``-state matrix per new pattern, and the number of patterns grows
with the number of joints.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from jointdyn import _lazy, _validate
from jointdyn.results import EnergyAccount, JointEvent, TimeResponse
from jointdyn.simulate import _common, _phase
from jointdyn.simulate._phase import EPS
from jointdyn.simulate.base import Integrator
from jointdyn.structure import JointElements, Structure

#: Above this condition number (1-norm) of the stuck system's eigenvector
#: matrix (in the balanced coordinates of ``_phase._Mapping``) the modal
#: propagation is not trusted: round-off grows like ``cond * eps``, here
#: up to about 2e-9 relative. A (nearly) defective stuck system: a mode
#: close to critical damping (stiffness-proportional damping of a large
#: model passes through it; 5.5e4 on a 1720-DOF truss) or undamped
#: rigid-body motion that a joint loads.
CONDITION_LIMIT = 1.0e7

#: Default step: the lowest stuck period over this number (see
#: :class:`StuckModal`, *Accuracy*).
DEFAULT_STEPS_PER_PERIOD = 400

#: Default of :attr:`StuckModal.max_steps`.
MAX_STEPS = 10_000_000

_HOLD_DEGREE = {"linear": 1, "cubic": 3}
_TAYLOR_RADIUS = 2.0  # |z| below which phi_k(z) is summed as a series ...
_TAYLOR_TERMS = 32  # ... of at most this many terms (2^32 / 32! < 1e-24)
#: Relative distance to the slip force within which a stuck joint counts as at the limit.
_FORCE_TOLERANCE = 1e-9
_INVERSE_FACTORIAL = np.array([1.0 / math.factorial(k) for k in range(64)])
_SIGMA = np.linspace(0.0, 1.0, 21)[:, None]
#: cubic Hermite basis on 21 points of [0, 1]
_HERMITE = (2 * _SIGMA**3 - 3 * _SIGMA**2 + 1, _SIGMA**3 - 2 * _SIGMA**2 + _SIGMA, -2 * _SIGMA**3 + 3 * _SIGMA**2,
            _SIGMA**3 - _SIGMA**2)
#: largest |z| for which the n-th series term z^n / n! is below 1e-24 (index n; increasing)
_SERIES_RADIUS = np.array([(1e-24 * math.factorial(n)) ** (1.0 / n) if n else 0.0 for n in range(_TAYLOR_TERMS + 1)])


@dataclass(frozen=True)
class StuckModal(Integrator):
    """Fixed steps, exact in the stuck modes, sliders held polynomially (method ``"stuck-modal"``).

    Parameters
    ----------
    dt : float or None
        Step (time), > 0. None: the lowest stuck period divided by
        :data:`DEFAULT_STEPS_PER_PERIOD`. The step used is ``t_end / n`` with
        ``n = ceil(t_end / dt)``; located switches split steps.
    hold : str
        How the slider positions vary within a step: ``"cubic"`` (default,
        Hermite through ``y`` and ``y'`` at both ends; needs
        ``locate_switches``) or ``"linear"`` (first-order hold).
    locate_switches : bool
        True (default): every stick/slip switch is located on the step's
        closed-form solution and the step is split there, so that each
        piece has a fixed stick/slip pattern. False (``"linear"`` hold
        only): the joint law is the return mapping at the step end, switches
        fall at step ends.
    n_modes : int or None
        None (default): all modes (the linear part is exact). An int: a
        reduced basis of the lowest `n_modes` stuck modes, the static
        responses to unit joint forces (``K_s^-1 b_j``) and the release
        shape ``x0``, mass-orthonormalised (Galerkin projection; see *Notes*).
    max_steps : int
        Bound on the number of steps ``ceil(t_end / dt)`` (-, located
        switches not counted); a run that needs more is refused before it
        starts (``ValueError`` naming this option; CLI ``--max-steps``).
        Default :data:`MAX_STEPS`.
    batched : bool
        True (default, with `locate_switches`): steps in which every joint
        stays stuck are computed in blocks (see *Notes*, **Stuck blocks**).
        False: every step on its own (the reference of the blocks; the same
        result to round-off).

    Notes
    -----
    **Propagation.** In balanced state coordinates (``_phase._Mapping``)
    ``z' = A z + G y`` with ``A = W diag(lambda) W^-1`` decomposed once; the
    modal state ``q = W^-1 z`` obeys ``q' = lambda q + H y``, ``H = W^-1 G``.
    With ``y(tau) = sum_k a_k tau^k / k!`` on a step starting at ``tau = 0``::

        q(tau) = phi_0(lambda tau) q(0) + sum_k tau^(k+1) phi_(k+1)(lambda tau) H a_k

    with ``phi_0(z) = e^z``, ``phi_(k+1)(z) = (phi_k(z) - 1/k!) / z``
    (series for small ``|z|``). Only one of each complex-conjugate pair of
    modes is kept (real signals are ``2 Re`` of its part). So the linear
    structure is propagated exactly for the held ``y``; the step is limited
    by how well the held ``y`` follows the true slider motion, not by the
    highest mode.

    **Joint law.** With `locate_switches` every piece has a fixed pattern:
    a stuck joint keeps ``y_j``; a slipping joint (direction ``s_j``) obeys
    ``y_j = b_j @ x - s_j muN_j / k_j``, imposed at the step end (and, with
    the cubic hold, ``y_j' = b_j @ x'`` too; ``y_j'`` at the start is the
    stretch rate). That is a linear system in the slipping joints' unknown
    coefficients only. After each step the switch functions are checked
    (stuck: ``muN_j - |f_j|``, slipping: ``s_j b_j @ x'``, at the ends and,
    where the derivative changes sign, at the interior extremum); the
    earliest switch is located on the step's closed form (safeguarded
    Newton) and the step is cut there: the closed form holds up to the
    switch because the pattern does, and the switch function is zero at the
    cut. The held sliders of the slipping joints are then put back on the
    slip condition (a jump of the size of the hold error). Classification
    at a switch: a joint at its slip force slips if ``s_j b_j @ x' > 0``
    (or, if that is round-off, ``s_j b_j @ x'' > 0``); in this formulation
    ``x'`` and ``x''`` are continuous (the forces are), so the test does not
    depend on the pattern being chosen, and a joint whose every test is
    round-off (a release from static equilibrium, where the stretch of a
    joint far from the load starts like ``t^(2k)``) keeps its state until
    its force clearly passes the limit.
    Without `locate_switches` the step end is the return mapping
    ``y_j = b_j @ x - clip(k_j (b_j @ x - y_j,old), -muN_j, muN_j) / k_j``
    with ``x`` depending on the new ``y`` through the linear hold: a
    piecewise-linear system in ``n_joints`` unknowns, solved by active-set
    (semismooth) Newton.

    **Accuracy.** The only approximation (full basis) is the held ``y``
    during slip. Measured global orders (extrema, fitted slopes of the error
    against ``dt``): 4.0 for the located cubic hold, 2.0 for the located
    linear hold and for the return mapping (tests). The error is set by how
    well the steps resolve the joints' stretch motion, not by the lowest
    period: over 20 first-mode periods with ``dt = T1 / 400`` (the default)
    the extrema agreed with the exact method to 2e-11 (single DOF, Fig. 2),
    5e-10 (the two-DOF example), 6e-7 (chain of 30 DOF, 5 joints) and 2e-6
    (50 DOF, 10 joints) of ``max |x0|``; the first mode's extrema to 8e-6
    (100 DOF, 20 joints) and, by self-convergence, 2e-5 on the default
    truss. Long chains, whose joints chatter at high frequencies, need finer
    steps for the extrema of every DOF. Halving ``dt`` should reduce the error 16-fold; if
    it does not, the steps do not resolve the joint motion. A switch
    function that changes sign twice within one step with no interior
    extremum of the right kind is missed.

    **Extrema** (per DOF and per given mode): sign changes of the velocity
    between step ends, and local minima of ``|v|`` within a step (its
    derivative changes sign), located by safeguarded Newton on the step's
    closed form. Oscillations faster than the step are not resolved (their
    extrema are missed), unlike :class:`~jointdyn.simulate.exact.Exact`,
    which samples at the highest frequency. Time history at `output_times`:
    the closed form.

    **Energy.** Friction ``sum_j muN_j |y_j increment|``. Viscous, exact for
    the propagated motion, from the power balance of the stuck system,
    ``integral v^T C v = -[0.5 x^T K_s x + 0.5 v^T M v] + integral (b @ v)^T
    Kd y``, the last integral in closed form per step (moments of ``q`` are
    ``phi`` functions too). So the residual ``initial - remaining -
    viscous - friction`` equals ``integral f^T y' dt - sum muN |dy|``: the
    error of the held joint law, which vanishes with the step at the
    method's order (only round-off when nothing slips).

    **Reduced basis** (`n_modes`). The basis reproduces the static response
    to any joint forces and the release shape, so statics, the release state
    and the rest position are exact; the dynamics is that of the lowest
    `n_modes` modes (plus the quasi-static response of the others to the
    joint forces). The linear part is then no longer exact; measure its
    error against the full basis.

    **Stuck blocks.** While every joint is stuck the sliders are constant,
    ``q' = lambda q + H y`` has the closed form
    ``q(t) = q* + exp(lambda t) (q(0) - q*)``, ``q* = -H y / lambda``, and a
    block of grid steps is evaluated at once. Each step of the block is
    checked as a single step would be (no joint force over or at its
    limit at the step end, no interior maximum of a switch function that
    may reach zero); the block ends before the first step that fails, and
    that step is taken on its own. Extrema and history of the block are
    located on the same closed form (vectorised safeguarded Newton).

    **Stopping, rest position.** As :class:`~jointdyn.simulate.rk4.RK4`:
    ``rest_position`` is the all-stuck equilibrium if nothing slips in the
    last step and the energy certificate of
    :class:`~jointdyn.simulate._phase.StuckEquilibrium` holds at `t_end`.

    **Decoupled motion.** Directions that no stiffness, damper or joint acts
    on (undamped rigid-body modes of a free structure) keep their initial
    value and are removed first, as in the exact method (under a load they
    move as ``a (1 - cos(omega t))``).

    **Harmonic forcing** (``force`` of :func:`~jointdyn.simulate.simulate`).
    The stuck system is linear with one coefficient matrix, so under
    ``F cos(omega t)`` the motion is ``x = Re(X e^{i omega t}) + x~`` with
    ``X = (K_s - omega^2 M + i omega C)^-1 F`` (once, refused if ``omega``
    is an undamped stuck frequency) and ``x~`` the unforced stuck-modal
    motion with the sliders as inputs, started from the state minus the
    particular one: every closed form above (steps, stuck blocks
    ``q* + exp(lambda t) (q0 - q*)``, switches, extrema, history) holds for
    ``x~``, and the joint law, the switch functions and the signals see
    ``x``. Energy: the power balance above gains the load's work
    ``W = integral F^T v cos(omega t) dt``, in closed form per step
    (``integral e^{+-i omega s} q~(s) ds`` from the mode's equation by
    parts, ``(e^{c tau} q~(tau) - q~(0) - integral e^{c s} u(s) ds) / (lambda + c)``,
    or 16-point Gauss-Legendre where ``|lambda + c| tau < 0.5``, both
    accurate to round-off for steps below the forcing period); the residual
    is still the held joint law's error. The default step is also at most
    the forcing period over :data:`DEFAULT_STEPS_PER_PERIOD`; a reduced
    basis also spans the static response ``K_s^-1 F``; ``rest_position``
    is None.

    ``result.diagnostics``: ``dt`` (time), ``n_modes`` (complex modes kept),
    ``n_located`` (switches located), ``condition`` (eigenvector matrix).
    """

    dt: float | None = None
    hold: str = "cubic"
    locate_switches: bool = True
    n_modes: int | None = None
    max_steps: int = MAX_STEPS
    batched: bool = True

    name: ClassVar[str] = "stuck-modal"

    def __post_init__(self):
        if self.dt is not None:
            object.__setattr__(self, "dt", _validate.positive("dt", self.dt))
        if not isinstance(self.hold, str):
            raise TypeError(f"`hold` must be a string, got {type(self.hold).__name__}")
        if self.hold not in _HOLD_DEGREE:
            raise ValueError(f"`hold` must be one of {sorted(_HOLD_DEGREE)}, got {self.hold!r}")
        if not isinstance(self.locate_switches, bool):
            raise TypeError(f"`locate_switches` must be True or False, got {self.locate_switches!r}")
        if self.hold == "cubic" and not self.locate_switches:
            raise ValueError("`hold` 'cubic' needs `locate_switches` True (use hold='linear' for the return mapping)")
        if self.n_modes is not None:
            if isinstance(self.n_modes, bool) or not isinstance(self.n_modes, (int, np.integer)):
                raise TypeError(f"`n_modes` must be an int or None, got {self.n_modes!r}")
            if self.n_modes < 1:
                raise ValueError(f"`n_modes` must be at least 1, got {self.n_modes}")
            object.__setattr__(self, "n_modes", int(self.n_modes))
        _validate.integer("max_steps", self.max_steps, 1)
        if not isinstance(self.batched, bool):
            raise TypeError(f"`batched` must be True or False, got {self.batched!r}")

    def default_dt(self, structure, force=None) -> float:
        """The lowest stuck period of `structure` over :data:`DEFAULT_STEPS_PER_PERIOD` (time).

        With a harmonic load `force` (:class:`~jointdyn.simulate._common.HarmonicLoad`),
        at most its period over :data:`DEFAULT_STEPS_PER_PERIOD`.
        """
        stuck = structure.stuck_stiffness()
        squares = _lazy.linalg().eigvalsh(stuck, structure.mass)
        positive = squares[squares > 1e-12 * max(float(np.max(squares)), 0.0)]
        if positive.size:
            dt = 2.0 * math.pi / math.sqrt(float(positive[0])) / DEFAULT_STEPS_PER_PERIOD
        else:
            rates = np.abs(_lazy.linalg().eigvals(structure.damping, structure.mass))
            rate = float(np.max(rates))
            dt = 1.0 / (DEFAULT_STEPS_PER_PERIOD * rate) if rate > 0 else math.inf
        if force is not None:
            dt = min(dt, 2.0 * math.pi / force.omega / DEFAULT_STEPS_PER_PERIOD)
        return dt

    def integrate(self, model, t_end: float, recording, progress=None, force=None) -> TimeResponse:
        """Integrate `model` from release to `t_end` (see :class:`~jointdyn.simulate.base.Integrator`)."""
        start_clock = time.perf_counter()  # the decomposition counts in the wall time
        dt = self.dt if self.dt is not None else self.default_dt(model.structure, force)
        if math.isfinite(dt) and t_end / dt > self.max_steps:
            raise ValueError(
                f"stuck-modal: t_end / dt = {t_end:.6g} / {dt:.6g} = {t_end / dt:.3g} steps, more than max_steps = "
                f"{self.max_steps}; raise `max_steps` on the method (CLI --max-steps), use a larger `dt` or a "
                f"shorter `t_end`"
            )
        run = _StuckModalRun(self, model, t_end, recording, force)
        run.progress = _common.Progress(progress, max(1, int(math.ceil(t_end / dt))) if math.isfinite(dt) else 1000)
        return run.run(start_clock)


# --------------------------------------------------------------------------
# phi functions
# --------------------------------------------------------------------------
def phi_functions(z, order: int) -> np.ndarray:
    """``phi_0(z)`` to ``phi_order(z)``, shape ``(order + 1,) + z.shape`` (complex).

    ``phi_0(z) = exp(z)``, ``phi_k(z) = sum_j z^j / (j + k)!``, so that
    ``tau^k phi_k(lambda tau) = integral_0^tau e^(lambda (tau - s)) s^(k-1) / (k-1)! ds``.
    For ``|z| < 2`` the highest order is summed as a series and the others
    follow by the stable downward recurrence ``phi_k = z phi_(k+1) + 1/k!``
    (``phi_0 = exp(z)`` directly);
    otherwise the upward recurrence ``phi_(k+1) = (phi_k - 1/k!) / z``
    (its error grows by at most ``order! / 2^order``, 40 for ``order = 7``, at ``|z| = 2``).
    """
    z = np.asarray(z, dtype=complex)
    out = np.empty((order + 1,) + z.shape, dtype=complex)
    small = np.abs(z) < _TAYLOR_RADIUS
    every_small = bool(np.all(small))
    if not every_small:
        large = ~small
        zl = z[large]
        current = np.exp(zl)
        out[0][large] = current
        for k in range(order):
            current = (current - _INVERSE_FACTORIAL[k]) / zl
            out[k + 1][large] = current
    if every_small or np.any(small):
        zs = z if every_small else z[small]
        radius = float(np.max(np.abs(zs))) if zs.size else 0.0
        terms = max(int(np.searchsorted(_SERIES_RADIUS, radius)), 1)  # radius^terms / terms! < 1e-24
        top = np.full(zs.shape, _INVERSE_FACTORIAL[order + terms], dtype=complex)
        for j in range(terms - 1, -1, -1):
            top = top * zs + _INVERSE_FACTORIAL[order + j]
        current = top
        if every_small:
            out[order] = top
            for k in range(order - 1, 0, -1):
                current = zs * current + _INVERSE_FACTORIAL[k]
                out[k] = current
            out[0] = np.exp(zs)
        else:
            out[order][small] = top
            for k in range(order - 1, 0, -1):
                current = zs * current + _INVERSE_FACTORIAL[k]
                out[k][small] = current
            out[0][small] = np.exp(zs)
    return out


# --------------------------------------------------------------------------
# coordinates
# --------------------------------------------------------------------------
def _reduced_basis(structure: Structure, x0, n_modes: int, load=None):
    """Lowest `n_modes` stuck modes, static joint responses and `x0` (and ``K_s^-1 F``), mass-orthonormal (columns).

    The static responses ``K_s^-1 b_j`` make the basis reproduce the static
    response to any joint forces exactly (the Galerkin solution of a
    positive definite problem whose solution lies in the subspace), so the
    release state, the slider equilibria and the rest position are those of
    the full model; with a harmonic `load`, its static response
    ``K_s^-1 F`` is kept as well.
    """
    n = structure.n_dof
    stiffness = structure.stuck_stiffness()
    mass = structure.mass
    _, shapes = _lazy.linalg().eigh(stiffness, mass, subset_by_index=[0, min(n_modes, n) - 1])
    try:
        factor = _lazy.linalg().cho_factor(stiffness)
    except np.linalg.LinAlgError:
        raise ValueError("`n_modes` needs a positive definite stuck stiffness (a supported structure)") from None
    static = _lazy.linalg().cho_solve(factor, structure.connections.reshape(-1, n).T)
    if load is not None:
        static = np.column_stack([static, _lazy.linalg().cho_solve(factor, load.vector)])
    columns = np.column_stack([shapes, static, np.asarray(x0, dtype=float)])
    norms = np.linalg.norm(columns, axis=0)
    columns = columns[:, norms > 0.0] / norms[norms > 0.0]
    # with L^T columns = U S V^T, columns V S^-1 is mass-orthonormal; drop dependent directions
    _, singular, vt = np.linalg.svd(np.linalg.cholesky(mass).T @ columns, full_matrices=False)
    keep = singular > 1e-10 * singular[0]
    return columns @ (vt[keep].T / singular[keep])


class _StuckModes:
    """The stuck system in complex modal coordinates (one of each conjugate pair).

    Attributes
    ----------
    lam : ndarray (m,)
        Kept eigenvalues (1/time).
    input : ndarray (m, n_joints)
        ``H``: modal forcing per unit slider displacement.
    to_internal : ndarray (n, m)
        ``x = Re(to_internal @ q)`` in internal coordinates (factor 2 of the
        conjugate pairs included).
    """

    def __init__(self, structure: Structure, joints: JointElements):
        n = structure.n_dof
        stiffness = structure.stuck_stiffness()
        mapping = _phase._Mapping(np.linalg.cholesky(structure.mass), structure.damping, stiffness)
        self.mapping = mapping
        a = mapping.state_matrix()
        lam, vectors = np.linalg.eig(a)
        inverse = np.linalg.inv(vectors)
        # 1-norm condition number from the inverse (an SVD would cost more than the eig)
        condition = float(np.linalg.norm(vectors, 1) * np.linalg.norm(inverse, 1)) if a.size else 1.0
        if not np.isfinite(condition) or condition > CONDITION_LIMIT:
            raise ValueError(
                f"stuck-modal integration: the all-stuck system is (nearly) defective (eigenvector condition "
                f"number {condition:.3g} > {CONDITION_LIMIT:g}: a critically damped mode, or rigid-body motion "
                f"that a joint loads without damping); use method='exact'"
            )
        self.condition = condition
        #: highest undamped stuck frequency (rad/time), the scale of round-off thresholds
        self.omega_max = math.sqrt(float(np.max(mapping.omega_squared, initial=0.0)))
        keep = lam.imag >= 0.0  # LAPACK returns exact conjugate pairs and exactly real eigenvalues
        weight = np.where(lam[keep].imag > 0.0, 2.0, 1.0)
        self.lam = lam[keep]
        displacement_part = mapping.to_physical @ vectors[:n, keep]
        self.to_internal = displacement_part * weight[None, :]
        joint_load = joints.connections.T * joints.stiffness[None, :]  # B^T Kd, (n, n_joints)
        forcing = np.vstack([np.zeros((n, joints.n_elements)), (mapping.to_physical.T @ joint_load) / mapping.scale[:, None]])
        self.input = (inverse @ forcing)[keep]
        self._inverse = inverse[keep]
        self.m = int(np.count_nonzero(keep))
        self.max_rate = float(np.max(np.abs(lam))) if lam.size else 0.0

    def state(self, displacement, velocity) -> np.ndarray:
        """Modal state (kept part) of internal displacement and velocity."""
        return self._inverse @ self.mapping.state(displacement, velocity)


@dataclass
class _Coefficients:
    """Step functions of one step length ``tau``, per kept mode (complex).

    ``gamma[k] = tau^(k+1) phi_(k+1)(lambda tau)`` (response at ``tau`` to
    the input ``tau^k / k!``), ``moment_free[r] = tau^(r+1) phi_(r+1)``,
    ``moment_forced[r][k] = tau^(r+k+2) phi_(r+k+2)`` (the convolutions
    ``(u_r * q)(tau)`` of the free and forced parts, ``u_r = tau^r / r!``).
    """

    tau: float
    exp: np.ndarray
    gamma: np.ndarray
    moment_free: np.ndarray
    moment_forced: np.ndarray
    blocks: dict | None = None


def _gauss_legendre():
    """16-point Gauss-Legendre nodes and weights on [-1, 1] (computed once)."""
    cache = _gauss_legendre.__dict__
    if "rule" not in cache:
        cache["rule"] = np.polynomial.legendre.leggauss(16)
    return cache["rule"]


# --------------------------------------------------------------------------
# roots on a step
# --------------------------------------------------------------------------
def _hermite_guess(f0, f1, d0, d1, width):
    """First sign change of the cubic Hermite interpolant (ends ``f``, slopes ``d``) on ``[0, width]``.

    A starting point for Newton's method (linear interpolation between the
    21 sample points; the middle where the interpolant does not change sign).
    """
    h00, h10, h01, h11 = _HERMITE
    values = h00 * f0 + h10 * (d0 * width) + h01 * f1 + h11 * (d1 * width)  # (21, k)
    change = np.signbit(values[1:]) != np.signbit(values[:-1])
    first = np.argmax(change, axis=0)
    k = np.arange(values.shape[1])
    a, b = values[first, k], values[first + 1, k]
    with np.errstate(divide="ignore", invalid="ignore"):
        fraction = np.where(a != b, a / (a - b), 0.5)
    sigma = (first + np.clip(fraction, 0.0, 1.0)) / (values.shape[0] - 1)
    return np.where(np.any(change, axis=0), sigma, 0.5) * width


def _newton_bracketed(evaluate, lo, hi, f_lo, f_hi, guess, xtol, ftol=0.0, max_iter=100, brackets=False):
    """Roots of ``f`` in brackets ``[lo, hi]`` (``f_lo * f_hi <= 0``), Newton from `guess`, bisection as safeguard.

    ``evaluate(t, index) -> (f, f')`` for the brackets `index`; a zero end
    value is the root. Like :func:`~jointdyn.simulate._phase.refine_roots`
    (a Newton step is taken only if it stays in the bracket and at least
    halves the previous step), but started from a guess: a step's Hermite
    interpolant usually puts it within a few digits of the root. An
    iterate with ``|f| <= ftol`` (round-off level) is taken as the root. With
    `brackets`, also returns the final brackets ``(root, lo, hi)`` (after
    `max_iter` evaluations at most).
    """
    lo = np.array(lo, dtype=float)
    hi = np.array(hi, dtype=float)
    f_lo = np.array(f_lo, dtype=float)
    f_hi = np.asarray(f_hi, dtype=float)
    x = np.clip(np.where(np.isfinite(guess), guess, 0.5 * (lo + hi)), lo, hi)
    xtol = np.broadcast_to(np.asarray(xtol, dtype=float), lo.shape)
    ftol = np.broadcast_to(np.asarray(ftol, dtype=float), lo.shape)
    root = np.where(f_lo == 0.0, lo, np.where(f_hi == 0.0, hi, x))
    step_old = hi - lo
    index = np.flatnonzero((f_lo != 0.0) & (f_hi != 0.0))
    lo[f_lo == 0.0] = hi[f_lo == 0.0] = lo[f_lo == 0.0]
    lo[f_hi == 0.0] = hi[f_hi == 0.0] = hi[f_hi == 0.0]
    for _ in range(max_iter):
        if index.size == 0:
            break
        f, df = evaluate(x[index], index)
        xi, lo_i, hi_i = x[index], lo[index], hi[index]
        same = np.signbit(f) == np.signbit(f_lo[index])
        lo_i = np.where(same, xi, lo_i)
        hi_i = np.where(same, hi_i, xi)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = xi - f / df
        inside = np.isfinite(newton) & (newton > lo_i) & (newton < hi_i)
        fast = np.abs(newton - xi) <= 0.5 * step_old[index]
        new = np.where(inside & fast, newton, 0.5 * (lo_i + hi_i))
        small = np.abs(f) <= ftol[index]
        done = small | (inside & (np.abs(newton - xi) <= xtol[index])) | (hi_i - lo_i <= xtol[index])
        step_old[index] = np.abs(new - xi)
        lo[index], hi[index] = lo_i, hi_i
        root[index] = np.where(small, xi, new)
        x[index] = new
        finished = index[done]
        lo[finished] = np.minimum(lo[finished], root[finished])
        hi[finished] = np.maximum(hi[finished], root[finished])
        index = index[~done]
    if brackets:
        return root, lo, hi
    return root


# --------------------------------------------------------------------------
# one run
# --------------------------------------------------------------------------
class _Segment:
    """Closed form of one (sub)step from phase-local time 0 to `tau`.

    ``q(t) = phi_0(lambda t) q0 + sum_k t^(k+1) phi_(k+1)(lambda t) g_k``
    with ``g_k = H a_k`` and the held sliders ``y(t) = sum_k a_k t^k / k!``;
    ``q1 = q(tau)``, ``u1 = H y(tau)``.
    """

    __slots__ = ("t0", "tau", "q0", "g", "a", "q1", "u1")

    def __init__(self, tau, q0, g, a, q1):
        self.t0 = 0.0
        self.tau = tau
        self.q0, self.g, self.a, self.q1 = q0, g, a, q1
        self.u1 = self.input_at(tau)

    def input_at(self, t, derivative: int = 0):
        """``H y^(derivative)(t)`` (modal input), `t` scalar."""
        out = np.zeros_like(self.q0)
        for k in range(derivative, self.g.shape[0]):
            out = out + self.g[k] * (t ** (k - derivative) * _INVERSE_FACTORIAL[k - derivative])
        return out


class _StuckModalRun(_common.Run):
    """One integration: coordinates, modal system, stepping and collected output."""

    def __init__(self, method: StuckModal, model, t_end, recording: _common.Recording, force=None):
        super().__init__(method, model, t_end, recording)
        self.progress = _common.Progress(None, 1)
        coordinates = _common.decouple(self.original, model.initial_displacement, force)
        self.coordinates = coordinates
        #: the physical load (None: free motion) and the load in the run's coordinates
        self.force = force
        load = coordinates.load
        basis, offset, structure, eta0 = coordinates.basis, coordinates.offset, coordinates.structure, coordinates.x0
        if method.n_modes is not None and method.n_modes + structure.n_joints + 1 < structure.n_dof:
            inner = _common.project(structure, _reduced_basis(structure, eta0, method.n_modes, load), eta0)
            offset = offset + basis @ inner.offset
            basis = basis @ inner.basis
            structure, eta0 = inner.structure, inner.x0
            if load is not None:
                load = load.projected(inner.basis)
        self.load = load
        self.basis, self.offset, self.structure, self.x0 = basis, offset, structure, eta0
        self.joints = structure.joint_elements()
        self.nj = self.joints.n_elements
        self.degree = _HOLD_DEGREE[method.hold]
        self.locate = method.locate_switches
        self.system = _StuckModes(structure, self.joints)
        modal = self.system
        physical_rows = recording.signal_rows(self.original.mass)
        self.n_signals = physical_rows.shape[0]
        self.signal_rows = (physical_rows @ basis) @ modal.to_internal  # (n_signals, m)
        self.signal_offset = physical_rows @ offset
        #: rows giving every DOF (time history only)
        self.dof_rows = basis @ modal.to_internal if recording.times is not None else None
        self.stretch_rows = self.joints.connections @ modal.to_internal  # (n_joints, m)
        self.all_rows = np.vstack([self.stretch_rows, self.signal_rows])
        self.all_rows_split = np.hstack([self.all_rows.real, -self.all_rows.imag])  # Re(R z) = [Re R, -Im R] [Re z; Im z]
        self.stiffness_stuck = structure.stuck_stiffness()
        self.omega_ref = modal.omega_max or (modal.max_rate or 1.0)
        self.x_ref = float(np.max(np.abs(model.initial_displacement), initial=0.0)) or 1.0
        if load is not None:
            self._add_harmonic(physical_rows, basis, model)
        self.signal_noise = 1e3 * EPS * self.omega_ref * self.x_ref * np.sum(np.abs(physical_rows), axis=1)
        #: round-off level of the stretch rates (length/time)
        self.rate_tolerance = 1e3 * EPS * self.omega_ref * self.x_ref * np.sum(np.abs(self.joints.connections), axis=1)

    def _add_harmonic(self, physical_rows, basis, model) -> None:
        """The particular solution ``Re(X e^{i omega t})`` of the stuck system and its parts in every row."""
        structure, load = self.structure, self.load
        mass_factor = np.linalg.cholesky(structure.mass)
        amplitude = _phase.particular_amplitude(mass_factor, structure.damping, self.stiffness_stuck, load.vector,
                                                load.omega, "the all-stuck structure")
        self.harmonic_x = amplitude  # X, internal coordinates
        rigid = self.coordinates.rigid
        rigid_rows = physical_rows @ rigid if rigid is not None else np.zeros(physical_rows.shape[0])
        self.signal_offset = self.signal_offset + rigid_rows  # x_r = a - a cos(omega t)
        self.stretch_harmonic = self.joints.connections @ amplitude
        self.signal_harmonic = (physical_rows @ basis) @ amplitude - rigid_rows
        self.all_harmonic = np.concatenate([self.stretch_harmonic, self.signal_harmonic])
        #: F^T v~ = Re(load_modal @ q~) for the load's work
        self.load_modal = (load.vector @ self.system.to_internal) * self.system.lam
        a = 1j * load.omega * amplitude
        self._fa = complex(load.vector @ a)  # F^T a, a = i omega X
        scale = max(float(np.max(np.abs(amplitude), initial=0.0)),
                    float(np.max(np.abs(rigid), initial=0.0)) if rigid is not None else 0.0)
        self.x_ref = max(float(np.max(np.abs(model.initial_displacement), initial=0.0)), scale) or 1.0

    def _harmonic(self, amplitudes, t, order: int):
        """``Re(amplitudes (i omega)^order e^{i omega t})``; `amplitudes` (k,) with `t` scalar or (k,)."""
        omega = self.load.omega
        return np.real(amplitudes * ((1j * omega) ** order * np.exp(1j * omega * np.asarray(t, dtype=float))))

    def _harmonic_columns(self, amplitudes, times, orders):
        """``[Re(amplitudes (i omega)^d e^{i omega t_j})]`` for each order d: arrays (k, len(times))."""
        omega = self.load.omega
        rotation = amplitudes[:, None] * np.exp(1j * omega * np.asarray(times, dtype=float))[None, :]
        return [np.real((1j * omega) ** d * rotation) for d in orders]

    def _harmonic_state(self, t):
        """The particular solution's internal ``(x, v)`` at times `t` (scalar or (k,)): (n,) or (n, k)."""
        omega = self.load.omega
        rotation = np.multiply.outer(self.harmonic_x, np.exp(1j * omega * np.asarray(t, dtype=float)))
        return np.real(rotation), np.real(1j * omega * rotation)

    def _particular_work(self, t0, tau) -> float:
        """``integral_t0^(t0+tau) F^T v_p cos(omega t) dt`` (energy), ``v_p = Re(a e^{i omega t})``.

        ``0.5 Re(F^T a) tau + 0.5 Re(e^{2 i omega t0} F^T a phi(2 i omega, tau))``.
        """
        omega = self.load.omega
        twice = 2j * omega
        phi2 = np.expm1(twice * tau) / twice
        return 0.5 * self._fa.real * tau + 0.5 * float(np.real(np.exp(twice * t0) * self._fa * phi2))

    def _load_work(self, seg: "_Segment") -> float:
        """``integral F^T v cos(omega t) dt`` over the segment (energy), closed form (see :class:`StuckModal`).

        For each mode and ``c = +- i omega``,
        ``I(c) = integral_0^tau e^{c s} q~(s) ds = (e^{c tau} q~(tau) - q~(0) - U(c)) / (lambda + c)``
        with ``U(c) = sum_k g_k e^{c tau} tau^(k+1) phi_(k+1)(-c tau)`` (the input's
        moment); modes with ``|lambda + c| tau < 0.5`` by Gauss-Legendre on the
        closed form instead. Then ``W~ = 0.5 Re(sum_i r_i (e^{i omega t0} I_i(i omega)
        + e^{-i omega t0} I_i(-i omega)))``, ``r = lambda o (F^T to_internal)``.
        """
        omega = self.load.omega
        lam = self.system.lam
        tau = seg.tau
        p = seg.g.shape[0] - 1
        total = 0.0
        nodes = weights = values = None
        both = phi_functions(np.array([-1j * omega * tau, 1j * omega * tau]), p + 1)
        for which, c in enumerate((1j * omega, -1j * omega)):
            ph = both[:, which]
            ect = np.exp(c * tau)
            moment = sum(seg.g[k] * (ect * tau ** (k + 1) * ph[k + 1]) for k in range(p + 1))
            mu = lam + c
            close = np.abs(mu) * tau < 0.5
            with np.errstate(divide="ignore", invalid="ignore"):
                integral = (ect * seg.q1 - seg.q0 - moment) / mu
            if np.any(close):
                if nodes is None:
                    nodes, weights = _gauss_legendre()
                    nodes, weights = 0.5 * tau * (nodes + 1.0), 0.5 * tau * weights
                    values = self._modal(seg, nodes, 0)[0]  # (m, 16)
                integral[close] = values[close] @ (weights * np.exp(c * nodes))
            total += 0.5 * float(np.real(np.exp(c * seg.t0) * (self.load_modal @ integral)))
        return total + self._particular_work(seg.t0, tau)

    # -- step functions -----------------------------------------------------
    def _coefficients(self, tau) -> _Coefficients:
        p = self.degree
        orders = 2 * p + 1
        ph = phi_functions(self.system.lam * tau, orders)
        powers = tau ** np.arange(orders + 1)
        gamma = np.array([powers[k + 1] * ph[k + 1] for k in range(p + 1)])
        moment_free = np.array([powers[r + 1] * ph[r + 1] for r in range(p)])
        moment_forced = np.array([[powers[r + k + 2] * ph[r + k + 2] for k in range(p + 1)] for r in range(p)])
        return _Coefficients(float(tau), ph[0], gamma, moment_free, moment_forced)

    def _unknown_orders(self):
        return (1,) if self.degree == 1 else (2, 3)

    def _blocks(self, coef: _Coefficients, joints=None):
        """``{k: (S_k, D_k)}``: end stretch and rate per unit hold coefficient ``a_k``.

        ``S_k = Re(R_s diag(gamma_k) H)``, ``D_k = Re(R_s diag(lambda gamma_k) H)``,
        restricted to rows and columns `joints` (None: all).
        """
        lam = self.system.lam
        rows = self.stretch_rows if joints is None else self.stretch_rows[joints]
        forcing = self.system.input if joints is None else self.system.input[:, joints]
        return {
            k: (np.real((rows * coef.gamma[k]) @ forcing), np.real((rows * (lam * coef.gamma[k])) @ forcing))
            for k in self._unknown_orders()
        }

    # -- solving one step -----------------------------------------------------
    def _solve_pattern(self, q0, y0, rate0, status, coef: _Coefficients, full_blocks=None, t0=0.0) -> _Segment:
        """Step with the pattern `status` fixed: hold coefficients and end state.

        Linear hold, unknown ``c1 = a1 tau``: ``(I - S_1 / tau) c1 = s_base - s muN/k - y0``.
        Cubic hold (``a1 = y0'``: the stretch rate of the slipping joints),
        unknowns ``c2 = a2 tau^2 / 2``, ``c3 = a3 tau^3 / 6`` from
        ``y(tau) = s(tau) - s muN / k`` and ``tau y'(tau) = tau s'(tau)``.
        """
        modal = self.system
        p = self.degree
        tau = coef.tau
        joints = self.joints
        a = np.zeros((p + 1, self.nj))
        a[0] = y0
        slip = np.flatnonzero(status)
        if p == 3:
            a[1, slip] = rate0[slip]
        known = 1 if p == 1 else 2
        g = np.zeros((p + 1, modal.m), dtype=complex)
        g[0] = modal.input @ y0
        base = coef.exp * q0 + coef.gamma[0] * g[0]
        if slip.size:
            forcing = modal.input[:, slip]
            if p == 3:
                g[1] = forcing @ a[1, slip]
                base = base + coef.gamma[1] * g[1]
            rows = self.stretch_rows[slip]
            s_base = np.real(rows @ base)
            if self.load is not None:
                s_base = s_base + self._harmonic(self.stretch_harmonic[slip], t0 + tau, 0)
            target = s_base - status[slip] * joints.slip_force[slip] / joints.stiffness[slip]
            if full_blocks is not None:
                blocks = {k: (s_k[np.ix_(slip, slip)], d_k[np.ix_(slip, slip)]) for k, (s_k, d_k) in full_blocks.items()}
            else:
                blocks = self._blocks(coef, slip)
            eye = np.eye(slip.size)
            if p == 1:
                c1 = np.linalg.solve(eye - blocks[1][0] / tau, target - a[0, slip])
                a[1, slip] = c1 / tau
            else:
                rate_base = np.real(rows @ (modal.lam * base))
                if self.load is not None:
                    rate_base = rate_base + self._harmonic(self.stretch_harmonic[slip], t0 + tau, 1)
                (s2, d2), (s3, d3) = blocks[2], blocks[3]
                matrix = np.block([
                    [eye - 2.0 * s2 / tau**2, eye - 6.0 * s3 / tau**3],
                    [2.0 * eye - 2.0 * d2 / tau, 3.0 * eye - 6.0 * d3 / tau**2],
                ])
                rhs = np.concatenate([target - a[0, slip] - a[1, slip] * tau, tau * (rate_base - a[1, slip])])
                c = np.linalg.solve(matrix, rhs)
                a[2, slip] = 2.0 * c[: slip.size] / tau**2
                a[3, slip] = 6.0 * c[slip.size :] / tau**3
            for k in range(known, p + 1):
                g[k] = forcing @ a[k, slip]
                base = base + coef.gamma[k] * g[k]
        segment = _Segment(tau, q0, g, a, base)
        segment.t0 = t0
        return segment

    def _solve_return_mapping(self, q0, y0, active, coef: _Coefficients, t0=0.0):
        """Linear hold, return mapping at the step end, by active-set (semismooth) Newton.

        Unknown: the slider increments ``d`` (linear hold ``a_1 = d / tau``);
        the end stretch is ``s = s_base + S_1 d / tau``. On the active set
        (joints over their slip force) ``d_j = s_j - s_j muN_j / k_j - y_j``,
        elsewhere ``d_j = 0``; the set is updated from the trial forces until
        it repeats (finite for this piecewise-linear system unless it
        cycles, which raises). Returns ``(segment, active)``, `active` the
        slip sign or 0 per joint.
        """
        modal = self.system
        joints = self.joints
        tau = coef.tau
        g0 = modal.input @ y0
        base = coef.exp * q0 + coef.gamma[0] * g0
        s_base = np.real(self.stretch_rows @ base)
        if self.load is not None:
            s_base = s_base + self._harmonic(self.stretch_harmonic, t0 + tau, 0)
        s1_full = coef.blocks[1][0]
        seen = set()
        for _ in range(2 * self.nj + 5):
            idx = np.flatnonzero(active)
            delta = np.zeros(self.nj)
            if idx.size:
                target = s_base[idx] - active[idx] * joints.slip_force[idx] / joints.stiffness[idx] - y0[idx]
                delta[idx] = np.linalg.solve(np.eye(idx.size) - s1_full[np.ix_(idx, idx)] / tau, target)
            trial = joints.stiffness * (s_base + s1_full @ delta / tau - y0)
            new = np.where(np.abs(trial) > joints.slip_force * (1.0 + 1e-12), np.sign(trial), 0).astype(int)
            if np.array_equal(new, active):
                break
            key = new.tobytes()
            if key in seen:
                raise RuntimeError("stuck-modal integration: the return mapping's active set cycles; reduce `dt`")
            seen.add(key)
            active = new
        else:
            raise RuntimeError("stuck-modal integration: the return mapping did not converge; reduce `dt`")
        a = np.zeros((2, self.nj))
        a[0] = y0
        a[1] = delta / tau
        g = np.zeros((2, modal.m), dtype=complex)
        g[0] = g0
        idx = np.flatnonzero(active)
        if idx.size:
            g[1] = modal.input[:, idx] @ a[1, idx]
        segment = _Segment(tau, q0, g, a, base + coef.gamma[1] * g[1])
        segment.t0 = t0
        return segment, active

    # -- closed-form evaluation ----------------------------------------------
    def _modal(self, seg: _Segment, t, max_order: int):
        """``[w_0 .. w_max]``, each (m, len(t)), with ``signal^(d)(t) = Re(R @ w_d)``.

        ``w_0 = q``; ``w_d = lambda c_d`` with ``c_1 = q``,
        ``c_(d+1) = lambda c_d + H y^(d-1)(t)`` (``q' = lambda q + H y``).
        """
        lam = self.system.lam[:, None]
        p = seg.g.shape[0] - 1
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tt = t[None, :]
        ph = phi_functions(lam * tt, p + 1)
        q = ph[0] * seg.q0[:, None]
        power = tt
        for k in range(p + 1):
            q = q + power * ph[k + 1] * seg.g[k][:, None]
            power = power * tt
        out = [q]
        c = q
        for d in range(1, max_order + 1):
            if d > 1:
                u = np.zeros_like(q)
                for k in range(d - 2, p + 1):
                    u = u + seg.g[k][:, None] * (tt ** (k - d + 2) * _INVERSE_FACTORIAL[k - d + 2])
                c = lam * c + u
            out.append(lam * c)
        return out

    def _observe(self, seg, rows, t, max_order, harmonic=None):
        """``signal^(d)(t_k)`` of row ``rows[k]`` for ``d = 0 .. max_order``, shape (max_order + 1, k).

        `harmonic` (k,): the rows' particular-solution amplitudes (forced runs).
        """
        w = self._modal(seg, t, max_order)
        out = np.array([np.real(np.einsum("km,mk->k", rows, wd)) for wd in w])
        if harmonic is not None:
            absolute = seg.t0 + np.atleast_1d(np.asarray(t, dtype=float))
            out = out + np.array([self._harmonic(harmonic, absolute, d) for d in range(max_order + 1)])
        return out

    def _end(self, seg: _Segment):
        """At the segment end: stretch, rate and acceleration of the joints; rate and acceleration of the signals."""
        return self._values(seg.q1, seg.u1, seg.t0 + seg.tau)

    def _real_rows(self, columns):
        """``Re(all_rows @ columns)`` as one real product (half the work of the complex one)."""
        return self.all_rows_split @ np.concatenate([columns.real, columns.imag])

    def _values(self, q, u, t=0.0):
        lam = self.system.lam
        out = self._real_rows(np.column_stack([q, lam * q, lam * (lam * q + u)]))
        if self.load is not None:
            out = out + np.column_stack([self._harmonic(self.all_harmonic, t, d) for d in (0, 1, 2)])
        nj = self.nj
        return out[:nj, 0], out[:nj, 1], out[:nj, 2], out[nj:, 1], out[nj:, 2]

    # -- switches -------------------------------------------------------------
    def _classify(self, forces, rate, accel, status):
        """Pattern after a step: a joint at its slip force slips iff it moves outward.

        Outward: ``s_j b_j @ v > 0``, or, if that is round-off, ``s_j b_j @ a > 0``.
        Both are continuous here (the forces are), so the test does not
        depend on the pattern being chosen.
        """
        joints = self.joints
        sigma = np.where(status != 0, status, np.where(forces >= 0.0, 1, -1))
        outward_rate = sigma * rate
        outward_accel = sigma * accel
        clear_rate = np.abs(outward_rate) > self.rate_tolerance
        clear_accel = np.abs(outward_accel) > self.rate_tolerance * self.omega_ref
        outward = np.where(clear_rate, outward_rate > 0, outward_accel > 0)
        decided = clear_rate | clear_accel  # else every test is round-off: keep the state
        at_limit = np.abs(forces) >= joints.slip_force * (1.0 - _FORCE_TOLERANCE)
        new = status.copy()
        start = (status == 0) & at_limit & outward & decided
        new[start] = sigma[start]
        new[(status != 0) & ~outward & decided] = 0
        return new

    def _first_switch(self, seg: _Segment, y0, status, start, end):
        """Earliest switch inside `seg` (pattern fixed), or None: ``(tau, joint, new state)``.

        Per joint a function ``F`` that is negative while the joint's state
        is consistent: ``s f_j - muN_j`` for a stuck joint (each sign ``s``),
        ``-s_j b_j @ v`` for a slipping one, i.e. ``F = alpha * stretch^(o) + beta``
        with ``o`` 0 or 1. A switch is where ``F`` first becomes positive:
        bracketed by the end values, or, where ``F'`` changes sign from + to
        - and the cubic Hermite estimate from the end values may reach zero,
        by the interior maximum (root of ``F'``). All roots by vectorised
        safeguarded Newton from a Hermite guess (:func:`_newton_bracketed`).
        `start`, `end`: (stretch, rate, acceleration) of every joint.
        """
        joints = self.joints
        tau = seg.tau
        kd, mun = joints.stiffness, joints.slip_force
        # fast exit: nothing over its limit at the end, no extremum of a switch function inside
        is_stuck = status == 0
        force1 = np.abs(kd * (end[0] - y0)) - mun
        outward1 = status * end[1]
        if not (
            np.any(is_stuck & ((force1 > _FORCE_TOLERANCE * mun) | (start[1] * end[1] < 0.0)))
            or np.any(~is_stuck & ((outward1 < self.rate_tolerance) | (status * start[2] * (status * end[2]) < 0.0)))
        ):
            return None
        stuck = np.flatnonzero(is_stuck)
        slip = np.flatnonzero(~is_stuck)
        joint = np.concatenate([stuck, stuck, slip])
        order = np.concatenate([np.zeros(2 * stuck.size, dtype=int), np.ones(slip.size, dtype=int)])
        sign = np.concatenate([np.ones(stuck.size), -np.ones(stuck.size), status[slip].astype(float)])
        alpha = np.where(order == 0, sign * kd[joint], -sign)
        beta = np.where(order == 0, -(sign * kd[joint] * y0[joint] + mun[joint]), 0.0)
        new_state = np.where(order == 0, sign, 0.0).astype(int)
        derivs0 = np.array(start[:3])[:, joint]  # (3, n_candidates): stretch, rate, accel
        derivs1 = np.array(end[:3])[:, joint]
        pick = (order, np.arange(joint.size))
        f0 = alpha * derivs0[pick] + beta
        f1 = alpha * derivs1[pick] + beta
        d0 = alpha * derivs0[order + 1, np.arange(joint.size)]
        d1 = alpha * derivs1[order + 1, np.arange(joint.size)]
        tol = np.where(order == 0, _FORCE_TOLERANCE * mun[joint], self.rate_tolerance[joint])
        slope_tol = np.where(order == 0, kd[joint] * self.rate_tolerance[joint], self.rate_tolerance[joint] * self.omega_ref)
        rows = self.stretch_rows[joint]
        harmonic = self.stretch_harmonic[joint] if self.load is not None else None
        xtol = 4 * EPS * (seg.t0 + tau) + 1e-300

        def evaluate(t, index, derivative=0):
            """``F^(derivative)`` and ``F^(derivative+1)`` of candidates `index` at `t`."""
            o = order[index] + derivative
            obs = self._observe(seg, rows[index], t, int(np.max(o, initial=0)) + 1,
                                None if harmonic is None else harmonic[index])
            k = np.arange(index.size)
            first = alpha[index] * obs[o, k] + (beta[index] if derivative == 0 else 0.0)
            return first, alpha[index] * obs[o + 1, k]

        hi = np.where(f1 > tol, tau, np.nan)
        f_hi = f1.copy()
        tangent = ~(f1 > tol) & (d0 > slope_tol) & (d1 < -slope_tol)
        tangent &= self._may_reach(f0, f1, d0 * tau, d1 * tau)
        if np.any(tangent):
            idx = np.flatnonzero(tangent)
            # the maximum only decides whether F reaches zero: a loose tolerance suffices
            t_max = _newton_bracketed(
                lambda t, i: evaluate(t, idx[i], 1), np.zeros(idx.size), np.full(idx.size, tau),
                d0[idx], d1[idx], tau * d0[idx] / (d0[idx] - d1[idx]), 1e-6 * tau, slope_tol[idx],
            )
            peak, _ = evaluate(t_max, idx)
            over = peak > tol[idx]
            hi[idx[over]] = t_max[over]
            f_hi[idx[over]] = peak[over]
        cand = np.flatnonzero(np.isfinite(hi))
        if cand.size == 0:
            return None
        lo = np.zeros(cand.size)
        fa = f0[cand].copy()
        ambiguous = fa > -tol[cand]
        if np.any(ambiguous):
            # At the limit at the start, within round-off (just switched, or a flat start
            # such as a release from static equilibrium). If F first moves clearly below
            # zero, bracket from there (geometric scan); if it never does, the switch is
            # where it leaves zero: bracket from the start, taking F(0) as not positive.
            amb = np.flatnonzero(ambiguous)
            fractions = 2.0 ** -np.array([40.0, 32.0, 26.0, 20.0, 16.0, 13.0, 10.0, 8.0, 6.0, 4.0, 3.0, 2.0, 1.0])
            times = (hi[cand[amb]][:, None] * fractions[None, :]).ravel()
            values, _ = evaluate(times, np.repeat(cand[amb], fractions.size))
            below = values.reshape(amb.size, fractions.size) < -tol[cand[amb]][:, None]
            found = np.any(below, axis=1)
            first = np.argmax(below, axis=1)
            lo[amb[found]] = hi[cand[amb[found]]] * fractions[first[found]]
            fa[amb[found]] = values.reshape(amb.size, fractions.size)[found, first[found]]
            fa[amb[~found]] = -0.0
        fb = f_hi[cand]
        valid = (fa <= 0.0) & (fb > 0.0)
        if not np.any(valid):
            return None
        cand, lo, fa, fb = cand[valid], lo[valid], fa[valid], fb[valid]
        fa = np.where(fa == 0.0, -np.finfo(float).tiny, fa)
        whole = (lo == 0.0) & (hi[cand] == tau)
        guess = np.where(
            whole,
            _hermite_guess(f0[cand], f1[cand], d0[cand], d1[cand], tau),
            lo + (hi[cand] - lo) * fa / (fa - fb),
        )
        # only the earliest root matters: refine all a little, then those that may come first
        roots, lo, up = _newton_bracketed(
            lambda t, i: evaluate(t, cand[i]), lo, hi[cand], fa, fb, guess, xtol, 1e-3 * tol[cand], max_iter=3,
            brackets=True,
        )
        first = lo < np.min(up)
        first[np.argmin(up)] = True
        if np.any(up[first] - lo[first] > xtol):
            cand, lo, up, roots = cand[first], lo[first], up[first], roots[first]
            f_lo, _ = evaluate(lo, cand)
            f_up, _ = evaluate(up, cand)
            open_ = (up - lo > xtol) & (f_lo * f_up < 0.0)
            if np.any(open_):
                idx = np.flatnonzero(open_)
                roots[idx] = _newton_bracketed(
                    lambda t, i: evaluate(t, cand[idx[i]]), lo[idx], up[idx], f_lo[idx], f_up[idx], roots[idx], xtol,
                    1e-3 * tol[cand[idx]],
                )
        best = int(np.argmin(roots))
        k = int(cand[best])
        return float(roots[best]), int(joint[k]), int(new_state[k])

    @staticmethod
    def _may_reach(f0, f1, d0, d1):
        """Whether the cubic Hermite interpolant of ``f`` (``d = tau f'`` at the ends) may reach 0.

        The margin covers the interpolation error of an under-resolved step
        generously (a false positive costs one root search).
        """
        h00, h10, h01, h11 = _HERMITE
        estimate = np.max(h00 * f0 + h10 * d0 + h01 * f1 + h11 * d1, axis=0)
        return estimate >= 0.5 * np.maximum(f0, f1) - 0.25 * np.abs(d1 - d0)

    def _truncate(self, seg: _Segment, tau):
        """The segment cut at `tau` (its closed form holds up to there)."""
        out = _Segment.__new__(_Segment)
        out.t0, out.tau, out.q0, out.g, out.a = seg.t0, tau, seg.q0, seg.g, seg.a
        out.q1 = self._modal(seg, np.array([tau]), 0)[0][:, 0]
        out.u1 = seg.input_at(tau)
        return out

    # -- the run -------------------------------------------------------------
    def run(self, start_clock: float) -> TimeResponse:
        method = self.method
        structure = self.structure
        joints = self.joints
        modal = self.system
        nj = self.nj
        dt = method.dt if method.dt is not None else method.default_dt(self.original)
        n_grid = max(1, int(math.ceil(self.t_end / dt))) if math.isfinite(dt) else 1000
        h = self.t_end / n_grid
        x = self.x0.copy()
        v = np.zeros_like(x)
        y = structure.release_sliders(x) if nj else np.zeros(0)
        initial_energy = _phase.stored_energy(structure, joints, x, v, joints.forces(x, y))
        stuck_energy_0 = 0.5 * float(x @ self.stiffness_stuck @ x)
        forced = self.load is not None
        if forced:  # the unforced part x~ = x - x_p starts from the state minus the particular solution
            x_p, v_p = self._harmonic_state(0.0)
            q = modal.state(x - x_p, v - v_p)
        else:
            q = modal.state(x, v)
        regular = self._coefficients(h)
        if nj:
            regular.blocks = self._blocks(regular)
        stretch, rate, accel, signal_v, signal_a = self._values(q, modal.input @ y, 0.0)
        status = np.zeros(nj, dtype=int)
        if self.locate and nj:
            status = self._classify(joints.stiffness * (stretch - y), rate, accel, status)
        events = [JointEvent(0.0, int(j), "slip", int(status[j])) for j in np.flatnonzero(status)]
        active = status.copy()  # return mapping: slip sign in the last step
        carry = np.sign(np.where(np.abs(signal_v) > self.signal_noise, signal_v, signal_a))
        history = self.history
        friction = work = load_work = 0.0
        n_steps = n_located = stalls = 0
        t = 0.0
        k = 0
        block = self.FIRST_BLOCK
        batch = self.locate and method.batched and bool(np.all(np.abs(modal.lam) > 0.0))
        while k < n_grid:
            if batch and k + 1 < n_grid and t == k * h and not np.any(status):
                done, state = self._stuck_block(k, h, min(block, n_grid - 1 - k), q, y, carry, history)
                if done:
                    q, carry, work_block, load_block, (stretch, rate, accel, signal_v, signal_a) = state
                    work += work_block
                    load_work += load_block
                    n_steps += done
                    k += done
                    t = k * h
                    block = min(2 * block, self.MAX_BLOCK) if done == block else self.FIRST_BLOCK
                    self.progress.update(k)
                    continue
                block = self.FIRST_BLOCK
            t_grid = self.t_end if k + 1 == n_grid else (k + 1) * h
            on_grid = t == k * h
            coef = regular if on_grid else self._coefficients(t_grid - t)
            switch = None
            reached = True
            if self.locate:
                seg = self._solve_pattern(q, y, rate, status, coef, regular.blocks if on_grid else None, t)
                end = self._end(seg)
                if nj:
                    switch = self._first_switch(seg, y, status, (stretch, rate, accel), end)
                if switch is not None:
                    root, joint, new_state = switch
                    n_located += 1
                    if root <= 1e-12 * coef.tau:  # switch at the start: no step
                        stalls += 1
                        if stalls > 4 * nj + 10:
                            raise RuntimeError(f"stuck-modal integration makes no progress at t = {t:.17g}")
                        new = status.copy()
                        new[joint] = new_state
                        events += self._events(t, status, new)
                        status = new
                        continue
                    if root < coef.tau * (1.0 - 1e-12):
                        # cut the step at the switch: its closed form holds up to there and
                        # the switch function is zero at the new step end
                        coef = self._coefficients(root)
                        seg = self._truncate(seg, root)
                        end = self._end(seg)
                        reached = False
                held_y = np.where(status != 0, self._held(seg), y)
                new_y = held_y.copy()
                if not reached:
                    # the held sliders are off the slip condition by the hold error at an
                    # interior point: put the slipping ones back on it (a jump of that order)
                    slip = status != 0
                    new_y[slip] = end[0][slip] - status[slip] * joints.slip_force[slip] / joints.stiffness[slip]
            else:
                before = active
                seg, active = self._solve_return_mapping(q, y, active, coef, t)
                end = self._end(seg)
                new_y = held_y = y + seg.a[1] * seg.tau
            seg.t0 = t
            stalls = 0
            n_steps += 1
            work += self._work(seg, coef, stretch, end[0], y, held_y)
            if forced:
                load_work += self._load_work(seg)
            if nj:
                friction += float(joints.slip_force @ np.abs(new_y - y))
            carry = self._extrema(seg, carry, signal_v, signal_a, end[3], end[4])
            self._history_segment(history, seg, final=reached and k + 1 == n_grid)
            if reached:
                k += 1
                t = t_grid
                self.progress.update(k)
            else:
                t = t + seg.tau
            q = seg.q1
            if np.array_equal(new_y, held_y):
                stretch, rate, accel, signal_v, signal_a = end
            else:  # the sliders jumped: the accelerations follow
                stretch, rate, accel, signal_v, signal_a = self._values(q, modal.input @ new_y, t)
            y = new_y
            if self.locate and nj:
                new = self._classify(joints.stiffness * (stretch - y), rate, accel, status)
                if switch is not None:
                    new[switch[1]] = switch[2]
                events += self._events(t, status, new)
                status = new
            elif nj:
                events += self._events(t, before, active)
        x, v = self._internal(q)
        if forced:
            x_p, v_p = self._harmonic_state(self.t_end)
            x, v = x + x_p, v + v_p
        remaining = _phase.stored_energy(structure, joints, x, v, joints.forces(x, y))
        stuck_energy_1 = 0.5 * float(x @ self.stiffness_stuck @ x) + 0.5 * float(v @ structure.mass @ v)
        supplied = None
        if forced:
            kinetic, rigid_work = self.coordinates.rigid_energy(self.original.mass, self.force.vector, self.t_end)
            remaining += kinetic
            supplied = load_work + rigid_work
        energy = EnergyAccount(
            initial=initial_energy, remaining=remaining, viscous=stuck_energy_0 - stuck_energy_1 + work + load_work,
            friction=friction, work=supplied,
        )
        still = not np.any(status) if self.locate else not np.any(active)
        rest_position = None
        if still and not forced:
            certified = _phase.StuckEquilibrium(structure, joints).certify(x, v, y)
            if certified is not None:
                rest_position = self.offset + self.basis @ certified
                rest_position.setflags(write=False)
        diagnostics = {"dt": h, "n_modes": modal.m, "n_located": n_located, "condition": modal.condition}
        return self.response(events, rest_position, y, energy, n_steps, time.perf_counter() - start_clock, diagnostics)

    # -- stuck blocks ----------------------------------------------------------
    FIRST_BLOCK = 32
    MAX_BLOCK = 1024

    def _stuck_block(self, k0, h, count, q0, y, carry, history):
        """Up to `count` grid steps from step `k0` with every joint stuck, at once (see :class:`StuckModal`).

        Returns ``(steps done, (q, carry, work, end values))``, or ``(0, None)``
        if the first step must be taken on its own.
        """
        modal = self.system
        lam = modal.lam
        joints = self.joints
        nj = self.nj
        u = modal.input @ y if nj else np.zeros_like(q0)
        fixed = -u / lam  # q*
        offsets = np.arange(count + 1) * h
        states = fixed[:, None] + np.exp(lam[:, None] * offsets[None, :]) * (q0 - fixed)[:, None]
        states[:, 0] = q0
        stacked = np.hstack([states, lam[:, None] * states, lam[:, None] * (lam[:, None] * states + u[:, None])])
        values, rates, accels = np.split(self._real_rows(stacked), 3, axis=1)
        if self.load is not None:
            extra = self._harmonic_columns(self.all_harmonic, k0 * h + offsets, (0, 1, 2))
            values, rates, accels = values + extra[0], rates + extra[1], accels + extra[2]
        good = count
        if nj:
            kd, mun = joints.stiffness, joints.slip_force
            stretch, rate = values[:nj], rates[:nj]
            force = kd[:, None] * (stretch - y[:, None])  # (nj, count + 1)
            # a step whose end force is at or over the limit, or whose switch functions may peak at zero
            # inside (the checks of _first_switch and _classify for an all-stuck step)
            bad = np.any(np.abs(force[:, 1:]) >= mun[:, None] * (1.0 - _FORCE_TOLERANCE), axis=0)
            turning = np.any(rate[:, :-1] * rate[:, 1:] < 0.0, axis=0)
            check = np.flatnonzero(turning & ~bad)
            if check.size:
                slope_tol = (kd * self.rate_tolerance)[:, None]
                tol = (_FORCE_TOLERANCE * mun)[:, None]
                for sign in (1.0, -1.0):
                    f0 = sign * force[:, check] - mun[:, None]
                    f1 = sign * force[:, check + 1] - mun[:, None]
                    d0 = sign * kd[:, None] * rate[:, check]
                    d1 = sign * kd[:, None] * rate[:, check + 1]
                    tangent = ~(f1 > tol) & (d0 > slope_tol) & (d1 < -slope_tol)
                    if np.any(tangent):
                        ji, si = np.nonzero(tangent)
                        reach = self._may_reach(f0[ji, si], f1[ji, si], d0[ji, si] * h, d1[ji, si] * h)
                        bad[check[si[reach]]] = True
            if np.any(bad):
                good = int(np.argmax(bad))
        if good == 0:
            return 0, None
        states = states[:, :good + 1]
        signal_v, signal_a = rates[nj:, :good + 1], accels[nj:, :good + 1]
        carry = self._block_extrema(k0, h, states, fixed, signal_v, signal_a, carry)
        work = load_work = 0.0
        if nj:
            stretch = values[:nj, :good + 1]
            work = float(np.sum((joints.stiffness * y) @ (stretch[:, 1:] - stretch[:, :-1])))
        if self.load is not None:
            load_work = self._block_load_work(k0, h, states, fixed)
        if history is not None:
            t0 = k0 * h
            lo, hi = history.pending(t0, (k0 + good) * h, False)
            if hi > lo:
                times = history.times[lo:hi] - t0
                step = np.clip(np.floor(times / h).astype(int), 0, good - 1)
                local = np.clip(times - step * h, 0.0, h)
                q = fixed[:, None] + np.exp(lam[:, None] * local[None, :]) * (states[:, step] - fixed[:, None])
                dof_rows = self.dof_rows
                self._fill_history(history, lo, hi, history.times[lo:hi], np.real(dof_rows @ q),
                                   np.real(dof_rows @ (lam[:, None] * q)))
        end = (values[:nj, good], rates[:nj, good], accels[:nj, good], rates[nj:, good], accels[nj:, good])
        return good, (states[:, good].copy(), carry, work, load_work, end)

    def _block_load_work(self, k0, h, states, fixed) -> float:
        """The load's work over the steps of a stuck block (energy), closed form.

        On a step from ``t_j``, ``q~(t_j + s) = q* + e^{lambda s} (q_j - q*)``, so
        ``integral_0^h e^{c s} q~ ds = q* (e^{c h} - 1) / c + (q_j - q*) h phi_1((lambda + c) h)``.
        """
        omega = self.load.omega
        lam = self.system.lam
        steps = states.shape[1] - 1
        starts = (k0 + np.arange(steps)) * h
        total = 0.0
        for c in (1j * omega, -1j * omega):
            mu = lam + c
            phi = np.where(mu == 0.0, h, np.expm1(mu * h) / np.where(mu == 0.0, 1.0, mu))
            integral = (fixed * (np.expm1(c * h) / c))[:, None] + (states[:, :-1] - fixed[:, None]) * phi[:, None]
            total += 0.5 * float(np.real(np.sum(np.exp(c * starts) * (self.load_modal @ integral))))
        return total + self._particular_work(k0 * h, steps * h)

    def _block_extrema(self, k0, h, states, fixed, signal_v, signal_a, carry):
        """:meth:`_extrema` for the steps of a stuck block; returns the sign carry at its end."""
        noise = self.signal_noise[:, None]
        v0, v1 = signal_v[:, :-1], signal_v[:, 1:]
        a0, a1 = signal_a[:, :-1], signal_a[:, 1:]
        steps = v1.shape[1]
        signs = np.where(np.abs(v1) > noise, np.sign(v1), 0.0)
        # the carry before each step: the last clear sign (forward fill)
        index = np.where(signs != 0.0, np.arange(steps)[None, :], -1)
        index = np.maximum.accumulate(index, axis=1)
        filled = np.where(index >= 0, np.take_along_axis(signs, np.maximum(index, 0), axis=1), carry[:, None])
        before = np.column_stack([carry, filled[:, :-1]])
        sign1 = filled
        loud = np.maximum(np.abs(v0), np.abs(v1)) > noise
        change = (sign1 != before) & (before != 0) & loud
        tangent = (sign1 == before) & (before * a0 < 0) & (before * a1 > 0) & loud
        if not (np.any(change) or np.any(tangent)):
            return sign1[:, -1]
        lam = self.system.lam
        rows = self.signal_rows
        diff = states - fixed[:, None]  # (m, steps + 1)
        forced = self.load is not None

        def evaluate(signal, step, derivative):
            r, d = rows[signal], diff[:, step].T  # (B, m)

            def f(t, i):
                e = np.exp(lam[None, :] * t[:, None]) * d[i]
                power = lam ** derivative
                if derivative == 1:
                    first = np.real(np.sum(r[i] * (lam * fixed)[None, :], axis=1) + np.sum(r[i] * power * e, axis=1))
                else:
                    first = np.real(np.sum(r[i] * power * e, axis=1))
                second = np.real(np.sum(r[i] * (power * lam) * e, axis=1))
                if forced:
                    absolute = (k0 + step[i]) * h + t
                    amplitude = self.signal_harmonic[signal[i]]
                    first = first + self._harmonic(amplitude, absolute, derivative)
                    second = second + self._harmonic(amplitude, absolute, derivative + 1)
                return first, second
            return f

        sig, step = np.nonzero(change)
        lo, hi = np.zeros(sig.size), np.full(sig.size, h)
        f_lo, f_hi = v0[sig, step], v1[sig, step]
        index, steps_of = [sig], [step]
        lows, highs, flo, fhi = [lo], [hi], [f_lo], [f_hi]
        if np.any(tangent):
            ts, tj = np.nonzero(tangent)
            t_min = _newton_bracketed(evaluate(ts, tj, 2), np.zeros(ts.size), np.full(ts.size, h), a0[ts, tj],
                                      a1[ts, tj], h * a0[ts, tj] / (a0[ts, tj] - a1[ts, tj]), 1e-6 * h)
            v_min, _ = evaluate(ts, tj, 1)(t_min, np.arange(ts.size))
            split = (np.sign(v_min) != before[ts, tj]) & (np.abs(v_min) > self.signal_noise[ts])
            if np.any(split):
                ts, tj, tm, vm = ts[split], tj[split], t_min[split], v_min[split]
                index += [ts, ts]
                steps_of += [tj, tj]
                lows += [np.zeros(ts.size), tm]
                highs += [tm, np.full(ts.size, h)]
                flo += [v0[ts, tj], vm]
                fhi += [vm, v1[ts, tj]]
        sig, step = np.concatenate(index).astype(int), np.concatenate(steps_of).astype(int)
        if sig.size:
            a, b = np.concatenate(lows), np.concatenate(highs)
            fa, fb = np.concatenate(flo), np.concatenate(fhi)
            noise_b = self.signal_noise[sig]
            quiet_a = (fa * fb > 0) & (np.abs(fa) <= noise_b)
            quiet_b = (fa * fb > 0) & (np.abs(fb) <= noise_b) & ~quiet_a
            fa = np.where(quiet_a, 0.0, fa)
            fb = np.where(quiet_b, 0.0, fb)
            keep = fa * fb <= 0
            sig, step, a, b, fa, fb = sig[keep], step[keep], a[keep], b[keep], fa[keep], fb[keep]
            whole = (a == 0.0) & (b == h)
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = a + (b - a) * fa / (fa - fb)
            guess = np.where(whole, _hermite_guess(v0[sig, step], v1[sig, step], a0[sig, step], a1[sig, step], h),
                             secant)
            xtol = 4 * EPS * ((k0 + step) * h + h) + 1e-300
            roots = _newton_bracketed(evaluate(sig, step, 1), a, b, fa, fb, guess, xtol, 0.1 * noise_b[keep])
            e = np.exp(lam[None, :] * roots[:, None]) * diff[:, step].T
            x = np.real(np.sum(rows[sig] * (fixed[None, :] + e), axis=1)) + self.signal_offset[sig]
            if forced:
                x = x + self._harmonic(self.signal_harmonic[sig], (k0 + step) * h + roots, 0)
            for i, t, value in zip(sig, (k0 + step) * h + roots, x):
                self.log.add(i, float(t), value)
        return sign1[:, -1]

    # -- helpers of the run -------------------------------------------------
    @staticmethod
    def _held(seg: _Segment):
        """Held slider positions at the segment end (length)."""
        return sum(seg.a[k] * (seg.tau**k * _INVERSE_FACTORIAL[k]) for k in range(seg.a.shape[0]))

    def _internal(self, q):
        """Internal displacement and velocity of the modal state."""
        to_internal = self.system.to_internal
        return np.real(to_internal @ q), np.real(to_internal @ (self.system.lam * q))

    @staticmethod
    def _events(t, old, new):
        out = []
        for j in np.flatnonzero(new != old):
            if old[j] != 0:
                out.append(JointEvent(t, int(j), "stick", 0))
            if new[j] != 0:
                out.append(JointEvent(t, int(j), "slip", int(new[j])))
        return out

    def _work(self, seg: _Segment, coef: _Coefficients, s0, s1, y0, y1):
        """``integral_0^tau (b @ v)^T Kd y dt`` on the segment, closed form (energy).

        By parts, ``[s^T Kd y] - integral s^T Kd y'``, with ``y' = sum_(k>=1)
        a_k t^(k-1) / (k-1)!`` and the moments ``mu_j = integral t^j / j! q dt
        = sum_r (-1)^r tau^(j-r) / (j-r)! (u_r * q)(tau)`` (``u_r = t^r / r!``,
        ``*`` convolution, see :class:`_Coefficients`).
        """
        if not self.nj:
            return 0.0
        kd = self.joints.stiffness
        total = float(kd @ (s1 * y1 - s0 * y0))
        p = seg.a.shape[0] - 1
        moving = np.flatnonzero(np.any(seg.a[1:] != 0.0, axis=0))
        if moving.size == 0:
            return total
        tau = seg.tau
        conv = []
        for r in range(p):
            c = coef.moment_free[r] * seg.q0
            for k in range(p + 1):
                c = c + coef.moment_forced[r][k] * seg.g[k]
            conv.append(c)
        rows = self.stretch_rows[moving]
        harmonic = None
        if self.load is not None:  # integral_0^tau e^{i omega t} t^j / j! dt = e^{i omega tau} tau^(j+1) phi_(j+1)(-i omega tau)
            omega = self.load.omega
            ph = phi_functions(np.array([-1j * omega * tau]), p)[:, 0]
            rotation = self.stretch_harmonic[moving] * np.exp(1j * omega * (seg.t0 + tau))
            harmonic = [np.real(rotation * (tau ** (j + 1) * ph[j + 1])) for j in range(p)]
        for k in range(1, p + 1):
            j = k - 1
            mu = sum(((-1) ** r) * tau ** (j - r) * _INVERSE_FACTORIAL[j - r] * conv[r] for r in range(j + 1))
            moment = np.real(rows @ mu)
            if harmonic is not None:
                moment = moment + harmonic[j]
            total -= float((kd[moving] * seg.a[k, moving]) @ moment)
        return total

    def _extrema(self, seg: _Segment, carry, v0, a0, v1, a1):
        """Locate the extrema of the signals in `seg`; returns the new sign carry."""
        noise = self.signal_noise
        sign1 = np.where(np.abs(v1) > noise, np.sign(v1), carry)
        loud = np.maximum(np.abs(v0), np.abs(v1)) > noise
        change = (sign1 != carry) & (carry != 0) & loud
        tangent = (sign1 == carry) & (carry * a0 < 0) & (carry * a1 > 0) & loud
        if not (np.any(change) or np.any(tangent)):
            return sign1
        rows = self.signal_rows
        harmonic = self.signal_harmonic if self.load is not None else None
        xtol = 4 * EPS * (seg.t0 + seg.tau) + 1e-300

        def pick(index):
            return None if harmonic is None else harmonic[index]

        def evaluate(index, derivative):
            def f(t, i):
                obs = self._observe(seg, rows[index[i]], t, derivative + 1, pick(index[i]))
                return obs[derivative], obs[derivative + 1]
            return f

        index = [np.flatnonzero(change)]
        lo = [np.zeros(index[0].size)]
        hi = [np.full(index[0].size, seg.tau)]
        f_lo = [v0[index[0]]]
        f_hi = [v1[index[0]]]
        if np.any(tangent):
            ts = np.flatnonzero(tangent)
            t_min = _newton_bracketed(
                evaluate(ts, 2), np.zeros(ts.size), np.full(ts.size, seg.tau), a0[ts], a1[ts],
                seg.tau * a0[ts] / (a0[ts] - a1[ts]), 1e-6 * seg.tau,
            )
            v_min = self._observe(seg, rows[ts], t_min, 1, pick(ts))[1]
            split = (np.sign(v_min) != carry[ts]) & (np.abs(v_min) > noise[ts])
            if np.any(split):
                ts, tm, vm = ts[split], t_min[split], v_min[split]
                index += [ts, ts]
                lo += [np.zeros(ts.size), tm]
                hi += [tm, np.full(ts.size, seg.tau)]
                f_lo += [v0[ts], vm]
                f_hi += [vm, v1[ts]]
        index = np.concatenate(index).astype(int)
        if index.size:
            a = np.concatenate(lo)
            b = np.concatenate(hi)
            fa = np.concatenate(f_lo)
            fb = np.concatenate(f_hi)
            # a velocity at round-off at an end (an extremum at a switch): the extremum is there
            quiet_a = (fa * fb > 0) & (np.abs(fa) <= noise[index])
            quiet_b = (fa * fb > 0) & (np.abs(fb) <= noise[index]) & ~quiet_a
            fa = np.where(quiet_a, 0.0, fa)
            fb = np.where(quiet_b, 0.0, fb)
            keep = fa * fb <= 0
            index, a, b, fa, fb = index[keep], a[keep], b[keep], fa[keep], fb[keep]
            whole = (a == 0.0) & (b == seg.tau)
            with np.errstate(divide="ignore", invalid="ignore"):
                secant = a + (b - a) * fa / (fa - fb)
            guess = np.where(whole, _hermite_guess(v0[index], v1[index], a0[index], a1[index], seg.tau), secant)
            roots = _newton_bracketed(evaluate(index, 1), a, b, fa, fb, guess, xtol, 0.1 * noise[index])
            values = self._observe(seg, rows[index], roots, 0, pick(index))[0] + self.signal_offset[index]
            for i, tau, value in zip(index, roots, values):
                self.log.add(i, seg.t0 + float(tau), value)
        return sign1

    # -- time history ---------------------------------------------------------
    def _history_segment(self, history, seg: _Segment, final: bool):
        if history is None:
            return
        lo, hi = history.pending(seg.t0, seg.t0 + seg.tau, final)
        if hi <= lo:
            return
        local = np.clip(history.times[lo:hi] - seg.t0, 0.0, seg.tau)
        q, velocity = self._modal(seg, local, 1)
        rows = self.dof_rows
        self._fill_history(history, lo, hi, seg.t0 + local, np.real(rows @ q), np.real(rows @ velocity))

    def _fill_history(self, history, lo, hi, times, displacement, velocity):
        """Store the history from the unforced part's physical `displacement`, `velocity` (n_dof, k) at `times`."""
        displacement = displacement + self.offset[:, None]
        if self.load is not None:
            x_p, v_p = self._harmonic_state(times)
            displacement, velocity = displacement + self.basis @ x_p, velocity + self.basis @ v_p
            if self.coordinates.rigid is not None:
                x_r, v_r = self.coordinates.rigid_motion(times)
                displacement, velocity = displacement + x_r, velocity + v_r
        history.fill(lo, hi, displacement, velocity)
