"""The fixed-step RK4 integrator: convergence order and agreement with the exact one.

The smooth reference is the closed-form damped linear oscillator; the
non-smooth one is :class:`~jointdyn.simulate.exact.Exact`, itself checked
against independent references in ``test_simulate_exact.py``.
"""

from __future__ import annotations

import math
import time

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


# --------------------------------------------------------------------------
# batched steps against one step at a time; bounded work
# --------------------------------------------------------------------------
@pytest.mark.parametrize("case", ["sdf", "chain", "modes and history"])
def test_batched_steps_agree_with_one_step_at_a_time(case):
    model = chain_model() if case == "chain" else fig2_model(0.3)
    t_end, dt = (20.0, 0.01) if case == "chain" else (60.0, 2 * math.pi / 300)
    kwargs = {}
    if case == "modes and history":
        kwargs = dict(output_times=np.linspace(0.0, t_end, 333), modes=np.array([[1.0, -2.0]]))
    batched = simulate(model, t_end, method=RK4(dt=dt), **kwargs)
    single = simulate(model, t_end, method=RK4(dt=dt, batched=False), **kwargs)
    scale = float(np.max(np.abs(model.initial_displacement)))
    for a, b in zip(batched.extrema + (batched.modal_extrema or ()), single.extrema + (single.modal_extrema or ())):
        assert len(a) == len(b)
        np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-11 * t_end)
        np.testing.assert_allclose(a.values, b.values, rtol=0, atol=1e-11 * scale)
    assert [(e.time, e.joint, e.kind, e.direction) for e in batched.events] == [
        (e.time, e.joint, e.kind, e.direction) for e in single.events]
    for field in ("remaining", "viscous", "friction"):
        assert getattr(batched.energy, field) == pytest.approx(getattr(single.energy, field), abs=1e-11 * single.energy.initial)
    np.testing.assert_allclose(batched.final_sliders, single.final_sliders, rtol=0, atol=1e-11 * scale)
    if kwargs:
        np.testing.assert_allclose(batched.displacement, single.displacement, rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(batched.velocity, single.velocity, rtol=0, atol=1e-11 * scale)
    assert batched.n_steps == single.n_steps


def test_stability_limit_and_step_bound_refused_before_starting():
    model = fig2_model(0.5)  # highest stuck frequency 1 rad/time
    with pytest.raises(ValueError, match=r"stability limit 2 sqrt\(2\) / omega_max = 2\.82843 .*omega_max = 1 .*--dt"):
        simulate(model, 10.0, method=RK4(dt=100.0))
    assert simulate(model, 10.0, method=RK4(dt=2.8)).n_steps == 4  # just inside: runs
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"more than max_steps = 10000000; raise `max_steps` .*--max-steps"):
        simulate(model, 10.0, method=RK4(dt=1e-300))
    with pytest.raises(ValueError, match="max_steps = 100;"):
        simulate(model, 10.0, method=RK4(dt=0.01, max_steps=100))
    assert time.perf_counter() - start < 1.0
    with pytest.raises(ValueError, match="max_steps"):
        RK4(max_steps=0)
    with pytest.raises(TypeError, match="batched"):
        RK4(batched=1)


def test_progress_is_reported(monkeypatch):
    from jointdyn.simulate import _common

    calls = []
    model = fig2_model(0.5)
    monkeypatch.setattr(_common.Progress, "INTERVAL", 0.0)
    simulate(model, 50.0, method=RK4(dt=0.01), progress=lambda done, total: calls.append((done, total)))
    assert calls and all(total == 5000 for _, total in calls)
    assert [done for done, _ in calls] == sorted(done for done, _ in calls) and calls[-1][0] <= 5000
    with pytest.raises(TypeError, match="progress"):
        simulate(model, 1.0, method="rk4", progress="bar")
