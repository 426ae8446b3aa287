"""The optimiser against analytic optima, and the exact sweep against the optimiser."""

import numpy as np
import pytest
from scipy import integrate, optimize as scipy_optimize

from jointdyn import examples, optimize
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure


def cbar_star_reference(b):
    """Eq. (26) integrated by quadrature, independent of the closed form."""
    return integrate.quad(lambda s: 2 * (1 - 1 / s) / (np.pi * s), 1, b)[0] / (b - 1)


def kbar_star_reference(b):
    def k_e(s):
        theta = np.arccos(1 - 2 / s)
        return (theta - 0.5 * np.sin(2 * theta)) / np.pi

    return integrate.quad(k_e, 1, b, limit=200)[0] / (b - 1)


def test_average_damping_optimum_is_point_b():
    # d/dB [(1/B + ln B - 1)/(B - 1)] = 0  <=>  (B - 1)(1/B - 1/B^2) = 1/B + ln B - 1
    analytic = scipy_optimize.brentq(lambda b: (b - 1) * (1 / b - 1 / b**2) - (1 / b + np.log(b) - 1), 2, 5)
    model = examples.single_dof(0.5, b0=5.0)
    result = optimize.optimize(model, "J1", "average-damping")
    assert result.b0_star["J1"] == pytest.approx(analytic, rel=1e-7)
    assert analytic == pytest.approx(3.1626, abs=1e-4)
    assert result.objective == pytest.approx(cbar_star_reference(analytic), rel=1e-9)
    assert result.slip_forces[0] == pytest.approx(0.5 * 5.0 / analytic, rel=1e-7)


def test_first_swing_optimum_is_point_d():
    model = examples.single_dof(0.3, b0=2.0)
    result = optimize.optimize(model, "J1", "first-swing")
    assert result.b0_star["J1"] == pytest.approx(2.0, rel=1e-7)
    assert result.objective == pytest.approx(1 / (2 * np.pi), rel=1e-12)


def test_damping_ratio_optimum_depends_on_k_over_kd():
    # friction share of the averaged damping ratio: cbar*/(k/kd + kbar*) (NOTES.md §2), c = 0
    def share(b, k_over_kd):
        return cbar_star_reference(b) / (k_over_kd + kbar_star_reference(b))

    for k_over_kd in (1.0, 0.25):
        expected = scipy_optimize.minimize_scalar(lambda b: -share(b, k_over_kd), bounds=(1.5, 20),
                                                  method="bounded", options={"xatol": 1e-9}).x
        eps = 1 / (1 + k_over_kd)
        model = examples.single_dof(eps, b0=5.0, damping=0.0)
        result = optimize.optimize(model, "J1", "average-damping-ratio")
        assert result.b0_star["J1"] == pytest.approx(expected, rel=1e-5)
    # NOTES.md: for k = kd the optimum is near B0* = 4.57, not 3.16
    model = examples.single_dof(0.5, b0=5.0, damping=0.0)
    assert optimize.optimize(model, "J1", "average-damping-ratio").b0_star["J1"] == pytest.approx(4.57, abs=0.01)


def test_range_criterion_against_brute_force():
    model = examples.single_dof(0.5, b0=5.0)
    low, high = 1.0, 4.0

    def brute(slip_force):
        x_crit = slip_force / 0.5
        lo = max(low, x_crit)
        if lo >= high:
            return 0.0
        # cbar* over [low, high] with zero damping below x_crit, in units of B* = A / x_crit
        return integrate.quad(lambda a: 2 * (1 - x_crit / a) / (np.pi * a / x_crit), lo, high)[0] / (high - low)

    forces = np.geomspace(0.05, 2.0, 4001)
    best = forces[np.argmax([brute(f) for f in forces])]
    result = optimize.optimize(model, "J1", "range", amplitude_range=(low, high))
    assert result.slip_forces[0] == pytest.approx(best, rel=2e-3)
    assert result.objective == pytest.approx(brute(result.slip_forces[0]), rel=1e-8)


def test_normal_load_is_reported_with_a_friction_coefficient():
    joint = JenkinsJoint.from_normal_load("J1", stiffness=0.5, friction_coefficient=0.25, normal_load=2.0)
    model = Model(Structure.single_dof(1.0, 0.5, 0.02, joint), [5.0])
    result = optimize.optimize(model, "J1", "average-damping")
    assert result.normal_loads[0] == pytest.approx(result.slip_forces[0] / 0.25)
    assert result.model.structure.joints[0].slip_force == pytest.approx(result.slip_forces[0])
    payload = result.to_dict()  # the single-DOF JSON keys of 0.1
    assert payload["joint"] == "J1" and payload["slip_force"] == pytest.approx(result.slip_forces[0])
    assert payload["normal_load"] == pytest.approx(result.normal_loads[0]) and "B0_star" in payload


def test_rank_joints_orders_by_averaged_damping():
    model = examples.single_dof(0.5, b0=5.0)
    # same stiffness, slip forces giving B0* = 1.5, 3.16 and 10 over the whole range [x_crit, B0]
    candidates = [JenkinsJoint(name, 0.5, 0.5 * 5.0 / b) for name, b in (("tight", 1.5), ("best", 3.16), ("loose", 10.0))]
    ranking = optimize.rank_joints(model, "J1", candidates, amplitude_range=(0.0, 5.0))
    assert ranking.names[0] == "best"
    assert np.all(np.diff(ranking.average_damping) <= 0)


def test_bad_criterion_and_range():
    model = examples.single_dof(0.5)
    with pytest.raises(ValueError, match="criterion"):
        optimize.optimize(model, "J1", "fastest")
    with pytest.raises(ValueError, match="amplitude_range"):
        optimize.optimize(model, "J1", "range")
    with pytest.raises(ValueError, match="A_low < A_high"):
        optimize.optimize(model, "J1", "range", amplitude_range=(3.0, 1.0))
    with pytest.raises(ValueError, match="unknown joint"):
        optimize.optimize(model, "J9", "average-damping")


def test_measured_joint_gives_the_jenkins_answers():
    from jointdyn.estimate import estimate
    from jointdyn.joints import measured

    jenkins_model = examples.single_dof(0.5, b0=5.0)
    joint = jenkins_model.structure.joints[0]
    loops = measured.jenkins_loops(joint, np.linspace(0.5, 40.0, 80), 801)
    measured_joint = measured.MeasuredJoint.from_loops("J1", loops)
    measured_model = Model(jenkins_model.structure.with_joint("J1", measured_joint), [5.0])
    for method in ("half-cycle", "amplitude-averaging"):
        a = estimate(jenkins_model, 60.0, method=method).extrema[0]
        b = estimate(measured_model, 60.0, method=method).extrema[0]
        np.testing.assert_allclose(b.values, a.values, atol=2e-3 * 5.0)
        # k = F_c/B interpolates with ~1e-3 error just above the slip onset (order 1.5 there)
        np.testing.assert_allclose(b.times, a.times, rtol=3e-3)
    exact = optimize.optimize(jenkins_model, "J1", "average-damping")
    approx = optimize.optimize(measured_model, "J1", "average-damping")
    # slip force scale of the measured joint is its peak loop force; compare through B0*
    assert approx.b0_star["J1"] == pytest.approx(exact.b0_star["J1"], rel=5e-3)
    assert approx.objective == pytest.approx(exact.objective, rel=2e-3)
