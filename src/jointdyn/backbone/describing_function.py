"""The describing-function backbone: the single-harmonic nonlinear mode (route ``"describing-function"``).

At modal amplitude ``a`` every joint is replaced by its describing function
at the stretch amplitude the mode gives it (paper, Eqs. 3-7), and the mode
solves the balance of the first harmonic. Two variants (``variant``):

``"complex"`` (default)
    The single-harmonic nonlinear mode of the Extended Periodic Motion
    Concept (:mod:`jointdyn.backbone.epmc` at ``H = 1``): the complex mode
    ``psi`` (``x = a Re(psi e^{i theta})``), the frequency ``omega`` and the
    damping ratio ``zeta`` solve::

        (K_o + K_eq(a) - omega^2 M + i omega (C + C_eq(a)) - 2 i zeta omega^2 M) psi = 0
        K_eq + i omega C_eq = sum_j (F_c,j(B_j) - i F_s,j(B_j)) / B_j  b_j b_j^T,   B_j = |b_j . psi| a
        psi^H M psi = 1,    Im(phi^T M psi) = 0

    (``phi`` the stuck mode the route starts from, so ``Re psi`` and
    ``-Im psi`` are the EPMC's ``psi_c1`` and ``psi_s1``: its normalisation
    and phase condition). Friction damping localised at the joints, or
    viscous damping not proportional to the mass, makes ``psi`` complex.
``"real"``
    The ``"physical"`` modal linearisation (:mod:`jointdyn.estimate.modal`)
    with the instantaneous, not averaged, joint stiffness: a real mode of
    the secant stiffness, its damping from the energy balance::

        (K_o + sum_j k_j(B_j) b_j b_j^T - omega^2 M) u = 0,   u^T M u = 1,   B_j = |b_j . u| a
        k_j(B) = F_c,j(B) / B      (the stuck stiffness at B = 0)
        zeta = E_d / (2 pi omega^2 a^2),   E_d = sum_j pi B_j (-F_s,j(B_j)) + pi omega a^2 u^T C u

    This is the physics of the modal Amplitude Averaging estimate (whose
    mode is this eigenproblem with the averaged joint stiffness), kept
    reachable for that comparison.

Both give the same backbone where the mode stays real (a single DOF; a
mode whose joint stretch direction is a mode and whose damping is
mass-proportional). Otherwise the real variant neglects the coupling of
the damping into the shape; its frequency and damping ratio then differ
from the EPMC's at one harmonic at second order in the damping (on the
paper's two-DOF system by up to ``1.6e-4`` in ``omega`` and ``1.8e-3`` in
``zeta``; ``jointdyn bench --sections backbone`` measures both).

Notes
-----
**Energy balance** (both variants). Multiplying the complex balance by
``psi^H`` and taking the imaginary part gives, with ``psi^H M psi = 1``::

    E_d = sum_j pi B_j (-F_s,j(B_j)) + pi omega a^2 psi^H C psi = 2 pi zeta omega^2 a^2

so ``zeta`` is the energy dissipated per cycle over ``4 pi`` times the peak
kinetic energy in both; what differs is the shape the energies are
evaluated on. For a single DOF both are the Half-Cycle method's
instantaneous damping ratio (paper, Eqs. 11-13).

**Solvers.** Newton's method with analytic Jacobians, from the stuck mode
at a small amplitude, continued in ``ln a``
(:func:`~jointdyn.backbone.continuation.sweep`, tangent predictor); the
shape is followed by continuity, so a mode keeps its identity where
frequencies cross. Above :data:`SPARSE_DOF` DOF the Jacobians are sparse.

- ``"real"``: unknowns ``(u, omega^2)``, Jacobian
  ``[[K_t - omega^2 M, -M u], [u^T M, 0]]``,
  ``K_t = K_o + sum_j F_c,j'(B_j) b_j b_j^T`` (``d(k(B) B)/dB = F_c'``).
- ``"complex"``: real unknowns ``(Re psi, Im psi, omega, zeta)`` (the joint
  terms depend on ``|b_j . psi|``, which is not analytic in ``psi``). With
  ``w = b_j . psi``, ``e = w / |w|``, ``kappa = (F_c - i F_s) / B`` and
  ``D = (F_c' - i F_s') - kappa``, the joint's term ``kappa w`` has
  ``d/d Re w = kappa + D e Re(e)``, ``d/d Im w = i kappa + D e Im(e)`` and
  ``d/d ln a = D w``.

**Repeated frequencies** (complex variant). If the stuck mode's frequency
is repeated (the two bending directions of a symmetric truss), the complex
balance can have a whole family of solutions with the same ``omega`` and
``zeta``: ``psi = phi_1 + i beta phi_2`` whirls, and when the joints see
both directions alike (four longerons) every ``beta`` gives the same
stretch amplitudes. Newton's method then has a singular Jacobian. The
route keeps the motion the release excites (the shape is aligned with it,
:func:`~jointdyn.backbone._common.stuck_cluster`) by asking
``phi_k^T M Im(psi) = 0`` for the cluster's other stuck shapes ``phi_k``,
with one multiplier ``mu_k`` each added to the imaginary balance
(``... + M phi_k mu_k``). Where the family exists the solution has
``mu_k = 0`` (to round-off on the default truss), so it solves the
unconstrained balance; the largest ``|mu_k| / omega^2`` is reported in
``details["cluster_multiplier"]``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import splu

from jointdyn import _validate
from jointdyn.backbone import _common, continuation
from jointdyn.results.backbone import Backbone
from jointdyn.structure import Structure

#: The variants of the route (module docstring).
VARIANTS = ("complex", "real")


@dataclass(frozen=True, kw_only=True)
class DescribingFunction:
    """Options of the describing-function route (``"describing-function"``).

    Parameters
    ----------
    variant : {"complex", "real"}
        ``"complex"`` (default): the single-harmonic nonlinear mode, the
        EPMC at one harmonic; ``"real"``: the real mode of the secant
        stiffness with the energy-balance damping (the modal
        linearisation's physics). See the module docstring.
    tolerance : float
        Newton's convergence: largest step in the shape and in ``omega^2``
        (real) or ``omega`` and ``zeta`` (complex) relative to
        ``max(1, |value|)`` (-), > 0.
    max_iterations : int
        Newton iterations allowed per amplitude, >= 1.
    """

    variant: str = "complex"
    tolerance: float = 1e-12
    max_iterations: int = 40
    name = "describing-function"

    def __post_init__(self):
        if not isinstance(self.variant, str):
            raise TypeError(f"`variant` must be a string, one of {VARIANTS}, got {type(self.variant).__name__}")
        if self.variant not in VARIANTS:
            raise ValueError(f"`variant` must be one of {VARIANTS}, got {self.variant!r}")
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
        omega2, shape, partners = _common.stuck_cluster(structure, mode, release)
        if self.variant == "complex":
            problem = _ComplexProblem(structure, shape, partners)
        else:
            problem = _RealProblem(structure, shape)
        start = _common.start_amplitude(structure, shape, float(amplitudes[0]))
        sweep = _factored_sweep if problem.sparse else continuation.sweep
        solutions, iterations = sweep(problem, problem.guess(shape, omega2), np.log(amplitudes), self.tolerance,
                                      self.max_iterations, start=math.log(start),
                                      residual_tolerance=problem.round_off(shape, omega2))
        count = len(amplitudes)
        omega, zeta, energy, viscous = (np.empty(count) for _ in range(4))
        first = np.empty((structure.n_dof, count))
        extremum = np.empty((structure.n_dof, count))
        for i, (a, z) in enumerate(zip(amplitudes.tolist(), solutions)):
            omega[i], zeta[i], energy[i], viscous[i] = problem.damping(z, a)
            first[:, i], extremum[:, i] = problem.shapes(z)
        first *= amplitudes
        details = {"variant": self.variant}
        if self.variant == "complex" and problem.m:
            multipliers = np.abs(solutions[:, 2 * structure.n_dof + 2:]).max(axis=1) / omega**2
            details["cluster_multiplier"] = float(multipliers.max())
        return Backbone(method=self.name, mode=mode, harmonics=1, amplitude=amplitudes, omega=omega, zeta=zeta,
                        dissipated_energy=energy, first_harmonic=first, extremum_shape=extremum,
                        dof_names=structure.dof_names, details=details, viscous_energy=viscous,
                        iterations=iterations, wall_time_s=time.perf_counter() - start_time)


#: Above this many DOF the Jacobian is assembled sparse (SuperLU; see :func:`continuation.solve`).
SPARSE_DOF = 50


def _factored_newton(fun, z0, parameter: float, tolerance: float, max_iterations: int, residual_tolerance: float):
    """:func:`continuation.newton` for sparse Jacobians, returning ``(z, LU of the last Jacobian, dR/dp, cost)``.

    The same iteration (convergence on the step, backtracking by halving
    up to :data:`continuation.MAX_BACKTRACKS` times, acceptance of a
    round-off residual); the factorisation is kept so the next predictor's
    tangent costs no second one.
    """
    z = np.array(z0, dtype=float)
    residual, jacobian, d_parameter = fun(z, parameter)
    evaluations = 1
    for _ in range(max_iterations):
        if not np.all(np.isfinite(residual)):
            raise continuation.ContinuationError(f"the residual is not finite at parameter {parameter:.6g}")
        try:
            factor = splu(sparse.csc_matrix(jacobian))
        except RuntimeError:
            raise continuation.ContinuationError(f"singular Jacobian at parameter {parameter:.6g}") from None
        if np.max(np.abs(residual)) <= residual_tolerance:
            return z, factor, d_parameter, evaluations
        step = factor.solve(residual)
        if not np.all(np.isfinite(step)):
            raise continuation.ContinuationError(f"singular Jacobian at parameter {parameter:.6g}")
        if np.max(np.abs(step) / np.maximum(np.abs(z - step), 1.0)) <= tolerance:
            return z - step, factor, d_parameter, evaluations
        norm = float(np.linalg.norm(residual))
        scale = 1.0
        for backtrack in range(continuation.MAX_BACKTRACKS + 1):
            trial = z - scale * step
            trial_residual, trial_jacobian, trial_parameter = fun(trial, parameter)
            evaluations += 1
            if (np.all(np.isfinite(trial_residual)) and np.linalg.norm(trial_residual) < norm) or \
                    backtrack == continuation.MAX_BACKTRACKS:
                break
            scale *= 0.5
        z, residual, jacobian, d_parameter = trial, trial_residual, trial_jacobian, trial_parameter
    raise continuation.ContinuationError(f"Newton did not converge in {max_iterations} iterations at parameter "
                                         f"{parameter:.6g} (last step {np.max(np.abs(step)):.3e})")


def _factored_sweep(fun, z0, parameters, tolerance, max_iterations, start, residual_tolerance, max_halvings=12):
    """:func:`continuation.sweep` with :func:`_factored_newton`: the tangent reuses the corrector's factorisation."""
    targets = np.asarray(parameters, dtype=float)
    p = float(start)
    z, factor, d_parameter, total = _factored_newton(fun, z0, p, tolerance, max_iterations, residual_tolerance)
    solutions = np.empty((targets.size, z.size))
    for index, target in enumerate(targets.tolist()):
        while p != target:
            h = target - p
            tangent = -factor.solve(d_parameter)
            if not np.all(np.isfinite(tangent)):
                tangent = np.zeros_like(tangent)
            for _ in range(max_halvings + 1):
                try:
                    trial = _factored_newton(fun, z + h * tangent, p + h, tolerance, max_iterations,
                                             residual_tolerance)
                    break
                except continuation.ContinuationError:
                    h *= 0.5
            else:
                raise continuation.ContinuationError(f"continuation failed between parameters {p:.6g} and "
                                                     f"{target:.6g} after {max_halvings} step halvings")
            z, factor, d_parameter, cost = trial
            total += cost
            p = target if h == target - p else p + h
        solutions[index] = z
    return solutions, total


class _Assembler:
    """A sparse matrix assembled many times on one pattern: fixed ``(row, col)`` parts, values given per call.

    :meth:`add` registers a part (COO coordinates) and returns nothing;
    :meth:`matrix` takes the parts' values in the order they were added and
    sums duplicates with one precomputed sparse product, which is much
    cheaper than building the matrix from blocks each time.
    """

    def __init__(self, size: int):
        self.size = size
        self.rows, self.cols = [], []

    def add(self, rows, cols) -> None:
        rows, cols = np.broadcast_arrays(np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64))
        self.rows.append(rows.ravel())
        self.cols.append(cols.ravel())

    def finish(self) -> None:
        rows, cols = np.concatenate(self.rows), np.concatenate(self.cols)
        keys = cols * self.size + rows
        unique, position = np.unique(keys, return_inverse=True)
        self.sum = sparse.csr_matrix((np.ones(keys.size), (position, np.arange(keys.size))),
                                     shape=(unique.size, keys.size))
        self.indices = (unique % self.size).astype(np.int32)
        self.indptr = np.searchsorted(unique // self.size, np.arange(self.size + 1)).astype(np.int32)

    def matrix(self, values) -> sparse.csc_matrix:
        data = self.sum @ np.concatenate([np.ravel(v) for v in values])
        return sparse.csc_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


class _Problem:
    """What both variants share: the structure's matrices and the joints' describing functions."""

    def __init__(self, structure: Structure, reference: np.ndarray):
        self.structure = structure
        self.mass = structure.mass
        self.stiffness = structure.stiffness
        self.damping_matrix = structure.damping
        self.connections = structure.connections
        self.joints = structure.joints
        self.n = structure.n_dof
        self.reference_mass = structure.mass @ reference
        self.sparse = self.n > SPARSE_DOF
        if self.sparse:
            self.sparse_mass = sparse.csr_matrix(self.mass)
            self.sparse_stiffness = sparse.csr_matrix(self.stiffness)
            self.sparse_damping = sparse.csr_matrix(self.damping_matrix)
            self.sparse_connections = sparse.csr_matrix(self.connections)

    def round_off(self, shape: np.ndarray, omega2: float) -> float:
        """Residual level of a solution exact to round-off: ``1e-13 (|K_s| + omega^2 |M| + omega |C|) max |u|``."""
        stuck = self.structure.stuck_stiffness()
        scale = (float(np.max(np.abs(stuck))) + omega2 * float(np.max(np.abs(self.mass)))
                 + math.sqrt(max(omega2, 0.0)) * float(np.max(np.abs(self.damping_matrix))))
        return 1e-13 * scale * float(np.max(np.abs(shape)))

    def joint_terms(self, stretch: np.ndarray, amplitude: float):
        """Per joint at stretch amplitudes ``|stretch| a``: ``B``, ``F_c/B``, ``F_c'``, ``-F_s/B``, ``-F_s'``, ``F_s``.

        At ``B = 0`` the stuck stiffness and no dissipation.
        """
        b = np.abs(stretch) * amplitude
        m = b.size
        secant, tangent, loss, loss_slope, quadrature = (np.empty(m) for _ in range(5))
        for j, (joint, value) in enumerate(zip(self.joints, b.tolist())):
            if value <= 0.0:
                secant[j] = tangent[j] = joint.stuck_stiffness
                loss[j] = loss_slope[j] = quadrature[j] = 0.0
                continue
            f_c, f_s = joint.fourier_coefficients(value)
            d_c, d_s = joint.fourier_derivatives(value)
            secant[j], tangent[j], loss[j], loss_slope[j], quadrature[j] = f_c / value, d_c, -f_s / value, -d_s, f_s
        return b, secant, tangent, loss, loss_slope, quadrature


class _RealProblem(_Problem):
    """The ``"real"`` variant: residual and Jacobian in ``(u, omega^2)`` and ``s = ln a``."""

    def guess(self, shape: np.ndarray, omega2: float) -> np.ndarray:
        return np.r_[shape, omega2]

    def __call__(self, z: np.ndarray, s: float):
        n = self.n
        u, lam = z[:n], z[n]
        stretch = self.connections @ u
        _, secant, tangent, _, _, _ = self.joint_terms(stretch, math.exp(s))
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

    def damping(self, z: np.ndarray, amplitude: float) -> tuple[float, float, float, float]:
        """``(omega, zeta, E_d, viscous share of E_d)`` of the converged mode (module docstring)."""
        u, lam = z[:self.n], z[self.n]
        b, _, _, _, _, quadrature = self.joint_terms(self.connections @ u, amplitude)
        omega = math.sqrt(max(lam, 0.0))
        friction = float(np.sum(np.pi * b * (-quadrature)))
        viscous = math.pi * omega * amplitude**2 * float(u @ self.damping_matrix @ u)
        energy = friction + viscous
        zeta = energy / (2.0 * math.pi * omega**2 * amplitude**2) if omega > 0.0 else math.inf
        return omega, zeta, energy, viscous

    def shapes(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(|first harmonic| per unit amplitude, extremum shape)``: ``(|u|, u)``."""
        u = z[:self.n]
        return np.abs(u), u


class _ComplexProblem(_Problem):
    """The ``"complex"`` variant: residual and Jacobian in ``(Re psi, Im psi, omega, zeta, mu)`` and ``s = ln a``.

    `partners`: the other stuck shapes of the mode's repeated-frequency
    cluster (module docstring, *Repeated frequencies*), with one multiplier
    ``mu_k`` each.
    """

    def __init__(self, structure: Structure, reference: np.ndarray, partners: np.ndarray | None = None):
        super().__init__(structure, reference)
        partners = np.zeros((self.n, 0)) if partners is None else partners
        self.m = partners.shape[1]
        self.partner_mass = (structure.mass @ partners).T  # (m, n): P^T M
        if self.sparse:
            self._prepare_assembly()

    def _prepare_assembly(self) -> None:
        """The pattern of the sparse Jacobian (:meth:`__call__` gives the values in the same order)."""
        n, m = self.n, self.m
        size = 2 * n + 2 + m
        assembler = _Assembler(size)
        self.coo = {}
        for name, matrix in (("K", self.sparse_stiffness), ("M", self.sparse_mass), ("C", self.sparse_damping)):
            coo = matrix.tocoo()
            self.coo[name] = coo.data
            for row_offset, col_offset in {"K": ((0, 0), (n, n)), "M": ((0, 0), (n, n), (0, n), (n, 0)),
                                           "C": ((0, n), (n, 0))}[name]:
                assembler.add(coo.row + row_offset, coo.col + col_offset)
        rows, cols, joints, weights = [], [], [], []
        connections = self.sparse_connections.tocsr()
        for j in range(connections.shape[0]):
            dofs = connections.indices[connections.indptr[j]:connections.indptr[j + 1]]
            values = connections.data[connections.indptr[j]:connections.indptr[j + 1]]
            rows.append(np.repeat(dofs, dofs.size))
            cols.append(np.tile(dofs, dofs.size))
            weights.append(np.outer(values, values).ravel())
            joints.append(np.full(dofs.size**2, j))
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self.outer_joint, self.outer_weight = np.concatenate(joints), np.concatenate(weights)
        for row_offset, col_offset in ((0, 0), (0, n), (n, 0), (n, n)):
            assembler.add(rows + row_offset, cols + col_offset)
        both = np.arange(2 * n)
        imaginary = n + np.arange(n)
        assembler.add(both, 2 * n)
        assembler.add(both, 2 * n + 1)
        assembler.add(imaginary[None, :], 2 * n + 2 + np.arange(m)[:, None])
        assembler.add(2 * n, both)
        assembler.add(2 * n + 1, imaginary)
        assembler.add(2 * n + 2 + np.arange(m)[:, None], imaginary[None, :])
        assembler.finish()
        self.assembler = assembler

    def guess(self, shape: np.ndarray, omega2: float) -> np.ndarray:
        """The stuck mode, real, with the damping ratio of its viscous damping (Newton makes it complex)."""
        omega = math.sqrt(omega2)
        return np.r_[shape, np.zeros(self.n), omega, float(shape @ self.damping_matrix @ shape) / (2.0 * omega),
                     np.zeros(self.m)]

    def joint_blocks(self, z: np.ndarray, amplitude: float):
        """Per joint: ``kappa w``, the 2x2 derivative blocks of it in ``(Re w, Im w)`` and ``D w`` (``w = b . psi``)."""
        n = self.n
        w_r, w_i = self.connections @ z[:n], self.connections @ z[n:2 * n]
        modulus = np.hypot(w_r, w_i)
        _, secant, tangent, loss, loss_slope, _ = self.joint_terms(modulus, amplitude)
        # kappa = secant + i loss; D = (F_c' - i F_s') - kappa = (tangent - secant) + i (loss_slope - loss)
        d_r, d_i = tangent - secant, loss_slope - loss
        safe = np.where(modulus > 0.0, modulus, 1.0)
        e_r = np.where(modulus > 0.0, w_r / safe, 0.0)
        e_i = np.where(modulus > 0.0, w_i / safe, 0.0)
        p, q = d_r * e_r - d_i * e_i, d_r * e_i + d_i * e_r  # D e
        blocks = (secant + e_r * p, -loss + e_i * p, loss + e_r * q, secant + e_i * q)
        d_ln_a = (d_r * w_r - d_i * w_i, d_r * w_i + d_i * w_r)  # D w
        force = (secant * w_r - loss * w_i, secant * w_i + loss * w_r)  # kappa w
        return force, blocks, d_ln_a

    def __call__(self, z: np.ndarray, s: float):
        n, m = self.n, self.m
        c, d = z[:n], z[n:2 * n]
        omega, zeta = z[2 * n], z[2 * n + 1]
        mu = z[2 * n + 2:]
        (force_r, force_i), (j11, j12, j21, j22), (ds_r, ds_i) = self.joint_blocks(z, math.exp(s))
        bt = self.connections.T
        mass_c, mass_d = self.mass @ c, self.mass @ d
        damp_c, damp_d = self.damping_matrix @ c, self.damping_matrix @ d
        w2 = omega * omega
        # A_r = K - omega^2 M, A_i = omega C - 2 zeta omega^2 M
        size = 2 * n + 2 + m
        residual = np.empty(size)
        residual[:n] = self.stiffness @ c - w2 * mass_c - omega * damp_d + 2.0 * zeta * w2 * mass_d + bt @ force_r
        residual[n:2 * n] = (omega * damp_c - 2.0 * zeta * w2 * mass_c + self.stiffness @ d - w2 * mass_d
                             + bt @ force_i + self.partner_mass.T @ mu)
        residual[2 * n] = 0.5 * (c @ mass_c + d @ mass_d - 1.0)
        residual[2 * n + 1] = self.reference_mass @ d
        residual[2 * n + 2:] = self.partner_mass @ d
        d_s = np.r_[bt @ ds_r, bt @ ds_i, np.zeros(2 + m)]
        col_omega = np.r_[-2.0 * omega * mass_c - (damp_d - 4.0 * zeta * omega * mass_d),
                          damp_c - 4.0 * zeta * omega * mass_c - 2.0 * omega * mass_d]
        col_zeta = np.r_[2.0 * w2 * mass_d, -2.0 * w2 * mass_c]
        if self.sparse:
            k, mm, cc = self.coo["K"], self.coo["M"], self.coo["C"]
            outer, which = self.outer_weight, self.outer_joint
            jacobian = self.assembler.matrix([
                k, k, -w2 * mm, -w2 * mm, 2.0 * zeta * w2 * mm, -2.0 * zeta * w2 * mm, -omega * cc, omega * cc,
                outer * j11[which], outer * j12[which], outer * j21[which], outer * j22[which],
                col_omega, col_zeta, self.partner_mass, np.r_[mass_c, mass_d], self.reference_mass,
                self.partner_mass])
            return residual, jacobian, d_s
        columns = np.column_stack([col_omega, col_zeta, np.vstack([np.zeros((n, m)), self.partner_mass.T])])
        rows = np.vstack([np.r_[mass_c, mass_d], np.r_[np.zeros(n), self.reference_mass],
                          np.column_stack([np.zeros((m, n)), self.partner_mass])])
        real_part = self.stiffness - w2 * self.mass
        imag_part = omega * self.damping_matrix - 2.0 * zeta * w2 * self.mass
        jacobian = np.zeros((size, size))
        jacobian[:n, :n] = real_part + (bt * j11) @ self.connections
        jacobian[:n, n:2 * n] = -imag_part + (bt * j12) @ self.connections
        jacobian[n:2 * n, :n] = imag_part + (bt * j21) @ self.connections
        jacobian[n:2 * n, n:2 * n] = real_part + (bt * j22) @ self.connections
        jacobian[:2 * n, 2 * n:] = columns
        jacobian[2 * n:, :2 * n] = rows
        return residual, jacobian, d_s

    def damping(self, z: np.ndarray, amplitude: float) -> tuple[float, float, float, float]:
        """``(omega, zeta, E_d, viscous share of E_d)``; ``E_d`` from the joints and ``C`` (module docstring)."""
        n = self.n
        c, d = z[:n], z[n:2 * n]
        omega, zeta = float(z[2 * n]), float(z[2 * n + 1])
        modulus = np.hypot(self.connections @ c, self.connections @ d)
        b, _, _, _, _, quadrature = self.joint_terms(modulus, amplitude)
        friction = float(np.sum(np.pi * b * (-quadrature)))
        viscous = math.pi * omega * amplitude**2 * float(c @ self.damping_matrix @ c + d @ self.damping_matrix @ d)
        return omega, zeta, friction + viscous, viscous

    def shapes(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(|psi|, x(theta*) / a)``: the extremum of ``phi^T M x`` is at ``theta = 0`` (``phi^T M psi`` real)."""
        n = self.n
        c, d = z[:n], z[n:2 * n]
        sign = 1.0 if self.reference_mass @ c >= 0.0 else -1.0
        return np.hypot(c, d), sign * c
