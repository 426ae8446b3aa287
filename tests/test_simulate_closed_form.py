"""The exact integrator's single-DOF closed forms against its general n-DOF path.

``Exact(kernel="general")`` is the event machinery every model had before the
closed forms (sampled switch and extremum search, Taylor pattern choice, the
eigen propagator): the closed forms must give the same run to round-off
(same events in the same order, same extrema, energy, sliders, rest
position, history). The accuracy of both against independent references is
in ``test_simulate_exact.py``.
"""

from __future__ import annotations

import numpy as np
import pytest

from jointdyn import examples
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.simulate import Exact, simulate
from jointdyn.structure import Model, Structure

GENERAL = Exact(kernel="general")


def sdf(stiffness=0.5, damping=0.02, joints=((0.5, 0.5, 1.0),), b0=5.0, mass=1.0):
    """One DOF; `joints` as (stiffness, slip force, connection factor)."""
    items = tuple(JenkinsJoint(f"J{i + 1}", kd, mun) for i, (kd, mun, _) in enumerate(joints))
    structure = Structure([[mass]], [[stiffness]], [[damping]], items, [[beta] for _, _, beta in joints])
    return Model(structure, [b0])


CASES = {
    **{f"fig2 eps={eps}": (examples.single_dof(eps), 400.0) for eps in examples.FIGURE_2_EPS},
    "fig2 eps=0.3 b0=-20": (examples.single_dof(0.3, b0=-20.0), 300.0),
    "undamped": (sdf(damping=0.0), 60.0),
    "zeta 0.3": (sdf(damping=0.6), 40.0),
    "connection factor -2": (sdf(joints=((0.5, 0.5, -2.0),)), 200.0),
    "two joints": (sdf(joints=((0.3, 0.2, 1.0), (0.4, 0.8, 1.0))), 300.0),
    "three joints, factors": (sdf(stiffness=0.2, joints=((0.3, 0.2, 1.0), (0.4, 0.8, -0.5), (1.0, 0.1, 2.0))), 300.0),
    "heavy, slow": (sdf(mass=40.0, stiffness=3.0, damping=0.5, b0=12.0), 2000.0),
    "released stuck": (sdf(b0=0.7), 100.0),
}


def assert_same_run(fast, general, model, t_end):
    scale = float(np.max(np.abs(model.initial_displacement)))
    assert fast.diagnostics["kernel"] == "closed-form"
    assert [(e.joint, e.kind, e.direction) for e in fast.events] == [
        (e.joint, e.kind, e.direction) for e in general.events]
    np.testing.assert_allclose([e.time for e in fast.events], [e.time for e in general.events], rtol=0,
                               atol=1e-11 * t_end)
    pairs = list(zip(fast.extrema, general.extrema)) + list(zip(fast.modal_extrema or (), general.modal_extrema or ()))
    for a, b in pairs:
        assert (a is None) == (b is None)
        if a is None:
            continue
        assert len(a) == len(b)
        np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-11 * t_end)
        np.testing.assert_allclose(a.values, b.values, rtol=0, atol=1e-12 * scale)
    energy = general.energy.initial
    for field in ("initial", "remaining", "viscous", "friction"):
        assert getattr(fast.energy, field) == pytest.approx(getattr(general.energy, field), abs=1e-12 * energy)
    assert abs(fast.energy.residual) <= 1e-13 * energy
    np.testing.assert_allclose(fast.final_sliders, general.final_sliders, rtol=0, atol=1e-12 * scale)
    assert (fast.rest_position is None) == (general.rest_position is None)
    if fast.rest_position is not None:
        np.testing.assert_allclose(fast.rest_position, general.rest_position, rtol=0, atol=1e-12 * scale)
    assert fast.n_steps == general.n_steps
    assert fast.diagnostics["n_patterns"] == general.diagnostics["n_patterns"]


@pytest.mark.parametrize("case", CASES)
def test_closed_forms_agree_with_the_general_path(case):
    model, t_end = CASES[case]
    assert_same_run(simulate(model, t_end), simulate(model, t_end, method=GENERAL), model, t_end)


def test_modes_history_and_tracked_dofs_agree():
    model, t_end = examples.single_dof(0.5), 150.0
    times = np.linspace(0.0, t_end, 777)
    modes = np.array([[1.0, -0.25, 0.0]])
    kwargs = dict(output_times=times, modes=modes)
    fast, general = simulate(model, t_end, **kwargs), simulate(model, t_end, method=GENERAL, **kwargs)
    assert_same_run(fast, general, model, t_end)
    assert len(fast.modal_extrema[2]) == 0 and len(fast.modal_extrema[1]) == len(fast.extrema[0])
    np.testing.assert_allclose(fast.displacement, general.displacement, rtol=0, atol=1e-12 * 5.0)
    np.testing.assert_allclose(fast.velocity, general.velocity, rtol=0, atol=1e-12 * 5.0)
    untracked = simulate(model, t_end, extrema_dofs=[], modes=modes)
    assert untracked.extrema == (None,)
    np.testing.assert_array_equal(untracked.modal_extrema[1].values, fast.modal_extrema[1].values)


def test_iwan_joint_of_many_elements_agrees():
    from jointdyn.joints.iwan import IwanJoint

    joint = IwanJoint("I", 1.0, 1.0, chi=-0.5, beta=0.5, sliders=12)
    model = Model(Structure([[1.0]], [[0.5]], [[0.02]], (joint,), [[1.0]]), [3.0])
    fast, general = simulate(model, 100.0), simulate(model, 100.0, method=GENERAL)
    assert len(fast.events) > 100  # the elements stick and slip one after another
    assert_same_run(fast, general, model, 100.0)


@pytest.mark.parametrize("seed", range(24))
def test_random_single_dof_systems_agree(seed):
    rng = np.random.default_rng(seed)
    n_joints = int(rng.integers(1, 4))
    joints = tuple((float(rng.uniform(0.1, 2.0)), float(rng.uniform(0.05, 1.0)), float(rng.choice([-1, 1]) * rng.uniform(0.3, 2.0)))
                   for _ in range(n_joints))
    model = sdf(stiffness=float(rng.uniform(0.05, 2.0)), damping=float(rng.uniform(0.0, 0.1)), joints=joints,
                b0=float(rng.uniform(-10, 10)), mass=float(rng.uniform(0.5, 3.0)))
    assert_same_run(simulate(model, 200.0), simulate(model, 200.0, method=GENERAL), model, 200.0)


def test_where_the_closed_forms_do_not_apply_the_general_path_runs():
    for model in (examples.single_dof(1.0),  # no stiffness while slipping
                  sdf(damping=1.5),  # a phase close to critical damping
                  examples.two_dof()):
        assert "kernel" not in simulate(model, 20.0).diagnostics


def test_kernel_validated():
    with pytest.raises(ValueError, match="`kernel` must be one of"):
        Exact(kernel="fast")
