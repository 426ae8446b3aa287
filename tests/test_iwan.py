"""The four-parameter Iwan joint: closed forms against independent integration over the density.

Every closed form of :mod:`jointdyn.joints.iwan` is checked against a
computation that does not use it: adaptive quadrature over the slip-
displacement density of the unit Jenkins elements' own laws (written out
here), quadrature of sampled loops, the Jenkins limit, and the discretised
joint's convergence.
"""

import math

import numpy as np
import pytest
from scipy import integrate

from jointdyn import io
from jointdyn.joints import describing, jenkins
from jointdyn.joints.base import JenkinsElements
from jointdyn.joints.iwan import DEFAULT_SLIDERS, IwanJoint, discretisation_error, discretise, fit_loops
from jointdyn.joints.loops_csv import read_loops_csv, write_loops_csv
from jointdyn.simulate import RK4, simulate
from jointdyn.structure import Model, Structure

CASES = [(-0.5, 0.7), (-0.9, 0.0), (0.0, 2.0), (-0.2, 0.3)]


@pytest.fixture(params=CASES, ids=lambda c: f"chi={c[0]},beta={c[1]}")
def joint(request):
    chi, beta = request.param
    return IwanJoint("bolt", stiffness=2.0, slip_force=3.0, chi=chi, beta=beta)


def density_integral(joint, function, upper=None, kink=None):
    """``integral rho(phi) function(phi) dphi`` over the density: the power law by quadrature, plus the point mass.

    The integrand may have a kink at `kink` (where the elements start to slip); the range is split there.
    """
    phi_max = joint.phi_max
    upper = phi_max if upper is None else min(upper, phi_max)
    r, chi = joint.power_coefficient, joint.chi
    first = upper if kink is None or not 0.0 < kink < upper else kink
    # quad's algebraic weight handles phi^chi at 0
    value, _ = integrate.quad(lambda p: r * function(p), 0.0, first, weight="alg", wvar=(chi, 0.0),
                              epsabs=0.0, epsrel=1e-12, limit=200)
    if first < upper:
        value += integrate.quad(lambda p: r * p**chi * function(p), first, upper, epsabs=0.0, epsrel=1e-12,
                                limit=200)[0]
    if upper >= phi_max:
        value += joint.point_stiffness * function(phi_max)
    return value


def unit_jenkins_loop(phi, amplitude, theta):
    """Steady force of a unit-stiffness Jenkins element of slip displacement `phi`, stretch ``A cos(theta)``."""
    if amplitude <= phi:
        return amplitude * math.cos(theta)
    theta = theta % (2.0 * math.pi)
    sign = 1.0 if theta < math.pi else -1.0
    phase = theta % math.pi
    return sign * max(phi - amplitude * (1.0 - math.cos(phase)), -phi)


def test_density_moments_give_the_four_parameters(joint):
    assert density_integral(joint, lambda p: 1.0) == pytest.approx(joint.stiffness, rel=1e-10)
    assert density_integral(joint, lambda p: p) == pytest.approx(joint.slip_force, rel=1e-10)


@pytest.mark.parametrize("fraction", [0.01, 0.3, 0.99, 1.0, 1.7])
def test_backbone_closed_form_against_the_density(joint, fraction):
    u = fraction * joint.phi_max
    # elements with phi < u slip (force phi), the others carry u
    expected = density_integral(joint, lambda p: p, upper=u) + u * (
        joint.stiffness - density_integral(joint, lambda p: 1.0, upper=u))
    if u >= joint.phi_max:
        expected = joint.slip_force
    assert joint.backbone_force(u) == pytest.approx(expected, rel=1e-9)
    assert joint.backbone_force(-u) == pytest.approx(-expected, rel=1e-9)


@pytest.mark.parametrize("fraction", [0.02, 0.5, 1.0, 2.5])
def test_dissipation_closed_form_against_the_density_and_the_loop_area(joint, fraction):
    a = fraction * joint.phi_max
    # a unit Jenkins element dissipates 4 phi (A - phi) per cycle when it slips
    expected = density_integral(joint, lambda p: 4.0 * p * max(a - p, 0.0), kink=a)
    assert joint.dissipated_energy(a) == pytest.approx(expected, rel=1e-9)
    x, f = joint.loop(a, 20001)
    area = float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x)))  # down the lower branch, up the upper one
    assert area == pytest.approx(expected, rel=1e-6)


def test_microslip_dissipation_power_law(joint):
    amplitudes = joint.phi_max * np.geomspace(1e-4, 0.5, 20)
    slope = np.polyfit(np.log(amplitudes), np.log(joint.dissipated_energy(amplitudes)), 1)[0]
    assert slope == pytest.approx(joint.chi + 3.0, abs=1e-12)


@pytest.mark.parametrize("fraction", [0.01, 0.4, 1.0, 3.0])
def test_describing_function_against_the_density_of_jenkins_loops(joint, fraction):
    """``F_c``, ``F_s`` as ``integral rho(phi) (1/pi) ∮ f_phi(theta) (cos, sin) dtheta`` by nested quadrature."""
    a = fraction * joint.phi_max

    def element_coefficient(phi, weight):
        breaks = []
        if a > phi:
            onset = math.acos(1.0 - 2.0 * phi / a)
            breaks = [onset, math.pi, math.pi + onset]
        value, _ = integrate.quad(lambda t: unit_jenkins_loop(phi, a, t) * weight(t), 0.0, 2.0 * math.pi,
                                  points=breaks or None, epsabs=1e-13 * a, epsrel=1e-11, limit=200)
        return value / math.pi

    expected_c = density_integral(joint, lambda p: element_coefficient(p, math.cos), kink=a)
    expected_s = density_integral(joint, lambda p: element_coefficient(p, math.sin), kink=a)
    f_c, f_s = joint.fourier_coefficients(a)
    assert f_c == pytest.approx(expected_c, rel=1e-8)
    assert f_s == pytest.approx(expected_s, rel=1e-8)


@pytest.mark.parametrize("fraction", [0.05, 0.6, 1.0, 2.0])
def test_describing_function_against_loop_quadrature_at_second_order(joint, fraction):
    a = fraction * joint.phi_max
    f_c, f_s = joint.fourier_coefficients(a)
    errors = []
    sizes = [401, 1601, 6401]
    for n in sizes:
        q_c, q_s = describing.loop_fourier_coefficients(*joint.loop(a, n))
        errors.append(max(abs(q_c - f_c), abs(q_s - f_s)) / joint.slip_force)
    assert errors[-1] < 1e-6
    order = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert order == pytest.approx(2.0, abs=0.3)


def test_masing_reversal_of_the_loop_matches_element_by_element_integration(joint):
    """The loop's force at every phase equals the density integral of unit Jenkins elements' forces."""
    a = 0.8 * joint.phi_max
    x, f = joint.loop(a, 13)
    theta = np.linspace(0.0, 2.0 * np.pi, 13)
    for t, force in zip(theta[1:-1], f[1:-1]):
        expected = density_integral(joint, lambda p: unit_jenkins_loop(p, a, t))
        assert force == pytest.approx(expected, rel=1e-8, abs=1e-12 * joint.slip_force)


@pytest.mark.parametrize("fraction", [1e-3, 0.2, 0.9, 1.3, 4.0])
def test_fourier_derivatives_against_finite_differences(joint, fraction):
    a = fraction * joint.phi_max
    h = 1e-6 * a
    plus, minus = joint.fourier_coefficients(a + h), joint.fourier_coefficients(a - h)
    slopes = joint.fourier_derivatives(a)
    for i in range(2):
        assert slopes[i] == pytest.approx((plus[i] - minus[i]) / (2 * h), rel=1e-6, abs=1e-9 * joint.stiffness)


def test_small_amplitude_limit_is_the_tangent_stiffness(joint):
    """``K_T - F_c/A`` and ``-F_s/A`` vanish as ``A^(chi + 1)`` (the microslip power law)."""
    a = joint.phi_max * np.geomspace(1e-8, 1e-4, 5)
    f_c, f_s = joint.fourier_coefficients(a)
    softening = joint.stiffness - f_c / a
    slope = np.polyfit(np.log(a), np.log(softening), 1)[0]
    assert slope == pytest.approx(joint.chi + 1.0, abs=1e-6)
    assert np.polyfit(np.log(a), np.log(-f_s / a), 1)[0] == pytest.approx(joint.chi + 1.0, abs=1e-6)
    assert joint.fourier_coefficients(0.0) == (0.0, 0.0)
    assert joint.fourier_derivatives(0.0)[0] == pytest.approx(joint.stiffness)


def test_large_beta_approaches_the_jenkins_joint():
    jenkins_joint = jenkins.JenkinsJoint("J", 2.0, 3.0)
    iwan = IwanJoint("I", 2.0, 3.0, chi=-0.5, beta=1e7)
    amplitudes = np.array([0.5, 1.2, 2.0, 5.0, 20.0])
    for got, expected in zip(iwan.fourier_coefficients(amplitudes), jenkins_joint.fourier_coefficients(amplitudes)):
        np.testing.assert_allclose(got, expected, rtol=2e-6, atol=2e-6)


def test_macroslip_is_gross_slip_at_the_slip_force(joint):
    a = 1e4 * joint.phi_max
    f_c, f_s = joint.fourier_coefficients(a)
    assert -f_s == pytest.approx(4.0 * joint.slip_force / math.pi, rel=1e-3)
    assert joint.backbone_force(a) == joint.slip_force


def test_coulomb_similarity_of_the_load_scaling(joint):
    scale = 2.5
    loaded = joint.with_slip_force(scale * joint.slip_force)
    assert loaded.phi_max == pytest.approx(scale * joint.phi_max)
    assert loaded.stuck_stiffness == joint.stuck_stiffness
    a = np.array([0.1, 0.7, 1.5]) * joint.phi_max
    np.testing.assert_allclose(loaded.dissipated_energy(scale * a), scale**2 * joint.dissipated_energy(a), rtol=1e-12)
    np.testing.assert_allclose(loaded.fourier_coefficients(scale * a), scale * np.array(joint.fourier_coefficients(a)),
                               rtol=1e-12)


def test_normal_load_and_validation():
    joint = IwanJoint.from_normal_load("J", 1.0, 0.4, 5.0, chi=-0.3, beta=0.1)
    assert joint.slip_force == pytest.approx(2.0) and joint.normal_load == pytest.approx(5.0)
    assert joint.linear_limit == 0.0 and joint.quadrature_breakpoints() == (joint.phi_max,)
    for kwargs, error, text in [({"chi": -1.0}, ValueError, "chi"), ({"chi": 0.1}, ValueError, "chi"),
                                ({"beta": -0.1}, ValueError, "beta"), ({"sliders": 1}, ValueError, "sliders"),
                                ({"sliders": 2.5}, TypeError, "sliders"), ({"stiffness": 0.0}, ValueError, "stiffness")]:
        arguments = {"name": "J", "stiffness": 1.0, "slip_force": 1.0, "chi": -0.5, "beta": 0.5, **kwargs}
        with pytest.raises(error, match=text):
            IwanJoint(**arguments)


# -- the discretised joint ------------------------------------------------------
def test_discretisation_keeps_the_moments_and_the_backbone_at_the_nodes(joint):
    stiffness, slip_force = discretise(joint, 20)
    assert np.sum(stiffness) == pytest.approx(joint.stiffness, rel=1e-12)
    assert np.sum(slip_force) == pytest.approx(joint.slip_force, rel=1e-12)
    elements = JenkinsElements(stiffness, slip_force)
    # every element's slip displacement lies inside its interval, so the backbone is exact at the nodes
    from jointdyn.joints import iwan

    ratio = 10.0 ** (iwan.DECADES / 19)
    nodes = joint.phi_max * ratio ** (np.arange(1, 21) - 20.0)
    force, _ = elements.force(nodes, np.zeros((nodes.size, elements.n_elements)))
    np.testing.assert_allclose(force, joint.backbone_force(nodes), rtol=1e-12)


def test_discretised_dissipation_converges_at_second_order():
    joint = IwanJoint("I", 1.0, 1.0, chi=-0.5, beta=0.5)
    sizes = np.array([16, 24, 32, 48, 64])
    errors = np.array([discretisation_error(joint, n)[0] for n in sizes])
    assert np.all(np.diff(errors) < 0)
    order = -np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert 1.6 < order < 2.6


@pytest.mark.parametrize("chi", [-0.9, -0.5, -0.1, 0.0])
@pytest.mark.parametrize("beta", [0.0, 1.0])
def test_default_sliders_keep_the_dissipation_within_one_percent_over_two_decades(chi, beta):
    joint = IwanJoint("I", 1.0, 1.0, chi=chi, beta=beta)
    dissipation, backbone = discretisation_error(joint, DEFAULT_SLIDERS, 1e-2, 1.0, 1000)
    assert dissipation < 0.01
    assert backbone < 0.01
    # the discretised joint's own describing function (the sum of its elements' closed forms) agrees
    a = np.geomspace(1e-2, 1.0, 7) * joint.phi_max
    _, quadrature = jenkins.elements_fourier_coefficients(joint.elements(), a)
    np.testing.assert_allclose(quadrature, joint.fourier_coefficients(a)[1], rtol=0.01)


def test_discretised_joint_integrates_exactly_and_agrees_with_rk4():
    joint = IwanJoint("I", 0.5, 0.5, chi=-0.5, beta=0.5, sliders=12)
    model = Model(Structure.single_dof(1.0, 0.5, 0.01, joint), [0.6 * joint.phi_max])
    exact = simulate(model, 12.0)
    assert abs(exact.energy.relative_residual) < 1e-10
    assert exact.energy.friction > 0.0
    rk4 = simulate(model, 12.0, method=RK4(dt=1e-3))
    n = min(len(exact.extrema[0]), len(rk4.extrema[0]))
    assert n >= 3
    np.testing.assert_allclose(rk4.extrema[0].values[:n], exact.extrema[0].values[:n], atol=1e-6)


def test_elements_as_joints_splits_a_joint_of_several_elements():
    joint = IwanJoint("I", 0.5, 0.5, chi=-0.5, beta=0.5, sliders=4)
    structure = Structure.single_dof(1.0, 0.5, 0.0, joint)
    split = structure.elements_as_joints()
    assert split.n_joints == 5 and [j.name for j in split.joints][:2] == ["I[0]", "I[1]"]
    np.testing.assert_allclose(split.stuck_stiffness(), structure.stuck_stiffness())
    elements = structure.joint_elements()
    np.testing.assert_allclose(split.joint_elements().slip_force, elements.slip_force)
    jenkins_only = Structure.single_dof(1.0, 0.5, 0.0, jenkins.JenkinsJoint("J", 1.0, 1.0))
    assert jenkins_only.elements_as_joints() is jenkins_only


# -- fitting to measured loops --------------------------------------------------
def test_fit_recovers_the_parameters_of_iwan_loops(tmp_path):
    truth = IwanJoint("truth", stiffness=3.0, slip_force=2.0, chi=-0.4, beta=0.6)
    loops = {float(a): truth.loop(float(a), 181) for a in truth.phi_max * np.array([0.05, 0.2, 0.5, 0.9, 1.6])}
    path = tmp_path / "loops.csv"
    write_loops_csv(path, loops)
    fit = fit_loops("fitted", read_loops_csv(path))
    joint = fit.joint
    assert joint.name == "fitted"
    for name in ("stiffness", "slip_force", "chi", "beta"):
        assert getattr(joint, name) == pytest.approx(getattr(truth, name), rel=1e-4, abs=1e-5)
    assert fit.residual < 1e-6
    np.testing.assert_allclose(fit.energy_errors, 0.0, atol=1e-3)
    assert set(fit.to_dict()) >= {"slip_force", "stiffness", "chi", "beta", "residual", "loops"}


def test_fit_to_jenkins_loops_reports_how_far_the_iwan_form_is():
    joint = jenkins.JenkinsJoint("J", 2.0, 1.0)
    loops = {float(a): describing.steady_loop(joint, float(a), 201) for a in [0.3, 0.8, 1.5, 3.0]}
    fit = fit_loops("fitted", loops)
    # a Jenkins joint is the Iwan limit beta -> infinity: the fit goes there and fits well
    assert fit.joint.beta > 10.0
    assert fit.residual < 0.05
    assert fit.joint.stiffness == pytest.approx(2.0, rel=0.05)


def test_fit_needs_two_loops():
    joint = IwanJoint("t", 1.0, 1.0, -0.5, 0.5)
    with pytest.raises(ValueError, match="2 or more"):
        fit_loops("f", {0.5: joint.loop(0.5, 101)})


# -- model files ----------------------------------------------------------------
IWAN_MODEL = """
name = "Iwan SDF"
[[dof]]
name = "x1"
mass = 1.0
[[spring]]
between = ["x1", "ground"]
stiffness = 0.5
[[joint]]
name = "bolt"
type = "iwan"
between = ["x1", "ground"]
stiffness = 0.5
slip_force = 0.5
chi = -0.5
beta = 0.3
sliders = 16
"""


def test_model_file_with_an_iwan_joint_and_without_initial(tmp_path):
    path = tmp_path / "iwan.toml"
    path.write_text(IWAN_MODEL)
    with pytest.raises(io.ModelError, match="missing table \\[initial\\]"):
        io.load_model(path)
    model = io.load_model(path, require_initial=False)
    joint = model.structure.joints[0]
    assert isinstance(joint, IwanJoint) and joint.sliders == 16 and joint.chi == -0.5
    assert not np.any(model.initial_displacement)
    path.write_text(IWAN_MODEL.replace("slip_force = 0.5", "friction_coefficient = 0.25\nnormal_load = 2.0"))
    assert io.load_model(path, require_initial=False).structure.joints[0].normal_load == pytest.approx(2.0)


@pytest.mark.parametrize("change, message", [
    (("chi = -0.5", "chi = 0.5"), "-1 < chi <= 0"),
    (("beta = 0.3", "beta = -1.0"), "`beta` must be non-negative"),
    (("sliders = 16", "sliders = 1"), "`sliders` must be an integer >= 2"),
    (("sliders = 16", "loops = \"x.csv\""), "does not apply"),
])
def test_bad_iwan_tables_are_refused(tmp_path, change, message):
    path = tmp_path / "iwan.toml"
    path.write_text(IWAN_MODEL.replace(*change))
    with pytest.raises(io.ModelError, match=message):
        io.load_model(path, require_initial=False)
