"""Forced time integration, ``F cos(omega t)``: every method against references independent of it.

- linear limits (slip force huge: linear with ``k + k_d``; slip force tiny:
  linear with ``k``): the whole motion from rest equals the matrix
  exponential of the state augmented by the load's phase ``(cos, sin)``
  (``scipy.linalg.expm``), and the steady state's amplitude equals
  ``|F| / |k - m omega^2 + i c omega|``;
- the energy balance with the load's work: ``initial + work = remaining +
  viscous + friction``, the work also checked against a quadrature of
  ``F^T v cos(omega t)`` on a fine history;
- exact, RK4 and stuck-modal agree on a forced, jointed two-DOF case;
- bad input is refused naming the argument.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg

from jointdyn.forcing import HarmonicForce
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.simulate import RK4, StuckModal, simulate
from jointdyn.structure import Model, Structure

METHODS = ("exact", "rk4", "stuck-modal")


def linear_forced(mass, stiffness, damping, force, omega, x0, times):
    """``x(t)`` of ``M x'' + C x' + K x = F cos(omega t)`` from ``x(0) = x0``, ``v(0) = 0``, by one matrix exponential.

    The state ``[x; v; cos(omega t); sin(omega t)]`` obeys a linear system
    without input (the phase rotates), so ``z(t) = expm(A t) z(0)``.
    """
    mass, stiffness, damping = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (mass, stiffness, damping))
    n = mass.shape[0]
    inverse = np.linalg.inv(mass)
    a = np.zeros((2 * n + 2, 2 * n + 2))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n, :n] = -inverse @ stiffness
    a[n:2 * n, n:2 * n] = -inverse @ damping
    a[n:2 * n, 2 * n] = inverse @ np.asarray(force, dtype=float)
    a[2 * n, 2 * n + 1] = -omega
    a[2 * n + 1, 2 * n] = omega
    z0 = np.concatenate([x0, np.zeros(n), [1.0, 0.0]])
    return np.column_stack([scipy.linalg.expm(a * t) @ z0 for t in times])[:n]


def sdof(slip_force, damping=0.3):
    return Structure.single_dof(1.0, 1.0, damping, JenkinsJoint("joint", 0.5, slip_force))


def two_dof(slip_force=0.05):
    """Two masses in a chain, the joint between them; mass-proportional damping."""
    mass = np.diag([1.0, 0.5])
    stiffness = np.array([[2.0, -1.0], [-1.0, 1.0]])
    return Structure(mass, stiffness, 0.04 * mass, joints=(JenkinsJoint("joint", 0.8, slip_force),),
                     connections=[[1.0, -1.0]])


def first_harmonic(times, x, omega):
    """Amplitude of the first harmonic of samples `x` over whole periods of `omega` (trapezoid Fourier integrals)."""
    period = times[-1] - times[0]
    cosine = scipy.integrate.trapezoid(x * np.cos(omega * times), times) * 2.0 / period
    sine = scipy.integrate.trapezoid(x * np.sin(omega * times), times) * 2.0 / period
    return math.hypot(cosine, sine)


# -- linear limits -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("slip_force, joint_stiffness", [(1e6, 0.5), (1e-7, 0.0)], ids=["stuck", "free"])
def test_linear_limits_equal_the_matrix_exponential(method, slip_force, joint_stiffness):
    structure = sdof(slip_force)
    omega, amplitude = 1.1, 0.2
    times = np.linspace(0.0, 30.0, 301)
    if method == "stuck-modal" and slip_force < 1:
        method = StuckModal(dt=0.05)  # slipping steps are single steps: a coarser step than the default
    result = simulate(Model(structure, [0.0]), t_end=30.0, method=method, output_times=times,
                      force=HarmonicForce({"x1": amplitude}, omega=omega))
    reference = linear_forced(1.0, 1.0 + joint_stiffness, 0.3, [amplitude], omega, [0.0], times)
    # stuck: round-off for exact and stuck-modal (4e-14 measured), RK4 at its default step 2e-8; free: the
    # residual friction force 1e-7 itself moves the motion by 3.5e-7 from the linear one (all three methods)
    tolerance = 1e-6 if slip_force < 1 or method == "rk4" else 1e-12
    assert np.max(np.abs(result.displacement - reference)) < tolerance
    assert result.energy.work is not None and result.force.omega == omega
    assert abs(result.energy.relative_residual) < 1e-6


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("slip_force, joint_stiffness", [(1e6, 0.5), (1e-7, 0.0)], ids=["stuck", "free"])
def test_steady_amplitude_is_the_linear_frf(method, slip_force, joint_stiffness):
    omega, amplitude, damping = 1.3, 0.2, 0.6
    period = 2.0 * math.pi / omega
    t_end = 20 * period  # the transient decays as exp(-0.3 t): below 1e-12 of itself
    if method == "stuck-modal" and slip_force < 1:
        method = StuckModal(dt=0.05)  # slipping steps are single steps: a coarser step than the default 1/200 period
    times = np.linspace(t_end - 2 * period, t_end, 801)
    result = simulate(Model(sdof(slip_force, damping), [0.0]), t_end=t_end, method=method, output_times=times,
                      force=HarmonicForce({"x1": amplitude}, omega=omega))
    expected = amplitude / abs(1.0 + joint_stiffness - omega**2 + 1j * damping * omega)
    # free: the residual friction force 1e-7 lowers the amplitude by 4.8e-7 (all three methods)
    assert first_harmonic(times, result.displacement[0], omega) == pytest.approx(expected, rel=2e-6)
    steady = result.steady_state()
    assert steady["A1"]["x1"] == pytest.approx(expected, rel=2e-6)
    assert steady["max"]["x1"] == pytest.approx(expected, rel=2e-6)


def test_two_dof_stuck_equals_the_matrix_exponential():
    structure = two_dof(slip_force=1e6)
    times = np.linspace(0.0, 25.0, 126)
    force = HarmonicForce({"x1": 0.3, "x2": -0.1}, omega=0.9)
    stuck = structure.stuck_stiffness()
    reference = linear_forced(structure.mass, stuck, structure.damping, [0.3, -0.1], 0.9, [0.1, 0.0], times)
    for method in METHODS:
        result = simulate(Model(structure, [0.1, 0.0]), t_end=25.0, method=method, output_times=times, force=force)
        assert np.max(np.abs(result.displacement - reference)) < (1e-7 if method == "rk4" else 1e-12), method


# -- energy --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("method, tolerance", [("exact", 1e-12), ("stuck-modal", 1e-8), ("rk4", 1e-5)])
def test_energy_balance_with_the_load_work(method, tolerance):
    structure = two_dof()
    omega = 1.0
    times = np.linspace(0.0, 40.0, 40001)
    amplitudes = np.array([0.2, 0.0])
    result = simulate(Model(structure, [0.3, 0.0]), t_end=40.0, method=method, output_times=times,
                      force=HarmonicForce({"x1": 0.2}, omega=omega))
    energy = result.energy
    assert energy.friction > 0.1 * energy.supplied  # the joint slips
    assert abs(energy.residual) < tolerance * energy.supplied
    # the load's work, independently: Simpson on the history of F^T v cos(omega t)
    power = (amplitudes @ result.velocity) * np.cos(omega * times)
    assert energy.work == pytest.approx(scipy.integrate.simpson(power, x=times), rel=1e-6)
    assert energy.to_dict()["work"] == energy.work


def test_free_motion_has_no_work():
    result = simulate(Model(two_dof(), [0.3, 0.0]), t_end=10.0)
    assert result.energy.work is None and result.force is None
    assert "work" not in result.energy.to_dict()


# -- cross-method agreement ----------------------------------------------------------------------------------


def test_methods_agree_on_a_forced_jointed_case():
    structure = two_dof()
    times = np.linspace(0.0, 30.0, 301)
    force = HarmonicForce({"x1": 0.2}, omega=1.0)
    model = Model(structure, [0.3, 0.0])
    exact = simulate(model, t_end=30.0, output_times=times, force=force)
    assert exact.n_events > 10  # stick and slip under the load
    errors = {}
    for dt in (0.02, 0.01):
        errors[dt] = {}
        for name, method in (("rk4", RK4(dt=dt)), ("stuck-modal", StuckModal(dt=dt))):
            result = simulate(model, t_end=30.0, method=method, output_times=times, force=force)
            errors[dt][name] = float(np.max(np.abs(result.displacement - exact.displacement)))
    scale = float(np.max(np.abs(exact.displacement)))
    for name in ("rk4", "stuck-modal"):
        assert errors[0.01][name] < 1e-5 * scale, (name, errors)
        assert errors[0.01][name] < errors[0.02][name], (name, errors)  # converges to the exact motion


def test_forced_rigid_body_direction():
    """A free-free pair with the joint between them: the load's rigid part is ``a (1 - cos(omega t))``."""
    mass = np.eye(2)
    structure = Structure(mass, np.zeros((2, 2)), np.zeros((2, 2)), joints=(JenkinsJoint("joint", 1.0, 1e6),),
                          connections=[[1.0, -1.0]])
    omega, amplitude = 0.7, 0.4
    times = np.linspace(0.0, 20.0, 81)
    reference = linear_forced(mass, structure.stuck_stiffness(), np.zeros((2, 2)), [amplitude, 0.0], omega,
                              [0.0, 0.0], times)
    for method in METHODS:
        result = simulate(Model(structure, [0.0, 0.0]), t_end=20.0, method=method, output_times=times,
                          force=HarmonicForce({"x1": amplitude}, omega=omega))
        assert np.max(np.abs(result.displacement - reference)) < (1e-6 if method == "rk4" else 1e-10), method
        assert abs(result.energy.residual) < 1e-6 * result.energy.supplied, method


# -- input ---------------------------------------------------------------------------------------------------


def test_bad_force_is_refused_naming_the_argument():
    model = Model(sdof(0.1), [0.0])
    with pytest.raises(TypeError, match="`force`"):
        simulate(model, t_end=1.0, force={"x1": 1.0})
    with pytest.raises(ValueError, match="`force` needs its `omega`"):
        simulate(model, t_end=1.0, force=HarmonicForce({"x1": 1.0}))
    with pytest.raises(ValueError, match="`force`.*x9"):
        simulate(model, t_end=1.0, force=HarmonicForce({"x9": 1.0}, omega=1.0))
    undamped = Model(Structure.single_dof(1.0, 1.0, 0.0, JenkinsJoint("joint", 0.5, 1e6)), [0.0])
    with pytest.raises(ValueError, match="resonance|natural frequency"):
        simulate(undamped, t_end=1.0, force=HarmonicForce({"x1": 1.0}, omega=math.sqrt(1.5)))
    free = simulate(model, t_end=1.0)
    with pytest.raises(ValueError, match="force"):
        free.steady_state()


@pytest.mark.parametrize("slip_force", [1e-8, 1e-9])
def test_a_tiny_slip_force_under_a_load_slips_at_once(slip_force):
    """The round-off of a forced state is that of its particular part (0.9 here), not of the state (2e-8 at the
    first slip): the joint must slip there, and the motion is the linear one with ``k`` to the friction's effect."""
    times = np.linspace(0.0, 30.0, 301)
    result = simulate(Model(sdof(slip_force), [0.0]), t_end=30.0, output_times=times,
                      force=HarmonicForce({"x1": 0.2}, omega=1.1))
    reference = linear_forced(1.0, 1.0, 0.3, [0.2], 1.1, [0.0], times)
    assert np.max(np.abs(result.displacement - reference)) < 10 * slip_force
    assert result.n_events > 10
