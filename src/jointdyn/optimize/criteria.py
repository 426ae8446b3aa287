"""The damping criteria of the optimiser: one name, one quantity, one formula.

Every criterion is a property of one mode, computed on that mode's
single-DOF system: for a single-DOF model the model itself (mass ``m``,
stiffness ``k``, damping ``c``, joints with connection factors ``beta_j``,
coordinate ``x``); for a multi-DOF model the modal SDF of the mode
(:func:`jointdyn.modes.modal_structure`: ``m = 1``, ``k_i``, ``c_i``,
factors ``phi_ij``, coordinate ``y_i``). ``a0`` is the release amplitude in
that coordinate, ``a_lin = min_j linear_limit_j / |beta_j|`` the amplitude
below which every joint is stuck, and, from the joints' describing functions
at stretch ``|beta_j| a``::

    K(a) = sum_j beta_j^2 F_c,j / (|beta_j| a)        (joint stiffness)
    D(a) = sum_j beta_j^2 (-F_s,j) / (|beta_j| a)     (dissipation; friction damping = D / omega)
    k_s  = sum_j beta_j^2 k_stuck,j                    (the joints' stuck stiffness)

The table (:data:`CRITERIA`):

``"average-damping"``
    the paper's averaged nondimensional friction damping
    ``cbar_e* = mean_{[a_lin, a0]} D / (2 k_s)`` (Eqs. 26-27; one Jenkins
    joint: ``cbar_e*(B0*)``, maximum 0.13765 at ``B0* = 3.1626``); 0 if the
    joints do not slip.
``"range"``
    the same mean over a chosen amplitude range ``[A_low, A_high]`` (the
    stuck part of the range counts with zero damping).
``"first-swing"``
    the instantaneous ``c_e* = D(a0) / (2 k_s)`` at the release (point D of
    Fig. 3: maximum ``1/(2 pi)`` at ``B0* = 2``).
``"friction-damping-ratio"``
    the averaged friction damping ratio ``cbar_e / (2 sqrt(m kbar))`` of the
    AA system (``kbar = k + mean K``, ``cbar_e = mean D / omegabar``): the
    friction share of the decay rate, comparable across modes (NOTES.md §2:
    for one Jenkins joint it depends on ``k / k_d`` as well as on ``B0*``;
    optimum near ``B0* = 4.57`` for ``k = k_d``).
``"average-damping-ratio"``
    the total averaged damping ratio ``(c + cbar_e) / (2 sqrt(m kbar))``.
``"first-swing-damping-ratio"``
    the instantaneous friction damping ratio at the release,
    ``D(a0) / (2 (k + K(a0)))``; 0 if the joints do not slip.

The nondimensional ``cbar_e*``-type criteria are made with ``c_o = 2 sqrt(m
k_s)`` and ``omega* = omega / sqrt(k_s / m)`` (Eqs. 19-21 generalised to
several joints through ``k_s``).

Measured on a response (:func:`measured`): the mean decay rate ``sigma``
and damped frequency ``omega_d`` of the swing amplitudes over the
criterion's range (:func:`jointdyn.decay.decay_rate`; the first half swing
for the first-swing criteria) give ``omega_n = sqrt(sigma^2 + omega_d^2)``
and the equivalent linear damping ``2 m sigma``, from which

- ``cbar_e*``-type: ``(2 m sigma - c) omega* / c_o`` with ``omega = omega_n``;
- ratios: ``sigma / omega_n`` (total), ``(sigma - c / (2 m)) / omega_n``
  (friction).

A linear oscillator gives back its own damping ratio.
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn import _validate, decay
from jointdyn.estimate import _single_dof
from jointdyn.estimate.averaging import linearize

#: Criterion name -> what it measures (see the module docstring for the formulas).
CRITERIA = {
    "average-damping": "averaged nondimensional friction damping cbar_e* over [a_lin, a0] (Eq. 27)",
    "range": "cbar_e* averaged over a chosen amplitude range [A_low, A_high]",
    "first-swing": "instantaneous nondimensional friction damping c_e* at the release (point D)",
    "friction-damping-ratio": "averaged friction damping ratio cbar_e / (2 sqrt(m kbar))",
    "average-damping-ratio": "averaged total damping ratio (c + cbar_e) / (2 sqrt(m kbar))",
    "first-swing-damping-ratio": "instantaneous friction damping ratio at the release",
}

#: Criteria made nondimensional like ``cbar_e*`` (the others are damping ratios).
NONDIMENSIONAL = ("average-damping", "range", "first-swing")

#: Measurement range end for a mode whose joints do not slip (``a_lin >= a0``):
#: from ``a0`` down to this fraction of it.
UNSLIPPING_FRACTION = 0.5


def check(criterion: str, amplitude_range=None):
    """Validate `criterion` (and the range it needs); returns ``(low, high)`` for ``"range"``, else None."""
    if not isinstance(criterion, str) or criterion not in CRITERIA:
        raise ValueError(f"`criterion` must be one of {list(CRITERIA)}, got {criterion!r}")
    if criterion != "range":
        if amplitude_range is not None:
            raise ValueError("`amplitude_range` applies to criterion 'range' only")
        return None
    if amplitude_range is None:
        raise ValueError("`amplitude_range` (A_low, A_high) is required for criterion 'range'")
    try:
        pair = tuple(amplitude_range)
    except TypeError:
        raise TypeError(f"`amplitude_range` must be a pair (A_low, A_high), got {amplitude_range!r}") from None
    if len(pair) != 2:
        raise ValueError(f"`amplitude_range` must be a pair (A_low, A_high), got {len(pair)} values")
    low = _validate.non_negative("amplitude_range[0]", pair[0])
    high = _validate.positive("amplitude_range[1]", pair[1])
    if not low < high:
        raise ValueError(f"`amplitude_range` must satisfy A_low < A_high, got {pair}")
    return low, high


def _stuck_joint_stiffness(sdf: _single_dof.SingleDof) -> float:
    return float(sum(beta**2 * joint.stuck_stiffness for joint, beta in sdf.joints))


def predicted(criterion: str, structure, amplitude: float, amplitude_range=None, frequency: str = "averaged") -> float:
    """The value of `criterion` from the describing functions (see the module docstring).

    Parameters
    ----------
    criterion : str
        One of :data:`CRITERIA`.
    structure : Structure
        The mode's single-DOF system (the model itself for one DOF, else its
        modal SDF).
    amplitude : float
        Release amplitude ``a0`` in its coordinate (length, or modal coordinate), >= 0.
    amplitude_range : (float, float) or None
        ``(A_low, A_high)`` for ``"range"``.
    frequency : {"averaged", "instantaneous"}
        For the averaged ratios (:func:`jointdyn.estimate.averaging.linearize`).

    Returns
    -------
    float
        Nondimensional damping (``cbar_e*``, ``c_e*``) or damping ratio (-).
    """
    span = check(criterion, amplitude_range)
    amplitude = abs(float(amplitude))
    sdf = _single_dof.SingleDof.of(structure)
    if criterion in ("average-damping-ratio", "friction-damping-ratio"):
        linear = linearize(structure, amplitude, frequency=frequency)
        if criterion == "average-damping-ratio":
            return float(linear.zeta)
        return float(linear.friction_damping / (2.0 * math.sqrt(linear.mass * linear.stiffness)))
    if criterion == "first-swing-damping-ratio":
        if not amplitude > sdf.linear_limit():
            return 0.0
        stiffness, dissipation = sdf.joint_terms(amplitude)
        return float(dissipation / (2.0 * (sdf.stiffness + stiffness)))
    k_s = _stuck_joint_stiffness(sdf)
    if k_s <= 0.0:
        return 0.0
    if criterion == "first-swing":
        return sdf.joint_terms(amplitude)[1] / (2.0 * k_s)
    if criterion == "range":
        low, high = span
    else:
        low, high = sdf.linear_limit(), amplitude
        if high <= low:
            return 0.0
    return sdf.mean_joint_terms(low, high)[1] / (2.0 * k_s)


def measurement_range(criterion: str, structure, amplitude: float, amplitude_range=None) -> tuple[float, float]:
    """``(upper, lower)``: the swing amplitudes between which :func:`measured` reads the decay.

    ``[a_lin, a0]`` for the averaged criteria (``[UNSLIPPING_FRACTION a0,
    a0]`` if the joints do not slip); ``[A_low, min(A_high, a0)]`` for
    ``"range"``; ``(a0, a_1)`` nominally for the first-swing criteria (they
    use the first half swing).
    """
    span = check(criterion, amplitude_range)
    amplitude = abs(float(amplitude))
    if criterion == "range":
        return min(span[1], amplitude), span[0]
    lower = _single_dof.SingleDof.of(structure).linear_limit()
    if lower <= 0.0:
        raise ValueError(f"criterion {criterion!r} needs joints with a linear limit > 0 to measure the decay down "
                         "to it; use criterion 'range' with A_low > 0")
    if not lower < amplitude:
        lower = UNSLIPPING_FRACTION * amplitude
    return amplitude, float(lower)


def measured(criterion: str, structure, initial: float, extrema, amplitude_range=None) -> float:
    """`criterion` measured on a response's extrema (see the module docstring).

    Parameters
    ----------
    criterion : str
        One of :data:`CRITERIA`.
    structure : Structure
        The mode's single-DOF system, as for :func:`predicted`.
    initial : float
        Release value of the coordinate (signed).
    extrema : Extrema
        The response's extrema of that coordinate (the DOF for one DOF, the
        modal coordinate ``y_i = u_i^T M x`` of the mode otherwise).
    amplitude_range : (float, float) or None

    Raises
    ------
    ValueError
        If the response has no extremum (first-swing criteria) or does not
        decay over the range within its extrema (integrate longer).
    """
    check(criterion, amplitude_range)
    sdf = _single_dof.SingleDof.of(structure)
    amplitude = abs(float(initial))
    if amplitude == 0.0:
        raise ValueError("the coordinate is not excited (release 0): nothing to measure")
    if criterion in ("first-swing", "first-swing-damping-ratio"):
        if len(extrema) == 0:
            raise ValueError("the response has no extremum: no first swing to measure")
        first = abs(float(initial) - float(extrema.values[0])) / 2.0
        sigma = math.log(amplitude / first) / (float(extrema.times[0]) / 2.0)
        omega_d = math.pi / float(extrema.times[0])
    else:
        upper, lower = measurement_range(criterion, structure, amplitude, amplitude_range)
        sigma, omega_d = decay.decay_rate(extrema, float(initial), upper, lower)
    omega_n = float(np.hypot(sigma, omega_d))
    mass, damping = sdf.mass, sdf.damping
    if criterion == "average-damping-ratio":
        return float(sigma / omega_n)
    if criterion in ("friction-damping-ratio", "first-swing-damping-ratio"):
        return float((sigma - 0.5 * damping / mass) / omega_n)
    k_s = _stuck_joint_stiffness(sdf)
    c_o = 2.0 * math.sqrt(mass * k_s)
    omega_star = omega_n / math.sqrt(k_s / mass)
    return float((2.0 * mass * sigma - damping) * omega_star / c_o)
