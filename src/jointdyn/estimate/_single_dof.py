"""Amplitude-dependent coefficients of a single-DOF structure with joints.

All joints of a single-DOF structure connect the mass to ground with a
connection factor ``beta_j`` (stretch ``beta_j x``). At displacement
amplitude ``B`` joint ``j`` sees the stretch amplitude ``A_j = |beta_j| B``
and adds ``beta_j^2 F_c,j(A_j) / A_j`` to the stiffness and
``beta_j^2 (-F_s,j(A_j) / A_j) / omega`` to the damping (Eqs. 7-9).
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

from jointdyn.joints import jenkins
from jointdyn.structure import Structure


def require_single_dof(structure: Structure, method: str) -> None:
    if structure.n_dof != 1:
        raise ValueError(
            f"`{method}` on a structure needs a single DOF here, got {structure.n_dof} DOFs; "
            "use the modal method for multi-DOF structures"
        )


def _factors(structure: Structure) -> np.ndarray:
    return np.abs(structure.connections[:, 0])


def linear_limit(structure: Structure) -> float:
    """Displacement amplitude below which every joint is linear (length)."""
    if structure.n_joints == 0:
        return np.inf
    return float(min(joint.linear_limit / beta for joint, beta in zip(structure.joints, _factors(structure))))


def joint_terms(structure: Structure, amplitude: float) -> tuple[float, float]:
    """``(sum beta^2 F_c/A, sum beta^2 (-F_s/A))`` at displacement amplitude `amplitude`.

    Returns the joints' instantaneous stiffness (force/length) and
    dissipation term (force/length; damping = term / omega).
    """
    stiffness = 0.0
    dissipation = 0.0
    for joint, beta in zip(structure.joints, _factors(structure)):
        stretch = beta * amplitude
        if stretch <= 0.0:
            stiffness += beta**2 * joint.stuck_stiffness
            continue
        f_c, f_s = joint.fourier_coefficients(stretch)
        stiffness += beta**2 * f_c / stretch
        dissipation += beta**2 * (-f_s) / stretch
    return float(stiffness), float(dissipation)


def mean_joint_terms(structure: Structure, lower: float, upper: float) -> tuple[float, float]:
    """Means of :func:`joint_terms` over displacement amplitudes ``[lower, upper]``.

    Closed form for Jenkins joints (:func:`jointdyn.joints.jenkins.mean_coefficients`),
    adaptive quadrature (``scipy.integrate.quad``) for any other joint.
    """
    stiffness = 0.0
    dissipation = 0.0
    for joint, beta in zip(structure.joints, _factors(structure)):
        if isinstance(joint, jenkins.JenkinsJoint):
            k_mean, d_mean = jenkins.mean_coefficients(joint, beta * lower, beta * upper)
        else:
            k_mean, d_mean = _mean_by_quadrature(joint, beta * lower, beta * upper)
        stiffness += beta**2 * k_mean
        dissipation += beta**2 * d_mean
    return stiffness, dissipation


def _mean_by_quadrature(joint, lower: float, upper: float) -> tuple[float, float]:
    def stiffness(a):
        return joint.fourier_coefficients(a)[0] / a if a > 0 else joint.stuck_stiffness

    def dissipation(a):
        return -joint.fourier_coefficients(a)[1] / a if a > 0 else 0.0

    points = [joint.linear_limit] if lower < joint.linear_limit < upper else None
    width = upper - lower
    k_int = integrate.quad(stiffness, lower, upper, points=points, limit=200)[0]
    d_int = integrate.quad(dissipation, lower, upper, points=points, limit=200)[0]
    return k_int / width, d_int / width


def stuck_stiffness(structure: Structure) -> float:
    """``k + sum beta^2 k_stuck`` (force/length)."""
    return float(structure.stuck_stiffness()[0, 0])
