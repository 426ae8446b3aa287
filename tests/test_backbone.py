"""Backbones by three routes, and the harmonic-balance core they share.

Layers: the Fourier basis and the AFT against independent quadrature and
the sampled AFT; the continuation on curves with known folds; every route
on linear models (the linear modes), on single DOF against closed forms,
the describing-function route against an independent fixed-point solve,
the EPMC at one harmonic against the describing function, its convergence
in ``H`` and its periodic orbit against a time integration, the
quasi-static route against the closed-form Jenkins backbone.
"""

import math

import numpy as np
import pytest
from scipy import integrate, linalg

from jointdyn import benchmark_backbone, examples
from jointdyn.backbone import EPMC, METHODS, QSMA, DescribingFunction, aft, backbone, continuation, tracing
from jointdyn.backbone.harmonic import HarmonicBasis, linear_matrix
from jointdyn.joints.base import JenkinsElements
from jointdyn.joints.iwan import IwanJoint
from jointdyn.joints.jenkins import JenkinsJoint, elements_fourier_coefficients
from jointdyn.joints.measured import MeasuredJoint, jenkins_loops
from jointdyn.results import Backbone
from jointdyn.structure import Structure

EPS_CASES = (0.1, 0.25, 0.5, 0.9)
AMPLITUDES = np.geomspace(0.1, 100.0, 41)  # x_crit = 1 in the paper's single-DOF models


def jenkins_closed_form(eps, amplitudes, damping=0.02):
    """``omega`` and ``zeta`` of the paper's single DOF by the describing function, written out (Eqs. 4-13)."""
    joint = JenkinsJoint("J", eps, eps)
    f_c, f_s = joint.fourier_coefficients(amplitudes)
    omega = np.sqrt(1.0 - eps + f_c / amplitudes)
    energy = -np.pi * amplitudes * f_s + np.pi * omega * amplitudes**2 * damping
    return omega, energy / (2.0 * np.pi * omega**2 * amplitudes**2), energy


# -- the harmonic basis ----------------------------------------------------------
@pytest.mark.parametrize("odd", [False, True])
def test_product_integrals_against_quadrature(odd):
    basis = HarmonicBasis(4, odd=odd)
    rng = np.random.default_rng(3)
    start, stop = np.sort(rng.uniform(-1.0, 8.0, 2))
    extended = basis.extended_integrals(np.array([start]), np.array([stop]))[0]
    np.testing.assert_allclose(basis.primitives(stop) - basis.primitives(start), extended, atol=1e-13)
    products = basis.product_integrals(extended)
    for i in range(basis.n):
        for j in range(basis.n):
            expected = integrate.quad(lambda t: basis.values(t)[i] * basis.values(t)[j], start, stop,
                                      epsabs=1e-13)[0]
            assert products[i, j] == pytest.approx(expected, abs=1e-11)
    full = basis.product_integrals(basis.extended_integrals(np.array([0.0]), np.array([2 * np.pi]))[0])
    np.testing.assert_allclose(basis.weights[:, None] * full, np.eye(basis.n), atol=1e-13)


def test_linear_matrix_balances_a_sampled_motion():
    """``S psi`` are the Fourier coefficients of ``M x'' + D x' + K x`` sampled in time."""
    basis = HarmonicBasis(3)
    rng = np.random.default_rng(0)
    n = 2
    mass, damping = np.diag([1.0, 2.0]), np.array([[0.3, -0.1], [-0.1, 0.2]])
    stiffness = np.array([[3.0, -1.0], [-1.0, 2.0]])
    omega = 1.7
    psi = rng.normal(size=(basis.n, n))
    matrix, d_omega, _ = linear_matrix(basis, mass, damping, stiffness, omega)
    theta = 2 * np.pi * np.arange(64) / 64
    b, db = basis.values(theta), basis.derivatives(theta)
    d2b = basis.second_derivatives(theta)
    x, v, a = b @ psi, omega * db @ psi, omega**2 * d2b @ psi
    force = a @ mass.T + v @ damping.T + x @ stiffness.T
    coefficients = basis.weights[:, None] * (2 * np.pi / 64) * (b.T @ force)
    np.testing.assert_allclose(matrix @ psi.ravel(), coefficients.ravel(), atol=1e-12)
    h = 1e-6
    numeric = (linear_matrix(basis, mass, damping, stiffness, omega + h)[0]
               - linear_matrix(basis, mass, damping, stiffness, omega - h)[0]) / (2 * h)
    np.testing.assert_allclose(d_omega, numeric, atol=1e-7)


def test_basis_validation():
    with pytest.raises(ValueError, match="harmonics"):
        HarmonicBasis(0)
    with pytest.raises(TypeError, match="harmonics"):
        HarmonicBasis(2.0)


# -- the AFT ------------------------------------------------------------------------
@pytest.mark.parametrize("odd", [False, True])
@pytest.mark.parametrize("amplitude", [0.7, 1.5, 1.5 + 1e-9, 2.2, 40.0])
def test_exact_aft_at_one_harmonic_is_the_describing_function(odd, amplitude):
    elements = JenkinsElements([2.0], [3.0])  # x_crit = 1.5
    basis = HarmonicBasis(1, odd=odd)
    ic, is_ = basis.first
    phase = 0.4
    q = np.zeros(basis.n)
    q[ic], q[is_] = amplitude * math.cos(phase), amplitude * math.sin(phase)
    forces, _ = aft.exact_forces(elements, basis, q)
    f_c, f_s = elements_fourier_coefficients(elements, amplitude)
    expected = [f_c * math.cos(phase) - f_s * math.sin(phase), f_c * math.sin(phase) + f_s * math.cos(phase)]
    np.testing.assert_allclose(forces[[ic, is_]], expected, atol=1e-14 * 3.0 * max(1.0, amplitude))
    describing, jacobian = aft.describing_forces(JenkinsJoint("J", 2.0, 3.0), basis, q)
    np.testing.assert_allclose(describing, forces, atol=1e-13 * max(1.0, amplitude))


def multi_harmonic(basis, rng, extra=0.3):
    q = rng.normal(size=basis.n) * extra / np.maximum(basis.orders, 1)
    q[basis.first[0]] = 2.0
    return q


@pytest.mark.parametrize("harmonics, odd", [(3, False), (7, True), (5, False)])
def test_exact_aft_against_the_sampled_aft_at_second_order(harmonics, odd):
    elements = IwanJoint("I", 1.0, 1.0, -0.5, 0.5, sliders=12).elements()
    basis = HarmonicBasis(harmonics, odd=odd)
    q = multi_harmonic(basis, np.random.default_rng(harmonics))
    exact, _ = aft.exact_forces(elements, basis, q)
    sizes = np.array([256, 1024, 4096])
    errors = [np.max(np.abs(aft.sampled_forces(elements, basis, q, n)[0] - exact)) for n in sizes]
    assert errors[-1] < 1e-6
    assert -np.polyfit(np.log(sizes), np.log(errors), 1)[0] > 1.6


@pytest.mark.parametrize("harmonics, odd", [(3, False), (7, True)])
def test_exact_aft_jacobian_against_finite_differences(harmonics, odd):
    elements = JenkinsElements([1.0, 0.5, 2.0], [0.3, 0.7, 5.0])  # the last never slips
    basis = HarmonicBasis(harmonics, odd=odd)
    q = multi_harmonic(basis, np.random.default_rng(7))
    _, jacobian = aft.exact_forces(elements, basis, q)
    h = 1e-7
    for i in range(basis.n):
        step = np.zeros(basis.n)
        step[i] = h
        column = (aft.exact_forces(elements, basis, q + step)[0] - aft.exact_forces(elements, basis, q - step)[0])
        np.testing.assert_allclose(jacobian[:, i], column / (2 * h), atol=1e-6)
    sampled = aft.sampled_forces(elements, basis, q, 8192)[1]
    np.testing.assert_allclose(sampled, jacobian, atol=2e-3)  # the sampled Jacobian converges at first order


def test_exact_aft_with_several_reversals_per_period():
    """A strong third harmonic gives four reversals a period; the sampled AFT agrees."""
    basis = HarmonicBasis(3)
    q = np.zeros(basis.n)
    q[1], q[5] = 1.0, 0.6  # cos(theta) + 0.6 cos(3 theta): extra reversals
    elements = JenkinsElements([1.0, 1.0], [0.05, 0.2])
    reversals = aft._reversals(basis, q)
    assert reversals[0].size == 6
    exact, _ = aft.exact_forces(elements, basis, q)
    sampled, _ = aft.sampled_forces(elements, basis, q, 8192)
    np.testing.assert_allclose(exact, sampled, atol=2e-6)


def test_aft_of_stuck_elements_is_linear():
    elements = JenkinsElements([2.0, 3.0], [100.0, 100.0])
    basis = HarmonicBasis(3)
    q = multi_harmonic(basis, np.random.default_rng(1))
    forces, jacobian = aft.exact_forces(elements, basis, q)
    np.testing.assert_allclose(forces, 5.0 * q, atol=1e-12)
    np.testing.assert_allclose(jacobian, 5.0 * np.eye(basis.n), atol=1e-12)
    constant = np.zeros(basis.n)
    constant[0] = 0.5
    np.testing.assert_allclose(aft.exact_forces(elements, basis, constant)[0], 5.0 * constant, atol=1e-13)


def test_describing_forces_jacobian_and_the_one_harmonic_limit():
    joint = JenkinsJoint("J", 2.0, 3.0)
    basis = HarmonicBasis(1)
    q = np.array([0.1, 2.5, -1.2])
    _, jacobian = aft.describing_forces(joint, basis, q)
    h = 1e-7
    for i in range(3):
        step = np.zeros(3)
        step[i] = h
        column = (aft.describing_forces(joint, basis, q + step)[0] - aft.describing_forces(joint, basis, q - step)[0])
        np.testing.assert_allclose(jacobian[:, i], column / (2 * h), atol=1e-6)
    with pytest.raises(ValueError, match="one harmonic"):
        aft.describing_forces(joint, HarmonicBasis(3), np.zeros(7))


# -- the continuation -----------------------------------------------------------
def cubic(z, p):
    """``z^3 - z - p = 0``: folds at ``p = +-2 / (3 sqrt 3)``."""
    return np.array([z[0] ** 3 - z[0] - p]), np.array([[3 * z[0] ** 2 - 1]]), np.array([-1.0])


def test_arclength_continuation_passes_both_folds():
    branch = continuation.arclength(cubic, [-1.5], -1.875, 1.875, 0.05)
    assert len(branch.folds) == 2
    fold = 2.0 / (3.0 * math.sqrt(3.0))
    for index, located, expected in zip(branch.folds, branch.fold_parameters, (fold, -fold)):
        assert abs(branch.parameter[index] - expected) < 0.1  # the points bracket the fold, a step apart
        assert located == pytest.approx(expected, abs=5e-4)  # the Hermite estimate is O(h^3)
    residuals = branch.z[:, 0] ** 3 - branch.z[:, 0] - branch.parameter
    assert np.max(np.abs(residuals)) < 1e-10
    assert branch.parameter[-1] >= 1.875


def test_first_passage_through_a_smooth_s_curve():
    """``z^3 - z = p`` from the lower branch: up to its fold, back along the middle branch, up the upper one."""
    fold = 2.0 / (3.0 * math.sqrt(3.0))
    passage = tracing.first_passage(cubic, [-1.5], -1.875, 1.0, 0.05)
    z = passage.z[0]
    assert z**3 - z == pytest.approx(1.0, abs=1e-12) and z > 1.0  # the upper branch, not the lower one
    assert len(passage.folds) == 2
    np.testing.assert_allclose(passage.folds, [fold, -fold], atol=0.02)  # Hermite: O(h^3)


def corners(z, p):
    """``p = g(z)``, ``g`` piecewise linear: up to p = 1 (z = 1), down to p = -2 (z = 2), up again: two corners."""
    x = z[0]
    if x <= 1.0:
        value, slope = x, 1.0
    elif x <= 2.0:
        value, slope = 1.0 - 3.0 * (x - 1.0), -3.0
    else:
        value, slope = -2.0 + 4.0 * (x - 2.0), 4.0
    return np.array([p - value]), np.array([[-slope]]), np.array([1.0])


def test_first_passage_turns_the_corners_of_a_piecewise_linear_branch():
    passage = tracing.first_passage(corners, [0.0], 0.0, 3.0, 0.1)
    assert passage.z[0] == pytest.approx(3.25, abs=1e-12)  # -2 + 4 (z - 2) = 3 on the third piece
    assert passage.corners >= 2
    np.testing.assert_allclose(passage.folds, [1.0, -2.0], atol=0.2)
    with pytest.raises(continuation.ContinuationError, match="below"):
        tracing.first_passage(corners, [0.0], 0.0, 3.0, 0.1, lowest=-1.0)
    with pytest.raises(ValueError, match="target"):
        tracing.first_passage(corners, [0.0], 0.0, -1.0, 0.1)


def test_sweep_lands_on_every_parameter():
    targets = np.linspace(5.0, 50.0, 7)
    solutions, _ = continuation.sweep(cubic, [2.0], targets)
    np.testing.assert_allclose(solutions[:, 0] ** 3 - solutions[:, 0], targets, rtol=1e-12)
    with pytest.raises(continuation.ContinuationError):
        continuation.newton(lambda z, p: (np.array([z[0] ** 2 + 1.0]), np.array([[2 * z[0]]]), np.array([0.0])),
                            [1.0], 0.0, max_iterations=5)


# -- linear models: every route gives the linear mode ------------------------------------------
def linear_two_dof():
    """Two DOF with a joint that never slips at the amplitudes used (huge slip force), proportional damping."""
    stiffness = np.array([[2.0, -1.0], [-1.0, 3.0]])
    joint = JenkinsJoint("J", 0.25, 1e6)
    structure = Structure(np.eye(2), stiffness, 0.02 * np.eye(2), (joint,), np.array([[1.0, -1.0]]))
    return structure


@pytest.mark.parametrize("method", ["describing-function", EPMC(harmonics=5), "qsma"])
@pytest.mark.parametrize("mode", [1, 2])
def test_a_linear_model_returns_its_linear_modes(method, mode):
    structure = linear_two_dof()
    values, shapes = linalg.eigh(structure.stuck_stiffness(), structure.mass)
    result = backbone(structure, method=method, mode=mode, amplitudes=[0.1, 1.0, 10.0])
    omega = math.sqrt(values[mode - 1])
    np.testing.assert_allclose(result.omega, omega, rtol=1e-10)
    np.testing.assert_allclose(result.zeta, 0.02 / (2 * omega), rtol=1e-8)
    shape = shapes[:, mode - 1] / np.linalg.norm(shapes[:, mode - 1])
    for column, a in zip(result.first_harmonic.T, result.amplitude):
        np.testing.assert_allclose(column, a * np.abs(shape), rtol=1e-8)


# -- single DOF against the closed forms -----------------------------------------------------
@pytest.mark.parametrize("eps", EPS_CASES)
def test_describing_function_route_is_the_closed_form(eps):
    result = backbone(examples.single_dof(eps), amplitudes=AMPLITUDES)
    omega, zeta, energy = jenkins_closed_form(eps, AMPLITUDES)
    np.testing.assert_allclose(result.omega, omega, rtol=1e-13)
    np.testing.assert_allclose(result.zeta, zeta, rtol=1e-11)  # the complex variant solves for zeta (Newton)
    np.testing.assert_allclose(result.dissipated_energy, energy, rtol=1e-12)


@pytest.mark.parametrize("eps", EPS_CASES)
def test_epmc_at_one_harmonic_equals_the_describing_function(eps):
    model = examples.single_dof(eps)
    df = backbone(model, amplitudes=AMPLITUDES)
    epmc = backbone(model, method=EPMC(harmonics=1, check=False), amplitudes=AMPLITUDES)
    np.testing.assert_allclose(epmc.omega, df.omega, rtol=1e-10)
    np.testing.assert_allclose(epmc.zeta, df.zeta, rtol=1e-10)
    np.testing.assert_allclose(epmc.dissipated_energy, df.dissipated_energy, rtol=1e-10)
    np.testing.assert_allclose(epmc.first_harmonic, df.first_harmonic, rtol=1e-10)


def test_epmc_at_one_harmonic_on_a_symmetric_two_dof_equals_the_describing_function():
    """When the joint's connection is a mode of the mass-proportionally damped structure, no complex mode: equal."""
    joint = JenkinsJoint("J", 0.5, 0.2)
    structure = Structure(np.eye(2), np.array([[2.0, -1.0], [-1.0, 2.0]]), 0.02 * np.eye(2), (joint,),
                          np.array([[1.0, -1.0]]))
    amplitudes = np.geomspace(0.05, 20.0, 25)
    df = backbone(structure, mode=2, amplitudes=amplitudes)
    epmc = backbone(structure, method=EPMC(harmonics=1, check=False), mode=2, amplitudes=amplitudes)
    np.testing.assert_allclose(epmc.omega, df.omega, rtol=1e-10)
    np.testing.assert_allclose(epmc.zeta, df.zeta, rtol=1e-9)


@pytest.mark.parametrize("case, modes", [("paper two DOF", (1, 2)), ("four DOF", (1, 2, 3, 4))])
def test_complex_describing_function_equals_the_epmc_at_one_harmonic(case, modes):
    """Non-proportional damping (friction at the joints, local dashpots) makes the mode complex; both solve it."""
    if case == "paper two DOF":
        model, amplitudes = examples.two_dof(0.1, (0.0, 4.0)), np.geomspace(0.05, 50.0, 41)
    else:
        model, amplitudes = benchmark_backbone.nonproportional_four_dof(), np.geomspace(0.02, 50.0, 41)
    for mode in modes:
        df = backbone(model, mode=mode, amplitudes=amplitudes)
        epmc = backbone(model, method=EPMC(harmonics=1, check=False), mode=mode, amplitudes=amplitudes)
        assert df.details["variant"] == "complex"
        np.testing.assert_allclose(df.omega, epmc.omega, rtol=1e-11)
        np.testing.assert_allclose(df.zeta, epmc.zeta, rtol=1e-9)
        np.testing.assert_allclose(df.dissipated_energy, epmc.dissipated_energy, rtol=1e-9)
        np.testing.assert_allclose(df.viscous_energy, epmc.viscous_energy, rtol=1e-9)
        np.testing.assert_allclose(df.first_harmonic, epmc.first_harmonic, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(df.extremum_shape, epmc.extremum_shape, rtol=1e-8, atol=1e-11)
        # the energy balance: what the joints and the dashpots dissipate is what zeta says
        np.testing.assert_allclose(df.dissipated_energy, 2 * np.pi * df.zeta * df.omega**2 * amplitudes**2,
                                   rtol=1e-9)
        real = backbone(model, method=DescribingFunction(variant="real"), mode=mode, amplitudes=amplitudes)
        d_omega = np.max(np.abs(real.omega / df.omega - 1))
        assert 1e-6 < d_omega < 1e-2  # second order in the damping, not zero
        assert real.label == "describing-function (real mode)" and df.label == "describing-function"


@pytest.mark.parametrize("model", [examples.single_dof(0.5), benchmark_backbone.symmetric_two_dof()])
def test_the_variants_agree_where_the_mode_stays_real(model):
    mode = model.n_dof if isinstance(model, Structure) else 1
    amplitudes = np.geomspace(0.05, 20.0, 25)
    complex_mode = backbone(model, mode=mode, amplitudes=amplitudes)
    real_mode = backbone(model, method=DescribingFunction(variant="real"), mode=mode, amplitudes=amplitudes)
    np.testing.assert_allclose(complex_mode.omega, real_mode.omega, rtol=1e-12)
    np.testing.assert_allclose(complex_mode.zeta, real_mode.zeta, rtol=1e-10)
    np.testing.assert_allclose(complex_mode.extremum_shape, real_mode.extremum_shape, rtol=1e-10, atol=1e-13)


def test_complex_mode_of_a_linear_model_against_its_characteristic_equation():
    """No slip: ``det(K - omega^2 M + i omega (C - 2 zeta omega M)) = 0`` solved for ``(omega, zeta)`` directly."""
    from scipy import optimize

    mass = np.diag([1.0, 2.0, 1.5])
    stiffness = np.array([[3.0, -1.0, 0.0], [-1.0, 2.5, -1.2], [0.0, -1.2, 1.8]])
    damping = np.zeros((3, 3))
    damping[0, 0], damping[2, 2] = 0.08, 0.01  # local dashpots
    structure = Structure(mass, stiffness, damping, (JenkinsJoint("J", 0.3, 1e6),), np.array([[0.0, 1.0, -1.0]]))
    values, _ = linalg.eigh(structure.stuck_stiffness(), mass)
    for mode in (1, 2, 3):
        result = backbone(structure, mode=mode, amplitudes=[0.5, 2.0])

        def characteristic(x):
            omega, zeta = x
            value = np.linalg.det(structure.stuck_stiffness() - omega**2 * mass
                                  + 1j * omega * (damping - 2 * zeta * omega * mass))
            return [value.real, value.imag]

        solution = optimize.root(characteristic, [math.sqrt(values[mode - 1]), 0.01], method="lm",
                                 options={"xtol": 1e-15, "ftol": 1e-15})
        omega, zeta = solution.x
        np.testing.assert_allclose(result.omega, omega, rtol=1e-10)
        np.testing.assert_allclose(result.zeta, zeta, rtol=1e-8)


def test_complex_mode_of_a_repeated_pair_follows_the_release():
    """A mass in a plane with two Jenkins joints at +-45 degrees: the stuck pair is repeated, and the complex
    balance has a family of whirling solutions; released along x the route gives the planar mode, which is
    the single DOF with the joint seen through its direction cosine (slip force sqrt(2) times)."""
    k, kd, slip, c = 1.0, 0.6, 0.2, 0.03
    b = np.array([[1.0, 1.0], [1.0, -1.0]]) / math.sqrt(2.0)
    joints = (JenkinsJoint("A", kd, slip), JenkinsJoint("B", kd, slip))
    structure = Structure(np.eye(2), k * np.eye(2), c * np.eye(2), joints, b)
    amplitudes = np.geomspace(0.1, 30.0, 31)
    from jointdyn.structure import Model

    result = backbone(Model(structure, [1.0, 0.0]), amplitudes=amplitudes)
    single = backbone(Structure.single_dof(1.0, k, c, JenkinsJoint("J", kd, math.sqrt(2.0) * slip)),
                      amplitudes=amplitudes)
    np.testing.assert_allclose(result.omega, single.omega, rtol=1e-11)
    np.testing.assert_allclose(result.zeta, single.zeta, rtol=1e-9)
    np.testing.assert_allclose(np.abs(result.extremum_shape[0]), 1.0, rtol=1e-11)
    np.testing.assert_allclose(result.extremum_shape[1], 0.0, atol=1e-11)


def fixed_point_backbone(structure, mode, amplitude, iterations=400):
    """The describing-function mode by the physical variant's plain fixed-point iteration (an independent solver)."""
    values, shapes = linalg.eigh(structure.stuck_stiffness(), structure.mass)
    u = shapes[:, mode - 1]
    for _ in range(iterations):
        stretch = np.abs(structure.connections @ u) * amplitude
        k = np.array([joint.fourier_coefficients(float(b))[0] / b if b > 0 else joint.stuck_stiffness
                      for joint, b in zip(structure.joints, stretch)])
        stiffness = structure.stiffness + (structure.connections.T * k) @ structure.connections
        values, shapes = linalg.eigh(stiffness, structure.mass)
        new = shapes[:, mode - 1] * np.sign(shapes[:, mode - 1] @ structure.mass @ u)
        if np.max(np.abs(new - u)) < 1e-14:
            break
        u = 0.5 * (u + new)  # relaxed: the plain map may oscillate
        u /= math.sqrt(u @ structure.mass @ u)
    return math.sqrt(values[mode - 1]), u


@pytest.mark.parametrize("mode", [1, 2])
def test_describing_function_route_against_the_fixed_point_iteration(mode):
    model = examples.chain()
    structure = model.structure
    amplitudes = np.array([0.3, 1.0, 3.0])
    result = backbone(model, method=DescribingFunction(variant="real"), mode=mode, amplitudes=amplitudes)
    for i, a in enumerate(amplitudes):
        omega, u = fixed_point_backbone(structure, mode, a)
        assert result.omega[i] == pytest.approx(omega, rel=1e-10)
        np.testing.assert_allclose(result.first_harmonic[:, i], a * np.abs(u), rtol=1e-8, atol=1e-10)


# -- EPMC: convergence in H, the periodic orbit, options ------------------------------------------
def test_epmc_converges_in_harmonics_and_auto_meets_its_tolerance():
    model = examples.single_dof(0.9)
    amplitudes = np.geomspace(1.5, 60.0, 9)
    reference = backbone(model, method=EPMC(harmonics=31, check=False), amplitudes=amplitudes)
    errors = []
    for h in (3, 7, 15):
        result = backbone(model, method=EPMC(harmonics=h, check=False), amplitudes=amplitudes)
        errors.append(np.max(np.abs(result.zeta / reference.zeta - 1)))
    assert errors[0] > errors[1] > errors[2]
    checked = backbone(model, method=EPMC(harmonics=7), amplitudes=amplitudes)
    assert np.all(checked.convergence["harmonics"] == 9)
    assert np.max(checked.convergence["zeta"]) > 0.0
    tolerance = 3e-4
    auto = backbone(model, method=EPMC(harmonics="auto", tolerance=tolerance), amplitudes=amplitudes)
    assert np.all(auto.convergence["omega"] <= tolerance) and np.all(auto.convergence["zeta"] <= tolerance)
    assert auto.harmonics_used.min() >= 1 and auto.harmonics == auto.harmonics_used.max()
    # the reported points are within a few tolerances of the 31-harmonic reference
    assert np.max(np.abs(auto.zeta / reference.zeta - 1)) < 10 * tolerance
    assert np.max(np.abs(auto.omega / reference.omega - 1)) < 10 * tolerance


def test_epmc_periodic_orbit_against_time_integration():
    """Integrating ``x'' + (c - xi) x' + k x + f(x) = 0`` from the EPMC state over one period returns to it."""
    eps = 0.9
    model = examples.single_dof(eps)
    amplitude = 4.0
    result = backbone(model, method=EPMC(harmonics=21, check=False), amplitudes=[amplitude])
    omega, zeta = float(result.omega[0]), float(result.zeta[0])
    xi = 2.0 * zeta * omega
    x0 = amplitude * float(result.extremum_shape[0, 0])  # at the extremum: (nearly) zero velocity
    joint = model.structure.joints[0]
    k, c = 1.0 - eps, 0.02
    steps = 8_000
    dt = 2 * np.pi / omega / steps
    x, v, slider = x0, 0.0, x0 - joint.x_crit  # steady state at the maximum: slipping forward

    def accel(x, v, slider):
        force, _ = joint.force(x, slider)
        return -(c - xi) * v - k * x - force

    peak = x0
    for _ in range(steps):  # RK4 with the slider updated after each step (return mapping)
        a1 = accel(x, v, slider)
        a2 = accel(x + 0.5 * dt * v, v + 0.5 * dt * a1, slider)
        a3 = accel(x + 0.5 * dt * (v + 0.5 * dt * a1), v + 0.5 * dt * a2, slider)
        a4 = accel(x + dt * (v + 0.5 * dt * a2), v + dt * a3, slider)
        x, v = x + dt * (v + dt * (a1 + a2 + a3) / 6.0), v + dt * (a1 + 2 * a2 + 2 * a3 + a4) / 6.0
        _, slider = joint.force(x, slider)
        peak = max(peak, x)
    assert x == pytest.approx(x0, rel=2e-3)
    assert abs(v) < 2e-3 * omega * amplitude


def test_epmc_passes_the_internal_resonance_of_the_five_dof_chain():
    """Mode 1 of the chain at H = 7: near a = 5.2 its third harmonic meets mode 2 (3 omega_1 ~ omega_2) and the
    branch turns back along that resonance's tongue, down to small amplitudes; natural continuation used to
    stop there. The route now continues from the top, reports the gap, and every point is converged in H."""
    model = examples.chain()
    amplitudes = np.geomspace(3.0, 12.0, 19)
    with pytest.warns(UserWarning, match="goes far back"):
        result = backbone(model, method=EPMC(harmonics=7), amplitudes=amplitudes)
    (low, high), = result.details["jumps"]
    assert 5.0 < low < 5.3 < high < 6.0
    assert low in amplitudes or high in amplitudes
    assert result.convergence["omega"].max() < 1e-3 and result.convergence["zeta"].max() < 1e-2
    # the two sides join: omega moves across the gap by no more than twice the largest step elsewhere
    steps = np.abs(np.diff(result.omega) / result.omega[1:])
    across = int(np.flatnonzero(amplitudes[:-1] <= low)[-1])
    assert steps[across] < 2.0 * np.delete(steps, across).max()
    # below the gap the points are the plain continuation's (H = 5 agrees to its own truncation error)
    below = amplitudes < low
    h5 = backbone(model, method=EPMC(harmonics=5, check=False), amplitudes=amplitudes[below])
    np.testing.assert_allclose(h5.omega, result.omega[below], rtol=5e-3)  # steep next to the fold


def test_sampled_aft_epmc_converges_to_the_exact_one():
    model = examples.single_dof(0.5)
    amplitudes = np.array([2.0, 8.0])
    exact = backbone(model, method=EPMC(harmonics=5, check=False), amplitudes=amplitudes)
    errors = []
    for n in (128, 512):
        sampled = backbone(model, method=EPMC(harmonics=5, check=False, aft="sampled", n_samples=n),
                           amplitudes=amplitudes)
        errors.append(np.max(np.abs(sampled.zeta / exact.zeta - 1)))
    assert errors[1] < errors[0] / 8 and errors[1] < 1e-4


def test_epmc_energy_at_one_harmonic_and_all_harmonics_basis():
    model = examples.single_dof(0.5)
    result = backbone(model, method=EPMC(harmonics=1, check=False), amplitudes=AMPLITUDES)
    np.testing.assert_allclose(result.dissipated_energy,
                               2 * np.pi * result.omega**2 * AMPLITUDES**2 * result.zeta, rtol=1e-12)
    odd = backbone(model, method=EPMC(harmonics=5, check=False), amplitudes=[3.0])
    full = backbone(model, method=EPMC(harmonics=5, check=False, odd=False), amplitudes=[3.0])
    assert full.omega[0] == pytest.approx(odd.omega[0], rel=1e-10)  # even harmonics vanish by symmetry
    assert full.zeta[0] == pytest.approx(odd.zeta[0], rel=1e-9)


def test_measured_joints_enter_the_epmc_with_one_harmonic_only():
    jenkins = JenkinsJoint("J", 0.5, 0.5)
    measured = MeasuredJoint.from_loops("J", jenkins_loops(jenkins, np.geomspace(0.2, 60.0, 60), 1601))
    structure = Structure.single_dof(1.0, 0.5, 0.02, measured)
    amplitudes = np.geomspace(0.5, 30.0, 9)
    df = backbone(structure, amplitudes=amplitudes)
    epmc = backbone(structure, method=EPMC(harmonics=1, check=False), amplitudes=amplitudes)
    np.testing.assert_allclose(epmc.omega, df.omega, rtol=1e-10)
    np.testing.assert_allclose(epmc.zeta, df.zeta, rtol=1e-9)
    closed = jenkins_closed_form(0.5, amplitudes)
    np.testing.assert_allclose(df.omega, closed[0], rtol=1e-3)
    with pytest.raises(TypeError, match="harmonics = 1"):
        backbone(structure, method=EPMC(harmonics=3), amplitudes=amplitudes)
    with pytest.raises(TypeError, match="force law"):
        backbone(structure, method="qsma", amplitudes=amplitudes)


# -- QSMA ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("eps", EPS_CASES)
def test_qsma_on_a_jenkins_single_dof(eps):
    """Secant frequency of the closed-form backbone; Masing and loop dissipation equal the describing function's."""
    model = examples.single_dof(eps)
    loop = backbone(model, method="qsma", amplitudes=AMPLITUDES)
    masing = backbone(model, method=QSMA(damping="masing"), amplitudes=AMPLITUDES)
    joint = model.structure.joints[0]
    backbone_force = np.minimum(joint.stiffness * AMPLITUDES, joint.slip_force)
    secant = np.sqrt(1.0 - eps + backbone_force / AMPLITUDES)
    np.testing.assert_allclose(loop.omega, secant, rtol=1e-12)
    np.testing.assert_allclose(masing.omega, secant, rtol=1e-12)
    friction = 4.0 * joint.slip_force * np.maximum(AMPLITUDES - joint.x_crit, 0.0)
    for result in (loop, masing):
        viscous = np.pi * result.omega * AMPLITUDES**2 * 0.02
        np.testing.assert_allclose(result.dissipated_energy - viscous, friction, atol=1e-12 * AMPLITUDES.max())
        np.testing.assert_allclose(result.zeta, result.dissipated_energy / (2 * np.pi * secant**2 * AMPLITUDES**2),
                                   rtol=1e-12)
    # the describing function dissipates the same energy; its damping ratio differs by the frequency only
    df = backbone(model, amplitudes=AMPLITUDES)
    np.testing.assert_allclose((df.dissipated_energy - np.pi * df.omega * AMPLITUDES**2 * 0.02),
                               friction, atol=1e-12 * AMPLITUDES.max())
    assert loop.damping_model == "loop" and masing.damping_model == "masing"


def test_qsma_loop_on_two_dof_and_iwan():
    """The loop closes after one cycle, its work equals its friction dissipation, and Masing holds for these."""
    model = examples.two_dof(0.1, (0.0, 4.0))
    for mode in (1, 2):
        loop = backbone(model, method="qsma", mode=mode)
        masing = np.array(loop.details["masing_dissipation"])
        np.testing.assert_allclose(loop.details["loop_dissipation"], masing, rtol=1e-10, atol=1e-14)
        assert max(loop.details["loop_closure"]) < 1e-8
    joint = IwanJoint("I", 1.0, 1.0, chi=-0.5, beta=0.5, sliders=20)
    structure = Structure.single_dof(1.0, 1.0, 0.0, joint)
    amplitudes = np.geomspace(0.05, 3.0, 6) * joint.phi_max
    result = backbone(structure, method="qsma", amplitudes=amplitudes)
    elements = joint.elements()
    _, quadrature = elements_fourier_coefficients(elements, amplitudes)
    np.testing.assert_allclose(result.dissipated_energy, -np.pi * amplitudes * quadrature, rtol=1e-10)


# -- the library function -----------------------------------------------------------------
def test_backbone_api_defaults_results_and_validation(tmp_path):
    model = examples.single_dof(0.5)
    assert set(METHODS) == {"describing-function", "epmc", "qsma"}
    result = backbone(model)
    assert isinstance(result, Backbone) and result.method == "describing-function" and result.mode == 1
    assert len(result) == 61 and result.amplitude[0] == pytest.approx(0.1) and result.amplitude[-1] == pytest.approx(100)
    data = result.to_dict()
    assert set(data) >= {"method", "mode", "harmonics", "points", "wall_time_s", "definitions"}
    assert set(data["points"][0]) == {"amplitude", "omega", "zeta", "dissipated_energy", "A1"}
    assert set(data["points"][0]["A1"]) == {"x1"}
    checked = backbone(model, method="epmc", amplitudes=[1.0, 5.0])
    assert set(checked.to_dict()["points"][0]) >= {"harmonics", "convergence"}
    top, bottom = result.plot()
    assert top.get_xscale() == "log" and bottom.get_ylabel().startswith("zeta")
    same = backbone(model.structure, amplitudes=[1.0, 2.0], method=DescribingFunction())
    assert same.omega.size == 2
    for kwargs, error, text in [
        ({"mode": 2}, ValueError, "mode"), ({"mode": 1.0}, TypeError, "mode"),
        ({"amplitudes": [2.0, 1.0]}, ValueError, "increasing"), ({"amplitudes": [-1.0]}, ValueError, "positive"),
        ({"method": "harmonic"}, ValueError, "method"), ({"method": 3}, TypeError, "method"),
        ({"harmonics": 3}, ValueError, "harmonics"), ({"method": "qsma", "harmonics": 1}, ValueError, "harmonics"),
        ({"method": "epmc", "harmonics": 0}, ValueError, "harmonics"),
        ({"method": "epmc", "harmonics": "many"}, ValueError, "harmonics"),
    ]:
        with pytest.raises(error, match=text):
            backbone(model, **kwargs)
    with pytest.raises(TypeError, match="model"):
        backbone("model.toml")
    with pytest.raises(ValueError, match="aft"):
        EPMC(aft="fast")
    with pytest.raises(ValueError, match="variant"):
        DescribingFunction(variant="imaginary")
    with pytest.raises(TypeError, match="variant"):
        DescribingFunction(variant=1)
    with pytest.raises(ValueError, match="damping"):
        QSMA(damping="viscous")


@pytest.mark.parametrize("variant", ["complex", "real"])
def test_describing_function_sparse_jacobian_path_agrees_with_the_dense_one(monkeypatch, variant):
    from jointdyn.backbone import describing_function

    model = examples.chain()
    amplitudes = np.geomspace(0.1, 10.0, 9)
    method = DescribingFunction(variant=variant)
    dense = backbone(model, method=method, amplitudes=amplitudes)
    monkeypatch.setattr(describing_function, "SPARSE_DOF", 1)
    sparse = backbone(model, method=method, amplitudes=amplitudes)
    np.testing.assert_allclose(sparse.omega, dense.omega, rtol=1e-12)
    np.testing.assert_allclose(sparse.zeta, dense.zeta, rtol=1e-10)


# -- the core's additions for the forced response --------------------------------------------------------
def test_one_element_aft_path_equals_the_general_one():
    """One element (the fast path) against the same law as two half elements (the vectorised walk)."""
    one = JenkinsElements([0.5], [0.5])
    halves = JenkinsElements([0.25, 0.25], [0.25, 0.25])
    rng = np.random.default_rng(11)
    for odd in (True, False):
        for harmonics in (1, 3, 7):
            basis = HarmonicBasis(harmonics, odd=odd)
            for _ in range(60):
                q = rng.normal(size=basis.n) * rng.choice([0.3, 1.0, 3.0])
                q[basis.first[0]] += rng.choice([0.5, 3.0])
                f1, j1 = aft.exact_forces(one, basis, q)
                f2, j2 = aft.exact_forces(halves, basis, q)
                np.testing.assert_allclose(f1, f2, atol=1e-12)
                np.testing.assert_allclose(j1, j2, atol=1e-12)


def test_slip_schedule_against_the_sampled_return_mapping():
    elements = JenkinsElements([0.5, 1.0, 2.0], [0.1, 0.6, 5.0])
    basis = HarmonicBasis(5)
    q = np.zeros(basis.n)
    q[basis.first[0]], q[basis.first[1] + 2], q[0] = 1.0, 0.2, 0.1
    schedule = aft.slip_schedule(elements, basis, q)
    assert schedule.slipping.tolist() == [True, True, False]
    theta = schedule.start + np.linspace(0.0, 2 * np.pi, 200_001)
    u = basis.values(theta) @ q
    sliders = np.where(schedule.slipping, u[0] - elements.x_crit, 0.0)
    moving = np.zeros((theta.size, 3), dtype=bool)
    for i in range(1, theta.size):
        new = np.clip(sliders, u[i] - elements.x_crit, u[i] + elements.x_crit)
        moving[i] = new != sliders
        sliders = new
    for e in range(2):
        inside = np.zeros(theta.size, dtype=bool)
        for onset, end in zip(schedule.onsets[e], schedule.ends[e]):
            inside |= (theta > onset) & (theta < end)
        assert np.mean(inside[1:] == moving[1:, e]) > 0.9999


def corner(z, p):
    """``z = 5 p`` for ``p < 0``, ``z = -5 p`` for ``p > 0``: a corner of 157 degrees at the origin."""
    return np.array([z[0] - 5.0 * p + 10.0 * max(p, 0.0)]), np.array([[1.0]]), np.array([-5.0 + (10.0 if p > 0 else 0.0)])


def test_arclength_continuation_passes_a_sharp_corner():
    branch = continuation.arclength(corner, [-5.0], -1.0, 1.0, 0.05)
    assert branch.end == "end" and branch.corners >= 1 and branch.folds == ()
    np.testing.assert_allclose(branch.z[:, 0], -5.0 * np.abs(branch.parameter), atol=1e-10)
    assert np.all(np.diff(branch.parameter) > 0)
