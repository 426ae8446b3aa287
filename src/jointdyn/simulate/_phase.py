"""Closed-form solution of one linear phase, and what both integrators share.

Between stick/slip switches a structure with Jenkins joints is linear with
constant coefficients (NOTES.md §4). With the *pattern* fixed (which joints
are stuck, which slip and in which direction)::

    M x'' + C x' + K_p x = f_p
    K_p = K + sum_{stuck} k_j b_j b_j^T
    f_p = sum_{stuck} k_j b_j y_j - sum_{slipping} s_j muN_j b_j

This module solves that system in closed form (:class:`EigenPropagator`, with
:class:`ExpmPropagator` as the robust fallback), and holds the pieces both
integrators need: the joint data as arrays, the stored energy, and the
"no joint can slip again" certificate of the all-stuck system
(:class:`StuckEquilibrium`).

Under an external load ``F cos(omega t)`` each phase's solution gains the
particular solution ``Re(X e^{i omega t})``,
``X = (K_p - omega^2 M + i omega C)^-1 F`` (:func:`particular_amplitude`,
:class:`HarmonicPart`); the homogeneous part starts from the state minus
the particular one, so everything stays a sum of exponentials.

Units are the user's consistent set throughout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jointdyn import _lazy

from jointdyn.structure import JointElements

EPS = float(np.finfo(float).eps)

#: Above this condition number of the eigenvector matrix (in the scaled,
#: mass-normalised coordinates) the eigen-decomposition is not trusted and
#: the matrix-exponential path is used (defective or nearly defective ``A``:
#: critical damping, undamped rigid-body modes).
CONDITION_LIMIT = 100.0

#: Harmonic forcing is refused as resonant when the smallest singular value
#: of the mass-normalised impedance ``L^-1 (K_p - omega^2 M + i omega C) L^-T``
#: is below this fraction of ``omega^2``: for an undamped mode, a relative
#: distance ``|omega_r^2 - omega^2| / omega^2`` below it (the particular
#: solution's round-off would be about ``eps`` over it).
RESONANCE_TOLERANCE = 1e-9


class ResonanceError(ValueError):
    """Harmonic forcing at an undamped natural frequency of a stick/slip pattern (no periodic particular solution)."""


def particular_amplitude(mass_factor, damping, stiffness, load, omega: float, what: str = "the structure"):
    """The particular solution's amplitude ``X`` of ``M x'' + C x' + K_p x = F cos(omega t)`` (complex, length).

    Parameters
    ----------
    mass_factor : ndarray, shape (n, n)
        Lower Cholesky factor ``L`` of the mass matrix.
    damping, stiffness : ndarray, shape (n, n)
        ``C`` and ``K_p``.
    load : ndarray, shape (n,)
        ``F`` (force).
    omega : float
        Angular frequency (rad/time), > 0.
    what : str
        The system, for the message (e.g. the pattern's stuck joints).

    Returns
    -------
    ndarray, complex, shape (n,)
        ``X`` with ``x_p(t) = Re(X exp(i omega t))``.

    Raises
    ------
    ResonanceError
        (a ValueError) If ``omega`` is an undamped natural frequency of the
        system to within :data:`RESONANCE_TOLERANCE`: there the response
        grows secularly and has no periodic particular solution. The message
        names `omega` and the mode's frequency.

    Notes
    -----
    ``(K_p - omega^2 M + i omega C) X = F``, solved in mass-normalised
    coordinates ``Z = L^-1 (K_p - omega^2 M + i omega C) L^-T``,
    ``X = L^-T Z^-1 L^-1 F``; the resonance test is on the singular values
    of ``Z``.
    """
    n = mass_factor.shape[0]
    if n == 0:
        return np.zeros(0, dtype=complex)
    inverse = np.linalg.inv(mass_factor)
    impedance = inverse @ (stiffness - omega**2 * (mass_factor @ mass_factor.T) + 1j * omega * damping) @ inverse.T
    u, singular, vh = np.linalg.svd(impedance)
    if singular[-1] <= RESONANCE_TOLERANCE * omega**2:
        mode = vh[-1].conj()
        k_tilde = inverse @ stiffness @ inverse.T
        frequency = math.sqrt(max(float(np.real(mode.conj() @ k_tilde @ mode)), 0.0))
        raise ResonanceError(
            f"harmonic forcing at omega = {omega:.10g} rad/time resonates with an undamped mode of {what} "
            f"(natural frequency {frequency:.10g} rad/time, nothing damps it): the response grows without a "
            f"periodic particular solution; add damping to that mode or choose another `omega`"
        )
    reduced = inverse @ np.asarray(load, dtype=float)
    return inverse.T @ (vh.conj().T @ ((u.conj().T @ reduced) / singular))


@dataclass(frozen=True)
class HarmonicPart:
    """The particular solution of one pattern under ``F cos(omega t)``.

    Attributes
    ----------
    omega : float
        Angular frequency (rad/time).
    load : ndarray, shape (n,)
        ``F`` (force).
    amplitude : ndarray, complex, shape (n,)
        ``X`` (length): ``x_p(t) = Re(X exp(i omega t))``, absolute time.
    rows : ndarray, complex, shape (n_rows,)
        Amplitude of the observed rows' harmonic part (``L X`` plus any
        harmonic motion outside the coordinates, such as the forced
        decoupled directions).
    """

    omega: float
    load: np.ndarray
    amplitude: np.ndarray
    rows: np.ndarray


def stored_energy(structure, joints: JointElements, displacement, velocity, forces) -> float:
    """``0.5 x^T K x + 0.5 v^T M v + sum_j 0.5 f_j^2 / k_j`` (energy)."""
    x = np.asarray(displacement, dtype=float)
    v = np.asarray(velocity, dtype=float)
    joint_part = 0.5 * float(np.sum(np.asarray(forces) ** 2 / joints.stiffness)) if joints.n_elements else 0.0
    return 0.5 * float(x @ structure.stiffness @ x) + 0.5 * float(v @ structure.mass @ v) + joint_part


def pattern_matrices(structure, joints: JointElements, pattern, sliders):
    """``(K_p, f_p)`` of a stick/slip pattern (see the module docstring).

    Parameters
    ----------
    pattern : ndarray of int, shape (n_elements,)
        0 stuck, +1 / -1 slipping with positive / negative force.
    sliders : ndarray, shape (n_elements,)
        Slider positions (length); only those of stuck joints enter.
    """
    pattern = np.asarray(pattern)
    stuck = pattern == 0
    b = joints.connections
    k = np.where(stuck, joints.stiffness, 0.0)
    stiffness = structure.stiffness + (b.T * k) @ b
    force = b.T @ (k * sliders) - b.T @ (np.where(stuck, 0.0, pattern) * joints.slip_force)
    return stiffness, force


# --------------------------------------------------------------------------
# the all-stuck system: equilibrium and no-slip certificate
# --------------------------------------------------------------------------
class StuckEquilibrium:
    """Equilibrium of the all-stuck system and the no-slip certificate.

    With every joint stuck the motion about the equilibrium ``x_p`` (with
    ``K_s x_p = sum_j k_j b_j y_j``, ``K_s`` the all-stuck stiffness) has the
    energy ``E = 0.5 u^T K_s u + 0.5 v^T M v``, ``u = x - x_p``, which does not
    grow for a positive semi-definite damping matrix. On that energy level
    the largest stretch excursion of joint ``j`` is
    ``sqrt(2 E b_j^T K_s^-1 b_j)``, so joint ``j`` can never reach its slip
    force again if::

        E <= (muN_j - |f_j(x_p)|)^2 / (2 k_j^2 b_j^T K_s^-1 b_j)

    The certificate needs ``K_s`` positive definite; :attr:`available` is
    False otherwise (free structures).

    Under ``F cos(omega t)`` (:meth:`forced`) the motion is taken about
    ``x_p + Re(X_s e^{i omega t})`` (``X_s`` the all-stuck particular
    amplitude): the deviation obeys the free all-stuck equation, so its
    energy does not grow, and the joint force is bounded by
    ``|f_j(x_p)| + k_j |b_j @ X_s| + k_j |b_j @ u|``; the margin
    ``muN_j - |f_j(x_p)|`` loses ``k_j |b_j @ X_s|``.
    """

    #: Relative slack on the energy test. At a stick event of an SDF system
    #: the energy equals the bound exactly (the oscillation touches the slip
    #: force tangentially and sticks); a slack far below any physical effect
    #: keeps round-off from deciding.
    SLACK = 1e-12

    def __init__(self, structure, joints: JointElements):
        self._mass = structure.mass
        self._joints = joints
        stiffness = structure.stuck_stiffness()
        self.stiffness = stiffness
        squares = _lazy.linalg().eigvalsh(stiffness, structure.mass)
        self.available = bool(squares[-1] > 0.0 and squares[0] > 1e-12 * squares[-1])
        if self.available:
            self._factor = _lazy.linalg().cho_factor(stiffness)
            b = joints.connections
            kinv_b = _lazy.linalg().cho_solve(self._factor, b.T) if joints.n_elements else np.zeros((len(stiffness), 0))
            self._b_kinv_b = np.einsum("ji,ij->j", b, kinv_b)
        self._harmonic = None

    def forced(self, omega: float, amplitude) -> None:
        """Certify about the forced all-stuck motion: `amplitude` ``X_s`` (complex, length) at `omega` (rad/time)."""
        amplitude = np.asarray(amplitude, dtype=complex)
        joints = self._joints
        self._harmonic = (float(omega), amplitude, joints.stiffness * np.abs(joints.connections @ amplitude))

    def equilibrium(self, sliders) -> np.ndarray:
        """``x_p`` for the given slider positions (length)."""
        joints = self._joints
        load = joints.connections.T @ (joints.stiffness * sliders)
        return _lazy.linalg().cho_solve(self._factor, load)

    def certify(self, displacement, velocity, sliders, time: float = 0.0):
        """``x_p`` if no joint can slip again from this all-stuck state (at `time`, for a forced run), else None."""
        if not self.available:
            return None
        x_p = self.equilibrium(sliders)
        u = displacement - x_p
        if self._harmonic is not None:
            omega, amplitude, _ = self._harmonic
            rotated = amplitude * complex(math.cos(omega * time), math.sin(omega * time))
            u = u - np.real(rotated)
            velocity = velocity - np.real(1j * omega * rotated)
        energy = 0.5 * float(u @ self.stiffness @ u) + 0.5 * float(velocity @ self._mass @ velocity)
        joints = self._joints
        if joints.n_elements == 0:
            return x_p
        margin = joints.slip_force - np.abs(joints.forces(x_p, sliders))
        if self._harmonic is not None:
            margin = margin - self._harmonic[2]
        if np.any(margin < 0.0):
            return None
        bound = margin**2 / (2.0 * joints.stiffness**2 * self._b_kinv_b)
        if energy <= float(np.min(bound)) * (1.0 + self.SLACK):
            return x_p
        return None


# --------------------------------------------------------------------------
# closed-form propagators
# --------------------------------------------------------------------------
def _phi(mu, tau):
    """``(exp(mu tau) - 1) / mu`` elementwise, ``tau`` where ``mu == 0``.

    `mu` complex array, `tau` a float or an array broadcasting with `mu`.
    ``np.expm1`` is accurate for complex arguments (it uses ``expm1`` of the
    real part and ``sin^2`` of half the imaginary part).
    """
    mu = np.asarray(mu)
    zero = mu == 0
    safe = np.where(zero, 1.0, mu)
    return np.where(zero, tau, np.expm1(safe * tau) / safe)


class _Mapping:
    """Balanced coordinates of one pattern's system.

    With ``M = L L^T`` (Cholesky) and ``L^-1 K_p L^-T = U diag(omega^2) U^T``
    the undamped modal coordinates are ``eta = U^T L^T x``. Each modal
    velocity is scaled by its own frequency ``s_i`` (``omega_i``, or the
    modal damping rate for a rigid-body mode): the state is
    ``(eta, p)`` with ``eta' = S p``. In these coordinates the eigenvector
    matrix of a lightly damped structure is nearly unitary, whatever the
    spread of its frequencies, so its condition number measures genuine
    near-defectiveness (critical damping, coupled repeated frequencies).

    ``x = T eta`` and ``v = T S p`` with ``T = L^-T U``; the modal damping is
    ``D = T^T C T``.
    """

    def __init__(self, mass_factor, damping, stiffness):
        lower = mass_factor
        n = lower.shape[0]
        self.n = n
        inv_lower = np.linalg.inv(lower)
        k_tilde = inv_lower @ stiffness @ inv_lower.T
        squares, modes = np.linalg.eigh(0.5 * (k_tilde + k_tilde.T))
        top = float(np.max(squares)) if n else 0.0
        omega = np.sqrt(np.clip(squares, 0.0, None))
        rigid = squares <= 1e-14 * top if top > 0 else np.ones(n, dtype=bool)
        self.to_physical = inv_lower.T @ modes  # T: x = T eta
        self.from_physical = modes.T @ lower.T  # T^-1
        modal_damping = self.to_physical.T @ damping @ self.to_physical
        self.modal_damping = 0.5 * (modal_damping + modal_damping.T)
        rate = np.abs(np.diag(self.modal_damping))
        fallback = float(np.max(omega)) if top > 0 else float(np.max(rate, initial=0.0)) or 1.0
        scale = np.where(rigid, np.where(rate > 0, rate, fallback), omega)
        self.scale = scale
        self.omega_squared = np.where(rigid, 0.0, squares)

    def state_matrix(self) -> np.ndarray:
        """``A`` of ``(eta, p)' = A (eta, p) + forcing``."""
        n = self.n
        s = self.scale
        return np.block(
            [
                [np.zeros((n, n)), np.diag(s)],
                [-np.diag(self.omega_squared / s), -(self.modal_damping * s[None, :]) / s[:, None]],
            ]
        )

    def state(self, displacement, velocity) -> np.ndarray:
        return np.concatenate([self.from_physical @ displacement, (self.from_physical @ velocity) / self.scale])

    def forcing(self, force) -> np.ndarray:
        """The p-equation forcing ``S^-1 T^T f``."""
        return (self.to_physical.T @ force) / self.scale


def make_propagator(mass_factor, damping, stiffness, rows):
    """Closed-form solver for ``M x'' + C x' + K_p x = f``, f constant.

    Parameters
    ----------
    mass_factor : ndarray, shape (n, n)
        Lower Cholesky factor of the mass matrix.
    damping, stiffness : ndarray, shape (n, n)
        ``C`` and ``K_p``.
    rows : ndarray, shape (n_rows, n)
        Observation rows ``L``: the integrators look at ``L x`` and ``L v``.

    Returns
    -------
    EigenPropagator or ExpmPropagator
        The eigen path if the eigenvector matrix is well conditioned
        (:data:`CONDITION_LIMIT`), else the matrix-exponential path.
    """
    mapping = _Mapping(mass_factor, damping, stiffness)
    a = mapping.state_matrix()
    eigenvalues, vectors = np.linalg.eig(a)
    condition = float(np.linalg.cond(vectors)) if a.size else 1.0
    if np.isfinite(condition) and condition <= CONDITION_LIMIT:
        return EigenPropagator(mapping, damping, rows, eigenvalues, vectors, condition)
    return ExpmPropagator(mapping, damping, rows, eigenvalues)


@dataclass
class PhaseStart:
    """Phase-specific data of a propagator (initial state and forcing).

    Eigen path: modal initial state `q0`, modal forcing `h`, ``d = lambda q0 + h``,
    and ``u = q0 + h / lambda``, ``w = -h / lambda`` (``x = X (e u + w)``) for
    the eigenvalues away from zero.
    Expm path: `q0` is the augmented initial state; `boundaries` caches the
    state at multiples of the propagation chunk.
    Forced: `harmonic` is ``exp(i omega t0)`` (the phase's start on the
    forcing's clock); the homogeneous part starts from the state minus the
    particular solution there. None for a phase without forcing.
    """

    q0: np.ndarray
    h: np.ndarray | None = None
    d: np.ndarray | None = None
    u: np.ndarray | None = None
    w: np.ndarray | None = None
    boundaries: list | None = None
    harmonic: complex | None = None


class _PropagatorBase:
    """Shared interface of the two closed-form paths.

    The integrator observes rows ``L`` (joint stretches, DOF displacements,
    modal coordinates) through ``observe(phase, t, order, rows)``: the
    ``order``-th time derivative of ``L[rows] x`` at phase-local times ``t``
    (``order`` 1 is ``L v``, 2 is ``L a``).
    """

    kind = ""
    condition = 1.0
    #: The pattern's particular solution under harmonic forcing (:meth:`add_harmonic`), or None.
    harmonic = None

    def __init__(self, mapping: _Mapping, eigenvalues):
        self.mapping = mapping
        self.n = mapping.n
        imag = np.abs(np.imag(eigenvalues))
        #: Highest oscillation frequency ``max |Im lambda|`` (rad/time); the forcing's too when forced.
        self.max_frequency = float(np.max(imag)) if imag.size else 0.0
        #: Fastest rate ``max |lambda|`` (1/time): oscillation or decay; the forcing's too when forced.
        self.max_rate = float(np.max(np.abs(eigenvalues))) if imag.size else 0.0

    # -- harmonic forcing ------------------------------------------------------
    def add_harmonic(self, harmonic: HarmonicPart, damping) -> None:
        """Make the phases of this propagator forced by ``F cos(omega t)`` (see :class:`HarmonicPart`).

        With ``a = i omega X`` (so ``v_p = Re(a e^{i omega t})``) the energy
        terms that need only the particular solution are prepared here.
        """
        self.harmonic = harmonic
        omega = harmonic.omega
        self.max_frequency = max(self.max_frequency, omega)
        self.max_rate = max(self.max_rate, omega)
        a = 1j * omega * harmonic.amplitude
        self._h_ca = damping @ a  # C a
        self._h_aca = complex(a @ damping @ a)  # a^T C a
        self._h_ahca = float(np.real(a.conj() @ damping @ a))  # a^H C a
        self._h_fa = complex(harmonic.load @ a)  # F^T a
        self._h_damped = bool(np.any(damping != 0.0))

    def _particular_start(self, displacement, velocity, t0):
        """``(x0 - x_p(t0), v0 - v_p(t0), exp(i omega t0))``: the homogeneous part's start."""
        omega = self.harmonic.omega
        g = complex(math.cos(omega * t0), math.sin(omega * t0))
        rotated = self.harmonic.amplitude * g
        return displacement - np.real(rotated), velocity - np.real(1j * omega * rotated), g

    def _harmonic_factor(self, phase, t, order):
        """``(i omega)^order exp(i omega t0) exp(i omega t)`` at phase-local `t` (array)."""
        omega = self.harmonic.omega
        return (1j * omega) ** order * phase.harmonic * np.exp(1j * omega * np.asarray(t, dtype=float))

    def _harmonic_rows(self, phase, t, order, rows):
        """The harmonic part of ``observe``: shape (len(rows), len(t))."""
        factor = self._harmonic_factor(phase, np.reshape(t, -1), order)
        return np.real(np.atleast_1d(self.harmonic.rows[rows])[:, None] * factor[None, :])

    def _harmonic_states(self, phase, t):
        """The particular solution's ``(x, v)`` at phase-local times `t`, each (n, len(t))."""
        amplitude = self.harmonic.amplitude[:, None]
        return (np.real(amplitude * self._harmonic_factor(phase, t, 0)[None, :]),
                np.real(amplitude * self._harmonic_factor(phase, t, 1)[None, :]))

    def _harmonic_energy(self, phase, tau, homogeneous):
        """``(viscous, work)`` terms of a forced phase beyond the homogeneous viscous integral (energy).

        `homogeneous` is ``integral_0^tau v_h(s) exp(i omega s) ds`` (complex, (n,)) of
        the homogeneous velocity ``v_h``. With ``g = exp(i omega t0)``::

            viscous += 2 Re(g (C a)^T int) + 0.5 a^H C a tau + 0.5 Re(g^2 a^T C a phi(2 i omega, tau))
            work     = Re(g F^T int)        + 0.5 Re(F^T a) tau + 0.5 Re(g^2 F^T a phi(2 i omega, tau))
        """
        omega = self.harmonic.omega
        g = phase.harmonic
        twice = 2j * omega
        phi2 = complex(np.expm1(twice * tau) / twice)
        g2 = g * g
        work = (float(np.real(g * (self.harmonic.load @ homogeneous))) + 0.5 * float(np.real(self._h_fa)) * tau
                + 0.5 * float(np.real(g2 * self._h_fa * phi2)))
        viscous = 0.0
        if self._h_damped:
            viscous = (2.0 * float(np.real(g * (self._h_ca @ homogeneous))) + 0.5 * self._h_ahca * tau
                       + 0.5 * float(np.real(g2 * self._h_aca * phi2)))
        return viscous, work

    def work(self, phase, tau) -> float:
        """``integral_0^tau F^T v cos(omega (t0 + t)) dt`` (energy), the work of the load in the phase; 0 unforced."""
        if phase.harmonic is None or tau <= 0.0:
            return 0.0
        return self._harmonic_energy(phase, tau, self._homogeneous_integral(phase, tau))[1]

    def observe_many(self, phase, t, requests):
        """Several ``(order, rows)`` observations at the same times."""
        return [self.observe(phase, t, order, rows) for order, rows in requests]

    def observe_scalar(self, phase, t, order, row) -> float:
        return float(self.observe_pairs(phase, np.array([float(t)]), order, np.array([row]))[0])

    def state(self, phase, t):
        """``(x, v)`` at the phase-local time `t` (scalar), physical coordinates."""
        x, v = self.states(phase, np.array([float(t)]))
        return x[:, 0], v[:, 0]


class EigenPropagator(_PropagatorBase):
    """Closed form by eigen-decomposition of the state matrix.

    With ``A = W diag(lambda) W^-1`` (balanced coordinates, see
    :class:`_Mapping`), ``q0 = W^-1 z0`` and ``h = W^-1 g`` (``g`` the
    constant forcing)::

        x(t) = X (exp(lambda t) q0 + phi(lambda, t) h),   phi = (e^{lambda t} - 1) / lambda
        v(t) = X exp(lambda t) d,                            d = lambda q0 + h

    where ``X`` is the displacement part of the eigenvectors in physical
    coordinates. Only ``X`` is used (``v`` is the exact derivative of ``x``
    because ``X h = 0``), so no division by a small eigenvalue occurs: a
    damped rigid-body drift (``lambda = 0``) is handled by ``phi(0, t) = t``.
    Higher derivatives: ``x^(k) = X exp(lambda t) lambda^(k-1) d``.

    The viscous dissipation of a phase, with ``G = X^T C X``::

        integral_0^tau v^T C v dt = d^T (G o Phi) d,   Phi_ij = phi(lambda_i + lambda_j, tau)

    Its round-off grows like ``cond(W)^2`` (near-equal eigenvalues make
    large cancelling terms), hence the low :data:`CONDITION_LIMIT`.

    Forced (:meth:`add_harmonic`): ``x`` gains ``Re(X g e^{i omega t})``
    (``g = e^{i omega t0}``) and ``q0`` is that of the state minus it; the
    integral of the homogeneous velocity against ``e^{i omega t}``, needed
    by the viscous and work integrals, is ``X (d o phi(lambda + i omega, tau))``.
    """

    kind = "eigen"

    def __init__(self, mapping, damping, rows, eigenvalues, vectors, condition):
        super().__init__(mapping, eigenvalues)
        n = self.n
        self.eigenvalues = eigenvalues
        self.condition = condition
        self.inverse = np.linalg.inv(vectors)
        displacement_part = mapping.to_physical @ vectors[:n]  # X
        self.displacement_part = displacement_part
        self.rows = rows @ displacement_part  # (n_rows, 2n), complex
        self.gram = displacement_part.T @ damping @ displacement_part
        self._damped = bool(np.any(damping != 0.0))
        #: eigenvalues near zero (rigid-body drift): use phi = expm1(lambda t) / lambda
        self._small = np.abs(eigenvalues) <= 1e-3 * self.max_rate
        self._any_small = bool(np.any(self._small))

    def start(self, displacement, velocity, force, t0: float = 0.0) -> PhaseStart:
        """The phase from `displacement`, `velocity` under the constant pattern force `force`, at time `t0`."""
        m = self.mapping
        g = None
        if self.harmonic is not None:
            displacement, velocity, g = self._particular_start(displacement, velocity, t0)
        forcing = np.concatenate([np.zeros(self.n), m.forcing(force)])
        q0 = self.inverse @ m.state(displacement, velocity)
        h = self.inverse @ forcing
        lam = self.eigenvalues
        big = ~self._small
        # x(t) = X (e u + w) for the eigenvalues away from zero (no expm1 needed)
        u = q0.copy()
        w = np.zeros_like(q0)
        u[big] = q0[big] + h[big] / lam[big]
        w[big] = -h[big] / lam[big]
        return PhaseStart(q0=q0, h=h, d=lam * q0 + h, u=u, w=w, harmonic=g)

    def _homogeneous_integral(self, phase, tau):
        """``integral_0^tau v_h(s) exp(i omega s) ds`` of the homogeneous velocity, closed form (n,)."""
        return self.displacement_part @ (phase.d * _phi(self.eigenvalues + 1j * self.harmonic.omega, tau))

    def _exponentials(self, t):
        t = np.asarray(t, dtype=float).reshape(1, -1)
        return np.exp(self.eigenvalues[:, None] * t), t

    def _coefficients(self, phase, e, t, order: int):
        """Modal coefficients of the ``order``-th derivative of x, shape (2n, m)."""
        if order > 0:
            if order == 1:
                return e * phase.d[:, None]
            return e * (phase.d * self.eigenvalues ** (order - 1))[:, None]
        c = e * phase.u[:, None] + phase.w[:, None]
        if self._any_small:
            s = self._small
            lam = self.eigenvalues[s][:, None]
            c[s] = e[s] * phase.q0[s, None] + _phi(lam, t) * phase.h[s, None]
        return c

    def observe(self, phase, t, order, rows=slice(None)):
        e, tt = self._exponentials(t)
        out = np.real(self.rows[rows] @ self._coefficients(phase, e, tt, order))
        if phase.harmonic is not None:
            out = out + self._harmonic_rows(phase, t, order, rows)
        return out

    def observe_many(self, phase, t, requests):
        e, tt = self._exponentials(t)
        out = [np.real(self.rows[rows] @ self._coefficients(phase, e, tt, order)) for order, rows in requests]
        if phase.harmonic is not None:
            out = [o + self._harmonic_rows(phase, t, order, rows) for o, (order, rows) in zip(out, requests)]
        return out

    def observe_pairs(self, phase, t, order, rows):
        """Derivative `order` of row ``rows[k]`` at time ``t[k]``, for each k.

        `order` is an int, or a tuple of ints: then a tuple of arrays is
        returned (one exponential evaluation for all).
        """
        e, tt = self._exponentials(t)
        selected = self.rows[rows].T
        if isinstance(order, tuple):
            out = tuple(np.real(np.sum(selected * self._coefficients(phase, e, tt, k), axis=0)) for k in order)
            if phase.harmonic is not None:
                out = tuple(o + self._harmonic_pairs(phase, t, k, rows) for o, k in zip(out, order))
            return out
        out = np.real(np.sum(selected * self._coefficients(phase, e, tt, order), axis=0))
        if phase.harmonic is not None:
            out = out + self._harmonic_pairs(phase, t, order, rows)
        return out

    def _harmonic_pairs(self, phase, t, order, rows):
        return np.real(self.harmonic.rows[rows] * self._harmonic_factor(phase, t, order))

    def observe_scalar(self, phase, t, order, row) -> float:
        lam = self.eigenvalues
        e = np.exp(lam * t)
        if order == 0:
            coefficients = e * phase.u + phase.w
            if self._any_small:
                s = self._small
                coefficients[s] = e[s] * phase.q0[s] + _phi(lam[s], t) * phase.h[s]
        else:
            coefficients = e * phase.d * lam ** (order - 1)
        value = float(np.real(self.rows[row] @ coefficients))
        if phase.harmonic is not None:
            value += float(np.real(self.harmonic.rows[row] * self._harmonic_factor(phase, t, order)))
        return value

    def states(self, phase, t):
        """``(x, v)``, each shape (n, len(t)), at phase-local times `t`."""
        e, tt = self._exponentials(t)
        x = np.real(self.displacement_part @ self._coefficients(phase, e, tt, 0))
        v = np.real(self.displacement_part @ self._coefficients(phase, e, tt, 1))
        if phase.harmonic is not None:
            xp, vp = self._harmonic_states(phase, np.reshape(t, -1))
            x, v = x + xp, v + vp
        return x, v

    def viscous(self, phase, tau) -> float:
        """``integral_0^tau v^T C v dt`` (energy), closed form (forced: with the particular solution)."""
        if tau <= 0.0 or not (self._damped or (phase.harmonic is not None and self._h_damped)):
            return 0.0
        lam = self.eigenvalues
        weights = self.gram * _phi(lam[:, None] + lam[None, :], tau)
        total = float(np.real(phase.d @ weights @ phase.d))
        if phase.harmonic is not None:
            total += self._harmonic_energy(phase, tau, self._homogeneous_integral(phase, tau))[0]
        return total

    def decay_bound(self, phase, t) -> float:
        """Bound on ``max_i |x_i(t) - x_i(inf)|`` for a nonsingular ``K_p`` (length)."""
        lam = self.eigenvalues
        amplitude = np.abs(self.displacement_part) @ (np.abs(phase.d / lam) * np.exp(np.real(lam) * t))
        return float(np.max(amplitude)) if amplitude.size else 0.0


class ExpmPropagator(_PropagatorBase):
    """Closed form by matrix exponentials of the augmented state matrix.

    The constant forcing is carried as extra state (``s = (eta, p, r)``,
    ``s' = A3 s``, ``r`` constant), so ``s(t) = expm(A3 t) s0`` is exact for
    any ``A``, defective or singular. To keep ``expm`` accurate the time is
    split in chunks of length ``H = 1 / max|lambda|``: the states at
    ``k H`` are propagated by the cached ``expm(A3 H)`` and
    ``s(t) = expm(A3 (t - k H)) s(k H)``.

    The viscous dissipation uses Van Loan's block exponential:
    ``expm([[-A3^T, Q], [0, A3]] h)`` has blocks ``F12``, ``F22`` with
    ``integral_0^h expm(A3 s)^T Q expm(A3 s) ds = F22^T F12``, applied on
    pieces with ``h <= 2 H`` so that the growing ``expm(-A3^T h)`` never
    costs accuracy.

    Forced (:meth:`add_harmonic`): the particular solution is added as on
    the eigen path; the integral of the homogeneous velocity against
    ``e^{i omega t}`` is, on each piece, ``Psi(h) s(t_k)`` with
    ``Psi(h) = integral_0^h expm((A3 + i omega I) s) ds`` (the top-right
    block of ``expm([[A3 + i omega I, I], [0, 0]] h)``).
    """

    kind = "expm"

    def __init__(self, mapping, damping, rows, eigenvalues):
        super().__init__(mapping, eigenvalues)
        n = self.n
        a = mapping.state_matrix()
        self.a3 = np.zeros((3 * n, 3 * n))
        self.a3[: 2 * n, : 2 * n] = a
        self.a3[n : 2 * n, 2 * n :] = np.eye(n)
        self.rows_x = np.zeros((rows.shape[0], 3 * n))
        self.rows_x[:, :n] = rows @ mapping.to_physical
        s = mapping.scale
        self.q = np.zeros((3 * n, 3 * n))
        self.q[n : 2 * n, n : 2 * n] = mapping.modal_damping * s[:, None] * s[None, :]
        self._damped = bool(np.any(damping != 0.0))
        self.chunk = 1.0 / self.max_rate if self.max_rate > 0 else 1.0
        self._step = _lazy.linalg().expm(self.a3 * self.chunk)
        self._van_loan = {}

    def start(self, displacement, velocity, force, t0: float = 0.0) -> PhaseStart:
        """The phase from `displacement`, `velocity` under the constant pattern force `force`, at time `t0`."""
        m = self.mapping
        g = None
        if self.harmonic is not None:
            displacement, velocity, g = self._particular_start(displacement, velocity, t0)
        state = np.concatenate([m.state(displacement, velocity), m.forcing(force)])
        return PhaseStart(q0=state, boundaries=[state], harmonic=g)

    def _homogeneous_integral(self, phase, tau):
        """``integral_0^tau v_h(s) exp(i omega s) ds`` of the homogeneous velocity, on pieces (n,)."""
        pieces = max(1, int(np.ceil(tau / (2.0 * self.chunk))))
        h = tau / pieces
        starts = self._augmented(phase, h * np.arange(pieces))
        omega = self.harmonic.omega
        combined = self._psi(h) @ (starts @ np.exp(1j * omega * h * np.arange(pieces)))
        n = self.n
        m = self.mapping
        return m.to_physical @ (m.scale * combined[n : 2 * n])

    def _psi(self, h):
        cache = self.__dict__.setdefault("_psi_cache", {})
        key = float(h)
        if key not in cache:
            size = self.a3.shape[0]
            block = np.zeros((2 * size, 2 * size), dtype=complex)
            block[:size, :size] = self.a3 + 1j * self.harmonic.omega * np.eye(size)
            block[:size, size:] = np.eye(size)
            if len(cache) > 64:
                cache.clear()
            cache[key] = _lazy.linalg().expm(block * h)[:size, size:]
        return cache[key]

    def _augmented(self, phase, t):
        """Augmented states, shape (3n, len(t))."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        k = np.floor(t / self.chunk).astype(int)
        k = np.clip(k, 0, None)
        bounds = phase.boundaries
        while len(bounds) <= int(np.max(k, initial=0)):
            bounds.append(self._step @ bounds[-1])
        rest = t - k * self.chunk
        exps = _lazy.linalg().expm(self.a3[None, :, :] * rest[:, None, None])
        starts = np.stack([bounds[i] for i in k])  # (m, 3n)
        return np.einsum("mij,mj->im", exps, starts)

    def _derivative(self, states, order):
        for _ in range(order):
            states = self.a3 @ states
        return states

    def observe(self, phase, t, order, rows=slice(None)):
        out = self.rows_x[rows] @ self._derivative(self._augmented(phase, t), order)
        if phase.harmonic is not None:
            out = out + self._harmonic_rows(phase, t, order, rows)
        return out

    def observe_many(self, phase, t, requests):
        states = self._augmented(phase, t)
        out = [self.rows_x[rows] @ self._derivative(states, order) for order, rows in requests]
        if phase.harmonic is not None:
            out = [o + self._harmonic_rows(phase, t, order, rows) for o, (order, rows) in zip(out, requests)]
        return out

    def observe_pairs(self, phase, t, order, rows):
        """Derivative `order` (int or tuple of ints) of row ``rows[k]`` at ``t[k]``."""
        states = self._augmented(phase, t)
        selected = self.rows_x[rows].T
        orders = order if isinstance(order, tuple) else (order,)
        out = []
        current, level = states, 0
        for k in sorted(set(orders)):
            while level < k:
                current = self.a3 @ current
                level += 1
            out.append((k, np.sum(selected * current, axis=0)))
        lookup = dict(out)
        if phase.harmonic is not None:
            lookup = {k: value + np.real(self.harmonic.rows[rows] * self._harmonic_factor(phase, t, k))
                      for k, value in lookup.items()}
        return tuple(lookup[k] for k in orders) if isinstance(order, tuple) else lookup[order]

    def states(self, phase, t):
        s = self._augmented(phase, t)
        n = self.n
        m = self.mapping
        x, v = m.to_physical @ s[:n], m.to_physical @ (m.scale[:, None] * s[n : 2 * n])
        if phase.harmonic is not None:
            xp, vp = self._harmonic_states(phase, np.atleast_1d(np.asarray(t, dtype=float)))
            x, v = x + xp, v + vp
        return x, v

    def _gramian(self, h):
        key = float(h)
        if key not in self._van_loan:
            size = self.a3.shape[0]
            block = np.zeros((2 * size, 2 * size))
            block[:size, :size] = -self.a3.T
            block[:size, size:] = self.q
            block[size:, size:] = self.a3
            big = _lazy.linalg().expm(block * h)
            gram = big[size:, size:].T @ big[:size, size:]
            if len(self._van_loan) > 64:
                self._van_loan.clear()
            self._van_loan[key] = 0.5 * (gram + gram.T)
        return self._van_loan[key]

    def viscous(self, phase, tau) -> float:
        """``integral_0^tau v^T C v dt`` (energy), Van Loan on pieces (forced: with the particular solution)."""
        if not self._damped or tau <= 0.0:
            return 0.0
        pieces = max(1, int(np.ceil(tau / (2.0 * self.chunk))))
        h = tau / pieces
        starts = self._augmented(phase, h * np.arange(pieces))
        total = float(np.einsum("ik,ij,jk->", starts, self._gramian(h), starts))
        if phase.harmonic is not None:
            total += self._harmonic_energy(phase, tau, self._homogeneous_integral(phase, tau))[0]
        return total

    def decay_bound(self, phase, t) -> float:
        """Deviation of the state from its equilibrium at `t` (length), nonsingular ``K_p``."""
        s = self._augmented(phase, [t])[:, 0]
        n = self.n
        m = self.mapping
        eta_eq = m.scale * s[2 * n :] / m.omega_squared  # S^-1 Omega^2 eta = r
        x_dev = m.to_physical @ (s[:n] - eta_eq)
        v = m.to_physical @ (m.scale * s[n : 2 * n])
        return float(np.max(np.abs(x_dev)) + np.max(np.abs(v)) / np.sqrt(np.min(m.omega_squared)))


# --------------------------------------------------------------------------
# roots
# --------------------------------------------------------------------------
def refine_roots(evaluate, a, b, fa, fb, xtol, max_iter=200):
    """Vectorised safeguarded Newton iteration on brackets (rtsafe).

    Parameters
    ----------
    evaluate : callable
        ``evaluate(t, index) -> (f, df)``: function and derivative at times
        ``t`` for the brackets ``index``.
    a, b : ndarray
        Brackets with ``fa * fb <= 0``.
    fa, fb : ndarray
        Function values there.
    xtol : ndarray or float
        Absolute tolerance on the root (same units as `a`).

    Returns
    -------
    ndarray
        Roots, one per bracket. Newton steps are taken only when they stay in
        the bracket and shrink fast enough, else bisection: convergence is
        guaranteed, quadratic near simple roots.
    """
    a = np.array(a, dtype=float)
    b = np.array(b, dtype=float)
    fa = np.array(fa, dtype=float)
    fb = np.array(fb, dtype=float)
    xtol = np.broadcast_to(np.asarray(xtol, dtype=float), a.shape).copy()
    root = np.where(fa == 0.0, a, np.where(fb == 0.0, b, np.nan))
    # orient: lo has f < 0, hi has f > 0
    swap = fa > 0
    lo = np.where(swap, b, a)
    hi = np.where(swap, a, b)
    active = np.isnan(root)
    t = 0.5 * (lo + hi)
    step_old = np.abs(hi - lo)
    step = step_old.copy()
    index = np.flatnonzero(active)
    if index.size:
        f, df = evaluate(t[index], index)
    for _ in range(max_iter):
        if index.size == 0:
            break
        ti, lo_i, hi_i = t[index], lo[index], hi[index]
        exact = f == 0.0
        root[index[exact]] = ti[exact]
        # bracket update
        neg = f < 0.0
        lo_i = np.where(neg, ti, lo_i)
        hi_i = np.where(neg, hi_i, ti)
        lo[index], hi[index] = lo_i, hi_i
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = ti - f / df
        inside = np.isfinite(newton) & ((newton - lo_i) * (newton - hi_i) <= 0.0)
        newton_step = np.abs(newton - ti)
        converged = inside & (newton_step <= xtol[index])
        fast = np.abs(2.0 * f) < np.abs(step_old[index] * df)
        use_newton = inside & fast
        new_t = np.where(use_newton | converged, newton, 0.5 * (lo_i + hi_i))
        step_old[index] = step[index]
        step[index] = np.abs(new_t - ti)
        narrow = np.abs(hi_i - lo_i) <= xtol[index]
        new_t = np.where(narrow & ~converged, 0.5 * (lo_i + hi_i), new_t)
        done = exact | converged | narrow
        finished = index[done & ~exact]
        root[finished] = new_t[done & ~exact]
        keep = ~done
        index = index[keep]
        t[index] = new_t[keep]
        if index.size:
            f, df = evaluate(t[index], index)
    if index.size:
        root[index] = t[index]
    return root
