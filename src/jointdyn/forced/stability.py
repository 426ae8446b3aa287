"""Stability of a periodic forced response by Hill's method.

A small perturbation ``dx`` of the periodic motion ``x(theta)``,
``theta = omega t``, obeys the equation of motion linearised about it. By
Floquet theory it grows or decays as ``exp(lambda t) p(t)`` with ``p``
periodic; Hill's method writes ``p`` in the harmonic basis of the balance
(:class:`~jointdyn.backbone.harmonic.HarmonicBasis`) and turns the
linearised equation into the quadratic eigenproblem::

    (lambda^2 M_H + lambda D_H + J) v = 0,
    M_H = I ⊗ M,   D_H = I ⊗ C + 2 omega (V ⊗ M),

where ``J`` is the Jacobian of the harmonic-balance residual at the
solution (the linear part ``S(omega)`` plus the joints' ``dF/dq`` of the
AFT) and ``V`` the basis' derivative operator
(:func:`~jointdyn.backbone.harmonic.velocity_operator`):
``x' = exp(lambda t)(lambda p + omega p')`` and
``x'' = exp(lambda t)(lambda^2 p + 2 lambda omega p' + omega^2 p'')``.
It is solved in the companion form (real, of size ``2 n_b n_dof``).

**Which eigenvalues.** Each Floquet exponent appears with copies shifted
by ``i omega`` (all harmonics) or ``2 i omega`` (odd harmonics only: a
shift by ``e^(2 i theta)`` keeps the odd harmonics odd); the ``2 n_dof``
eigenvalues of smallest ``|Im lambda|`` are taken as the exponents (the
classical choice; the copies far from the centre are the least accurate).
For a half-wave symmetric motion ``x(theta + pi) = -x(theta)`` the odd
family alone holds every Floquet multiplier ``mu = exp(lambda T)``: the
linearised equation is then invariant under the half-period shift, and a
perturbation of either symmetry class has a representative with odd
harmonics (``exp(lambda t) p_even = exp((lambda - i omega) t) p_odd``),
so a symmetry-breaking instability is not missed.

**Stable** when the largest real part, the growth rate, is at most
:data:`STABILITY_TOLERANCE` times ``omega``. At ``lambda = 0`` the
problem is ``J v = 0``, so the stability changes exactly where the
balance's Jacobian is singular, at the folds; between two folds where
``det J < 0`` the determinant of the real pencil changes sign on
``0 < lambda < inf`` and a real exponent is positive (the middle branch is
unstable).

**Hysteretic joints.** ``J`` contains the AFT's Jacobian, in which a stuck
Jenkins element's force responds to the stretch since its last reversal,
``k (du(theta) - du(theta_a))``. Used as the stiffness of the pencil, the
reversal's term is taken at the same ``exp(lambda t)`` factor as the
current one, i.e. the slider's memory is treated as instantaneous: exact
at ``lambda = 0`` (so the folds and the sign of a real exponent are
right), an approximation of the growth rates elsewhere. This is the usual
Hill treatment of friction in harmonic balance codes. For perturbations at
frequencies well above the forcing the memory's phase is badly wrong:
Hill's method then reports growing perturbations where there are none (a
six-DOF chain with three joints, in the tests; the truss). For joints with
force laws the exact monodromy (:mod:`jointdyn.forced.floquet`) is the
default; Hill's method is what a joint known only by its describing
function allows (one harmonic, where the joint has no memory to
approximate), and it is exact for the Duffing-like test joint's folds.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg

from jointdyn.backbone.harmonic import HarmonicBasis, velocity_operator

#: A growth rate up to this multiple of ``omega`` (1/time per rad/s) counts as stable (round-off of neutral modes).
STABILITY_TOLERANCE = 1e-9


class Hill:
    """Hill's method for one structure and basis: the parts of the companion matrix that do not change.

    Parameters
    ----------
    mass, damping : ndarray, shape (n_dof, n_dof)
        ``M`` (mass) and ``C`` (force*time/length).
    basis : HarmonicBasis
        The basis of the balance.
    """

    def __init__(self, mass: np.ndarray, damping: np.ndarray, basis: HarmonicBasis):
        n = mass.shape[0]
        self.n_dof = n
        self.basis = basis
        self.size = basis.n * n
        self.inverse_mass = np.linalg.inv(mass)
        self.viscous = np.kron(np.eye(basis.n), self.inverse_mass @ damping)
        self.gyroscopic = 2.0 * np.kron(velocity_operator(basis), np.eye(n))

    def exponents(self, jacobian: np.ndarray, omega: float) -> np.ndarray:
        """The Floquet exponents at one solution (module docstring).

        Parameters
        ----------
        jacobian : ndarray, shape (n_b n_dof, n_b n_dof)
            Jacobian of the harmonic-balance residual with respect to the
            coefficients, harmonic-major (force/length).
        omega : float
            Fundamental angular frequency (rad/s).

        Returns
        -------
        ndarray of complex, shape (2 n_dof,)
            The exponents ``lambda`` (1/time) of smallest ``|Im lambda|``,
            sorted by decreasing real part.
        """
        n, size, n_b = self.n_dof, self.size, self.basis.n
        companion = np.zeros((2 * size, 2 * size))
        companion[:size, size:] = np.eye(size)
        if n == 1:
            companion[size:, :size] = -self.inverse_mass[0, 0] * np.asarray(jacobian)
        else:
            blocks = np.asarray(jacobian).reshape(n_b, n, n_b, n)
            companion[size:, :size] = -np.einsum("de,iekf->idkf", self.inverse_mass, blocks).reshape(size, size)
        companion[size:, size:] = -(self.viscous + omega * self.gyroscopic)
        values = scipy.linalg.eigvals(companion, overwrite_a=True, check_finite=False)
        central = values[np.argsort(np.abs(values.imag), kind="stable")[:2 * n]]
        return central[np.argsort(-central.real, kind="stable")]


def hill_exponents(jacobian: np.ndarray, mass: np.ndarray, damping: np.ndarray, basis: HarmonicBasis,
                   omega: float) -> np.ndarray:
    """:meth:`Hill.exponents` for one solution (builds the :class:`Hill` operator each call)."""
    return Hill(mass, damping, basis).exponents(jacobian, omega)


def growth_rate(exponents: np.ndarray) -> float:
    """The largest real part of `exponents` (1/time): negative for a stable solution."""
    return float(np.max(exponents.real))


def is_stable(rate: float, omega: float) -> bool:
    """Whether a growth rate `rate` (1/time) at `omega` (rad/s) counts as stable (:data:`STABILITY_TOLERANCE`)."""
    return bool(rate <= STABILITY_TOLERANCE * omega)
