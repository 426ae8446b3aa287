"""The fixed-step RK4 integrator: convergence order and agreement with the exact one.

The smooth reference is the closed-form damped linear oscillator; the
non-smooth one is :class:`~jointdyn.simulate.exact.Exact`, itself checked
against independent references in ``test_simulate_exact.py``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.simulate import RK4, simulate
from jointdyn.structure import Model, Structure


def sdf_model(mass, stiffness, damping, joint_stiffness, slip_force, b0):
    joint = JenkinsJoint("joint", joint_stiffness, slip_force)
    return Model(Structure.single_dof(mass, stiffness, damping, joint), [b0])


def fig2_model(eps, damping=0.02, b0=5.0):
    return sdf_model(1.0, 1.0 - eps, damping, eps, eps, b0)


def chain_model():
    mass = np.diag([1.0, 1.5, 0.8])
    stiffness = np.array([[3.0, -1.2, 0.0], [-1.2, 2.5, -1.3], [0.0, -1.3, 1.3]])
    damping = 0.01 * stiffness + 0.02 * mass
    joints = [JenkinsJoint("a", 1.5, 0.6), JenkinsJoint("b", 0.8, 0.3)]
    structure = Structure(mass, stiffness, damping, joints, [[1.0, 0.0, 0.0], [0.0, -1.0, 1.0]])
    return Model(structure, [2.0, -1.0, 3.0])


def fitted_slope(steps, errors):
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


def test_smooth_case_converges_with_order_four():
    # slip force out of reach: the linear oscillator m = 1, k + kd = 1, c = 0.05
    model = sdf_model(1.0, 0.4, 0.05, 0.6, 1e9, 2.0)
    t_out = np.linspace(0.0, 20.0, 41)
    omega_d = math.sqrt(1.0 - 0.025**2)
    exact = 2.0 * np.exp(-0.025 * t_out) * (np.cos(omega_d * t_out) + 0.025 / omega_d * np.sin(omega_d * t_out))
    steps = np.array([0.2, 0.1, 0.05, 0.025])
    errors = [
        np.max(np.abs(simulate(model, 20.0, method=RK4(dt=dt), output_times=t_out).displacement[0] - exact))
        for dt in steps
    ]
    slope = fitted_slope(steps, errors)
    assert 3.5 <= slope <= 4.5, f"fitted order {slope:.2f}, errors {errors}"


def test_slipping_case_converges_with_reduced_order():
    model = fig2_model(0.5)
    reference = simulate(model, 15.0).extrema[0]
    steps = np.array([0.04, 0.02, 0.01, 0.005])
    errors = []
    for dt in steps:
        got = simulate(model, 15.0, method=RK4(dt=dt)).extrema[0]
        assert len(got) == len(reference)
        errors.append(max(np.max(np.abs(got.values - reference.values)), np.max(np.abs(got.times - reference.times))))
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    slope = fitted_slope(steps, errors)
    # the order drops at the stick/slip switches (measured ~1.3 to 2 here, well below 4)
    assert 0.8 < slope < 3.5, f"fitted order {slope:.2f}"
    assert errors[-1] < 1e-5 * 5.0


def test_agrees_with_exact_on_a_chain():
    model = chain_model()
    modes = np.linalg.eigh(model.structure.stuck_stiffness())[1]  # any basis will do for the check
    exact = simulate(model, 20.0, modes=modes)
    rk4 = simulate(model, 20.0, method=RK4(dt=0.002), modes=modes)
    for got, ref in zip(rk4.extrema + rk4.modal_extrema, exact.extrema + exact.modal_extrema):
        assert len(got) == len(ref)
        np.testing.assert_allclose(got.times, ref.times, atol=1e-4)
        np.testing.assert_allclose(got.values, ref.values, atol=1e-4)
    assert [(e.joint, e.kind) for e in rk4.events] == [(e.joint, e.kind) for e in exact.events]
    np.testing.assert_allclose([e.time for e in rk4.events], [e.time for e in exact.events], atol=0.003)
    energy = rk4.energy
    assert abs(energy.relative_residual) < 1e-6  # viscous part integrated by the RK stages
    assert energy.friction == pytest.approx(exact.energy.friction, rel=1e-4)
    np.testing.assert_allclose(rk4.final_sliders, exact.final_sliders, atol=1e-5)


def test_default_step_and_history():
    model = fig2_model(0.8)
    method = RK4()
    assert method.default_dt(model.structure) == pytest.approx(2 * math.pi / 1.0 / 200.0)
    t_out = np.linspace(0.0, 60.0, 121)
    rk4 = simulate(model, 60.0, method=method, output_times=t_out)
    exact = simulate(model, 60.0, output_times=t_out)
    assert rk4.n_steps == math.ceil(60.0 / (2 * math.pi / 200.0))
    np.testing.assert_allclose(rk4.displacement, exact.displacement, atol=2e-4)
    np.testing.assert_allclose(rk4.velocity, exact.velocity, atol=2e-4)
    assert rk4.method == "rk4" and rk4.displacement.shape == (1, t_out.size)
    # no slip after the first half-cycles: the same rest position as the exact method
    assert exact.rest_position is not None
    np.testing.assert_allclose(rk4.rest_position, exact.rest_position, atol=1e-4)
    assert simulate(fig2_model(0.5), 3.0, method="rk4").rest_position is None


def test_one_step_uses_the_jenkins_return_mapping():
    # a single RK4 step written out with JenkinsJoint.force, slider from the step start
    joint = JenkinsJoint("j", 0.5, 0.5)
    m, k, c, h, b0 = 1.0, 0.5, 0.02, 0.3, 5.0
    model = Model(Structure.single_dof(m, k, c, joint), [b0])
    slider = b0 - joint.x_crit

    def accel(x, v):
        force, _ = joint.force(x, slider)
        return (-k * x - c * v - force) / m

    x, v = b0, 0.0
    k1 = (v, accel(x, v))
    k2 = (v + h / 2 * k1[1], accel(x + h / 2 * k1[0], v + h / 2 * k1[1]))
    k3 = (v + h / 2 * k2[1], accel(x + h / 2 * k2[0], v + h / 2 * k2[1]))
    k4 = (v + h * k3[1], accel(x + h * k3[0], v + h * k3[1]))
    x1 = x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
    v1 = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    _, slider1 = joint.force(x1, slider)
    result = simulate(model, h, method=RK4(dt=h), output_times=[h])
    assert result.displacement[0, 0] == pytest.approx(x1, abs=1e-15)
    assert result.velocity[0, 0] == pytest.approx(v1, abs=1e-15)
    assert result.final_sliders[0] == pytest.approx(slider1, abs=1e-15)


def test_bad_input():
    with pytest.raises(ValueError, match="dt"):
        RK4(dt=-0.1)
    with pytest.raises(TypeError, match="dt"):
        RK4(dt="small")

    class Described(Joint):
        name = "measured"
        stuck_stiffness = linear_limit = slip_force = 1.0

        def fourier_coefficients(self, amplitude):
            return amplitude, amplitude

        def with_slip_force(self, slip_force):
            return self

    structure = Structure.single_dof(1.0, 1.0, 0.0, Described())
    with pytest.raises(TypeError, match="joint 'measured' \\(Described\\)"):
        simulate(Model(structure, [1.0]), 1.0, method=RK4(dt=0.1))
