"""Amplitude-dependent coefficients of a single-DOF structure with joints.

All joints of a single-DOF structure connect the mass to ground with a
connection factor ``beta_j`` (stretch ``beta_j x``). At displacement
amplitude ``B`` joint ``j`` sees the stretch amplitude ``A_j = |beta_j| B``
and adds ``beta_j^2 F_c,j(A_j) / A_j`` to the stiffness and
``beta_j^2 (-F_s,j(A_j) / A_j) / omega`` to the damping (Eqs. 7-9).

The estimators evaluate these once per half swing, so :class:`SingleDof`
reads the structure into plain floats once and works with ``math``; the
functions taking a :class:`~jointdyn.structure.Structure` are for one-off
calls.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from jointdyn.estimate import _decay
from jointdyn.structure import Structure


def require_single_dof(structure: Structure, method: str) -> None:
    if structure.n_dof != 1:
        raise ValueError(
            f"`{method}` on a structure needs a single DOF here, got {structure.n_dof} DOFs; "
            "use the modal method for multi-DOF structures"
        )


class SingleDof(NamedTuple):
    """A single-DOF structure as plain floats (read once with :meth:`of`).

    Attributes
    ----------
    mass, stiffness, damping : float
        ``m``, ``k`` (joints excluded) and ``c`` (mass, force/length,
        force*time/length).
    joints : tuple of (Joint, float)
        Each joint with its connection factor ``|beta_j|`` (-).
    """

    mass: float
    stiffness: float
    damping: float
    joints: tuple

    @classmethod
    def of(cls, structure: Structure) -> "SingleDof":
        """Read a single-DOF `structure`; ValueError unless it has one DOF and a positive stuck stiffness."""
        require_single_dof(structure, "single-DOF estimate")
        factors = map(abs, structure.connections[:, 0].tolist())
        out = cls(structure.mass.item(), structure.stiffness.item(), structure.damping.item(),
                  tuple(zip(structure.joints, factors)))
        stuck = out.stiffness + sum(beta**2 * joint.stuck_stiffness for joint, beta in out.joints)
        if not stuck > 0.0:
            raise ValueError(f"a single-DOF estimate needs a positive stiffness with the joints stuck "
                             f"(structure stiffness plus joint stiffnesses), got {stuck}")
        return out

    def linear_limit(self) -> float:
        """Displacement amplitude below which every joint is linear (length)."""
        return min((joint.linear_limit / beta for joint, beta in self.joints), default=math.inf)

    def exactly_stuck_limit(self) -> float:
        """Displacement amplitude up to which :meth:`joint_terms` gives the stuck system (length).

        ``min_j exact_linear_limit_j / beta_j``
        (:attr:`jointdyn.joints.base.Joint.exact_linear_limit`): a Jenkins
        joint is exactly a linear spring up to ``x_crit`` (closed form); a
        measured joint is linear below its linear limit only to within its
        interpolation, so its limit is 0.
        """
        return min((joint.exact_linear_limit / beta for joint, beta in self.joints), default=math.inf)

    def joint_terms(self, amplitude: float) -> tuple[float, float]:
        """``(sum beta^2 F_c/A, sum beta^2 (-F_s/A))`` at displacement amplitude `amplitude` (length).

        The joints' instantaneous stiffness (force/length) and dissipation
        term (force/length; damping = term / omega).
        """
        stiffness = 0.0
        dissipation = 0.0
        for joint, beta in self.joints:
            stretch = beta * amplitude
            if stretch <= 0.0:
                stiffness += beta**2 * joint.stuck_stiffness
                continue
            f_c, f_s = joint.fourier_coefficients(stretch)
            stiffness += beta**2 * f_c / stretch
            dissipation += beta**2 * (-f_s) / stretch
        return float(stiffness), float(dissipation)

    def instantaneous_properties(self, amplitude: float) -> dict:
        """Instantaneous ``k_eff, c_eff, omega_n, zeta, omega_d`` at displacement amplitude `amplitude`.

        See :func:`jointdyn.estimate.half_cycle.instantaneous_properties`
        (paper, Eqs. 8-13).
        """
        joint_stiffness, joint_dissipation = self.joint_terms(amplitude)
        stiffness = self.stiffness + joint_stiffness
        omega_n = math.sqrt(stiffness / self.mass)
        damping = self.damping + joint_dissipation / omega_n
        zeta = damping / (2.0 * math.sqrt(self.mass * stiffness))
        omega_d = _decay.damped_frequency(omega_n, zeta)
        return {"stiffness": stiffness, "damping": damping, "omega_n": omega_n, "zeta": zeta, "omega_d": omega_d}

    def half_cycle(self, amplitude: float) -> tuple[float, float]:
        """``(omega_d, zeta)`` of :meth:`instantaneous_properties` at `amplitude`, without the dict (the Half-Cycle loop)."""
        joint_stiffness, joint_dissipation = self.joint_terms(amplitude)
        stiffness = self.stiffness + joint_stiffness
        omega_n = math.sqrt(stiffness / self.mass)
        zeta = (self.damping + joint_dissipation / omega_n) / (2.0 * math.sqrt(self.mass * stiffness))
        return (omega_n * math.sqrt(1.0 - zeta**2) if zeta < 1.0 else 0.0), zeta

    def mean_joint_terms(self, lower: float, upper: float) -> tuple[float, float]:
        """Means of :meth:`joint_terms` over displacement amplitudes ``[lower, upper]`` (length).

        Each joint's :meth:`~jointdyn.joints.base.Joint.mean_coefficients` over
        its stretch range (closed form for Jenkins joints, quadrature of the
        describing function otherwise).
        """
        stiffness = 0.0
        dissipation = 0.0
        for joint, beta in self.joints:
            k_mean, d_mean = joint.mean_coefficients(beta * lower, beta * upper)
            stiffness += beta**2 * k_mean
            dissipation += beta**2 * d_mean
        return stiffness, dissipation


def linear_limit(structure: Structure) -> float:
    """Displacement amplitude below which every joint is linear (length)."""
    return SingleDof.of(structure).linear_limit()


def joint_terms(structure: Structure, amplitude: float) -> tuple[float, float]:
    """:meth:`SingleDof.joint_terms` of `structure` at displacement amplitude `amplitude`."""
    return SingleDof.of(structure).joint_terms(amplitude)


def mean_joint_terms(structure: Structure, lower: float, upper: float) -> tuple[float, float]:
    """:meth:`SingleDof.mean_joint_terms` of `structure` over ``[lower, upper]``."""
    return SingleDof.of(structure).mean_joint_terms(lower, upper)


def stuck_stiffness(structure: Structure) -> float:
    """``k + sum beta^2 k_stuck`` (force/length)."""
    return float(structure.stuck_stiffness()[0, 0])
