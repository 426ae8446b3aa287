"""The deployable truss beam: assembly against beam theory, symmetry, the release state, refusals.

Beam-theory references (derived here, not taken from the code):

- Bending stiffness. Four longerons of area ``A`` at ``y = +-L/2``, ``z = +-L/2``
  give ``I = 4 A (L/2)^2 = A L^2``, so ``EI_0 = EA L^2``. In pure bending the
  diagonals of the two web faces (parallel to the load) are unstrained (the
  relative end displacement of a 45-degree web diagonal is normal to it), and
  so are the battens of the webs and the batten diagonals. A flange face (the
  faces at ``y = +-L/2`` for bending about ``z``) strained by ``eps`` along
  ``x`` also strains its own bracing:

  * one diagonal per face: the panel (2 longerons, 2 battens, 1 diagonal) is
    statically determinate in its plane, so it follows the longerons without
    stress: ``EI = EA L^2``;
  * crossed diagonals: by symmetry the panel does not shear; with lateral
    strain ``r eps`` (held by the flange batten, one per bay), each diagonal
    strains ``(1 + r) eps / 2``. The energy per bay and flange,
    ``EA L eps^2 [c (1 + r)^2 / 2 + r^2 / 2]`` with ``c = 2 sqrt(2) / 4``
    (two diagonals of length ``sqrt(2) L``), is least at ``r = -c / (1 + c)``,
    where it equals that of an extra longitudinal area ``A c / (1 + c)`` per
    flange: ``EI = EA L^2 (1 + c / (2 (1 + c))) = 1.2071 EA L^2``. The truss is
    *stiffer* than the longerons alone by 21 %.

- Shear flexibility. A transverse force ``V`` is carried by the diagonals of
  the two web faces, which make 45 degrees with the axis. One diagonal per
  face: force ``V / sqrt(2)``, energy per bay ``2 (V^2 / 2) sqrt(2) L / (2 EA)``,
  so ``delta_s = sqrt(2) V L / EA`` per bay; crossed: four diagonals at
  ``V sqrt(2) / 4`` each, ``delta_s = V L / (sqrt(2) EA)`` per bay. For a
  cantilever of ``n`` bays under a tip force ``P``:
  ``delta = P (n L)^3 / (3 EI) + n P L s``, the shear term a fraction
  ``~ 1 / n^2`` of the bending term (0.2 % at 40 bays: small).

- What is left is an end effect (the clamp and the tip station differ from an
  interior bay), of relative order ``1 / n``: below 1 % at 40 bays.
"""

import functools
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from jointdyn import examples, io, truss
from jointdyn.joints import measured
from jointdyn.joints.jenkins import JenkinsJoint

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SQRT2 = math.sqrt(2.0)


@pytest.fixture(scope="module")
def default():
    return truss.build_truss()


def unjointed(n_bays, crossed=True, tip_load=(1.0, 0.0)):
    spec = replace(truss.TrussSpec.default(), n_bays=n_bays, crossed_face_diagonals=crossed, jointed=(),
                   tip_load=tip_load)
    return truss.build_truss(spec)


def bending_rigidity(spec):
    c = 2 * SQRT2 / 4 if spec.crossed_face_diagonals else 0.0
    return spec.axial_rigidity * spec.side**2 * (1.0 + c / (2.0 * (1.0 + c)))


def lowest_modes(structure, count):
    values, vectors = scipy.linalg.eigh(structure.stuck_stiffness(), structure.mass, subset_by_index=[0, count - 1])
    return np.sqrt(values), vectors


def load_vector(built, tip_load):
    """The tip force (F_y, F_z) shared by the four tip nodes, built from the node table."""
    force = np.zeros(built.structure.n_dof)
    for node in built.tip_nodes:
        force[built.node_dofs[node, 1]] += tip_load[0] / 4
        force[built.node_dofs[node, 2]] += tip_load[1] / 4
    return force


# -- the default --------------------------------------------------------------


def test_the_default_has_at_least_20_bays_40_joints_and_250_dof(default):
    spec, s = default.spec, default.structure
    assert spec.n_bays >= 20 and s.n_joints >= 40
    assert s.n_dof == 4 * 3 * spec.n_bays + s.n_joints >= 250
    assert len(default.members) == 18 * spec.n_bays
    jointed = [m for m in default.members if m.joint is not None]
    assert {(m.kind, m.bay) for m in jointed} == {("longeron", bay) for bay in range(10)}
    assert [m.joint for m in jointed] == [joint.name for joint in s.joints] == [f"J{j}" for j in range(1, 41)]
    assert [s.dof_names[m.fitting_dof] for m in jointed] == [f"fit{j}" for j in range(1, 41)]
    assert s.dof_names[:3] == ("n4.x", "n4.y", "n4.z")
    assert all(joint == JenkinsJoint(joint.name, 1.0e7, 300.0) for joint in s.joints)
    np.testing.assert_array_equal(default.tip_nodes, [80, 81, 82, 83])
    np.testing.assert_allclose(default.node_positions[83], [10.0, -0.25, 0.25])


def test_the_default_release_has_part_of_the_joints_slipped(default):
    assert 0 < default.n_slipped < default.structure.n_joints
    slipped_bays = {m.bay for m, onset in zip([m for m in default.members if m.joint], default.slip_onset)
                    if np.isfinite(onset)}
    assert min(slipped_bays) == 0  # slip starts at the root and spreads outwards
    assert slipped_bays == set(range(max(slipped_bays) + 1))


def test_examples_truss_is_the_default_and_the_example_file_equals_it(default):
    model = examples.truss()
    from_file = io.load_model(EXAMPLES / "truss.toml")
    for other in (model, from_file):
        for key in ("mass", "stiffness", "damping", "connections"):
            np.testing.assert_array_equal(getattr(other.structure, key), getattr(default.structure, key))
        np.testing.assert_array_equal(other.initial_displacement, default.model.initial_displacement)
        assert other.structure.joints == default.structure.joints


# -- matrices -------------------------------------------------------------------


@pytest.mark.parametrize("crossed", [True, False], ids=["crossed", "single"])
def test_mass_is_positive_definite_and_the_clamped_stiffness_too(crossed):
    spec = replace(truss.TrussSpec.default(), n_bays=6, crossed_face_diagonals=crossed,
                   jointed=truss.MemberSelection(("longeron", "face_diagonal"), (0, 2)), tip_load=(10.0, 0.0))
    s = truss.build_truss(spec).structure
    assert np.linalg.eigvalsh(s.mass)[0] > 0.0
    stuck = np.linalg.eigvalsh(s.stuck_stiffness())
    assert stuck[0] > 1e-8 * stuck[-1]
    members = np.linalg.eigvalsh(s.stiffness)  # the members alone, without the joint springs
    assert members[0] > -1e-12 * members[-1]


def rigid_motions(positions, node_dofs, members, n_dof):
    """The six rigid-body motions: node displacement ``t + theta x p``; a fitting moves ``e . u`` of its node."""
    motions = []
    for axis in range(6):
        vector = np.zeros(n_dof)
        unit = np.eye(3)[axis % 3]
        for node, position in enumerate(positions):
            u = unit if axis < 3 else np.cross(unit, position)
            vector[node_dofs[node]] = u
        for m in members:
            if m.fitting_dof is not None:
                start, end = m.nodes
                e = (positions[end] - positions[start]) / m.length
                vector[m.fitting_dof] = e @ vector[node_dofs[start]]
        motions.append(vector)
    return np.array(motions).T


def test_the_free_truss_has_exactly_six_rigid_body_modes_and_its_full_mass():
    spec = replace(truss.TrussSpec.default(), n_bays=6, jointed=truss.MemberSelection(("longeron", "batten"), (0, 5)))
    mass, stiffness, connections, joints, node_dofs, members, positions, _ = truss._assemble(spec, clamp_root=False)
    stuck = stiffness + (connections.T * np.array([j.stiffness for j in joints])) @ connections
    rigid = rigid_motions(positions, node_dofs, members, mass.shape[0])
    scale = np.max(np.abs(stuck))
    assert np.max(np.abs(stuck @ rigid)) < 1e-12 * scale * np.max(np.abs(rigid))
    values = np.linalg.eigvalsh(stuck)
    assert np.sum(values < 1e-10 * values[-1]) == 6
    L, n = spec.side, spec.n_bays
    length = n * L * (4 + 8 * SQRT2 + 4 + 2 * SQRT2)  # longerons, face diagonals, battens, batten diagonals
    total = spec.node_mass * 4 * (n + 1) + spec.mass_per_length * length + spec.fitting_mass * len(joints)
    for axis in range(3):
        assert rigid[:, axis] @ mass @ rigid[:, axis] == pytest.approx(total, rel=1e-12)


def test_a_jointed_member_is_in_series_with_its_joint():
    """Condensing the fittings out of the stuck stiffness leaves each jointed member as ``k kd / (k + kd)``."""
    kd = 3.0e6
    spec = replace(truss.TrussSpec.default(), n_bays=3, jointed=truss.MemberSelection(("longeron", "face_diagonal")),
                   joint=JenkinsJoint("J", kd, 1.0e9), tip_load=(1.0, 0.0))
    jointed = truss.build_truss(spec)
    plain = truss.build_truss(replace(spec, jointed=()))
    s = jointed.structure
    fittings = np.array([m.fitting_dof for m in jointed.members if m.joint])
    nodes = np.setdiff1d(np.arange(s.n_dof), fittings)
    K = s.stuck_stiffness()
    condensed = K[np.ix_(nodes, nodes)] - K[np.ix_(nodes, fittings)] @ np.linalg.solve(
        K[np.ix_(fittings, fittings)], K[np.ix_(fittings, nodes)])
    expected = plain.structure.stiffness.copy()
    for m in jointed.members:
        if m.joint:
            start, end = m.nodes
            e = (plain.node_positions[end] - plain.node_positions[start]) / m.length
            g = np.zeros(plain.structure.n_dof)
            for node, sign in ((start, -1.0), (end, 1.0)):
                if plain.node_dofs[node, 0] >= 0:
                    g[plain.node_dofs[node]] = sign * e
            k = spec.axial_rigidity / m.length
            expected -= (k - k * kd / (k + kd)) * np.outer(g, g)
    np.testing.assert_allclose(condensed, expected, atol=1e-8 * np.max(np.abs(expected)))


# -- beam theory ----------------------------------------------------------------


@pytest.mark.parametrize("crossed", [True, False], ids=["crossed", "single"])
def test_static_tip_deflection_matches_beam_theory_with_shear(crossed):
    errors = []
    for n in (20, 40):
        built = unjointed(n, crossed, tip_load=(1.0, 0.0))
        spec = built.spec
        L, EA = spec.side, spec.axial_rigidity
        bending = (n * L) ** 3 / (3.0 * bending_rigidity(spec))
        shear = n * L / EA * (1.0 / SQRT2 if crossed else SQRT2)
        tip = built.tip_displacement(built.model.initial_displacement)
        errors.append(abs(tip[1] / (bending + shear) - 1.0))
        assert abs(tip[0]) < 1e-9 * tip[1] and abs(tip[2]) < 1e-9 * tip[1]
    assert errors[1] < 0.01  # end effect, ~ 1/n
    assert errors[1] < errors[0]  # and it shrinks as the truss gets longer
    if crossed:  # the longerons alone would overestimate the deflection by the 21 % of the crossed bracing
        longerons_only = (40 * L) ** 3 / (3.0 * EA * L**2)
        assert tip[1] / longerons_only == pytest.approx(1.0 / 1.2071, rel=0.01)


def cantilever_with_tip_mass(rigidity, mass_per_length, length, tip_mass):
    """First bending omega of a uniform Euler-Bernoulli cantilever with a tip mass (closed-form frequency equation)."""
    def equation(beta_l):
        beta = beta_l / length
        return (1.0 + math.cos(beta_l) * math.cosh(beta_l) + tip_mass * beta / mass_per_length
                * (math.cos(beta_l) * math.sinh(beta_l) - math.sin(beta_l) * math.cosh(beta_l)))

    beta_l = scipy.optimize.brentq(equation, 0.5, 1.8751041)
    return beta_l**2 * math.sqrt(rigidity / (mass_per_length * length**4))


@pytest.mark.parametrize("crossed", [True, False], ids=["crossed", "single"])
def test_first_bending_frequency_matches_the_cantilever_formula(crossed):
    """Lumped station masses: a uniform beam plus half a station at the tip (the tip carries a full batten frame).

    Each station has 4 nodes, 4 battens and 2 batten diagonals; a lumped model of
    a uniform beam gives the end station half of that, so the other half is a
    tip mass. Residual: end effects and lumping, ~1/n.
    """
    n = 40
    built = unjointed(n, crossed)
    spec, s = built.spec, built.structure
    L = spec.side
    station = 4 * spec.node_mass + spec.mass_per_length * L * (4 + 2 * SQRT2)
    total = np.trace(s.mass) / 3.0  # no fittings: every free node has mass m on x, y and z
    tip_mass = station / 2.0
    omega = cantilever_with_tip_mass(bending_rigidity(spec), (total - tip_mass) / (n * L), n * L, tip_mass)
    omegas, _ = lowest_modes(s, 2)
    assert omegas[0] == pytest.approx(omega, rel=0.015)
    assert omegas[1] == pytest.approx(omegas[0], rel=1e-7)


def test_bending_in_y_and_z_is_symmetric(default):
    """A quarter turn about x maps the default truss onto itself: y and z bending are the same."""
    s = default.structure
    omegas, shapes = lowest_modes(s, 3)
    # round-off of a generalised eigenvalue: ~ eps * lambda_max / lambda_1 ~ 1e-9 here
    assert omegas[1] == pytest.approx(omegas[0], rel=1e-7)
    assert omegas[2] > 1.5 * omegas[1]
    tip = default.tip_matrix() @ shapes[:, :2]
    assert np.linalg.matrix_rank(tip[1:], tol=1e-6 * np.max(np.abs(tip))) == 2  # the pair spans y and z
    compliance = np.linalg.solve(s.stuck_stiffness(), np.column_stack(
        [load_vector(default, (1.0, 0.0)), load_vector(default, (0.0, 1.0))]))
    tip = default.tip_matrix() @ compliance
    assert tip[1, 0] == pytest.approx(tip[2, 1], rel=1e-9)
    assert abs(tip[2, 0]) < 1e-9 * tip[1, 0] and abs(tip[1, 1]) < 1e-9 * tip[1, 0]
    # the check can fail: joints at one corner only break the symmetry
    lopsided = replace(default.spec, jointed=truss.MemberSelection(("longeron",), (0, 9), (0,)))
    omegas, _ = lowest_modes(truss.build_truss(lopsided).structure, 2)
    assert omegas[1] / omegas[0] - 1.0 > 1e-4


# -- the release state ------------------------------------------------------------


def release_residual(built, tip_load):
    """``K x0 + sum_j b_j f_j - F`` with each joint's force from a monotone push from zero to its stretch."""
    s = built.structure
    x0 = built.model.initial_displacement
    stretch = s.connections @ x0
    forces = np.array([joint.force(e, 0.0)[0] for joint, e in zip(s.joints, stretch)])
    internal = s.stiffness @ x0 + s.connections.T @ forces
    return internal - load_vector(built, tip_load), np.max(np.abs(s.stiffness @ x0))


@functools.lru_cache
def first_slip_load(direction, crossed=True):
    """Magnitude of the tip load along `direction` at which the first joint of the stuck default truss slips."""
    direction = np.array(direction) / np.linalg.norm(direction)
    spec = replace(truss.TrussSpec.default(), crossed_face_diagonals=crossed, tip_load=tuple(direction))
    built = truss.build_truss(spec)  # 1 force unit: below slip
    s = built.structure
    x = np.linalg.solve(s.stuck_stiffness(), load_vector(built, direction))
    stretch = np.abs(s.connections @ x)
    return min(joint.x_crit / e for joint, e in zip(s.joints, stretch) if e > 0.0)


@pytest.mark.parametrize("scale", [0.5, 1.05, 1.6], ids=["stuck", "first-slips", "part-slipped"])
@pytest.mark.parametrize("direction", [(1.0, 0.0), (0.6, 0.8)], ids=["y", "oblique"])
def test_the_release_state_balances_the_tip_load(scale, direction):
    spec = replace(truss.TrussSpec.default(), tip_load=direction)
    factor = first_slip_load(direction) * scale
    tip_load = (direction[0] * factor, direction[1] * factor)
    built = truss.build_truss(replace(spec, tip_load=tip_load))
    s = built.structure
    residual, scale_force = release_residual(built, tip_load)
    assert np.max(np.abs(residual)) < 1e-10 * scale_force
    np.testing.assert_allclose(built.sliders, s.release_sliders(built.model.initial_displacement),
                               atol=1e-12 * s.joints[0].x_crit)
    np.testing.assert_allclose(built.tip_load, tip_load)
    if scale < 1.0:
        assert built.n_slipped == 0
        x = np.linalg.solve(s.stuck_stiffness(), load_vector(built, tip_load))
        np.testing.assert_allclose(built.model.initial_displacement, x, rtol=1e-6, atol=1e-9 * np.max(np.abs(x)))
    else:
        assert 0 < built.n_slipped < s.n_joints
        assert np.min(built.slip_onset) == pytest.approx(1.0 / scale, rel=1e-9)


def test_a_tip_displacement_is_reached_by_a_push_in_its_direction():
    target = (0.02, 0.03)
    spec = replace(truss.TrussSpec.default(), tip_load=None, tip_displacement=target)
    built = truss.build_truss(spec)
    tip = built.tip_displacement(built.model.initial_displacement)
    direction = np.array(target) / np.linalg.norm(target)
    assert tip[1:] @ direction == pytest.approx(np.linalg.norm(target), rel=1e-12)
    np.testing.assert_allclose(built.tip_load / np.linalg.norm(built.tip_load), direction, rtol=1e-12)
    assert built.n_slipped > 0
    residual, scale_force = release_residual(built, built.tip_load)
    assert np.max(np.abs(residual)) < 1e-10 * scale_force


def test_jointing_all_longerons_of_a_bay_with_single_diagonals_makes_a_plastic_hinge():
    """With one diagonal per face, a bay whose four longerons slip is a mechanism: no load beyond first slip."""
    spec = replace(truss.TrussSpec.default(), crossed_face_diagonals=False)
    first = first_slip_load((1.0, 0.0), crossed=False)
    truss.build_truss(replace(spec, tip_load=(0.99 * first, 0.0)))
    with pytest.raises(ValueError, match="collapse load"):
        truss.build_truss(replace(spec, tip_load=(1.01 * first, 0.0)))
    crossed = replace(spec, crossed_face_diagonals=True)
    assert truss.build_truss(replace(crossed, tip_load=(1.01 * first_slip_load((1.0, 0.0)), 0.0))).n_slipped > 0


def test_stiff_joints_are_the_plain_members():
    spec = replace(truss.TrussSpec.default(), n_bays=10, jointed=truss.MemberSelection(("longeron",), (0, 4)),
                   joint=JenkinsJoint("J", 1.0e11, 1.0e12), tip_load=(50.0, 0.0))
    jointed = truss.build_truss(spec)
    plain = truss.build_truss(replace(spec, jointed=()))
    a = jointed.tip_displacement(jointed.model.initial_displacement)
    b = plain.tip_displacement(plain.model.initial_displacement)
    # the joints add a compliance 1/kd = 1e-4 / k to the root longerons
    np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-9 * np.abs(b).max())
    assert abs(a[1] - b[1]) > 1e-7 * b[1]


def test_a_joint_without_force_law_is_pushed_linearly_and_warns_beyond_its_linear_limit():
    prototype = JenkinsJoint("J", 1.0e7, 300.0)
    loops = measured.jenkins_loops(prototype, prototype.x_crit * np.array([0.5, 2.0, 4.0, 8.0]), 401)
    joint = measured.MeasuredJoint.from_loops("J", loops)
    spec = replace(truss.TrussSpec.default(), joint=joint, tip_load=(20.0, 0.0))
    built = truss.build_truss(spec)
    s = built.structure
    x = np.linalg.solve(s.stuck_stiffness(), load_vector(built, (20.0, 0.0)))
    np.testing.assert_allclose(built.model.initial_displacement, x, rtol=1e-6, atol=1e-9 * np.abs(x).max())
    with pytest.warns(UserWarning, match="linear limit"):
        truss.build_truss(replace(spec, tip_load=(200.0, 0.0)))


# -- damping ----------------------------------------------------------------------


def test_zeta_is_the_damping_ratio_of_the_first_stuck_mode(default):
    s = default.structure
    omegas, shapes = lowest_modes(s, 1)
    phi = shapes[:, 0]
    assert phi @ s.damping @ phi / (2.0 * omegas[0]) == pytest.approx(default.spec.zeta, rel=1e-9)
    beta = s.damping[0, 0] / s.stiffness[0, 0]
    np.testing.assert_allclose(s.damping, beta * s.stiffness, atol=1e-14 * np.abs(s.damping).max())


def test_explicit_rayleigh_damping():
    spec = replace(truss.TrussSpec.default(), n_bays=4, jointed=(), zeta=None, mass_proportional_damping=0.3,
                   stiffness_proportional_damping=2e-5, tip_load=(1.0, 0.0))
    s = truss.build_truss(spec).structure
    np.testing.assert_allclose(s.damping, 0.3 * s.mass + 2e-5 * s.stiffness, rtol=1e-14, atol=1e-14)


# -- refusals ---------------------------------------------------------------------

BAD_SPECS = [
    (dict(n_bays=0), ValueError, "`n_bays`"),
    (dict(n_bays=2.5), ValueError, "`n_bays`"),
    (dict(side=-1.0), ValueError, "`side` must be positive"),
    (dict(axial_rigidity=0.0), ValueError, "`axial_rigidity` must be positive"),
    (dict(fitting_mass=0.0), ValueError, "`fitting_mass` must be positive"),
    (dict(mass_per_length=-0.1), ValueError, "`mass_per_length` must be non-negative"),
    (dict(mass_per_length=0.0, node_mass=0.0), ValueError, "`node_mass`"),
    (dict(crossed_face_diagonals="yes"), TypeError, "`crossed_face_diagonals`"),
    (dict(zeta=1.5), ValueError, "`zeta`"),
    (dict(zeta=0.01, stiffness_proportional_damping=1e-4), ValueError, "`zeta`"),
    (dict(tip_load=None), ValueError, "`tip_load`"),
    (dict(tip_displacement=(0.0, 0.1)), ValueError, "exactly one of `tip_load` and `tip_displacement`"),
    (dict(tip_load=(1.0, 2.0, 3.0)), ValueError, "`tip_load` must be two numbers"),
    (dict(tip_load=(0.0, 0.0)), ValueError, "`tip_load` must not be zero"),
    (dict(tip_load=(float("nan"), 0.0)), ValueError, "`tip_load` must contain only finite"),
    (dict(jointed=truss.MemberSelection(("longeron",), (0, 25))), ValueError, "`jointed.bays`"),
    (dict(jointed=truss.MemberSelection(("batten_diagonal",), None, (3,))), ValueError, "`jointed.positions`"),
    (dict(jointed=(0, 5000)), ValueError, "`jointed` member indices"),
    (dict(jointed=(3, 3)), ValueError, "`jointed` member indices must be unique"),
    (dict(jointed="longeron"), TypeError, "`jointed`"),
    (dict(joint=3.0), TypeError, "`joint`"),
    (dict(joint_by_kind={"strut": JenkinsJoint("J", 1.0, 1.0)}), ValueError, "`joint_by_kind`"),
]


@pytest.mark.parametrize("fields, error, message", BAD_SPECS, ids=[m for _, _, m in BAD_SPECS])
def test_bad_spec_fields_are_refused_naming_the_field(fields, error, message):
    with pytest.raises(error) as info:
        replace(truss.TrussSpec.default(), **fields)
    assert message in str(info.value)


@pytest.mark.parametrize("fields, message", [
    (dict(kinds=("strut",)), "`jointed.kinds`: unknown member kind 'strut'"),
    (dict(kinds="longeron"), "`jointed.kinds`"),
    (dict(bays=(5, 2)), "`jointed.bays`"),
    (dict(positions=(9,)), "`jointed.positions`"),
])
def test_bad_member_selections_are_refused(fields, message):
    with pytest.raises((ValueError, TypeError), match=message.replace("(", r"\(")):
        truss.MemberSelection(**fields)


# -- model files --------------------------------------------------------------------

TRUSS_TOML = (EXAMPLES / "truss.toml").read_text()


def write(tmp_path, text):
    path = tmp_path / "truss.toml"
    path.write_text(text)
    return path


def test_truss_table_options(tmp_path):
    text = TRUSS_TOML.replace("n_bays = 20", "n_bays = 4").replace("bays = [0, 9]", "bays = [0, 1]")
    text = text.replace("mass_per_length = 0.3 ", "density = 2700.0\narea = 1.0e-4")
    text = text.replace("slip_force = 300.0", "friction_coefficient = 0.3\nnormal_load = 1000.0\n"
                        "[truss.joint.face_diagonal]\nstiffness = 2.0e7\nslip_force = 100.0")
    text = text.replace('jointed = { kinds = ["longeron"], bays = [0, 1] }',
                        'jointed = { kinds = ["longeron", "face_diagonal"], bays = [0, 1], positions = [0, 2] }')
    text = text.replace("tip_load = [60.0, 0.0]", "tip_displacement = [0.0, 0.001]")
    model = io.load_model(write(tmp_path, text))
    expected = truss.build_truss(truss.TrussSpec(
        n_bays=4, mass_per_length=0.27, name=model.name,
        joint=JenkinsJoint.from_normal_load("J", 1.0e7, 0.3, 1000.0),
        joint_by_kind={"face_diagonal": JenkinsJoint("J", 2.0e7, 100.0)},
        jointed=truss.MemberSelection(("longeron", "face_diagonal"), (0, 1), (0, 2)),
        tip_load=None, tip_displacement=(0.0, 0.001))).model
    np.testing.assert_allclose(model.structure.mass, expected.structure.mass, rtol=1e-14)
    assert model.structure.joints == expected.structure.joints
    assert [j.slip_force for j in model.structure.joints].count(100.0) == 4
    np.testing.assert_allclose(model.initial_displacement, expected.initial_displacement, rtol=1e-12, atol=1e-15)


def test_an_empty_truss_table_is_the_default(tmp_path, default):
    model = io.load_model(write(tmp_path, "[truss]\n"))
    np.testing.assert_array_equal(model.structure.stiffness, default.structure.stiffness)
    np.testing.assert_array_equal(model.initial_displacement, default.model.initial_displacement)


def test_explicit_member_indices_and_rayleigh_keys(tmp_path):
    text = "[truss]\nn_bays = 2\njointed = [0, 1, 18]\nzeta = 0.01\n[truss.initial]\ntip_load = [5.0, 5.0]\n"
    s = io.load_model(write(tmp_path, text)).structure
    assert s.n_joints == 3
    text = text.replace("zeta = 0.01", "stiffness_proportional_damping = 1e-5")
    s = io.load_model(write(tmp_path, text)).structure
    np.testing.assert_allclose(s.damping, 1e-5 * s.stiffness)


BAD_TOML = [
    (("side = 0.5 ", "sides = 0.5 "), "[truss]: unknown key 'sides'"),
    (("type = \"jenkins\"", "type = \"jenkins\"\ncolour = 1"), "[truss].joint: unknown key 'colour'"),
    (("type = \"jenkins\"", "type = \"rivet\""), "`type` must be one of"),
    (("slip_force = 300.0", ""), "missing field `slip_force`"),
    (("tip_load = [60.0, 0.0]", "tip_force = [60.0, 0.0]"), "[truss].initial: unknown key 'tip_force'"),
    (("tip_load = [60.0, 0.0]", "tip_load = [60.0]"), "`tip_load` must be two numbers"),
    (("tip_load = [60.0, 0.0]", "tip_load = [60.0, 0.0]\ntip_displacement = [0.1, 0.0]"), "exactly one of"),
    (("bays = [0, 9] }", "bays = [0, 9], corners = [1] }"), "[truss].jointed: unknown key 'corners'"),
    (("bays = [0, 9]", "bays = [0, 29]"), "`jointed.bays` must lie within bays 0..19"),
    (('kinds = ["longeron"]', 'kinds = ["strut"]'), "unknown member kind 'strut'"),
    (("n_bays = 20", "n_bays = 20.5"), "`n_bays` must be an integer"),
    (("side = 0.5 ", "side = -0.5 "), "`side` must be positive"),
    (("axial_rigidity = 5.0e6", "axial_rigidity = \"stiff\""), "`axial_rigidity` must be a number"),
    (("mass_per_length = 0.3 ", "mass_per_length = 0.3\ndensity = 2700.0\narea = 1e-4"),
     "`mass_per_length` or `density` and `area`"),
    (("mass_per_length = 0.3 ", "density = 2700.0"), "missing field `area`"),
    (("crossed_face_diagonals = true", "crossed_face_diagonals = 1"), "`crossed_face_diagonals` must be true or false"),
    (("zeta = 0.002", "zeta = 0.002\nmass_proportional_damping = 0.1"), "not both"),
    (("stiffness = 1.0e7", "stiffness = 1.0e7\n[truss.joint.strut]\nstiffness = 1.0"), "unknown key 'strut'"),
    (("[truss]", "[[dof]]\nname = \"x1\"\nmass = 1.0\n[truss]"), "[truss] cannot be combined with [[dof]]"),
    (("[truss]", "[initial]\ndisplacement = { x1 = 1.0 }\n[truss]"), "[truss] cannot be combined with [initial]"),
    ((("crossed_face_diagonals = true", "crossed_face_diagonals = false"),
      ("tip_load = [60.0, 0.0]", "tip_load = [1e3, 0.0]")), "collapse load"),
]


@pytest.mark.parametrize("change, message", BAD_TOML, ids=[m for _, m in BAD_TOML])
def test_bad_truss_tables_are_refused_with_the_reason(tmp_path, change, message):
    text = TRUSS_TOML
    for old, new in (change,) if isinstance(change[0], str) else change:
        assert old in text
        text = text.replace(old, new, 1)
    with pytest.raises(io.ModelError) as info:
        io.load_model(write(tmp_path, text))
    assert message in str(info.value)
    assert "\n" not in str(info.value)
