"""The swing map against closed forms, limits, energy balance and the exact integrator."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from jointdyn import decay, examples
from jointdyn.compare import compare
from jointdyn.estimate import SwingMap, estimate
from jointdyn.estimate._oscillator import Phase
from jointdyn.estimate._sdf_map import SdfMap
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.modes import default_t_end, lowest_stuck_period
from jointdyn.results import Extrema
from jointdyn.simulate import simulate
from jointdyn.structure import Model, Structure


def ground_chain(n, joints_at, joint_stiffness, slip_force, damping, x0):
    """Fixed-free chain of unit masses and unit springs, Jenkins joints from masses to ground."""
    return examples.ground_chain(n, joints_at, joint_stiffness, slip_force, damping, x0)


def linear_extrema(stiffness, damping, x0, t_end):
    """Closed-form extrema of x'' + c x' + k x = 0 (unit mass) released from rest at x0."""
    omega_d = math.sqrt(stiffness - damping**2 / 4)
    k = np.arange(1, int(t_end * omega_d / math.pi) + 1)
    t = k * math.pi / omega_d
    return t, x0 * (-1.0) ** k * np.exp(-0.5 * damping * t)


# -- the closed-form phase ------------------------------------------------------------------
def test_phase_matches_an_ode_solver_in_every_damping_regime():
    rng = np.random.default_rng(7)
    for case in range(60):
        mass = rng.uniform(0.5, 2.0)
        stiffness = [rng.uniform(0.2, 3.0), 0.0, rng.uniform(0.2, 3.0)][case % 3]
        critical = 2.0 * math.sqrt(mass * stiffness)
        damping = [rng.uniform(0.0, 0.2), rng.uniform(0.0, 0.3), critical * rng.choice([0.5, 1.0 + 1e-7, 2.0])][case % 3]
        force, x0, v0 = rng.normal(size=3)
        phase = Phase(mass, damping, stiffness, force, x0, v0)
        solution = solve_ivp(lambda t, y: [y[1], (force - damping * y[1] - stiffness * y[0]) / mass], [0, 5],
                             [x0, v0], rtol=1e-12, atol=1e-13, dense_output=True)
        for t in (0.3, 2.0, 4.9):
            np.testing.assert_allclose(phase.state(t), solution.sol(t), atol=1e-9)
        turn = phase.turning_time()
        if math.isfinite(turn) and turn < 5:
            assert abs(phase.state(turn)[1]) < 1e-10
            inside = np.linspace(0, turn, 40)[1:-1]
            velocity = np.array([phase.state(t)[1] for t in inside])
            assert np.all(velocity > 0) or np.all(velocity < 0)  # the first zero
            target = x0 + 0.4 * (phase.state(turn)[0] - x0)
            assert phase.state(phase.crossing_time(target, turn))[0] == pytest.approx(target, abs=1e-12)
            loss = damping * quad(lambda t: phase.state(t)[1] ** 2, 0, turn, epsabs=1e-14, epsrel=1e-12)[0]
            assert phase.viscous_loss(turn) == pytest.approx(loss, rel=1e-9, abs=1e-13)


# -- single DOF: exact ---------------------------------------------------------------------
@pytest.mark.parametrize("eps", [0.1, 0.5, 0.8, 1.0])
@pytest.mark.parametrize("b0_star", [0.6, 1.5, 3.0, 12.0])
def test_undamped_single_dof_map_is_the_exact_response(eps, b0_star):
    model = examples.single_dof(eps, b0=b0_star, damping=0.0)
    t_end = 40.0
    exact = simulate(model, t_end)
    mapped = estimate(model, t_end, method="swing-map")
    ref, got = exact.extrema[0], mapped.extrema[0]
    assert len(got) == len(ref)
    np.testing.assert_allclose(got.values, ref.values, rtol=0, atol=1e-10 * b0_star)
    np.testing.assert_allclose(got.times, ref.times, rtol=0, atol=1e-10 * t_end)


def test_damped_single_dof_grid_agrees_with_exact_to_round_off():
    """eps 0.1-0.9, B0* 1.5-12, c = 0.02: every extremum, the rest position and t50 / t20."""
    for eps in (0.1, 0.3, 0.6, 0.9):
        for b0_star in (1.5, 4.0, 12.0):
            model = examples.single_dof(eps, b0=b0_star)
            t_end = default_t_end(model.structure)
            exact = simulate(model, t_end)
            mapped = estimate(model, t_end, method="swing-map")
            ref, got = exact.extrema[0], mapped.extrema[0]
            n = min(len(ref), len(got))
            assert n >= len(ref) - 1
            np.testing.assert_allclose(got.values[:n], ref.values[:n], atol=1e-10 * b0_star)
            if exact.rest_position is not None:
                assert mapped.rest_position[0] == pytest.approx(exact.rest_position[0], abs=1e-10 * b0_star)
            rest = 0.0 if mapped.rest_position is None else float(mapped.rest_position[0])
            a = decay.designer_measures(got, b0_star, rest, mapped.lock_in_time)
            b = decay.designer_measures(ref, b0_star, rest)
            assert (a.t50, a.t20) == pytest.approx((b.t50, b.t20), rel=1e-9)


def test_several_elements_and_connection_factors_take_the_general_path_exactly():
    joints = (JenkinsJoint("J1", 0.4, 0.3), JenkinsJoint("J2", 0.9, 0.5))
    structure = Structure([[1.3]], [[0.35]], [[0.03]], joints, np.array([[1.0], [-0.7]]))
    model = Model(structure, [4.2])
    exact = simulate(model, 60.0)
    mapped = estimate(model, 60.0, method="swing-map")
    np.testing.assert_allclose(mapped.extrema[0].values, exact.extrema[0].values, atol=1e-10 * 4.2)
    np.testing.assert_allclose(mapped.rest_position, exact.rest_position, atol=1e-10)


def test_fast_and_general_single_element_paths_agree():
    model = examples.single_dof(0.4, b0=7.0)
    s = model.structure
    kwargs = (1.0, 0.6, 0.02, [1.0], [0.4], [0.4], [0])
    fast = SdfMap(*kwargs).run(7.0, 80.0, 1000)
    general = SdfMap(*kwargs)
    general._fast_path = lambda: False
    slow = general.run(7.0, 80.0, 1000)
    np.testing.assert_allclose(fast["values"], slow["values"], atol=1e-12)
    np.testing.assert_allclose([w[4] for w in fast["swings"]], [w[4] for w in slow["swings"]], rtol=1e-9, atol=1e-14)
    assert s.n_dof == 1


def test_energy_balance_per_swing_and_against_the_exact_account():
    """Stored energy lost in each half-swing = friction + viscous (closed form), and their sums equal the
    exact integrator's account up to the same turning point."""
    joints = (JenkinsJoint("J1", 0.5, 0.4), JenkinsJoint("J2", 1.5, 0.3))  # two elements: the general path
    structure = Structure([[1.0]], [[0.5]], [[0.04]], joints, np.array([[1.0], [1.0]]))
    model = Model(structure, [6.0])
    sdf = SdfMap(1.0, 0.5, 0.04, [1.0, 1.0], [0.5, 1.5], [0.4, 0.3], [0, 1])
    out = sdf.run(6.0, 200.0, 1000)
    sliders, x = sdf.release(6.0), 6.0
    slipping = [swing for swing in out["swings"] if swing[2] > 0]
    assert len(slipping) >= 3
    for swing, t_next, x_next in zip(slipping, out["times"], out["values"]):
        step = sdf.half_swing(x, sliders)
        lost = sdf.energy(x, sliders) - sdf.energy(x_next, step[2])
        assert lost == pytest.approx(swing[3] + swing[4], rel=1e-10)
        x, sliders = x_next, step[2]
    t_k = out["times"][len(slipping) - 1]
    account = simulate(model, t_k).energy
    assert sum(s[3] for s in slipping) == pytest.approx(account.friction, rel=1e-9)
    assert sum(s[4] for s in slipping) == pytest.approx(account.viscous, rel=1e-9)


def test_single_dof_limits_stuck_and_free():
    t_end = 60.0
    stuck = estimate(examples.single_dof(0.5, b0=5.0, slip_force=1e9), t_end, method="swing-map")
    t, x = linear_extrema(1.0, 0.02, 5.0, t_end)
    np.testing.assert_allclose(stuck.extrema[0].times, t, rtol=1e-12)
    np.testing.assert_allclose(stuck.extrema[0].values, x, rtol=1e-12)
    assert stuck.lock_in_time == 0.0 and stuck.rest_position[0] == 0.0 and stuck.route == "single-dof"
    free = estimate(examples.single_dof(0.5, b0=5.0, slip_force=1e-9), 40.0, method="swing-map")
    t, x = linear_extrema(0.5, 0.02, 5.0, 40.0)
    np.testing.assert_allclose(free.extrema[0].times, t, rtol=1e-7)
    np.testing.assert_allclose(free.extrema[0].values, x, rtol=1e-7, atol=1e-7)


def test_lock_in_rest_position_is_the_offset_of_the_frozen_slider():
    """eps = 0.8, B0* = 3: the issue's case; the rest offset is kd y / (k + kd) with the final slider."""
    model = examples.single_dof(0.8, b0=3.0)
    result = estimate(model, method="swing-map")
    exact = simulate(model, result.t_end)
    assert result.rest_position[0] == pytest.approx(exact.rest_position[0], abs=1e-12)
    assert result.rest_position[0] / 3.0 == pytest.approx(0.255, abs=0.005)  # "comes to rest 0.26 x0 off zero"
    first = decay.designer_measures(result.extrema[0], 3.0, float(result.rest_position[0])).first_swing
    assert first / 3.0 == pytest.approx(0.51, abs=0.005)  # "falls to 0.51 x0 in the first half-swing"
    slips = [event.time for event in exact.events if event.kind == "slip"]
    assert result.swings[-1].slipping == 0 and result.lock_in_time >= max(slips)
    assert result.lock_in_time <= result.swings[-1].time


# -- several DOF -----------------------------------------------------------------------------
def test_decoupled_two_dof_map_is_the_single_dof_map():
    """A jointed DOF and an unexcited free DOF: the pushover path of the mode is the single-DOF path."""
    joint = JenkinsJoint("J1", 0.6, 0.6)
    structure = Structure(np.diag([2.0, 1.0]), np.diag([0.8, 3.0]), np.diag([0.05, 0.01]), (joint,),
                          np.array([[1.0, 0.0]]))
    model = Model(structure, [4.0, 0.0])
    t_end = 80.0
    result = estimate(model, t_end, method=SwingMap(energy_correction=False))
    exact = simulate(model, t_end)
    assert result.route == "map"
    mode = int(np.argmax([abs(m.shape[0]) for m in result.modes]))
    scale = float(result.modes[mode].shape[0])  # y = u^T M x = x1 / u_1
    mapped = result.extrema[mode].values * scale
    np.testing.assert_allclose(mapped[: len(exact.extrema[0])], exact.extrema[0].values, atol=1e-10)
    np.testing.assert_allclose(result.rest_position, exact.rest_position, atol=1e-10)


def test_pushover_half_swing_is_an_equilibrium_path_with_its_work_energy_balance():
    """c = 0, a 4-DOF chain with three joints to ground: each quasi-static half-swing of mode 1 ends on the path
    K x + B^T f = lambda M u + r_perp (r_perp held from the release), with every joint force within its slip
    force, and the work of r_perp equals the stored energy gained plus the friction work (the turning point is
    the work-energy balance integral lambda dq = 0)."""
    import scipy.linalg

    from jointdyn.estimate._pushover import ModePushover

    model = ground_chain(4, (0, 1, 3), 0.6, 0.25, 0.0, [1.0, 1.8, 2.4, 2.9])
    structure = model.structure
    elements = structure.joint_elements()
    b, kd, slip = elements.connections, elements.stiffness, elements.slip_force
    k_stuck = structure.stuck_stiffness()
    values, shapes = scipy.linalg.eigh(k_stuck, structure.mass)
    u = shapes[:, 0]
    push = ModePushover(structure, elements, u, values[0], np.linalg.solve(k_stuck, b.T))
    sliders = structure.release_sliders(model.initial_displacement)
    state = push.start(model.initial_displacement, np.asarray(sliders, dtype=float).copy())

    def internal(x, y):
        f = kd * (b @ x - y)
        return structure.stiffness @ x + b.T @ f, f

    def stored(x, y):
        f = kd * (b @ x - y)
        return 0.5 * x @ structure.stiffness @ x + 0.5 * np.sum(f**2 / kd)

    x, y = model.initial_displacement.copy(), state["y"].copy()
    r0, _ = internal(x, y)
    r_perp = r0 - float(u @ r0) * (structure.mass @ u)
    slipping_swings = 0
    for _ in range(6):
        swing = push.half_swing(state)
        if swing is None:
            break
        x_end, y_end = push.displacement(state), state["y"].copy()
        r, f = internal(x_end, y_end)
        np.testing.assert_allclose(r - state["lam"] * (structure.mass @ u), r_perp, atol=1e-10)
        assert np.all(np.abs(f) <= slip * (1 + 1e-9))
        friction = float(np.sum(slip * np.abs(y_end - y)))
        assert swing[2] == pytest.approx(friction, rel=1e-9, abs=1e-12)
        assert r_perp @ (x_end - x) == pytest.approx(stored(x_end, y_end) - stored(x, y) + friction, abs=1e-10)
        slipping_swings += swing[1] > 0
        x, y = x_end, y_end
    assert slipping_swings >= 2


def test_huge_slip_force_on_a_chain_is_the_stuck_structure():
    model = ground_chain(5, (0, 2), 0.5, 1e9, 0.01, [0.5, 1.0, 1.4, 1.7, 2.0])
    result = estimate(model, 60.0, method=SwingMap(dofs=["x5"]))
    assert result.route == "stuck" and result.lock_in_time == 0.0
    exact = simulate(model, 60.0, modes=np.column_stack([m.shape for m in result.modes]))
    for got, ref in zip(result.extrema, exact.modal_extrema):
        n = min(len(got), len(ref))
        np.testing.assert_allclose(got.values[:n], ref.values[:n], atol=1e-8)
    tip, ref = result.dof_extrema[4], exact.extrema[4]  # a multi-frequency DOF: sampled and refined
    assert len(tip) == len(ref)
    np.testing.assert_allclose(tip.times, ref.times, atol=1e-9)
    np.testing.assert_allclose(tip.values, ref.values, atol=1e-9)
    assert result.dof_extrema[0] is None and set(result.to_dict()["extrema"]) == {"x5"}


def test_tiny_slip_force_on_several_dof_is_the_free_structure():
    """Two DOF with a joint to ground each and a release in one of them (stuck and free modes coincide):
    as the slip force goes to 0 the map tends to the free oscillation of that DOF."""
    joints = (JenkinsJoint("J1", 0.7, 1e-9), JenkinsJoint("J2", 0.4, 1e-9))
    structure = Structure(np.diag([1.5, 1.0]), np.diag([0.9, 2.5]), np.diag([0.03, 0.02]), joints, np.eye(2))
    result = estimate(Model(structure, [3.0, 0.0]), 40.0, method="swing-map")
    mode = int(np.argmax([abs(m.shape[0]) for m in result.modes]))
    x1 = result.extrema[mode].values * result.modes[mode].shape[0]  # y = u^T M x = x1 / u_1
    t, x = linear_extrema(0.9 / 1.5, 0.03 / 1.5, 3.0, 40.0)
    np.testing.assert_allclose(result.extrema[mode].times[: len(t)], t, rtol=1e-6)
    np.testing.assert_allclose(x1[: len(t)], x, atol=1e-6)


def test_chain_agrees_with_exact_within_the_targets():
    """A chain with joints to ground, slipping at release, not used to develop the map."""
    model = ground_chain(8, (0, 2, 4, 6), 0.4, 0.15, 0.01, 3.0 * np.arange(1, 9) / 8)
    comparison = compare(model, methods=("swing-map",), dofs=[])
    result = comparison.results["swing-map"]
    assert result.route == "map"
    row = next(r for r in comparison.rows if r.method == "swing-map" and r.label == "mode 1")
    assert row.envelope_error <= 0.05
    assert abs(row.t50_error) <= 0.10 and abs(row.t20_error) <= 0.10
    assert row.rest_error <= 0.05 and row.plateau_error <= 0.05


def test_dynamic_slip_after_a_release_below_the_slip_force_is_detected():
    """No joint slips at release; modes adding up make one slip: the reference route runs and agrees with exact."""
    base = ground_chain(6, (1, 3, 5), 0.5, 0.2, 0.01, np.zeros(6))
    load = np.zeros(6)
    load[2] = 1.0
    x = np.linalg.solve(base.structure.stuck_stiffness(), load)
    forces = 0.5 * (base.structure.connections @ x)
    model = dataclasses.replace(base, initial_displacement=x * 0.95 * 0.2 / np.max(np.abs(forces)))
    assert np.all(np.abs(model.structure.release_sliders(model.initial_displacement)) == 0.0)
    t_end = 20 * lowest_stuck_period(model.structure)
    result = estimate(model, t_end, method="swing-map")
    assert result.route == "reference" and "dynamic slip" in result.route_reason
    exact = simulate(model, t_end, modes=np.column_stack([m.shape for m in result.modes[:2]]))
    assert any(event.kind == "slip" for event in exact.events)
    np.testing.assert_allclose(result.extrema[0].values[:12], exact.modal_extrema[0].values[:12], atol=1e-8)
    with pytest.warns(UserWarning, match="dynamic slip"):
        forced = estimate(model, t_end, method=SwingMap(route="map"))
    assert forced.route == "map"  # forced, with the warning: the quasi-static map has no multi-mode slip


def test_truss_lock_in_and_offset_against_stuck_modal():
    from jointdyn.truss import MemberSelection, TrussSpec, build_truss

    spec = TrussSpec(n_bays=3, jointed=MemberSelection(("longeron",), (0, 2)), tip_load=(700.0, 0.0))
    model = build_truss(spec).model
    t_end = 6 * lowest_stuck_period(model.structure)
    comparison = compare(model, t_end, methods=(SwingMap(n_modes=2, route="map"),), reference="stuck-modal", dofs=[])
    result = comparison.results["swing-map (map)"]  # a forced route is the result's variant
    assert result.route == "map" and result.lock_in_time is not None
    row = next(r for r in comparison.rows if r.method == "swing-map (map)" and r.label == "mode 1")
    assert row.rest_error <= 0.05 and row.plateau_error <= 0.05 and row.envelope_error <= 0.05
    reference = comparison.results["stuck-modal"]
    assert result.lock_in_time == pytest.approx(max(e.time for e in reference.events), rel=0.5)


# -- results and input -------------------------------------------------------------------------
def test_json_has_the_keys_of_the_issue():
    single = estimate(examples.single_dof(0.7, b0=4.0), 30.0, method="swing-map").to_dict()
    assert {"method", "extrema", "rest_position", "lock_in_time", "swings", "wall_time_s"} <= set(single)
    assert set(single["extrema"]) == {"x1"} and all(t > 0 for t, _ in single["extrema"]["x1"])
    assert set(single["swings"][0]) == {"t", "amplitude", "slipping"}
    two = estimate(examples.two_dof(0.1, (1.0, -1.0)), 120.0, method=SwingMap(dofs=["x2"])).to_dict()
    assert set(two["extrema"]) == {"x2"} and set(two["modal_extrema"]) == {"mode 1", "mode 2"}
    assert set(two["rest_position"]) == {"x1", "x2"}


def test_bad_options_and_inputs_are_refused_naming_the_argument():
    with pytest.raises(ValueError, match="`route`"):
        SwingMap(route="fast")
    with pytest.raises(ValueError, match="`energy_share`"):
        SwingMap(energy_share=2.0)
    with pytest.raises(ValueError, match="`n_modes`"):
        SwingMap(n_modes=0)
    with pytest.raises(TypeError, match="`energy_correction`"):
        SwingMap(energy_correction="yes")
    with pytest.raises(TypeError, match="`dofs`"):
        SwingMap(dofs=3)
    with pytest.raises(ValueError, match="`max_swings`"):
        SwingMap(max_swings=0)
    with pytest.raises(ValueError, match="`dofs`: no DOF named 'nope'"):
        estimate(examples.two_dof(), 10.0, method=SwingMap(dofs=["nope"]))
    with pytest.raises(ValueError, match="`dofs`: DOF index 5"):
        estimate(examples.two_dof(), 10.0, method=SwingMap(dofs=[5]))
    free = Structure(np.eye(2), np.zeros((2, 2)), np.zeros((2, 2)), (JenkinsJoint("J1", 1.0, 1.0),),
                     np.array([[1.0, -1.0]]))
    with pytest.raises(ValueError, match="positive definite"):
        estimate(Model(free, [1.0, 0.0]), 10.0, method="swing-map")


def test_designer_measures_of_a_linear_decay_are_its_envelope():
    sigma, omega_d, rest, a0 = 0.03, 1.1, 0.4, 2.0
    k = np.arange(1, 200)
    t = k * math.pi / omega_d
    extrema = Extrema(t, rest + a0 * (-1.0) ** k * np.exp(-sigma * t))
    measures = decay.designer_measures(extrema, rest + a0, rest, lock_in_time=0.0)
    assert measures.t50 == pytest.approx(math.log(2.0) / sigma, rel=1e-12)
    assert measures.t20 == pytest.approx(math.log(5.0) / sigma, rel=1e-12)
    assert measures.plateau == pytest.approx(a0 * math.exp(-sigma * t[0]), rel=1e-12)
    assert measures.first_swing == pytest.approx(0.5 * a0 * (1 + math.exp(-sigma * t[0])), rel=1e-12)


def test_plot_draws_the_envelope_about_the_rest_position():
    """eps = 0.8, B0* = 3 comes to rest 0.26 x0 off zero: the envelope's two lines are symmetric about it."""
    import matplotlib

    matplotlib.use("Agg")
    model = examples.single_dof(0.8, b0=3.0)
    result = estimate(model, 60.0, method="swing-map")
    rest = float(result.rest_position[0])
    assert abs(rest) > 0.5  # a visible offset, so a plot about zero would fail below
    ax = result.plot()
    upper, lower = (line.get_ydata() for line in ax.lines[:2])
    np.testing.assert_allclose(0.5 * (upper + lower), rest, atol=1e-12)
    np.testing.assert_allclose(0.5 * (upper - lower), result.envelope[0], atol=1e-12)
    assert upper[0] == pytest.approx(3.0, abs=1e-12)  # the envelope about the rest starts at the release
    marked = [line for line in ax.lines if np.allclose(line.get_ydata(), rest) and len(line.get_ydata()) == 2]
    assert marked, "the rest position is marked by a horizontal line"
    extrema = next(line for line in ax.lines if line.get_marker() == "o")
    np.testing.assert_allclose(extrema.get_ydata(), result.extrema[0].values)
