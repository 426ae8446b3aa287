"""Optimisation of multi-DOF structures (optimize.optimize, verify) against closed forms and brute force.

References are built here, independently of the optimiser's code path: the
paper's closed-form Jenkins curves (``jenkins.average_damping_star`` etc.) on a
hand-derived modal SDF, dense scans through ``AmplitudeAveraging.modes``
directly, and the single-DOF optimiser.

The paper's 2-DOF case (Figs. 6-8) does not state its release ``x0``. The
optimum of a mode puts that mode's ``B0* = k_d |phi_2 y_20| / muN`` at a
definite value (about 3.3 here, the maximiser of
``cbar_e*(B) / (k_2 / (k_d phi_2^2) + kbar_e*(B))``), so the optimal ``muN``
is proportional to ``|phi_2 y_20|``, and the quoted ``muN = 0.35`` fixes
``|phi_2 y_20|`` near 4.7, i.e. a modal release ``|y_20|`` near 3.4 (the
mode-2 plots of Figs. 6-7 have amplitude axes up to 4). The direction of
``x0`` is free; ``x0 = (0, 4)`` (the second mass pushed by 4) makes both
modes slip at ``muN = 0.1`` with neither at its optimum, as Fig. 6 says.
"""

import json

import numpy as np
import pytest
from scipy import optimize as scipy_optimize

from jointdyn import examples, optimize
from jointdyn.estimate import AmplitudeAveraging
from jointdyn.joints import jenkins
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

PAPER_X0 = (0.0, 4.0)
RATIOS = ("friction-damping-ratio", "average-damping-ratio", "first-swing-damping-ratio")


def friction(modes):
    """Friction damping ratio of each linearised mode (-)."""
    return np.array([m.zeta - m.viscous_zeta for m in modes])


# -- a 2-DOF system whose joint sees mode 2 only ------------------------------
K1, K3, KD, C = 1.0, 0.5, 0.5, 0.01


def symmetric_model(slip_force=0.3, x0=(1.0, -1.0), joint=None):
    """Equal masses and springs to ground, spring K3 and a joint between the masses.

    Mode 1 = [1, 1]/sqrt 2 does not stretch the joint (phi_1 = 0); mode 2 =
    [1, -1]/sqrt 2 has phi_2 = sqrt 2, k_2 = K1 + 2 K3, c_2 = C. Its modal
    friction element is a Jenkins element of stiffness KD phi_2^2 = 2 KD on
    ``y_2``, and the joint stretch amplitude is ``|x1 - x2|`` at release.
    """
    joint = joint or JenkinsJoint("J", stiffness=KD, slip_force=slip_force)
    structure = Structure(
        mass=np.eye(2),
        stiffness=[[K1 + K3, -K3], [-K3, K1 + K3]],
        damping=C * np.eye(2),
        joints=(joint,),
        connections=[[1.0, -1.0]],
    )
    return Model(structure, np.asarray(x0, dtype=float))


def mode_2_closed_form(b, criterion):
    """The criterion of mode 2 as a function of its B0* (derived by hand, see symmetric_model).

    ``r = k_2 / (k_d phi^2)``; friction damping ratio
    ``cbar_e / (2 omegabar) = cbar_e*(B) / (r + kbar_e*(B))``; total ratio
    adds ``c_2 / (2 omegabar)`` with ``omegabar^2 = k_2 + 2 KD kbar_e*``;
    first swing uses the instantaneous ``c_e*``, ``k_e*`` at ``B``.
    """
    k_2, k_joint = K1 + 2 * K3, 2 * KD
    r = k_2 / k_joint
    if criterion == "first-swing-damping-ratio":
        return jenkins.damping_star(b) / (r + jenkins.stiffness_star(b))
    share = jenkins.average_damping_star(b) / (r + jenkins.average_stiffness_star(b))
    if criterion == "friction-damping-ratio":
        return share
    omega = np.sqrt(k_2 + k_joint * jenkins.average_stiffness_star(b))
    return share + C / (2 * omega)


@pytest.mark.parametrize("criterion", RATIOS)
@pytest.mark.parametrize("x0", [(1.0, -1.0), (1.7, -0.3)], ids=["antisymmetric", "mixed"])
def test_mode_2_of_the_symmetric_system_is_the_closed_form_modal_sdf(criterion, x0):
    stretch = abs(x0[0] - x0[1])  # = |phi_2 y_20|: x0's mode-1 part does not stretch the joint
    grid = np.geomspace(1.0 + 1e-6, 1000.0, 200_001)
    values = mode_2_closed_form(grid, criterion)
    k = int(np.argmax(values))
    b_best = scipy_optimize.minimize_scalar(lambda b: -mode_2_closed_form(b, criterion),
                                            bounds=(grid[k - 1], grid[k + 1]), method="bounded",
                                            options={"xatol": 1e-12}).x
    result = optimize.optimize(symmetric_model(x0=x0), ["J"], criterion, mode=2)
    assert result.objective == pytest.approx(mode_2_closed_form(b_best, criterion), rel=1e-8)
    assert result.objective >= values.max() * (1 - 1e-10)
    assert result.slip_forces[0] == pytest.approx(KD * stretch / b_best, rel=1e-5)
    assert result.modes_after[1].b0_star["J"] == pytest.approx(b_best, rel=1e-5)
    assert result.b0_star["J"] == result.modes_after[1].b0_star["J"]
    # mode 1 is untouched: no friction damping, same frequency sqrt(K1)
    assert friction(result.modes_after)[0] == 0.0
    assert result.modes_after[0].omega == pytest.approx(np.sqrt(K1), rel=1e-12)


def test_mode_2_friction_optimum_is_not_point_b():
    # the damping ratio, not cbar_e*, is maximised: B0* > 3.1626 (NOTES.md §2)
    result = optimize.optimize(symmetric_model(), ["J"], "friction-damping-ratio", mode=2)
    assert result.b0_star["J"] > 3.5
    # the paper's cbar_e* of the same mode peaks at point B, generalised through the joints' stuck stiffness
    cbar = optimize.optimize(symmetric_model(), ["J"], "average-damping", mode=2)
    assert cbar.b0_star["J"] == pytest.approx(3.1626, rel=1e-4)


def test_single_dof_friction_ratio_equals_the_total_ratio_without_viscous_damping():
    # one mode, c = 0: the friction damping ratio is the total AA damping ratio of the SDF
    model = examples.single_dof(0.5, b0=5.0, damping=0.0)
    share = optimize.optimize(model, ["J1"], "friction-damping-ratio")
    total = optimize.optimize(model, "J1", "average-damping-ratio")
    assert share.slip_forces[0] == pytest.approx(total.slip_forces[0], rel=1e-5)
    assert share.objective == pytest.approx(total.objective, rel=1e-9)
    assert share.b0_star["J1"] == pytest.approx(4.57, abs=0.01)


# -- the paper's 2-DOF system -------------------------------------------------
def friction_zetas(slip_force, x0=PAPER_X0):
    model = examples.two_dof(slip_force, x0)
    return friction(AmplitudeAveraging(variant="physical").modes(model.structure, model.initial_displacement))


@pytest.fixture(scope="module")
def paper_mode_2():
    return optimize.optimize(examples.two_dof(0.1, PAPER_X0), ["J1"], "friction-damping-ratio", mode=2)


def test_paper_mode_2_optimum(paper_mode_2):
    result = paper_mode_2
    # the paper's Fig. 7 value for its (unstated) release; see the module docstring
    assert result.slip_forces[0] == pytest.approx(0.35, abs=0.01)
    # brute force through the modal AA itself
    forces = np.geomspace(0.1, 1.0, 41)
    scan = np.array([friction_zetas(f)[1] for f in forces])
    assert result.objective >= scan.max() * (1 - 1e-12)
    assert abs(np.log(forces[np.argmax(scan)] / result.slip_forces[0])) <= np.log(forces[1] / forces[0])
    # mode 2 damps more than at muN = 0.1; mode 1 stops slipping (B0* < 1): its friction damping is lost
    before = friction_zetas(0.1)
    assert friction(result.modes_before) == pytest.approx(before, rel=1e-12)
    assert friction(result.modes_after)[1] > 1.3 * before[1]
    assert before[0] > 0.0 and friction(result.modes_after)[0] == 0.0
    assert result.modes_before[0].b0_star["J1"] > 1.0 > result.modes_after[0].b0_star["J1"]
    assert result.modes_after[0].zeta < result.modes_before[0].zeta


def test_paper_mode_2_optimum_is_the_modal_sdf_formula(paper_mode_2):
    # at the optimum, mode 2's friction ratio is cbar*(B)/(k_2/(kd phi^2) + kbar*(B)) with its own shape
    model = paper_mode_2.model
    modes = AmplitudeAveraging(variant="physical").modes(model.structure, model.initial_displacement)
    u, phi = modes[1].shape, modes[1].participation["J1"]
    b = 0.25 * abs(phi * (u @ model.initial_displacement)) / paper_mode_2.slip_forces[0]
    r = (u @ model.structure.stiffness @ u) / (0.25 * phi**2)
    expected = jenkins.average_damping_star(b) / (r + jenkins.average_stiffness_star(b))
    assert paper_mode_2.objective == pytest.approx(expected, rel=1e-10)


def test_paper_optimum_scales_with_the_release():
    # Coulomb similarity: x0 -> 2 x0 and muN -> 2 muN leave every B0* and mode unchanged
    one = optimize.optimize(examples.two_dof(0.1, PAPER_X0), ["J1"], "friction-damping-ratio", mode=2)
    two = optimize.optimize(examples.two_dof(0.2, 2 * np.array(PAPER_X0)), ["J1"], "friction-damping-ratio", mode=2)
    assert two.slip_forces[0] == pytest.approx(2 * one.slip_forces[0], rel=1e-6)
    assert two.objective == pytest.approx(one.objective, rel=1e-9)


def test_paper_mode_1_optimum_detunes_mode_2():
    result = optimize.optimize(examples.two_dof(0.1, PAPER_X0), ["J1"], "friction-damping-ratio", mode=1)
    forces = np.geomspace(0.01, 0.3, 41)
    scan = np.array([friction_zetas(f)[0] for f in forces])
    assert result.objective >= scan.max() * (1 - 1e-12)
    assert 0.03 < result.slip_forces[0] < 0.08
    before, after = friction(result.modes_before), friction(result.modes_after)
    assert after[0] > before[0]
    # mode 2 is pushed far past its optimum (B0* ~ 3.3)
    assert result.modes_after[1].b0_star["J1"] > 15
    assert after[1] < 0.8 * before[1]


# -- weights ------------------------------------------------------------------
@pytest.mark.parametrize("mode", [1, 2])
def test_weight_on_one_mode_is_that_mode(mode):
    model = examples.two_dof(0.1, PAPER_X0)
    single = optimize.optimize(model, ["J1"], "friction-damping-ratio", mode=mode)
    weights = np.zeros(2)
    weights[mode - 1] = 3.0
    weighted = optimize.optimize(model, ["J1"], "friction-damping-ratio", weights=weights)
    assert weighted.slip_forces[0] == pytest.approx(single.slip_forces[0], rel=1e-6)
    assert weighted.objective == pytest.approx(3.0 * single.objective, rel=1e-10)
    assert weighted.mode is None and single.mode == mode
    assert weighted.bounds == single.bounds


def test_equal_weights_beat_both_single_mode_optima():
    model = examples.two_dof(0.1, PAPER_X0)
    both = optimize.optimize(model, ["J1"], "friction-damping-ratio", weights=[1.0, 1.0])
    for mode in (1, 2):
        other = optimize.optimize(model, ["J1"], "friction-damping-ratio", mode=mode)
        assert both.objective >= friction(other.modes_after).sum() - 1e-12
    assert both.objective == pytest.approx(friction(both.modes_after).sum(), rel=1e-12)


# -- several joints -----------------------------------------------------------
@pytest.fixture(scope="module")
def chain_two_joints():
    model = examples.chain()
    return model, optimize.optimize(model, ["J1", "J3"], "friction-damping-ratio", mode=1)


def test_two_joints_beat_each_joint_alone(chain_two_joints):
    model, both = chain_two_joints
    alone = [optimize.optimize(model, [name], "friction-damping-ratio", mode=1) for name in ("J1", "J3")]
    assert both.objective >= max(result.objective for result in alone) - 1e-12
    assert both.objective > 1.2 * max(result.objective for result in alone)
    for k, result in enumerate(alone):
        assert both.bounds[k] == pytest.approx(result.bounds[0])
    low, high = np.array(both.bounds).T
    assert np.all(both.slip_forces >= low) and np.all(both.slip_forces <= high)
    # the other joint keeps its slip force
    assert both.model.structure.joints[2].slip_force == model.structure.joints[2].slip_force


def test_two_joints_beat_a_brute_force_grid(chain_two_joints):
    model, both = chain_two_joints
    solver = AmplitudeAveraging(variant="physical")
    low, high = np.log(np.array(both.bounds)).T
    # the optimum is on a ridge: grid the part of the box around it, 11 x 11
    centre = np.log(both.slip_forces)
    g1, g2 = (np.linspace(max(low[k], centre[k] - 1.0), min(high[k], centre[k] + 1.0), 11) for k in (0, 1))
    best = 0.0
    for a in g1:
        for b in g2:
            structure = model.structure.with_joint("J1", model.structure.joints[0].with_slip_force(np.exp(a)))
            structure = structure.with_joint("J3", structure.joints[1].with_slip_force(np.exp(b)))
            mode = solver.modes(structure, model.initial_displacement)[0]
            best = max(best, mode.zeta - mode.viscous_zeta)
    assert both.objective >= best - 1e-12


def test_user_bounds_are_respected():
    model = examples.chain()
    bounds = [(0.1, 0.3), None]
    result = optimize.optimize(model, ["J1", "J3"], "friction-damping-ratio", mode=1, bounds=bounds)
    assert 0.1 <= result.slip_forces[0] <= 0.3
    assert result.bounds[0] == (0.1, 0.3)
    assert result.slip_forces[0] == pytest.approx(0.1, rel=1e-6)  # unconstrained optimum 0.08 is below


# -- results ------------------------------------------------------------------
def test_to_dict_is_json_and_summary_names_every_mode(paper_mode_2):
    payload = json.loads(json.dumps(paper_mode_2.to_dict()))
    for key in ("criterion", "joints", "slip_force", "normal_load", "mode", "objective", "modes"):
        assert key in payload
    assert payload["normal_load"] == {"J1": None} and payload["mode"] == 2
    assert payload["slip_force"]["J1"] == pytest.approx(paper_mode_2.slip_forces[0])
    assert len(payload["modes"]) == 2
    assert payload["modes"][1]["friction_zeta_after"] == pytest.approx(paper_mode_2.objective)
    expected = {"zeta_before", "zeta_after", "friction_zeta_before", "friction_zeta_after", "B0_star"}
    assert set(payload["modes"][0]) >= expected
    text = paper_mode_2.summary()
    assert "mode 1: zeta" in text and "mode 2: zeta" in text and "%" in text


def test_normal_load_is_reported():
    joint = JenkinsJoint.from_normal_load("J", stiffness=KD, friction_coefficient=0.2, normal_load=1.5)
    result = optimize.optimize(symmetric_model(joint=joint), ["J"], "friction-damping-ratio", mode=2)
    assert result.normal_loads[0] == pytest.approx(result.slip_forces[0] / 0.2)
    assert result.to_dict()["normal_load"]["J"] == pytest.approx(result.slip_forces[0] / 0.2)


# -- verification by exact integration ----------------------------------------
def test_exact_mode_2_optimum_is_near_the_predicted_one(paper_mode_2):
    """The exact sweep confirms the AA optimum of mode 2 (paper: "confirmed by Runge-Kutta simulations").

    Stated factor 1.5 on the slip force: on the exact *modal SDF* of mode 2
    (shape frozen at the optimum, no other mode) the exact optimum is at
    0.75 x the AA one, an intrinsic bias of Amplitude Averaging for this
    ``k_2 / (k_d phi^2) ~ 7.5``, and in the 2-DOF response the coupling with
    mode 1 makes the measured curve jitter by a few percent, which moves the
    sweep maximum of its flat peak by about 15% either way. What matters for
    design is that the peak is flat: the AA optimum loses under 10% of the
    best measured damping.
    """
    model = examples.two_dof(0.1, PAPER_X0)
    forces = paper_mode_2.slip_forces[0] * np.geomspace(0.4, 2.5, 9)
    sweep = optimize.verify(model, "J1", forces, 200.0, "friction-damping-ratio", mode=2)
    assert sweep.best_predicted == pytest.approx(paper_mode_2.slip_forces[0], rel=0.05)
    assert abs(np.log(sweep.best_measured / sweep.best_predicted)) < np.log(1.5)
    at_aa_optimum = sweep.measured[np.argmin(np.abs(np.log(forces / paper_mode_2.slip_forces[0])))]
    assert at_aa_optimum >= 0.9 * sweep.measured.max()
    # measured and predicted friction damping ratios agree to 20% over the sweep (B0* from 8 to 1.3)
    assert sweep.measured == pytest.approx(sweep.predicted, rel=0.2)
    assert np.all(sweep.amplitude_range[:, 1] < sweep.amplitude_range[:, 0])


def test_exact_mode_1_damping_is_below_the_aa_prediction():
    """Paper: "the AA estimates are not conservative in the lowest mode when both modes are actively slipping".

    With ``x0 = (0, 4)`` mode 2 dominates the joint's stretch (``|phi_2 y_20| ~ 4.6``
    against ``|phi_1 y_10| ~ 0.6``), so the slider follows mode 2 and mode 1 does
    not see the independent modal friction element the AA assumes: near its
    AA optimum (``muN ~ 0.05``) mode 1's exact friction damping ratio is about
    half the predicted one, and the exact sweep's optimum lies higher (~0.09).
    """
    model = examples.two_dof(0.1, PAPER_X0)
    sweep = optimize.verify(model, "J1", [0.04, 0.05, 0.0625], 500.0, "friction-damping-ratio", mode=1)
    assert np.all(sweep.measured < 0.7 * sweep.predicted)
    assert np.all(sweep.measured > 0.0)


def test_exact_modal_sdf_is_measured_like_the_single_dof_sweep():
    # the symmetric system's mode 2 is an exact SDF (mode 1 does not couple): the multi-DOF measure there
    # must equal the single-DOF measure of the same SDF, predicted and measured alike
    model = symmetric_model(x0=(1.0, -1.0))
    forces = np.array([0.15, 0.25, 0.4])
    k_2 = K1 + 2 * K3
    # the modal SDF in physical form: y2 = (x1 - x2)/sqrt 2, joint across it with factor sqrt 2
    sdf = Model(Structure(mass=[[1.0]], stiffness=[[k_2]], damping=[[C]],
                          joints=(JenkinsJoint("J", stiffness=KD, slip_force=0.3),), connections=[[np.sqrt(2.0)]]),
                [np.sqrt(2.0)])
    for criterion in ("friction-damping-ratio", "average-damping-ratio", "average-damping"):
        modal = optimize.verify(model, "J", forces, 150.0, criterion, mode=2)
        single = optimize.verify(sdf, "J", forces, 150.0, criterion)
        assert modal.predicted == pytest.approx(single.predicted, rel=1e-9)
        assert modal.measured == pytest.approx(single.measured, rel=1e-7)
        assert modal.b0_star == pytest.approx(single.b0_star, rel=1e-12)


# -- bad input ----------------------------------------------------------------
@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"joints": ["J9"]}, "joints"),
        ({"joints": []}, "joints"),
        ({"joints": ["J1", "J1"]}, "joints"),
        ({"mode": 3}, "mode"),
        ({"mode": 0}, "mode"),
        ({"weights": [1.0, -0.5]}, "weights"),
        ({"weights": [1.0]}, "weights"),
        ({"weights": [0.0, 0.0]}, "weights"),
        ({"bounds": (0.5, 0.1)}, "bounds"),
        ({"bounds": [(0.1, 0.5), (0.1, 0.5)]}, "bounds"),
        ({"bounds": (-0.1, 0.5)}, r"bounds\[0\]\[0\]"),
        ({"criterion": "fastest"}, "criterion"),
        ({"criterion": "range"}, "amplitude_range"),
        ({"method": "exact"}, "variant"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    args = {"joints": ["J1"], "mode": 2}
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        optimize.optimize(examples.two_dof(0.1, PAPER_X0), **args)


def test_a_joint_the_target_mode_does_not_stretch_is_refused():
    with pytest.raises(ValueError, match="`joints`.*not stretched"):
        optimize.optimize(symmetric_model(), ["J"], mode=1)


def test_mode_must_be_an_integer():
    with pytest.raises(TypeError, match="mode"):
        optimize.optimize(examples.two_dof(0.1, PAPER_X0), ["J1"], mode=1.0)


def test_verify_bad_input():
    model = examples.two_dof(0.1, PAPER_X0)
    with pytest.raises(ValueError, match="slip_forces"):
        optimize.verify(model, "J1", [0.3, 0.2, 0.4], 10.0, mode=2)
    with pytest.raises(ValueError, match="slip_forces"):
        optimize.verify(model, "J1", 2, 10.0, mode=2)
    with pytest.raises(ValueError, match="mode"):
        optimize.verify(model, "J1", [0.1, 0.2, 0.4], 10.0, mode=5)
    with pytest.raises(ValueError, match="`joint`: unknown joint 'J2'"):
        optimize.verify(model, "J2", [0.1, 0.2, 0.4], 10.0, mode=2)


def test_shared_factor_on_one_joint_equals_the_single_joint_search():
    from jointdyn import examples, optimize

    model = examples.two_dof(0.1, (0.0, 4.0))
    alone = optimize.optimize(model, ["J1"], "friction-damping-ratio", mode=2)
    shared = optimize.optimize(model, [["J1"]], "friction-damping-ratio", mode=2)
    assert shared.slip_forces[0] == pytest.approx(alone.slip_forces[0], rel=1e-6)


def test_shared_factor_keeps_ratios_and_is_no_better_than_free_joints():
    from jointdyn import examples, optimize

    model = examples.chain()
    free = optimize.optimize(model, ["J1", "J3"], "friction-damping-ratio", mode=1)
    shared = optimize.optimize(model, [["J1", "J3"]], "friction-damping-ratio", mode=1)
    ratio = shared.slip_forces / shared.slip_forces_before
    assert ratio[0] == pytest.approx(ratio[1], rel=1e-12)
    assert shared.groups == (("J1", "J3"),) and free.groups == (("J1",), ("J3",))
    assert shared.objective <= free.objective * (1 + 1e-9)
