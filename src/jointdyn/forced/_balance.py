"""The harmonic-balance residual of the forced response and its analytic Jacobian.

For ``M x'' + C x' + K x + sum_j b_j f_j(b_j . x) = F cos(omega t)`` and
``x(theta) = sum_i psi_i b_i(theta)`` (coefficients harmonic-major, as in
:mod:`jointdyn.backbone.harmonic`)::

    R(psi, omega) = S(omega) psi + sum_j (F_j(q_j) ⊗ b_j) - F_hat,    q_j = (I ⊗ b_j^T) psi

with ``S = I ⊗ K - omega^2 (P^2 ⊗ M) + omega (V ⊗ C)``
(:func:`~jointdyn.backbone.harmonic.linear_matrix`), ``F_j`` the Fourier
coefficients of joint ``j``'s steady force by the AFT
(:mod:`jointdyn.backbone.aft`: exact or sampled for a force law, the
describing function at one harmonic for a joint without one) and
``F_hat`` the load in the ``cos theta`` coefficient. Jacobians::

    dR/dpsi   = S(omega) + sum_j (dF_j/dq_j) ⊗ b_j b_j^T
    dR/domega = (-2 omega (P^2 ⊗ M) + V ⊗ C) psi

A joint known only by its describing function over a range of amplitudes
(a measured one) has no value beyond it: an iterate that goes there gets a
NaN residual, which the continuation refuses like a diverging step, and
:attr:`Balance.range_exceeded` records it for the error message.

Only the DOFs some joint connects enter the joint terms; with the
connection rows ``B`` restricted to them, the joint block is
``sum_j dF_j/dq ⊗ b_j b_j^T``, one matrix product over the joints.
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn.backbone import aft
from jointdyn.backbone.harmonic import HarmonicBasis, velocity_operator
from jointdyn.structure import Structure


class Balance:
    """``R(psi, omega)`` of one structure, basis and load (module docstring); callable as ``(R, dR/dpsi, dR/domega)``.

    Parameters
    ----------
    structure : Structure
    basis : HarmonicBasis
    load : ndarray, shape (n_dof,)
        Force amplitudes ``F`` (force).
    aft_method : {"exact", "sampled"}
    n_samples : int
        Phases of the sampled AFT.
    describing : bool
        Use every joint's describing function (one harmonic only), also for
        joints with a force law: the fast, equivalent route at ``H = 1`` for
        Jenkins joints (an Iwan joint's closed form instead of its
        discretisation).

    Raises
    ------
    TypeError
        If a joint without a force law meets a basis of more than one harmonic.
    """

    def __init__(self, structure: Structure, basis: HarmonicBasis, load: np.ndarray, aft_method: str = "exact",
                 n_samples: int = 256, describing: bool = False):
        n = structure.n_dof
        self.structure = structure
        self.basis = basis
        self.n_dof = n
        self.size = basis.n * n
        velocity = velocity_operator(basis)
        square = np.diag(basis.orders.astype(float) ** 2)
        self.static = np.kron(np.eye(basis.n), structure.stiffness)
        self.inertia = np.kron(square, structure.mass)
        self.viscous = np.kron(velocity, structure.damping)
        self.load = np.zeros(self.size)
        cosine, _ = basis.first
        self.load[cosine * n:(cosine + 1) * n] = load
        connections = structure.connections
        touched = np.flatnonzero(np.any(connections != 0.0, axis=0)) if structure.n_joints else np.zeros(0, int)
        self.touched = touched
        self.links = np.ascontiguousarray(connections[:, touched])  # (n_joints, n_touched)
        self.rows = (np.arange(basis.n)[:, None] * n + touched[None, :]).ravel()
        self.block_index = np.ix_(self.rows, self.rows)
        self.laws = []
        for joint in structure.joints:
            elements = None if describing else joint.elements()
            if elements is None and basis.harmonics > 1:
                raise TypeError(f"joint {joint.name!r} ({type(joint).__name__}) has no force law, only a "
                                f"describing function, so the harmonic balance can use it with harmonics = 1 "
                                f"only, got harmonics = {basis.harmonics}")
            self.laws.append((joint, elements))
        self.aft_method = aft_method
        self.n_samples = n_samples
        self.evaluations = 0
        self.range_exceeded = None  # (joint name, top of its known range) once an iterate went beyond it

    def joint_forces(self, shape: np.ndarray):
        """Per joint, the force coefficients and their Jacobian: shapes (n_joints, n_b) and (n_joints, n_b, n_b)."""
        stretches = shape[:, self.touched] @ self.links.T  # (n_b, n_joints)
        n_b = self.basis.n
        forces = np.empty((len(self.laws), n_b))
        jacobians = np.empty((len(self.laws), n_b, n_b))
        for j, (joint, elements) in enumerate(self.laws):
            q = stretches[:, j]
            if elements is None:
                known = joint.amplitude_range
                if known is not None and math.hypot(*(q[i] for i in self.basis.first)) > known[1]:
                    # beyond the joint's measured range: no value (a step there is refused, see the message)
                    self.range_exceeded = (joint.name, known[1])
                    forces[j], jacobians[j] = np.nan, np.nan
                    continue
                forces[j], jacobians[j] = aft.describing_forces(joint, self.basis, q)
            elif self.aft_method == "exact":
                forces[j], jacobians[j] = aft.exact_forces(elements, self.basis, q)
            else:
                forces[j], jacobians[j] = aft.sampled_forces(elements, self.basis, q, self.n_samples)
        return forces, jacobians

    def __call__(self, psi: np.ndarray, omega: float):
        self.evaluations += 1
        matrix = self.static - omega**2 * self.inertia + omega * self.viscous
        residual = matrix @ psi - self.load
        d_omega = (-2.0 * omega * self.inertia + self.viscous) @ psi
        if self.laws:
            shape = psi.reshape(self.basis.n, self.n_dof)
            forces, local = self.joint_forces(shape)
            residual[self.rows] += (forces.T @ self.links).ravel()
            matrix[self.block_index] += self.joint_block(local)
        return residual, matrix, d_omega

    def joint_block(self, local: np.ndarray) -> np.ndarray:
        """``sum_j dF_j/dq ⊗ b_j b_j^T`` on the touched DOFs, shape (n_b n_t, n_b n_t)."""
        n_b, n_t = self.basis.n, self.touched.size
        links = self.links
        if n_t == 1:
            if links.shape[0] == 1:
                return local[0] * (links[0, 0] * links[0, 0])
            return np.tensordot(links[:, 0] ** 2, local, axes=1)
        # W[j, i, k, e] = local[j, i, k] b_j[e]; block[i, d, k, e] = sum_j b_j[d] W[j, i, k, e]
        weighted = local[:, :, :, None] * links[:, None, None, :]
        block = np.tensordot(links, weighted, axes=([0], [0]))  # (d, i, k, e)
        return block.transpose(1, 0, 2, 3).reshape(n_b * n_t, n_b * n_t)

    def linear_guess(self, omega: float, stiffness: np.ndarray) -> np.ndarray:
        """The first harmonic of the linear response with `stiffness` (the stuck one, say) at `omega`.

        ``X = (K - omega^2 M + i omega C)^-1 F``: ``x = Re(X) cos theta - Im(X) sin theta``.
        """
        structure = self.structure
        cosine, sine = self.basis.first
        n = self.n_dof
        load = self.load[cosine * n:(cosine + 1) * n]
        impedance = stiffness - omega**2 * structure.mass + 1j * omega * structure.damping
        response = np.linalg.solve(impedance, load.astype(complex))
        psi = np.zeros((self.basis.n, n))
        psi[cosine] = response.real
        psi[sine] = -response.imag
        return psi.ravel()

    def load_homotopy(self, omega: float):
        """``(R, dR/dpsi, dR/ds)`` at `omega` (rad/s) with the load scaled by ``exp(s)``: a callable of ``(psi, s)``.

        For the homotopy from a small load (linear, the joints stuck) to the full one.
        """
        def fun(psi, s):
            scale = np.exp(s)
            residual, jacobian, _ = self(psi, omega)
            residual = residual + (1.0 - scale) * self.load
            return residual, jacobian, -scale * self.load

        return fun
