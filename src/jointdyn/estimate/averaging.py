"""Amplitude Averaging of a single-DOF structure: the equivalent constant system (paper, Eqs. 16-27).

The method that uses it, for any number of DOF, is
:class:`~jointdyn.estimate.amplitude_averaging.AmplitudeAveraging`.

The instantaneous joint stiffness ``F_c/B`` and dissipation term ``-F_s/B``
are averaged over the nonlinear amplitude range ``[B_lin, B0]``
(``B_lin = x_crit`` for one Jenkins joint)::

    kbar_e = mean(F_c(B) / B),          kbar = k + kbar_e              (17)
    cbar_e = mean(-F_s(B) / B) / omegabar,  omegabar = sqrt(kbar / m)   (16, 20)

and the response is that of ``m x'' + (c + cbar_e) x' + kbar x = 0`` (18)
until its envelope reaches ``B_lin``; from there on the joints are stuck and
the system is linear with ``k + k_d`` and ``c``.

For one Jenkins joint these are the paper's nondimensional forms
``kbar_e = k_d kbar_e*(B0*)`` and ``cbar_e = c_o cbar_e*(B0*) / omegabar*``
with ``c_o = 2 sqrt(m k_d)``, ``omegabar* = sqrt(k/k_d + kbar_e*)`` (19-27,
Eq. 27 as corrected in NOTES.md).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

from jointdyn import _validate
from jointdyn.estimate import _decay, _single_dof
from jointdyn.joints.base import b0_star as _joint_b0_star
from jointdyn.results import LinearizedSystem
from jointdyn.structure import Structure

FREQUENCIES = ("averaged", "instantaneous")


def _b0_star(sdf: _single_dof.SingleDof, amplitude: float) -> dict:
    return {joint.name: _joint_b0_star(joint, beta * amplitude) for joint, beta in sdf.joints}


def linearize(structure: Structure, amplitude: float, lower: float | None = None, frequency: str = "averaged") -> LinearizedSystem:
    """Equivalent constant stiffness and damping averaged over ``[lower, amplitude]``.

    Parameters
    ----------
    structure : Structure
        Single-DOF structure.
    amplitude : float
        Upper end of the range, normally the initial displacement ``B0`` (length).
    lower : float or None
        Lower end (length); None -> ``B_lin``, the amplitude below which all
        joints are linear (``x_crit``). ``lower >= amplitude`` (the joints
        never leave their linear range) gives the stuck linear system.
    frequency : {"averaged", "instantaneous"}
        ``"averaged"`` divides the averaged dissipation by the averaged
        frequency ``omegabar`` (Eq. 20, the paper's nondimensional form);
        ``"instantaneous"`` averages ``-F_s/(omega_n(B) B)`` with the
        instantaneous frequency of Eq. (12) inside the integral (Eq. 16 read
        literally; adaptive quadrature).

    Returns
    -------
    LinearizedSystem
    """
    _single_dof.require_single_dof(structure, "amplitude-averaging")
    amplitude = abs(_validate.real_scalar("amplitude", amplitude))
    if frequency not in FREQUENCIES:
        raise ValueError(f"`frequency` must be one of {FREQUENCIES}, got {frequency!r}")
    if lower is not None:
        lower = _validate.non_negative("lower", lower)
    return _linearize(_single_dof.SingleDof.of(structure), amplitude, lower, frequency)


def _linearize(sdf: _single_dof.SingleDof, amplitude: float, lower: float | None, frequency: str) -> LinearizedSystem:
    """:func:`linearize` of a structure already read into `sdf`, arguments already checked."""
    if lower is None:
        lower = sdf.linear_limit()
    mass, k_linear, c_linear = sdf.mass, sdf.stiffness, sdf.damping
    if amplitude <= lower:
        k_joint, _ = sdf.joint_terms(amplitude)
        friction_damping = 0.0
        lower = amplitude
    else:
        k_joint, dissipation = sdf.mean_joint_terms(lower, amplitude)
        if frequency == "averaged":
            friction_damping = dissipation / math.sqrt((k_linear + k_joint) / mass)
        else:
            def integrand(b):
                return sdf.instantaneous_properties(b)["damping"] - c_linear

            # kinks of the integrand: each joint's slip onset, as a displacement amplitude
            onsets = (joint.linear_limit / beta for joint, beta in sdf.joints if beta > 0.0)
            points = [p for p in onsets if lower < p < amplitude]
            friction_damping = integrate.quad(integrand, lower, amplitude, points=points or None, limit=200)[0] / (amplitude - lower)
    stiffness = k_linear + k_joint
    damping = c_linear + friction_damping
    return LinearizedSystem(
        mass=mass,
        stiffness=stiffness,
        damping=damping,
        friction_stiffness=k_joint,
        friction_damping=friction_damping,
        omega=math.sqrt(stiffness / mass),
        zeta=damping / (2.0 * math.sqrt(mass * stiffness)),
        b0_star=_b0_star(sdf, amplitude),
        amplitude_range=(float(lower), float(amplitude)),
    )


def decay_with_handover(x0, b_lin, sigma, omega_d, sigma_stuck, omega_d_stuck, t_end, n_envelope):
    """Extrema and envelope: linearised decay from ``|x0|`` to ``b_lin``, then stuck decay.

    Parameters
    ----------
    x0 : float
        Initial displacement (or modal coordinate), released from rest.
    b_lin : float
        Amplitude where the joints stop slipping (handover), ``<= |x0|``.
    sigma, omega_d : float
        Decay rate ``zeta omega`` (1/time) and damped frequency (rad/s) of the
        averaged system.
    sigma_stuck, omega_d_stuck : float
        The same for the stuck linear system.
    t_end : float
    n_envelope : int
        Points of the uniform envelope grid on ``[0, t_end]``; the handover
        time (if before `t_end`) is added to it.

    Returns
    -------
    times, values, envelope_time, envelope : ndarray
    """
    amplitude = abs(x0)
    if amplitude > b_lin > 0.0 and sigma > 0.0:
        t_handover = math.log(amplitude / b_lin) / sigma
    else:
        t_handover = 0.0 if amplitude <= b_lin else math.inf
    t_switch = min(t_handover, t_end)
    times, values = _decay.linear_extrema(0.0, x0, sigma, omega_d, t_switch)
    if t_handover < t_end:
        if len(times):
            t_last, v_last = times[-1], values[-1]
        else:  # no slipping extremum (overdamped averaged system): restart at the handover itself
            t_last, v_last = t_handover, x0
        # restart at the last slipping extremum with the amplitude the stuck envelope gives there
        v_start = np.sign(v_last) * b_lin * math.exp(-sigma_stuck * (t_last - t_handover))
        more_t, more_v = _decay.linear_extrema(t_last, v_start, sigma_stuck, omega_d_stuck, t_end)
        times = np.concatenate((times, more_t))
        values = np.concatenate((values, more_v))
    # the uniform grid with t_switch in its place; the averaged decay holds up to and including it
    grid = np.arange(n_envelope, dtype=float)  # np.linspace(0, t_end, n_envelope) to the bit, a fifth of its cost
    grid *= float(t_end) / (n_envelope - 1)
    grid[-1] = float(t_end)
    i = int(grid.searchsorted(t_switch))
    if i < len(grid) and grid[i] == t_switch:
        envelope_time = grid
    else:
        envelope_time = np.concatenate((grid[:i], [t_switch], grid[i:]))
    envelope = np.concatenate((
        amplitude * np.exp(-sigma * envelope_time[:i + 1]),
        b_lin * np.exp(-sigma_stuck * (envelope_time[i + 1:] - t_handover)),
    ))
    return times, values, envelope_time, envelope


