"""Modal Amplitude Averaging (estimate/modal.py, estimate/amplitude_averaging.py).

References are independent of the code under test: scipy eigenproblems of
matrices assembled here, the paper's nondimensional ``kbar_e*`` and the
closed-form Jenkins means, and the single-DOF Amplitude Averaging.
"""

import numpy as np
import pytest
from scipy import integrate, linalg

from jointdyn.estimate import (
    METHODS,
    AmplitudeAveraging,
    ModalIterationError,
    estimate,
    linearize,
    modal_response,
    reconstruct,
)
from jointdyn.results import LinearizedMode
from jointdyn.joints import jenkins
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

VARIANTS = ("appendix", "physical")


# -- structures -------------------------------------------------------------
def paper_structure(slip_force=0.1):
    """Fig. 5/6: m1 = m2 = 1, k1 = k3 = 1, k2 = 2, c1 = c2 = 0.01, kd = 0.25, muN = 0.1."""
    k1, k2, k3 = 1.0, 2.0, 1.0
    return Structure(
        mass=np.eye(2),
        stiffness=[[k1 + k3, -k3], [-k3, k2 + k3]],
        damping=0.01 * np.eye(2),
        joints=(JenkinsJoint("joint", stiffness=0.25, slip_force=slip_force),),
        connections=[[1.0, -1.0]],
    )


def chain_structure(scale=1.0, lumped=True):
    """5 masses in a chain to ground; joints across 1-2, 3-4 and from 5 to ground.

    `scale` multiplies every slip force. ``lumped=False`` gives a non-diagonal
    (consistent-like) mass matrix.
    """
    masses = np.array([1.0, 1.5, 0.8, 1.2, 1.0])
    springs = np.array([3.0, 2.0, 2.5, 1.5, 2.0])  # ground-1, 1-2, 2-3, 3-4, 4-5
    n = 5
    stiffness = np.zeros((n, n))
    stiffness[0, 0] += springs[0]
    for e in range(1, n):
        i, j = e - 1, e
        stiffness[np.ix_([i, j], [i, j])] += springs[e] * np.array([[1.0, -1.0], [-1.0, 1.0]])
    mass = np.diag(masses)
    if not lumped:
        for i in range(n - 1):
            mass[np.ix_([i, i + 1], [i, i + 1])] += 0.1 * np.array([[1.0, 0.5], [0.5, 1.0]])
    damping = 0.01 * mass + 0.002 * stiffness
    connections = np.zeros((3, n))
    connections[0, [0, 1]] = [1.0, -1.0]
    connections[1, [2, 3]] = [1.0, -1.0]
    connections[2, 4] = 1.0
    joints = (
        JenkinsJoint("a", stiffness=0.8, slip_force=0.05 * scale),
        JenkinsJoint("b", stiffness=0.5, slip_force=0.08 * scale),
        JenkinsJoint("c", stiffness=1.2, slip_force=0.1 * scale),
    )
    return Structure(mass=mass, stiffness=stiffness, damping=damping, joints=joints, connections=connections)


CHAIN_X0 = np.array([0.6, -0.4, 0.5, -0.3, 0.8])


def reference_modes(stiffness, mass):
    """Eigenpairs from scipy with this test's own normalisation (no sign choice)."""
    values, shapes = linalg.eigh(stiffness, mass)
    return values, shapes


def assert_same_shapes(actual_modes, expected_shapes, atol):
    """Shapes equal up to sign (the sign rule is tested separately)."""
    for mode, expected in zip(actual_modes, expected_shapes.T):
        sign = np.sign(mode.shape @ expected)
        np.testing.assert_allclose(mode.shape, sign * expected, atol=atol, rtol=0)


def stuck_matrix(structure):
    b = structure.connections
    kd = np.array([joint.stiffness for joint in structure.joints])
    return structure.stiffness + b.T @ np.diag(kd) @ b


# -- n_dof = 1 reduces to the single-DOF AA ----------------------------------
SDF_CASES = {
    "one joint": (
        Structure.single_dof(mass=2.0, stiffness=1.5, damping=0.03, joint=JenkinsJoint("j", 0.8, 0.2)),
        1.3,
    ),
    "two joints with factors": (
        Structure(
            mass=[[2.0]],
            stiffness=[[1.5]],
            damping=[[0.03]],
            joints=(JenkinsJoint("p", 0.8, 0.2), JenkinsJoint("q", 0.6, 0.05)),
            connections=[[1.0], [-0.5]],
        ),
        -1.7,
    ),
}


def with_idle_oscillator(structure):
    """`structure` and, uncoupled from it, a jointless oscillator of another frequency: two DOFs."""
    mass = np.diag([structure.mass[0, 0], 0.7])
    stiffness = np.diag([structure.stiffness[0, 0], 9.1])
    damping = np.diag([structure.damping[0, 0], 0.05])
    connections = np.column_stack([structure.connections[:, 0], np.zeros(structure.n_joints)])
    return Structure(mass=mass, stiffness=stiffness, damping=damping, joints=structure.joints, connections=connections)


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("case", sorted(SDF_CASES))
@pytest.mark.parametrize("frequency", ["averaged", "instantaneous"])
def test_single_dof_is_the_one_mode_case(variant, case, frequency):
    # the mode of a single-DOF structure is the single-DOF AA system, and a multi-DOF structure whose first
    # DOF is that system, uncoupled from the rest, predicts that DOF's mode exactly as the single-DOF estimate
    structure, x0 = SDF_CASES[case]
    mass = structure.mass[0, 0]
    t_end = 60.0
    # "instantaneous" integrates with scipy.integrate.quad's default epsrel (1.5e-8)
    rtol = 1e-12 if frequency == "averaged" else 1e-7
    reference = linearize(structure, abs(x0), frequency=frequency)
    reference_estimate = AmplitudeAveraging(frequency=frequency).estimate(Model(structure, [x0]), t_end)
    assert reference_estimate.modes is None and reference_estimate.labels == structure.dof_names
    method = AmplitudeAveraging(variant=variant, frequency=frequency)
    (single,) = method.modes(structure, [x0])
    result = method.estimate(Model(with_idle_oscillator(structure), [x0, 0.0]), t_end)
    row = [i for i, m in enumerate(result.modes) if abs(m.shape[0]) > 0.5][0]
    mode = result.modes[row]
    for candidate in (single, mode):
        assert candidate.omega == pytest.approx(reference.omega, rel=1e-13)
        assert candidate.zeta == pytest.approx(reference.zeta, rel=rtol)
        # unit modal mass: modal stiffness = physical / m
        assert candidate.friction_stiffness * mass == pytest.approx(reference.friction_stiffness, rel=1e-13)
        assert candidate.b0_star == pytest.approx(reference.b0_star, rel=1e-13)
        assert candidate.shape[0] == pytest.approx(1.0 / np.sqrt(mass), rel=1e-14)
        assert candidate.modal_initial_displacement == pytest.approx(np.sqrt(mass) * x0, rel=1e-14)
    assert mode.shape[1] == 0.0
    u = mode.shape[0]
    extrema = result.extrema[row]
    (expected,) = reference_estimate.extrema
    assert len(extrema) == len(expected) > 10
    np.testing.assert_allclose(extrema.times, expected.times, rtol=rtol)
    np.testing.assert_allclose(u * extrema.values, expected.values, rtol=100 * rtol, atol=1e-14)
    np.testing.assert_allclose(reconstruct(result, expected.times)[0], expected.values, rtol=1e3 * rtol, atol=1e-12)


# -- appendix variant: mode shapes of K_o are a fixed point ------------------
def test_notes_section_3_modal_stiffness_keeps_eigenvectors():
    # the claim the appendix variant rests on, checked with explicit inverses
    structure = chain_structure(lumped=False)
    values, shapes = reference_modes(structure.stiffness, structure.mass)
    k_q = np.array([0.3, 0.1, 0.7, 0.2, 0.05])
    inverse = np.linalg.inv(shapes)
    k_1 = structure.stiffness + inverse.T @ np.diag(k_q) @ inverse
    new_values, new_shapes = reference_modes(0.5 * (k_1 + k_1.T), structure.mass)
    np.testing.assert_allclose(new_values, values + k_q, rtol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(new_shapes * (structure.mass @ shapes), axis=0)), 1.0, rtol=1e-12)


def test_appendix_paper_case_shapes_and_shift():
    structure = paper_structure()
    joint = structure.joints[0]
    x0 = np.array([1.0, -1.0])
    modes = AmplitudeAveraging(variant="appendix").modes(structure, x0)
    values, shapes = reference_modes(structure.stiffness, structure.mass)
    assert_same_shapes(modes, shapes, atol=1e-13)
    for mode, value, shape in zip(modes, values, shapes.T):
        assert mode.iterations <= 2
        phi = np.array([1.0, -1.0]) @ shape
        b0 = abs(phi * (shape @ x0)) / joint.x_crit
        assert mode.b0_star["joint"] == pytest.approx(b0, rel=1e-12)
        # paper's nondimensional averaged stiffness, Eq. (24)
        k_q = joint.stiffness * phi**2 * jenkins.average_stiffness_star(b0)
        assert mode.friction_stiffness == pytest.approx(k_q, rel=1e-12)
        assert mode.omega**2 == pytest.approx(value + k_q, rel=1e-12)


@pytest.mark.parametrize("lumped", [True, False])
def test_appendix_chain_shapes_unchanged(lumped):
    structure = chain_structure(lumped=lumped)
    modes = AmplitudeAveraging(variant="appendix").modes(structure, CHAIN_X0)
    values, shapes = reference_modes(structure.stiffness, structure.mass)
    assert_same_shapes(modes, shapes, atol=1e-12)
    assert all(mode.iterations <= 2 for mode in modes)
    assert any(mode.friction_damping > 0 for mode in modes)
    for mode, value in zip(modes, values):
        assert mode.omega**2 == pytest.approx(value + mode.friction_stiffness, rel=1e-12)


def test_appendix_never_slipping_adds_stuck_modal_stiffness():
    structure = paper_structure(slip_force=1e6)
    modes = AmplitudeAveraging(variant="appendix").modes(structure, [1.0, -1.0])
    values, shapes = reference_modes(structure.stiffness, structure.mass)
    for mode, value, shape in zip(modes, values, shapes.T):
        phi = np.array([1.0, -1.0]) @ shape
        assert mode.omega**2 == pytest.approx(value + 0.25 * phi**2, rel=1e-13)
        assert mode.friction_damping == 0.0


# -- physical variant ---------------------------------------------------------
@pytest.mark.parametrize("make, x0", [(paper_structure, np.array([1.0, -1.0])), (chain_structure, CHAIN_X0)])
def test_physical_never_slipping_gives_stuck_modes(make, x0):
    structure = make(1e6) if make is chain_structure else make(slip_force=1e6)
    modes = AmplitudeAveraging(variant="physical").modes(structure, x0)
    values, shapes = reference_modes(stuck_matrix(structure), structure.mass)
    assert all(b0 < 1.0 for mode in modes for b0 in mode.b0_star.values())
    assert_same_shapes(modes, shapes, atol=1e-12)
    # the joint stiffness is in the modal frequency once, not twice
    np.testing.assert_allclose([mode.omega for mode in modes], np.sqrt(values), rtol=1e-12)
    assert all(mode.friction_damping == 0.0 for mode in modes)


def test_physical_tiny_slip_force_tends_to_linear_part_modes():
    structure = chain_structure()
    values, shapes = reference_modes(structure.stiffness, structure.mass)
    distances = []
    for scale in (1e-2, 1e-4, 1e-6):
        modes = AmplitudeAveraging(variant="physical").modes(chain_structure(scale), CHAIN_X0)
        shape_error = max(
            min(np.max(np.abs(mode.shape - shape)), np.max(np.abs(mode.shape + shape)))
            for mode, shape in zip(modes, shapes.T)
        )
        omega_error = max(abs(mode.omega / np.sqrt(value) - 1.0) for mode, value in zip(modes, values))
        distances.append(max(shape_error, omega_error))
    assert distances[0] > distances[1] > distances[2]
    assert distances[2] < 1e-4


def independent_joint_stiffness(structure, shapes, x0):
    """kbar_j = sum_i A_ij^2 kbar_j^(i) / sum_i A_ij^2 from the closed-form Jenkins means."""
    phi = structure.connections @ shapes
    y0 = shapes.T @ structure.mass @ x0
    n_joints, n_modes = phi.shape
    per_mode = np.zeros((n_joints, n_modes))
    for i in range(n_modes):
        lower = min(joint.x_crit / abs(phi[j, i]) for j, joint in enumerate(structure.joints))
        for j, joint in enumerate(structure.joints):
            f = abs(phi[j, i])
            if abs(y0[i]) <= lower:
                per_mode[j, i] = joint.stiffness
            else:
                per_mode[j, i] = jenkins.mean_coefficients(joint, f * lower, f * abs(y0[i]))[0]
    weights = (phi * y0) ** 2
    return np.sum(weights * per_mode, axis=1) / np.sum(weights, axis=1)


@pytest.mark.parametrize("make, x0", [(paper_structure, np.array([1.0, -1.0])), (chain_structure, CHAIN_X0)])
def test_physical_fixed_point_residual(make, x0):
    structure = make()
    method = AmplitudeAveraging(variant="physical", tolerance=1e-10)
    values, shapes, iterations = method.mode_shapes(structure, x0)
    assert 2 <= iterations < method.max_iterations
    k_joint = independent_joint_stiffness(structure, shapes, x0)
    b = structure.connections
    new_values, new_shapes = reference_modes(structure.stiffness + b.T @ np.diag(k_joint) @ b, structure.mass)
    np.testing.assert_allclose(np.sqrt(new_values), np.sqrt(values), rtol=1e-9)
    overlap = np.abs(np.sum(new_shapes * (structure.mass @ shapes), axis=0))
    np.testing.assert_allclose(overlap, 1.0, atol=1e-12)
    for column, new in zip(shapes.T, new_shapes.T):
        distance = min(np.linalg.norm(column - new), np.linalg.norm(column + new))
        assert distance < 1e-9


def small_slipping_truss():
    """6 bays, the longerons of bays 0-2 jointed, 200 N tip load: 84 DOF, 8 of 12 joints slip in the push.

    Its fitting modes and the bending pairs are (nearly) repeated: before the
    clusters and the sign-blind convergence test this iteration did not settle
    with all modes (change 2.0 after 200 passes, a sign flip; with the new
    test but clusters only at 1e-6, change 1.0).
    """
    from dataclasses import replace

    from jointdyn import truss

    spec = replace(truss.TrussSpec.default(), n_bays=6, jointed=truss.MemberSelection(("longeron",), (0, 2)),
                   tip_load=(200.0, 0.0))
    return truss.build_truss(spec).model


def subspace_sine(old, new, mass):
    """Sine of the largest principal angle between two mass-orthonormal blocks (own code, via the residual)."""
    residual = new - old @ (old.T @ mass @ new)
    return np.sqrt(max(np.linalg.eigvalsh(residual.T @ mass @ residual).max(), 0.0))


def eigenvalue_clusters(values, tolerance):
    """Index ranges of eigenvalues within `tolerance` (relative) of the first of their group."""
    ranges, start = [], 0
    while start < len(values):
        stop = start + 1
        while stop < len(values) and values[stop] - values[start] <= tolerance * values[stop]:
            stop += 1
        ranges.append((start, stop))
        start = stop
    return ranges


def test_physical_all_modes_of_a_truss_reach_the_fixed_point_and_agree_with_ten_modes():
    model = small_slipping_truss()
    structure, x0, mass = model.structure, model.initial_displacement, model.structure.mass
    method = AmplitudeAveraging(variant="physical", n_modes=None)
    values, shapes, iterations = method.mode_shapes(structure, x0)
    assert structure.n_dof == 84 and iterations < method.max_iterations
    # the fixed point, checked independently: kbar from the closed-form Jenkins means at the final
    # amplitudes, K assembled here, scipy's modes; the same frequencies and cluster subspaces
    with np.errstate(divide="ignore"):  # joints a mode does not stretch: phi = 0, no slip limit
        k_joint = independent_joint_stiffness(structure, shapes, x0)
    kd = np.array([joint.stiffness for joint in structure.joints])
    assert np.min(k_joint / kd) < 0.85  # the joints do slip: a real fixed point, not the stuck one
    b = structure.connections
    new_values, new_shapes = reference_modes(structure.stiffness + b.T @ np.diag(k_joint) @ b, mass)
    np.testing.assert_allclose(np.sqrt(values), np.sqrt(new_values), rtol=1e-9)
    groups = eigenvalue_clusters(new_values, method.cluster_tolerance)
    assert any(stop - start > 1 for start, stop in groups)  # the clusters are exercised
    y0 = shapes.T @ mass @ x0
    for start, stop in groups:
        assert subspace_sine(new_shapes[:, start:stop], shapes[:, start:stop], mass) < 1e-8
        # one mode of a cluster carries the release's component in it
        assert np.all(np.abs(y0[start + 1:stop]) <= 1e-12 * np.linalg.norm(y0))

    # the lowest 10 of a 10-mode run differ only by the joint stretch the modes above 10 carry: that
    # share r_j of joint j's squared stretch moves kbar_j by at most r_j kd_j (the per-mode means lie
    # in [0, kd_j]), hence, to first order, omega_i by at most sum_j r_j kd_j phi_ij^2 / (2 omega_i^2)
    ten_values, ten_shapes, _ = AmplitudeAveraging(variant="physical", n_modes=10).mode_shapes(structure, x0)
    phi = b @ shapes
    stretch = (phi * y0) ** 2
    share = stretch[:, 10:].sum(axis=1) / stretch.sum(axis=1)
    bound = (share * kd) @ phi[:, :10] ** 2 / (2.0 * values[:10])
    difference = np.abs(np.sqrt(ten_values) / np.sqrt(values[:10]) - 1.0)
    assert np.all(difference <= bound + 1e-12)
    assert difference.max() > 1e-4  # the truncation does matter here
    for start, stop in eigenvalue_clusters(values[:10], method.cluster_tolerance):
        assert subspace_sine(shapes[:, start:stop], ten_shapes[:, start:stop], mass) < 1e-2


def test_physical_max_iterations_raises_naming_count_and_change():
    method = AmplitudeAveraging(variant="physical", tolerance=1e-14, max_iterations=1)
    with pytest.raises(ModalIterationError, match=r"1 iteration.*last change") as info:
        method.modes(paper_structure(), [1.0, -1.0])
    assert isinstance(info.value, RuntimeError)
    assert info.value.iterations == 1
    assert info.value.change > 1e-14


# -- the paper's 2-DOF case ---------------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_paper_two_dof_case(variant):
    structure = paper_structure()
    x0 = np.array([1.0, -1.0])  # joint stretch 2 = 5 x_crit
    result = AmplitudeAveraging(variant=variant).estimate(Model(structure, x0), 100.0)
    assert result.labels == ("mode 1", "mode 2")
    mode_1, mode_2 = result.modes
    assert mode_1.omega < mode_2.omega
    # the modal stretches add up to the physical one
    stretch = sum(mode.participation["joint"] * mode.modal_initial_displacement for mode in result.modes)
    assert stretch == pytest.approx(2.0, rel=1e-12)
    # mostly the out-of-phase mode: it slips, the in-phase mode stays stuck
    assert 4.0 < mode_2.b0_star["joint"] < 5.5
    assert mode_1.b0_star["joint"] < 1.0
    assert mode_1.friction_damping == 0.0 and mode_1.zeta == pytest.approx(mode_1.viscous_zeta)
    assert mode_2.friction_damping > 0.0 and mode_2.zeta > 2 * mode_2.viscous_zeta
    np.testing.assert_allclose(reconstruct(result, [0.0])[:, 0], x0, atol=1e-14)
    linear_shapes = reference_modes(structure.stiffness, structure.mass)[1]
    shift = max(min(np.max(np.abs(m.shape - s)), np.max(np.abs(m.shape + s))) for m, s in zip(result.modes, linear_shapes.T))
    if variant == "appendix":
        assert mode_1.iterations <= 2 and shift < 1e-12
    else:
        assert mode_1.iterations >= 3 and shift > 1e-3


# -- a 5-DOF chain with 3 joints ----------------------------------------------
@pytest.mark.parametrize("variant", VARIANTS)
def test_chain_runs_and_is_consistent(variant):
    structure = chain_structure(lumped=False)
    t_end = 80.0
    result = AmplitudeAveraging(variant=variant, n_envelope=50).estimate(Model(structure, CHAIN_X0), t_end)
    assert result.method == "amplitude-averaging" and result.variant == variant
    assert result.labels == tuple(f"mode {i}" for i in range(1, 6))
    assert all(isinstance(mode, LinearizedMode) for mode in result.modes)
    assert [mode.index for mode in result.modes] == [1, 2, 3, 4, 5]
    omegas = [mode.omega for mode in result.modes]
    assert omegas == sorted(omegas)
    shapes = np.column_stack([mode.shape for mode in result.modes])
    np.testing.assert_allclose(shapes.T @ structure.mass @ shapes, np.eye(5), atol=1e-12)
    for mode in result.modes:
        assert mode.shape[np.argmax(np.abs(mode.shape))] > 0
        assert mode.zeta >= mode.viscous_zeta > 0
    for j, joint in enumerate(structure.joints):
        stretch = sum(mode.participation[joint.name] * mode.modal_initial_displacement for mode in result.modes)
        assert stretch == pytest.approx(structure.connections[j] @ CHAIN_X0, rel=1e-12, abs=1e-14)
    assert result.envelope.shape == (5, result.envelope_time.size)
    assert result.envelope_time[0] == 0.0 and result.envelope_time[-1] == t_end
    np.testing.assert_allclose(result.envelope[:, 0], np.abs([m.modal_initial_displacement for m in result.modes]))
    np.testing.assert_allclose(reconstruct(result, [0.0])[:, 0], CHAIN_X0, atol=1e-13)
    for row, (mode, extrema) in enumerate(zip(result.modes, result.extrema)):
        assert len(extrema) > 0 and np.all((extrema.times > 0) & (extrema.times <= t_end))
        # the modal history passes through every predicted extremum
        history = modal_response(result, extrema.times)[row]
        np.testing.assert_allclose(history, extrema.values, rtol=1e-9, atol=1e-12)
        assert modal_response(result, [0.0])[row, 0] == pytest.approx(mode.modal_initial_displacement)


@pytest.mark.parametrize("damping", [0.5, 6.0])  # under- and overdamped stuck mode
def test_modal_response_of_a_stuck_mode_solves_its_equation(damping):
    # the joint never slips: the history is the stuck linear oscillator from rest
    structure = Structure.single_dof(mass=1.0, stiffness=2.0, damping=damping, joint=JenkinsJoint("j", 1.0, 10.0))
    result = AmplitudeAveraging().estimate(Model(with_idle_oscillator(structure), [0.7, 0.0]), 20.0)
    row = [i for i, m in enumerate(result.modes) if abs(m.shape[0]) > 0.5][0]
    times = np.linspace(0.0, 20.0, 101)
    solution = integrate.solve_ivp(
        lambda t, z: [z[1], -damping * z[1] - 3.0 * z[0]], (0.0, 20.0), [0.7, 0.0], t_eval=times, rtol=1e-11, atol=1e-13
    )
    np.testing.assert_allclose(modal_response(result, times)[row], solution.y[0], atol=1e-9)


def test_appendix_truncated_modes_are_the_lowest_of_the_full_set():
    structure = chain_structure()
    full = AmplitudeAveraging(variant="appendix").modes(structure, CHAIN_X0)
    lowest = AmplitudeAveraging(variant="appendix", n_modes=2).modes(structure, CHAIN_X0)
    assert len(lowest) == 2
    for a, b in zip(lowest, full):
        np.testing.assert_allclose(a.shape, b.shape, atol=1e-12)
        assert a.omega == pytest.approx(b.omega, rel=1e-12)
        assert a.zeta == pytest.approx(b.zeta, rel=1e-12)
    physical = AmplitudeAveraging(variant="physical", n_modes=2).estimate(Model(structure, CHAIN_X0), 10.0)
    assert len(physical.modes) == 2 and reconstruct(physical, [0.0, 1.0]).shape == (5, 2)


# -- the estimate() driver ----------------------------------------------------
def test_estimate_runs_one_method_on_any_number_of_dof():
    model = Model(paper_structure(), [1.0, -1.0])
    assert {"half-cycle", "amplitude-averaging", "backbone", "swing-map"} <= set(METHODS)
    default = estimate(model, 50.0)
    explicit = AmplitudeAveraging().estimate(model, 50.0)
    by_name = estimate(model, 50.0, method="amplitude-averaging")
    assert default.method == by_name.method == "amplitude-averaging"
    assert default.variant == "physical"  # one default modal variant everywhere
    for result in (default, by_name):
        assert [m.omega for m in result.modes] == [m.omega for m in explicit.modes]
    configured = estimate(model, 50.0, method=AmplitudeAveraging(frequency="instantaneous"))
    reference = AmplitudeAveraging(frequency="instantaneous").modes(model.structure, model.initial_displacement)
    assert [m.zeta for m in configured.modes] == [m.zeta for m in reference]
    single = estimate(Model(SDF_CASES["one joint"][0], [1.3]), 50.0)
    assert single.method == "amplitude-averaging" and single.linearized is not None and single.modes is None
    assert single.variant is None


# -- bad input ----------------------------------------------------------------
@pytest.mark.parametrize(
    "options, field",
    [
        ({"variant": "exact"}, "variant"),
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": -1e-8}, "tolerance"),
        ({"cluster_tolerance": 0.0}, "cluster_tolerance"),
        ({"cluster_tolerance": 1.0}, "cluster_tolerance"),
        ({"variant": "appendix", "cluster_tolerance": 1e-2}, "cluster_tolerance"),
        ({"max_iterations": 0}, "max_iterations"),
        ({"n_modes": 0}, "n_modes"),
        ({"frequency": "peak"}, "frequency"),
        ({"n_envelope": 1}, "n_envelope"),
        ({"anderson_depth": -1}, "anderson_depth"),
    ],
)
def test_bad_options_name_the_field(options, field):
    with pytest.raises(ValueError, match=f"`{field}`"):
        AmplitudeAveraging(**options)


@pytest.mark.parametrize("options, field", [({"max_iterations": 2.5}, "max_iterations"), ({"n_envelope": "400"}, "n_envelope")])
def test_bad_option_types_name_the_field(options, field):
    with pytest.raises(TypeError, match=f"`{field}`"):
        AmplitudeAveraging(**options)


def test_bad_use_raises():
    structure = paper_structure()
    with pytest.raises(ValueError, match="`n_modes`"):
        AmplitudeAveraging(n_modes=3).modes(structure, [1.0, -1.0])
    with pytest.raises(ValueError, match="`initial_displacement`"):
        AmplitudeAveraging().modes(structure, [1.0, -1.0, 0.0])
    single = AmplitudeAveraging().estimate(Model(SDF_CASES["one joint"][0], [1.3]), 10.0)
    with pytest.raises(ValueError, match="`estimate`"):
        reconstruct(single, [0.0])
    free = Structure(
        mass=np.eye(2), stiffness=np.zeros((2, 2)), damping=np.zeros((2, 2)),
        joints=(JenkinsJoint("j", 1.0, 0.1),), connections=[[1.0, -1.0]],
    )
    with pytest.raises(ValueError, match="rigid-body"):
        AmplitudeAveraging().modes(free, [1.0, -1.0])


def test_repeated_frequencies_are_aligned_with_the_release():
    # two identical uncoupled oscillators with one joint each: a repeated frequency; the release excites
    # only the combination x0, so exactly one mode of the pair carries it whatever eigh returned
    joints = (JenkinsJoint("A", 0.5, 0.1), JenkinsJoint("B", 0.5, 0.1))
    structure = Structure(mass=np.eye(2), stiffness=np.eye(2), damping=0.01 * np.eye(2), joints=joints,
                          connections=np.eye(2))
    x0 = np.array([3.0, 4.0])
    modes = AmplitudeAveraging(variant="appendix").modes(structure, x0)
    y0 = sorted(abs(mode.modal_initial_displacement) for mode in modes)
    assert y0[0] == pytest.approx(0.0, abs=1e-12) and y0[1] == pytest.approx(5.0, rel=1e-12)
    # in physical coordinates the two joints soften differently (stretch 3 and 4), the degeneracy splits
    # and the modes are the two DOFs
    modes = AmplitudeAveraging(variant="physical").modes(structure, x0)
    y0 = sorted(abs(mode.modal_initial_displacement) for mode in modes)
    assert y0 == pytest.approx([3.0, 4.0], rel=1e-9)


def test_appendix_with_a_truncated_basis_converges_and_keeps_shapes():
    from jointdyn import examples
    from jointdyn.modes import eigenmodes

    model = examples.chain(n_dof=8, joints_at=(0, 3, 6))
    modes = AmplitudeAveraging(variant="appendix", n_modes=3).modes(model.structure, model.initial_displacement)
    _, shapes = eigenmodes(model.structure.stiffness, model.structure.mass, 3)
    for mode in modes:
        overlap = np.max(np.abs(shapes.T @ model.structure.mass @ mode.shape))
        assert overlap == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("n_bays, n_modes", [(20, 10), (8, 6)])
def test_warm_started_passes_converge_to_the_full_solves_modes(n_bays, n_modes):
    """Warm-started passes (one inverse-iteration step per pass) give the modes of full solves, to the tolerance."""
    from jointdyn.estimate import AmplitudeAveraging
    from jointdyn.estimate.modal import _change
    from jointdyn.truss import MemberSelection, TrussSpec, build_truss

    spec = TrussSpec(n_bays=n_bays, jointed=MemberSelection(("longeron",), (0, 3)), tip_load=(60.0 * 20 / n_bays, 0.0))
    model = build_truss(spec).model
    warm = AmplitudeAveraging(variant="physical", n_modes=n_modes).estimate(model, 1.0)
    full = AmplitudeAveraging(variant="physical", n_modes=n_modes, warm_start=False).estimate(model, 1.0)
    for a, b in zip(warm.modes, full.modes):
        assert a.omega == pytest.approx(b.omega, rel=1e-9)
        assert a.zeta == pytest.approx(b.zeta, rel=1e-7)
    # repeated pairs (equal frequencies) come in either order: compare the releases they carry as sets

    def releases(result):
        return np.sort([abs(mode.modal_initial_displacement) for mode in result.modes])

    np.testing.assert_allclose(releases(warm), releases(full), rtol=1e-7, atol=1e-9)
    shapes = [np.column_stack([mode.shape for mode in result.modes]) for result in (warm, full)]
    values = np.array([mode.omega**2 for mode in full.modes])
    assert _change(values, shapes[1], values, shapes[0], model.structure.mass, 3e-3) <= 1e-9
    with pytest.raises(TypeError, match="warm_start"):
        AmplitudeAveraging(warm_start=1)


def test_anderson_mixing_reaches_the_plain_iterations_fixed_point_in_fewer_passes():
    """The mixed iteration has the plain one's fixed point (checked independently) and needs fewer passes."""
    model = small_slipping_truss()
    structure, x0 = model.structure, model.initial_displacement
    plain = AmplitudeAveraging(variant="physical", n_modes=10, anderson_depth=0, warm_start=False)
    mixed = AmplitudeAveraging(variant="physical", n_modes=10, anderson_depth=4, warm_start=False)
    plain_values, _, plain_passes = plain.mode_shapes(structure, x0)
    mixed_values, mixed_shapes, mixed_passes = mixed.mode_shapes(structure, x0)
    assert mixed_passes < plain_passes
    np.testing.assert_allclose(np.sqrt(mixed_values), np.sqrt(plain_values), rtol=1e-9)
    # the mixed result is a fixed point of the unmixed map: kbar of its shapes rebuilds its frequencies
    with np.errstate(divide="ignore"):
        k_joint = independent_joint_stiffness(structure, mixed_shapes, x0)
    b = structure.connections
    values, _ = reference_modes(structure.stiffness + b.T @ np.diag(k_joint) @ b, structure.mass)
    np.testing.assert_allclose(np.sqrt(values[:10]), np.sqrt(mixed_values), rtol=1e-9)
    # the paper's two-DOF system: the same modes with and without mixing
    paper, release = paper_structure(), np.array([1.0, -1.0])
    results = [AmplitudeAveraging(variant="physical", anderson_depth=depth).mode_shapes(paper, release)[0]
               for depth in (0, 4)]
    np.testing.assert_allclose(results[1], results[0], rtol=1e-9)
