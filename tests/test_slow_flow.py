"""The slow-flow transient of a backbone (estimate ``"backbone"``) against the exact integrator."""

import numpy as np
import pytest

from jointdyn import examples
from jointdyn.compare import compare
from jointdyn.estimate import METHODS, BackboneEstimate, estimate
from jointdyn.joints.iwan import IwanJoint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.results import Backbone
from jointdyn.simulate import simulate
from jointdyn.structure import Model, Structure


def test_registered_and_configured():
    assert METHODS["backbone"] is BackboneEstimate
    model = examples.single_dof(0.5)
    result = estimate(model, 30.0, method="backbone")
    assert result.method == "backbone" and result.variant == "describing-function"
    assert result.key == "backbone (describing-function)"
    assert len(result.backbones) == 1 and isinstance(result.backbones[0], Backbone)
    assert result.labels == ("x1",) and result.envelope.shape == (1, result.envelope_time.size)
    assert set(result.to_dict()) >= {"method", "extrema", "wall_time_s"}
    for kwargs, text in [({"route": "fourier"}, "route"), ({"n_amplitudes": 2}, "n_amplitudes"),
                         ({"n_modes": 0}, "n_modes")]:
        with pytest.raises((ValueError, TypeError), match=text):
            BackboneEstimate(**kwargs)


def test_a_linear_mode_is_reproduced_exactly():
    """No slip: the slow flow with the damped frequency is the exact linear decay."""
    model = Model(Structure.single_dof(1.0, 0.5, 0.05, JenkinsJoint("J", 0.5, 100.0)), [1.0])
    predicted = estimate(model, 50.0, method="backbone")
    exact = simulate(model, 50.0)
    assert len(predicted.extrema[0]) == len(exact.extrema[0]) > 10
    np.testing.assert_allclose(predicted.extrema[0].values, exact.extrema[0].values, atol=1e-12)
    np.testing.assert_allclose(predicted.extrema[0].times, exact.extrema[0].times, atol=1e-10)


@pytest.mark.parametrize("route", ["describing-function", "epmc", "qsma"])
def test_nearly_sinusoidal_decay_eps_01_against_exact(route):
    """At eps = 0.1 the motion is close to sinusoidal: every route's slow flow follows the exact envelope."""
    model = examples.single_dof(0.1)
    comparison = compare(model, 60.0, methods=(BackboneEstimate(route=route), "half-cycle"))
    row = next(r for r in comparison.rows if r.method.startswith("backbone"))
    half_cycle = next(r for r in comparison.rows if r.method == "half-cycle")
    assert row.n_compared == 18
    assert row.envelope_error < 0.015  # of x0 (measured with the describing function: 6e-4)
    assert row.envelope_error < half_cycle.envelope_error
    assert row.time_error < 0.015  # of the stuck period


def test_iwan_microslip_slow_flow_against_exact():
    """A discretised Iwan joint (its elements as Jenkins joints, so the backbone is the integrated model's)."""
    joint = IwanJoint("I", 0.5, 0.5, chi=-0.5, beta=0.5, sliders=10)
    structure = Structure.single_dof(1.0, 0.5, 0.01, joint).elements_as_joints()
    model = Model(structure, [0.5 * joint.phi_max])
    comparison = compare(model, 40.0, methods=("backbone", "amplitude-averaging"))
    row = next(r for r in comparison.rows if r.method.startswith("backbone"))
    averaging = next(r for r in comparison.rows if r.method == "amplitude-averaging")
    assert row.n_compared >= 10
    # with the energy stored at a turning point (measured: 0.1 % of x0 after 11 swings; with the in-phase
    # energy 2.2 %, AA 10 %)
    assert row.envelope_error < 0.003
    assert row.envelope_error < 0.05 * averaging.envelope_error
    assert row.time_error < 0.001


def test_modal_rows_on_the_paper_two_dof():
    model = examples.two_dof(0.1, (0.0, 4.0))
    result = estimate(model, 100.0, method="backbone")
    assert result.labels == ("mode 1", "mode 2") and len(result.modes) == 2 and len(result.backbones) == 2
    assert result.modes[0].modal_initial_displacement == pytest.approx(
        float(result.modes[0].shape @ model.initial_displacement))
    comparison = compare(model, 100.0, methods=("backbone",))
    errors = [r.envelope_error for r in comparison.rows if r.method.startswith("backbone")]
    assert len(errors) == 2 and max(errors) < 0.06


# -- the energy of the slow flow -------------------------------------------------------------
def test_stored_energy_is_the_static_backbone_by_masings_rule():
    """From the describing function's dissipation alone: the closed-form static backbones and QSMA's secant."""
    from jointdyn.backbone import QSMA, backbone
    from jointdyn.estimate.backbone import stored_energy

    model = examples.single_dof(0.5)  # k = k_d = mu N = 0.5, x_crit = 1
    amplitudes = np.unique(np.r_[np.geomspace(0.5, 20.0, 200), 1.0])
    secant, slope = stored_energy(backbone(model, amplitudes=amplitudes))
    np.testing.assert_allclose(secant, 0.5 + np.minimum(0.5 * amplitudes, 0.5) / amplitudes, rtol=2e-4)
    away = np.abs(amplitudes - 1.0) > 0.05  # PCHIP rounds the kink at the slip onset
    np.testing.assert_allclose(slope[away], np.where(amplitudes < 1.0, 1.0, 0.5)[away], rtol=2e-4)
    quasi_static = backbone(model, method=QSMA(damping="masing"), amplitudes=amplitudes)
    np.testing.assert_allclose(stored_energy(quasi_static)[0], quasi_static.omega**2, rtol=5e-4)
    joint = IwanJoint("I", 0.5, 0.5, chi=-0.5, beta=0.3)
    amplitudes = joint.phi_max * np.geomspace(1e-3, 3.0, 300)
    secant, slope = stored_energy(backbone(Structure.single_dof(1.0, 0.5, 0.01, joint), amplitudes=amplitudes))
    np.testing.assert_allclose(secant, 0.5 + joint.backbone_force(amplitudes) / amplitudes, rtol=5e-4)
    h = 1e-6
    tangent = (joint.backbone_force(amplitudes * (1 + h)) - joint.backbone_force(amplitudes * (1 - h))) / (
        2 * h * amplitudes)
    micro = (amplitudes > 0.01 * joint.phi_max) & (amplitudes < 0.9 * joint.phi_max)
    np.testing.assert_allclose(slope[micro], 0.5 + tangent[micro], rtol=5e-4)
    with pytest.raises(ValueError, match="amplitudes"):
        stored_energy(backbone(model, amplitudes=[1.0, 2.0]), amplitudes=[3.0])


@pytest.mark.parametrize("case", ["jenkins", "iwan"])
def test_the_stored_energy_slow_flow_is_closer_to_exact_than_the_in_phase_one(case):
    if case == "jenkins":
        model, t_end = examples.single_dof(0.25, b0=3.0), 100.0
    else:
        joint = IwanJoint("I", 0.5, 0.5, chi=-0.2, beta=0.3, sliders=12)
        structure = Structure.single_dof(1.0, 0.5, 0.01, joint).elements_as_joints()
        model, t_end = Model(structure, [joint.phi_max]), 60.0
    comparison = compare(model, t_end, methods=(BackboneEstimate(), BackboneEstimate(energy="in-phase")))
    potential, in_phase = (r for r in comparison.rows if r.method.startswith("backbone"))
    assert in_phase.method.endswith("in-phase energy)")
    # measured: Jenkins 0.003 against 0.047 of x0, Iwan 0.011 against 0.046
    assert potential.envelope_error < 0.3 * in_phase.envelope_error
    assert potential.envelope_error < 0.015
    with pytest.raises(ValueError, match="energy"):
        BackboneEstimate(energy="kinetic")
    with pytest.raises(TypeError, match="energy"):
        BackboneEstimate(energy=1)
