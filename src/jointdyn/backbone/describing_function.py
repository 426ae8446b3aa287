"""The describing-function backbone: the single-harmonic nonlinear mode (route ``"describing-function"``).

At modal amplitude ``a`` every joint is replaced by its describing function
at the stretch amplitude the mode gives it, ``B_j = |b_j . u| a`` (paper,
Eqs. 3-7), and the mode shape ``u`` and frequency solve the amplitude-
dependent eigenproblem of the ``"physical"`` modal linearisation
(:mod:`jointdyn.estimate.modal`) with the instantaneous, not averaged,
joint stiffness::

    (K_o + sum_j k_j(B_j) b_j b_j^T - omega^2 M) u = 0,   u^T M u = 1,
    k_j(B) = F_c,j(B) / B      (the stuck stiffness at B = 0)

The damping ratio is the energy balance of the single-harmonic motion
``x = a u cos(omega t)``::

    E_d = sum_j pi B_j (-F_s,j(B_j)) + pi omega a^2 u^T C u
    zeta = E_d / (2 pi omega^2 a^2)

which for a single DOF is the Half-Cycle method's instantaneous damping
ratio (paper, Eqs. 11-13) and the EPMC's at one harmonic exactly. On
several DOF the EPMC at one harmonic solves the complex version of the
same balance (the friction and viscous damping shift the mode only at
second order unless they are proportional to the mass); the two agree
to that order.

**Solver.** The fixed point the physical variant iterates is solved by
Newton's method on ``(u, omega^2)`` with the analytic Jacobian
``[[K_t - omega^2 M, -M u], [u^T M, 0]]``,
``K_t = K_o + sum_j F_c,j'(B_j) b_j b_j^T`` (``d(k(B) B)/dB = F_c'``), from
the stuck mode at a small amplitude, continued in ``ln a``
(:func:`~jointdyn.backbone.continuation.sweep`); the shape is followed by
continuity, so a mode keeps its identity where frequencies cross.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from jointdyn import _validate
from jointdyn.backbone import _common, continuation
from jointdyn.results.backbone import Backbone
from jointdyn.structure import Structure


@dataclass(frozen=True, kw_only=True)
class DescribingFunction:
    """Options of the describing-function route (``"describing-function"``).

    Parameters
    ----------
    tolerance : float
        Newton's convergence: largest step in the shape and in ``omega^2``
        relative to ``max(1, |value|)`` (-), > 0.
    max_iterations : int
        Newton iterations allowed per amplitude, >= 1.
    """

    tolerance: float = 1e-12
    max_iterations: int = 40
    name = "describing-function"

    def __post_init__(self):
        object.__setattr__(self, "tolerance", _validate.positive("tolerance", self.tolerance))
        value = self.max_iterations
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"`max_iterations` must be an integer >= 1, got {value!r}")

    def compute(self, structure: Structure, mode: int, amplitudes: np.ndarray, release=None,
                harmonics=None) -> Backbone:
        """The backbone of `mode` at `amplitudes` (checked by :func:`jointdyn.backbone.backbone`)."""
        if harmonics not in (None, 1):
            raise ValueError(f"the describing-function route has one harmonic; `harmonics` must be 1 or None, "
                             f"got {harmonics!r} (use method='epmc' for more)")
        start_time = time.perf_counter()
        omega2, shape = _common.stuck_mode(structure, mode, release)
        problem = _Problem(structure)
        start = _common.start_amplitude(structure, shape, float(amplitudes[0]))
        z0 = np.r_[shape, omega2]
        solutions, iterations = continuation.sweep(problem, z0, np.log(amplitudes), self.tolerance,
                                                   self.max_iterations, start=math.log(start),
                                                   residual_tolerance=problem.round_off(shape, omega2))
        n = structure.n_dof
        omega, zeta, energy = np.empty(len(amplitudes)), np.empty(len(amplitudes)), np.empty(len(amplitudes))
        shapes = solutions[:, :n].T
        for i, (a, z) in enumerate(zip(amplitudes, solutions)):
            omega[i], zeta[i], energy[i] = problem.damping(z[:n], z[n], float(a))
        return Backbone(method=self.name, mode=mode, harmonics=1, amplitude=amplitudes, omega=omega, zeta=zeta,
                        dissipated_energy=energy, first_harmonic=np.abs(shapes) * amplitudes,
                        extremum_shape=shapes, dof_names=structure.dof_names, iterations=iterations,
                        wall_time_s=time.perf_counter() - start_time)


#: Above this many DOF the Jacobian is assembled sparse (SuperLU; see :func:`continuation.solve`).
SPARSE_DOF = 50


class _Problem:
    """Residual and Jacobian of the amplitude-dependent eigenproblem, in ``(u, omega^2)`` and ``s = ln a``."""

    def __init__(self, structure: Structure):
        self.structure = structure
        self.mass = structure.mass
        self.stiffness = structure.stiffness
        self.damping_matrix = structure.damping
        self.connections = structure.connections
        self.joints = structure.joints
        self.n = structure.n_dof
        self.sparse = self.n > SPARSE_DOF
        if self.sparse:
            self.sparse_mass = sparse.csr_matrix(self.mass)
            self.sparse_stiffness = sparse.csr_matrix(self.stiffness)
            self.sparse_connections = sparse.csr_matrix(self.connections)

    def round_off(self, shape: np.ndarray, omega2: float) -> float:
        """Residual level of a solution exact to round-off: ``1e-13 (|K_s| + omega^2 |M|) max |u|``."""
        stuck = self.structure.stuck_stiffness()
        return 1e-13 * (float(np.max(np.abs(stuck))) + omega2 * float(np.max(np.abs(self.mass)))) * float(
            np.max(np.abs(shape)))

    def joint_terms(self, u: np.ndarray, amplitude: float):
        """Per joint: stretch amplitude ``B``, secant ``F_c/B``, tangent ``F_c'``, ``F_s``."""
        stretch = self.connections @ u
        b = np.abs(stretch) * amplitude
        secant, tangent, quadrature = np.empty(b.size), np.empty(b.size), np.empty(b.size)
        for j, (joint, value) in enumerate(zip(self.joints, b.tolist())):
            if value <= 0.0:
                secant[j] = tangent[j] = joint.stuck_stiffness
                quadrature[j] = 0.0
                continue
            f_c, f_s = joint.fourier_coefficients(value)
            d_c, _ = joint.fourier_derivatives(value)
            secant[j], tangent[j], quadrature[j] = f_c / value, d_c, f_s
        return stretch, b, secant, tangent, quadrature

    def __call__(self, z: np.ndarray, s: float):
        n = self.n
        u, lam = z[:n], z[n]
        stretch, _, secant, tangent, _ = self.joint_terms(u, math.exp(s))
        bt = self.connections.T
        mass_u = self.mass @ u
        d_s = np.r_[bt @ ((tangent - secant) * stretch), 0.0]
        joint_force = bt @ (secant * stretch)  # sum_j k_j b_j (b_j . u)
        residual = np.r_[self.stiffness @ u + joint_force - lam * mass_u, 0.5 * (u @ mass_u - 1.0)]
        if self.sparse:
            b = self.sparse_connections
            block = self.sparse_stiffness + b.T @ sparse.diags(tangent) @ b - lam * self.sparse_mass
            column = sparse.csr_matrix(-mass_u[:, None])
            jacobian = sparse.bmat([[block, column], [column.T * -1.0, None]], format="csc")
            return residual, jacobian, d_s
        jacobian = np.zeros((n + 1, n + 1))
        jacobian[:n, :n] = self.stiffness + (bt * tangent) @ self.connections - lam * self.mass
        jacobian[:n, n] = -mass_u
        jacobian[n, :n] = mass_u
        return residual, jacobian, d_s

    def damping(self, u: np.ndarray, lam: float, amplitude: float) -> tuple[float, float, float]:
        """``(omega, zeta, E_d)`` of the converged mode (module docstring)."""
        _, b, _, _, quadrature = self.joint_terms(u, amplitude)
        omega = math.sqrt(max(lam, 0.0))
        friction = float(np.sum(np.pi * b * (-quadrature)))
        viscous = math.pi * omega * amplitude**2 * float(u @ self.damping_matrix @ u)
        energy = friction + viscous
        zeta = energy / (2.0 * math.pi * omega**2 * amplitude**2) if omega > 0.0 else math.inf
        return omega, zeta, energy
