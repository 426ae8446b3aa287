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
    assert row.envelope_error < 0.015  # of x0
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
    # the slow flow's energy balance takes the mode's energy as omega^2 a^2 / 2, above the stored energy of a
    # softening joint, so it decays a little slowly (measured: 2.2 % of x0 after 11 swings); AA is off by 10 %
    assert row.envelope_error < 0.03
    assert row.envelope_error < 0.5 * averaging.envelope_error
    assert row.time_error < 0.01


def test_modal_rows_on_the_paper_two_dof():
    model = examples.two_dof(0.1, (0.0, 4.0))
    result = estimate(model, 100.0, method="backbone")
    assert result.labels == ("mode 1", "mode 2") and len(result.modes) == 2 and len(result.backbones) == 2
    assert result.modes[0].modal_initial_displacement == pytest.approx(
        float(result.modes[0].shape @ model.initial_displacement))
    comparison = compare(model, 100.0, methods=("backbone",))
    errors = [r.envelope_error for r in comparison.rows if r.method.startswith("backbone")]
    assert len(errors) == 2 and max(errors) < 0.06
