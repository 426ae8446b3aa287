"""The joint protocol: a joint type defined here, from its force law alone, plugs in everywhere.

``ForceLawJoint`` is the Jenkins joint re-expressed through the protocol's
required members and its force law (one Jenkins element), with no closed
forms: its describing function is the protocol's default and its averaged
coefficients come by quadrature. It must pass the checks the Jenkins joint
passes, against the paper's closed forms and against the Jenkins joint
itself, with no edit anywhere in the package. A second type splits the same
law into two equal parallel elements (two sliders that switch at the same
instants).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy import optimize as scipy_optimize

from jointdyn import examples, io, optimize
from jointdyn.estimate import AmplitudeAveraging, HalfCycle, estimate
from jointdyn.joints.base import JenkinsElements, Joint
from jointdyn.simulate import simulate
from jointdyn.structure import Model, Structure

SOURCE = Path(__file__).resolve().parent.parent / "src" / "jointdyn"


@dataclass(frozen=True)
class ForceLawJoint(Joint):
    """A spring in series with a Coulomb slider, known through its force law only."""

    name: str
    stiffness: float
    slip_force: float

    @property
    def stuck_stiffness(self) -> float:
        return self.stiffness

    @property
    def linear_limit(self) -> float:
        return self.slip_force / self.stiffness

    def with_slip_force(self, slip_force: float) -> "ForceLawJoint":
        return ForceLawJoint(self.name, self.stiffness, slip_force)

    def elements(self) -> JenkinsElements:
        return JenkinsElements([self.stiffness], [self.slip_force])


@dataclass(frozen=True)
class TwoSliderJoint(ForceLawJoint):
    """The same law as two equal parallel elements (half the stiffness and slip force each)."""

    def with_slip_force(self, slip_force: float) -> "TwoSliderJoint":
        return TwoSliderJoint(self.name, self.stiffness, slip_force)

    def elements(self) -> JenkinsElements:
        return JenkinsElements([self.stiffness / 2] * 2, [self.slip_force / 2] * 2)


def with_joint(model: Model, joint: Joint) -> Model:
    return Model(model.structure.with_joint("J1", joint), model.initial_displacement)


def as_force_law(model: Model, cls=ForceLawJoint) -> Model:
    jenkins = model.structure.joints[0]
    return with_joint(model, cls("J1", jenkins.stiffness, jenkins.slip_force))


# -- no code outside joints/ asks which joint type it has -----------------------------
JOINT_CLASSES = {"JenkinsJoint", "MeasuredJoint", "IwanJoint"}
JOINT_ATTRIBUTES = {"x_crit", "stiffness", "slip_force", "normal_load", "friction_coefficient", "amplitude_range",
                    "amplitudes", "load_scale", "elements", "force", "linear_limit", "stuck_stiffness"}


def type_questions(tree: ast.AST) -> list[str]:
    """``isinstance(_, <joint class>)`` calls and ``getattr``/``hasattr`` probes of joint attributes."""
    found = []
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
            continue
        if node.func.id == "isinstance" and len(node.args) == 2:
            names = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
            names |= {n.attr for n in ast.walk(node.args[1]) if isinstance(n, ast.Attribute)}
            if names & JOINT_CLASSES:
                found.append(f"line {node.lineno}: isinstance(..., {sorted(names & JOINT_CLASSES)[0]})")
        if node.func.id in ("getattr", "hasattr") and len(node.args) >= 2:
            key = node.args[1]
            if isinstance(key, ast.Constant) and key.value in JOINT_ATTRIBUTES:
                found.append(f"line {node.lineno}: {node.func.id}(..., {key.value!r})")
    return found


def test_the_scan_finds_what_it_looks_for():
    code = "isinstance(j, JenkinsJoint)\ngetattr(j, 'normal_load', None)\nisinstance(j, (int, measured.MeasuredJoint))\n"
    assert len(type_questions(ast.parse(code))) == 3
    assert type_questions(ast.parse("isinstance(j, Joint)\ngetattr(spec, 'slip_factors')")) == []


def test_no_module_outside_joints_asks_a_joint_its_type():
    offenders = {}
    for path in SOURCE.rglob("*.py"):
        if "joints" in path.relative_to(SOURCE).parts:
            continue
        found = type_questions(ast.parse(path.read_text(encoding="utf-8")))
        if found:
            offenders[str(path.relative_to(SOURCE))] = found
    assert offenders == {}


# -- simulate -------------------------------------------------------------------------
@pytest.mark.parametrize("eps", examples.FIGURE_2_EPS)
def test_exact_integration_is_that_of_the_jenkins_joint(eps):
    model = examples.single_dof(eps)
    reference = simulate(model, 60.0)
    response = simulate(as_force_law(model), 60.0)
    np.testing.assert_array_equal(response.extrema[0].values, reference.extrema[0].values)
    np.testing.assert_array_equal(response.extrema[0].times, reference.extrema[0].times)
    assert abs(response.energy.residual) <= 1e-12 * response.energy.initial


@pytest.mark.parametrize("method", ["exact", "stuck-modal", "rk4"])
def test_two_equal_sliders_integrate_like_one(method):
    # two parallel elements with the same x_crit slip and stick together: the response is the Jenkins one
    model = examples.single_dof(0.5)
    reference = simulate(model, 40.0, method=method)
    response = simulate(as_force_law(model, TwoSliderJoint), 40.0, method=method)
    assert len(response.extrema[0]) == len(reference.extrema[0]) > 10
    np.testing.assert_allclose(response.extrema[0].values, reference.extrema[0].values, rtol=0, atol=1e-9)
    np.testing.assert_allclose(response.extrema[0].times, reference.extrema[0].times, rtol=0, atol=1e-9)
    assert response.final_sliders.shape == (2,)
    assert response.final_sliders[0] == pytest.approx(response.final_sliders[1], abs=1e-12)
    if method == "exact":
        assert abs(response.energy.residual) <= 1e-12 * response.energy.initial


# -- estimate ---------------------------------------------------------------------------
@pytest.mark.parametrize("eps", examples.FIGURE_2_EPS)
def test_describing_function_and_averages_are_the_jenkins_closed_forms(eps):
    jenkins = examples.single_dof(eps).structure.joints[0]
    joint = ForceLawJoint("J1", jenkins.stiffness, jenkins.slip_force)
    amplitudes = jenkins.x_crit * np.array([0.0, 0.5, 1.0, 1.0 + 1e-6, 2.0, 3.1626, 40.0])
    for a, b in zip(joint.fourier_coefficients(amplitudes), jenkins.fourier_coefficients(amplitudes)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15 * jenkins.slip_force)
    for lower, upper in ((0.0, 5.0), (1.0, 5.0), (2.0, 2.0), (0.3, 0.9)):
        mean = joint.mean_coefficients(lower * jenkins.x_crit, upper * jenkins.x_crit)
        np.testing.assert_allclose(mean, jenkins.mean_coefficients(lower * jenkins.x_crit, upper * jenkins.x_crit),
                                   rtol=1e-11)


@pytest.mark.parametrize("method", [HalfCycle(), AmplitudeAveraging()])
def test_single_dof_estimates_are_the_jenkins_ones(method):
    model = examples.single_dof(0.5)
    reference = estimate(model, 60.0, method=method).extrema[0]
    result = estimate(as_force_law(model), 60.0, method=method).extrema[0]
    assert len(result) == len(reference) > 10
    np.testing.assert_allclose(result.values, reference.values, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(result.times, reference.times, rtol=1e-10)


@pytest.mark.parametrize("variant", ["physical", "appendix"])
def test_modal_estimate_of_two_dof_is_the_jenkins_one(variant):
    model = examples.two_dof(0.1, (0.0, 4.0))
    reference = estimate(model, 100.0, method=AmplitudeAveraging(variant=variant))
    result = estimate(as_force_law(model), 100.0, method=AmplitudeAveraging(variant=variant))
    for a, b in zip(result.modes, reference.modes):
        assert a.omega == pytest.approx(b.omega, rel=1e-10)
        assert a.zeta == pytest.approx(b.zeta, rel=1e-9)
        assert a.b0_star == pytest.approx(b.b0_star, rel=1e-12)


# -- optimise ------------------------------------------------------------------------------
def test_optimum_is_the_papers_point_b():
    # d/dB [(1/B + ln B - 1)/(B - 1)] = 0, independent of the code under test
    analytic = scipy_optimize.brentq(lambda b: (b - 1) * (1 / b - 1 / b**2) - (1 / b + np.log(b) - 1), 2, 5)
    model = as_force_law(examples.single_dof(0.5, b0=5.0))
    result = optimize.optimize(model, "J1", "average-damping")
    assert result.b0_star["J1"] == pytest.approx(analytic, rel=1e-6)
    assert isinstance(result.model.structure.joints[0], ForceLawJoint)
    jenkins = optimize.optimize(examples.single_dof(0.5, b0=5.0), "J1", "average-damping")
    assert result.slip_forces[0] == pytest.approx(jenkins.slip_forces[0], rel=1e-6)


def test_verify_runs_on_the_force_law_joint():
    model = as_force_law(examples.single_dof(0.5, b0=5.0))
    check = optimize.verify(model, "J1", [0.5, 0.8, 1.2], 200.0, "average-damping")
    reference = optimize.verify(examples.single_dof(0.5, b0=5.0), "J1", [0.5, 0.8, 1.2], 200.0, "average-damping")
    np.testing.assert_allclose(check.measured, reference.measured, rtol=1e-12)
    np.testing.assert_allclose(check.predicted, reference.predicted, rtol=1e-10)


# -- model files: a new type is one registry entry -------------------------------------------
def test_a_new_type_is_one_entry_in_the_model_file_reader(tmp_path, monkeypatch):
    def reader(where, table, name, base):
        return ForceLawJoint(name, float(table["stiffness"]), float(table["slip_force"]))

    monkeypatch.setitem(io.JOINT_TYPES, "force-law", (reader, {"stiffness", "slip_force"}))
    path = tmp_path / "m.toml"
    path.write_text("[[dof]]\nname='x1'\nmass=1.0\n[[spring]]\nbetween=['x1','ground']\nstiffness=0.5\n"
                    "[[damper]]\nbetween=['x1','ground']\ndamping=0.02\n[[joint]]\nname='J1'\ntype='force-law'\n"
                    "between=['x1','ground']\nstiffness=0.5\nslip_force=0.5\n[initial]\ndisplacement={x1=5.0}\n")
    model = io.load_model(path)
    assert isinstance(model.structure.joints[0], ForceLawJoint)
    np.testing.assert_array_equal(simulate(model, 30.0).extrema[0].values,
                                  simulate(examples.single_dof(0.5), 30.0).extrema[0].values)
    path.write_text(path.read_text().replace("slip_force=0.5", "slip_force=0.5\nloops='x.csv'"))
    with pytest.raises(io.ModelError, match="`loops` does not apply to a joint of type 'force-law'"):
        io.load_model(path)


def test_a_joint_without_a_force_law_or_a_describing_function_says_so():
    @dataclass(frozen=True)
    class Bare(Joint):
        name: str = "bare"
        slip_force: float = 1.0
        stuck_stiffness = 1.0
        linear_limit = 1.0

        def with_slip_force(self, slip_force):
            return self

    joint = Bare()
    with pytest.raises(TypeError, match="neither a describing function nor a force law"):
        joint.fourier_coefficients(1.0)
    with pytest.raises(TypeError, match="force law"):
        simulate(Model(Structure.single_dof(1.0, 1.0, 0.0, joint), [1.0]), 1.0)
