"""Jenkins joint closed forms and the describing-function quadrature.

Layers (STYLE.md §10): closed forms against independent quadrature of the
analytic loop, limits (stuck, gross slip, muN -> 0 and -> inf), the optima
of Fig. 3, and the convergence order of the loop quadrature.
"""

import numpy as np
import pytest
from scipy import integrate, optimize

from jointdyn.joints import describing
from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import (
    JenkinsJoint,
    average_damping_star,
    average_stiffness_star,
    damping_star,
    stiffness_star,
)

STIFFNESS = 2.0
SLIP_FORCE = 3.0  # x_crit = 1.5


@pytest.fixture
def joint():
    return JenkinsJoint("bolt", STIFFNESS, SLIP_FORCE)


def analytic_loop_force(joint, amplitude, theta):
    """Steady Jenkins force for the stretch ``B cos(theta)``, written out by hand."""
    b, k, s = amplitude, joint.stiffness, joint.slip_force
    if b <= joint.x_crit:  # stuck: a linear spring
        return k * b * np.cos(theta)
    theta = np.mod(theta, 2.0 * np.pi)
    sign = np.where(theta < np.pi, 1.0, -1.0)
    phase = np.mod(theta, np.pi)  # f(theta + pi) = -f(theta)
    stuck = s - k * b * (1.0 - np.cos(phase))
    return sign * np.maximum(stuck, -s)


def quad_coefficients(joint, amplitude):
    """``(F_c, F_s)`` by adaptive quadrature of the analytic loop, split at the slip onsets."""
    breaks = []
    if amplitude > joint.x_crit:
        onset = np.arccos(1.0 - 2.0 * joint.x_crit / amplitude)
        breaks = [onset, np.pi, np.pi + onset]
    out = []
    for weight in (np.cos, np.sin):
        value, _ = integrate.quad(
            lambda t: analytic_loop_force(joint, amplitude, t) * weight(t),
            0.0,
            2.0 * np.pi,
            points=breaks or None,
            epsabs=1e-13 * joint.slip_force,
            epsrel=1e-12,
            limit=200,
        )
        out.append(value / np.pi)
    return tuple(out)


def fitted_order(steps, errors):
    """Slope of log(error) against log(step)."""
    return np.polyfit(np.log(steps), np.log(errors), 1)[0]


# -- the model ----------------------------------------------------------------
def test_jenkins_is_a_joint(joint):
    assert isinstance(joint, Joint)
    assert joint.x_crit == pytest.approx(SLIP_FORCE / STIFFNESS)
    assert joint.linear_limit == joint.x_crit
    assert joint.stuck_stiffness == STIFFNESS


def test_from_normal_load_and_with_slip_force():
    joint = JenkinsJoint.from_normal_load("bolt", 2.0, friction_coefficient=0.3, normal_load=10.0)
    assert joint.slip_force == pytest.approx(3.0)
    assert joint.normal_load == pytest.approx(10.0)
    heavier = joint.with_slip_force(6.0)
    assert heavier.normal_load == pytest.approx(20.0)
    assert heavier.stiffness == joint.stiffness
    assert heavier.x_crit == pytest.approx(2.0 * joint.x_crit)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"stiffness": -1.0, "slip_force": 1.0}, ValueError, "stiffness` must be positive"),
        ({"stiffness": 1.0, "slip_force": 0.0}, ValueError, "slip_force` must be positive"),
        ({"stiffness": 1.0, "slip_force": float("nan")}, ValueError, "finite"),
        ({"stiffness": "1", "slip_force": 1.0}, TypeError, "real number"),
    ],
)
def test_jenkins_validation(kwargs, error, match):
    with pytest.raises(error, match=match):
        JenkinsJoint("bolt", **kwargs)


def test_force_law_traces_the_elastic_plastic_loop(joint):
    force, slider = joint.force(1.0, 0.0)
    assert (force, slider) == (pytest.approx(2.0), 0.0)
    force, slider = joint.force(4.0, slider)
    assert force == pytest.approx(SLIP_FORCE) and slider == pytest.approx(4.0 - joint.x_crit)
    force, slider = joint.force(2.0, slider)  # unloading is elastic
    assert force == pytest.approx(SLIP_FORCE - 2.0 * STIFFNESS) and slider == pytest.approx(2.5)


# -- closed-form describing function -------------------------------------------
@pytest.mark.parametrize("b_star", [0.3, 1.0, 1.0 + 1e-6, 1.2, 2.0, 3.1626, 10.0, 250.0])
def test_closed_form_matches_quadrature_of_the_analytic_loop(joint, b_star):
    amplitude = b_star * joint.x_crit
    in_phase, quadrature = joint.fourier_coefficients(amplitude)
    expected_c, expected_s = quad_coefficients(joint, amplitude)
    assert in_phase == pytest.approx(expected_c, rel=1e-10, abs=1e-12 * SLIP_FORCE)
    assert quadrature == pytest.approx(expected_s, rel=1e-10, abs=1e-12 * SLIP_FORCE)


def test_stuck_below_and_at_x_crit(joint):
    amplitude = np.array([0.0, 0.1, 0.5, 1.0]) * joint.x_crit
    in_phase, quadrature = joint.fourier_coefficients(amplitude)
    np.testing.assert_allclose(in_phase, STIFFNESS * amplitude, rtol=1e-15)
    np.testing.assert_array_equal(quadrature, 0.0)


def test_continuous_at_x_crit(joint):
    below = joint.fourier_coefficients(joint.x_crit * (1.0 - 1e-9))
    above = joint.fourier_coefficients(joint.x_crit * (1.0 + 1e-9))
    assert above[0] == pytest.approx(below[0], rel=1e-8)
    assert abs(above[1]) < 1e-8 * SLIP_FORCE


def test_gross_slip_asymptote(joint):
    """``B -> inf``: the loop becomes a rectangle of height ``2 muN``.

    ``cos(theta*) = 1 - 2/B*`` gives ``sin(theta*/2) = B*^(-1/2)`` and
    ``theta - sin(2 theta)/2 = (2/3) theta^3 (1 + O(theta^2))``, so
    ``F_c = (16 / (3 pi)) muN B*^(-1/2) (1 + O(1/B*))`` -> 0 (not
    ``4 muN / pi``), while ``F_s -> -4 muN / pi``.
    """
    b_star = np.array([1e2, 1e3, 1e4, 1e5])
    in_phase, quadrature = joint.fourier_coefficients(b_star * joint.x_crit)
    ratio = in_phase * np.sqrt(b_star) / (16.0 / (3.0 * np.pi) * SLIP_FORCE)
    defect = np.abs(ratio - 1.0)
    assert defect[-1] < 1e-4
    np.testing.assert_allclose(defect * b_star, defect[-1] * b_star[-1], rtol=0.05)  # O(1/B*)
    np.testing.assert_allclose(quadrature, -4.0 * SLIP_FORCE / np.pi * (1.0 - 1.0 / b_star), rtol=1e-14)


def test_slip_force_limits():
    """``muN -> inf``: a linear spring ``k_d``; ``muN -> 0``: no force at all."""
    amplitude = np.array([0.5, 1.0, 4.0])
    in_phase, quadrature = JenkinsJoint("j", STIFFNESS, 1e9).fourier_coefficients(amplitude)
    np.testing.assert_allclose(in_phase, STIFFNESS * amplitude, rtol=1e-15)
    np.testing.assert_array_equal(quadrature, 0.0)
    tiny = 1e-9
    in_phase, quadrature = JenkinsJoint("j", STIFFNESS, tiny).fourier_coefficients(amplitude)
    assert np.all(np.abs(in_phase) < 10 * tiny) and np.all(np.abs(quadrature) <= 4 * tiny / np.pi)


def test_fourier_coefficients_validation(joint):
    for bad in (-1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="amplitude"):
            joint.fourier_coefficients(bad)


# -- energy per cycle ------------------------------------------------------------
def test_energy_per_cycle_closed_form(joint):
    b_star = np.array([0.5, 1.0, 1.5, 3.0, 20.0])
    energy = describing.dissipated_energy(joint, b_star * joint.x_crit)
    expected = 4.0 * SLIP_FORCE * joint.x_crit * np.maximum(b_star - 1.0, 0.0)
    np.testing.assert_allclose(energy, expected, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("b_star", [0.7, 1.3, 2.0, 7.5])
def test_energy_per_cycle_from_a_simulated_loop(joint, b_star):
    """Area of the loop driven through the force law, by the loop quadrature.

    The branches are piecewise linear, so the only error is the segment that
    contains each slip onset: ``O(n^-2)``; with 2001 points it is < 1e-5.
    """
    amplitude = b_star * joint.x_crit
    displacement, force = describing.steady_loop(joint, amplitude, 2001)
    work = np.sum(0.5 * (force[1:] + force[:-1]) * np.diff(displacement))
    _, quadrature = describing.loop_fourier_coefficients(displacement, force)
    expected = 4.0 * SLIP_FORCE * max(amplitude - joint.x_crit, 0.0)
    scale = 4.0 * SLIP_FORCE * amplitude
    assert work == pytest.approx(expected, abs=1e-5 * scale)
    assert -np.pi * amplitude * quadrature == pytest.approx(work, rel=1e-13, abs=1e-15 * scale)


# -- nondimensional curves (Fig. 3) ---------------------------------------------
@pytest.mark.parametrize("b0_star", 1.0 + np.array([2e-5, 9e-5, 1.1e-4, 5e-4, 2e-3, 0.1, 1.0, 2.1626, 9.0, 99.0]))
def test_average_stiffness_star_against_quadrature(b0_star):
    value, _ = integrate.quad(stiffness_star, 1.0, b0_star, epsabs=1e-15, epsrel=1e-13, limit=200)
    assert average_stiffness_star(b0_star) == pytest.approx(value / (b0_star - 1.0), rel=1e-11)


@pytest.mark.parametrize("b0_star", [1.0 + 1e-5, 1.0 + 9e-4, 1.0 + 1.1e-3, 1.01, 1.5, 3.1626, 10.0, 1e3])
def test_average_damping_star_against_quadrature(b0_star):
    value, _ = integrate.quad(damping_star, 1.0, b0_star, epsabs=1e-16, epsrel=1e-13, limit=200)
    assert average_damping_star(b0_star) == pytest.approx(value / (b0_star - 1.0), rel=1e-11)


def test_average_curves_are_smooth_across_their_series_switch():
    for function, switch in ((average_stiffness_star, 1e-4), (average_damping_star, 1e-3)):
        below, above = function(1.0 + switch * (1 - 1e-13)), function(1.0 + switch * (1 + 1e-13))
        assert above == pytest.approx(below, rel=1e-11)


def test_optimum_of_average_damping_star_point_b():
    result = optimize.minimize_scalar(lambda b: -average_damping_star(b), bracket=(2.0, 3.0, 5.0), tol=1e-12)
    assert result.x == pytest.approx(3.1626, abs=1e-4)
    assert -result.fun == pytest.approx(0.13765, abs=5e-6)


def test_maximum_of_damping_star_point_d():
    assert damping_star(2.0) == pytest.approx(1.0 / (2.0 * np.pi), rel=1e-15)
    result = optimize.minimize_scalar(lambda b: -damping_star(b), bracket=(1.5, 2.1, 4.0), tol=1e-12)
    assert result.x == pytest.approx(2.0, abs=1e-6)
    assert -result.fun == pytest.approx(0.15915, abs=5e-6)


def test_limits_as_b_star_tends_to_one():
    d = np.array([1e-8, 1e-6, 1e-4])
    b = 1.0 + d
    # k_e* = 1 - (16 / (3 pi)) d^1.5 + O(d^2.5), c_e* = (2/pi) d + O(d^2)
    np.testing.assert_allclose(1.0 - stiffness_star(b), 16.0 / (3.0 * np.pi) * d**1.5, rtol=1e-2)
    np.testing.assert_allclose(damping_star(b), 2.0 / np.pi * d, rtol=3e-4)
    np.testing.assert_allclose(1.0 - average_stiffness_star(b), 32.0 / (15.0 * np.pi) * d**1.5, rtol=1e-2)
    np.testing.assert_allclose(average_damping_star(b), d / np.pi, rtol=1e-3)
    assert stiffness_star(1.0) == 1.0 and damping_star(1.0) == 0.0
    assert average_stiffness_star(1.0) == 1.0 and average_damping_star(1.0) == 0.0
    assert average_stiffness_star(0.5) == 1.0 and average_damping_star(0.5) == 0.0


# -- describing-function entry point ---------------------------------------------
def test_equivalent_parameters(joint):
    amplitude = np.array([0.0, 0.5, 1.0, 3.0, 6.0]) * joint.x_crit
    omega = 2.5
    in_phase, quadrature = joint.fourier_coefficients(amplitude)
    stiffness = describing.equivalent_stiffness(joint, amplitude)
    damping = describing.equivalent_damping(joint, amplitude, omega)
    assert stiffness[0] == joint.stuck_stiffness and damping[0] == 0.0
    np.testing.assert_allclose(stiffness[1:], in_phase[1:] / amplitude[1:], rtol=1e-15)
    np.testing.assert_allclose(damping[1:], -quadrature[1:] / (omega * amplitude[1:]), rtol=1e-15)
    # c_e = (c_o / omega*) c_e*, c_o = 2 sqrt(m k_d): with m = 1, omega* = omega / sqrt(k_d)
    c_o, omega_star = 2.0 * np.sqrt(STIFFNESS), omega / np.sqrt(STIFFNESS)
    np.testing.assert_allclose(damping, c_o / omega_star * damping_star(amplitude / joint.x_crit), rtol=1e-14)
    assert isinstance(describing.equivalent_stiffness(joint, 2.0), float)
    assert isinstance(describing.equivalent_damping(joint, 2.0, 1.0), float)
    assert isinstance(describing.dissipated_energy(joint, 2.0), float)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda j: describing.equivalent_stiffness(j, -1.0), "amplitude"),
        (lambda j: describing.dissipated_energy(j, [1.0, np.nan]), "amplitude"),
        (lambda j: describing.equivalent_damping(j, 1.0, 0.0), "omega"),
        (lambda j: describing.equivalent_damping(j, 1.0, -2.0), "omega"),
        (lambda j: describing.fourier_coefficients(j, 1.0, method="spline"), "method"),
        (lambda j: describing.LoopQuadrature(n_points=3), "n_points"),
        (lambda j: describing.steady_loop(j, 0.0, 11), "amplitude"),
    ],
)
def test_describing_validation(joint, call, match):
    with pytest.raises(ValueError, match=match):
        call(joint)


def test_loop_method_agrees_with_closed_form_at_second_order(joint):
    """``method="loop"`` (simulated loop + quadrature) converges to Eqs. (4)-(6) as ``n^-2``."""
    b_star = np.array([1.1, 1.7, 2.9, 4.4, 6.3, 9.2])
    amplitude = b_star * joint.x_crit
    exact = np.array(joint.fourier_coefficients(amplitude))
    counts = np.array([64, 256, 1024, 4096])
    errors = []
    for n in counts:
        numeric = np.array(describing.fourier_coefficients(joint, amplitude, describing.LoopQuadrature(int(n))))
        errors.append(np.max(np.abs(numeric - exact)) / SLIP_FORCE)
    order = -fitted_order(counts, errors)
    assert 1.8 < order < 2.3, (errors, order)
    assert errors[-1] < 5e-7


def test_loop_method_is_exact_when_onsets_are_samples(joint):
    """Piecewise-linear branches with their corners at samples: exact up to round-off."""
    b_star = 2.0  # cos(theta*) = 0: the onsets are at theta = pi/2 and 3 pi/2
    amplitude = b_star * joint.x_crit
    numeric = describing.fourier_coefficients(joint, amplitude, describing.LoopQuadrature(401))
    np.testing.assert_allclose(numeric, joint.fourier_coefficients(amplitude), rtol=1e-13)


def test_steady_loop_shape(joint):
    displacement, force = describing.steady_loop(joint, 3.0, 10)  # even: -B falls between samples
    assert displacement.shape == force.shape == (10,)
    assert displacement[0] == displacement[-1] == 3.0 and force[0] == force[-1] == SLIP_FORCE
    assert np.min(force) == -SLIP_FORCE  # the turning point was passed through
    with pytest.raises(TypeError, match="must be a Joint"):
        describing.steady_loop(object(), 1.0, 11)


# -- quadrature of a general loop --------------------------------------------------
def harmonic_loop(theta, amplitude=2.0, centre=0.3):
    """A smooth loop with known coefficients (1.5, -0.7) plus offset and higher harmonics."""
    displacement = centre + amplitude * np.cos(theta)
    force = 5.0 + 1.5 * np.cos(theta) - 0.7 * np.sin(theta) + 0.2 * np.cos(3 * theta) + 0.1 * np.sin(2 * theta)
    return displacement, force


def test_loop_quadrature_second_order_on_nonuniform_samples():
    rng = np.random.default_rng(20240611)
    counts = np.array([40, 160, 640, 2560])
    errors = []
    for n in counts:
        theta = 2.0 * np.pi * (np.arange(n) + 0.45 * rng.uniform(-1.0, 1.0, n)) / n
        theta[0] = 0.0
        theta = np.r_[np.sort(theta), 2.0 * np.pi]
        in_phase, quadrature = describing.loop_fourier_coefficients(*harmonic_loop(theta))
        errors.append(max(abs(in_phase - 1.5), abs(quadrature + 0.7)))
    order = -fitted_order(counts, errors)
    assert 1.8 < order < 2.3, (errors, order)


def test_loop_quadrature_invariances():
    theta = np.linspace(0.0, 2.0 * np.pi, 201)
    reference = describing.loop_fourier_coefficients(*harmonic_loop(theta))
    displacement, force = harmonic_loop(theta[:-1])  # closing point left out
    np.testing.assert_allclose(describing.loop_fourier_coefficients(displacement, force), reference, rtol=1e-13)
    rolled = np.roll(displacement, 77), np.roll(force, 77)  # starts mid-branch
    np.testing.assert_allclose(describing.loop_fourier_coefficients(*rolled), reference, rtol=1e-13)
    shifted = describing.loop_fourier_coefficients(displacement + 10.0, force - 5.0)  # offsets drop out
    np.testing.assert_allclose(shifted, reference, rtol=1e-10)
    backwards = describing.loop_fourier_coefficients(displacement[::-1], force[::-1])  # time reversed
    np.testing.assert_allclose(backwards, (reference[0], -reference[1]), rtol=1e-13)


def test_loop_quadrature_validation():
    with pytest.raises(ValueError, match="same length"):
        describing.loop_fourier_coefficients([0.0, 1.0, 0.5], [0.0, 1.0])
    with pytest.raises(ValueError, match="at least 3"):
        describing.loop_fourier_coefficients([0.0, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="must vary"):
        describing.loop_fourier_coefficients([1.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        describing.loop_fourier_coefficients([0.0, 1.0, np.nan], [0.0, 1.0, 2.0])


def test_mean_coefficients_of_an_empty_range_are_the_instantaneous_values():
    from jointdyn.joints.jenkins import JenkinsJoint, mean_coefficients

    joint = JenkinsJoint("J", 0.5, 0.2)
    for amplitude in (0.2, 0.4, 3.0):
        f_c, f_s = joint.fourier_coefficients(amplitude)
        stiffness, dissipation = mean_coefficients(joint, amplitude, amplitude)
        assert stiffness == pytest.approx(f_c / amplitude, rel=1e-12)
        assert dissipation == pytest.approx(-f_s / amplitude, rel=1e-12, abs=1e-15)


def test_scalar_and_array_describing_function_paths_agree():
    from jointdyn.joints.jenkins import JenkinsJoint

    joint = JenkinsJoint("J", 0.7, 0.3)
    amplitudes = np.array([0.0, 0.1, joint.x_crit, 0.5, 1.0, 7.0, 1e3])
    f_c, f_s = joint.fourier_coefficients(amplitudes)
    for b, c, s in zip(amplitudes, f_c, f_s):
        c1, s1 = joint.fourier_coefficients(float(b))
        assert c1 == pytest.approx(c, rel=1e-13, abs=1e-300) and s1 == pytest.approx(s, rel=1e-12, abs=1e-15)
    with pytest.raises(ValueError, match="amplitude"):
        joint.fourier_coefficients(-1.0)


def test_scalar_integrals_of_the_star_coefficients_match_the_averaged_closed_forms():
    """``G(u) = 1 + (u - 1) kbar_e*(u)`` and ``H(u) = (u - 1) cbar_e*(u)`` (definitions of Eqs. 24, 27)."""
    from jointdyn.joints import jenkins

    for u in (0.3, 1.0, 1.0 + 1e-9, 1.5, 3.16, 10.0, 1e4):
        expected_g = u if u <= 1.0 else 1.0 + (u - 1.0) * float(jenkins.average_stiffness_star(u))
        expected_h = 0.0 if u <= 1.0 else (u - 1.0) * float(jenkins.average_damping_star(u))
        assert jenkins._integral_stiffness_star(u) == pytest.approx(expected_g, rel=1e-12, abs=1e-15)
        assert jenkins._integral_damping_star(u) == pytest.approx(expected_h, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("b_star", [0.5, 1.0 + 1e-3, 1.3, 2.0, 7.0, 300.0])
def test_fourier_derivatives_against_finite_differences(joint, b_star):
    """Closed-form slopes (scalar and array paths, and the elements' default) against central differences."""
    b = b_star * joint.x_crit
    h = 1e-7 * b
    plus, minus = joint.fourier_coefficients(b + h), joint.fourier_coefficients(b - h)
    scalar = joint.fourier_derivatives(float(b))
    array = joint.fourier_derivatives(np.array([b]))
    from jointdyn.joints.jenkins import elements_fourier_derivatives

    default = elements_fourier_derivatives(joint.elements(), b)
    for i in range(2):
        assert scalar[i] == pytest.approx((plus[i] - minus[i]) / (2 * h), rel=1e-6, abs=1e-9)
        assert array[i][0] == pytest.approx(scalar[i], rel=1e-12)
        assert default[i] == pytest.approx(scalar[i], rel=1e-12)
    # dF_c/dB is continuous at the slip onset (k_d on both sides)
    assert joint.fourier_derivatives(joint.x_crit * (1 + 1e-12))[0] == pytest.approx(joint.stiffness, rel=1e-5)
