"""Craig-Bampton reduction: closed forms, the all-modes limit, convergence, static exactness, a 10^5-DOF model."""

import time

import numpy as np
import pytest
import scipy.linalg
import scipy.sparse as sparse
import scipy.sparse.linalg as sparse_linalg

import fe_models
from jointdyn.fe import DofMap, FEMatrices
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.reduce import ReductionError, craig_bampton
from jointdyn.simulate import simulate
from jointdyn.structure import Model, Structure


def _eigenvalues(structure, stuck=True):
    stiffness = structure.stuck_stiffness() if stuck else structure.stiffness
    return scipy.linalg.eigh(stiffness, structure.mass, eigvals_only=True)


def test_fixed_interface_modes_of_a_bar_are_the_fixed_fixed_closed_form():
    """Holding the tip of a fixed-free bar leaves a fixed-fixed bar: omega_k = k pi (L = EA = m = 1)."""
    bar = fe_models.bar(3000)
    reduction = craig_bampton(bar, keep=["node 3001 x"], cutoff_omega=30.5 * np.pi, n_check=0)
    assert reduction.n_modes == 30  # the cut-off loop needed more than its first 20 modes
    k = np.arange(1, 31)
    np.testing.assert_allclose(reduction.fixed_interface_omega, fe_models.chain_omega(k * np.pi / 3000, 3000),
                               rtol=1e-10)  # the discrete model's closed form
    np.testing.assert_allclose(reduction.fixed_interface_omega, np.pi * k, rtol=5e-5)  # the continuum's


def test_reduced_bar_and_beam_frequencies_match_the_closed_forms():
    bar = fe_models.bar(2000)
    reduction = craig_bampton(bar, keep=["node 2001 x"], n_modes=40, n_check=3)
    k = np.arange(1, 4)
    discrete = fe_models.chain_omega((2 * k - 1) * np.pi / 4000, 2000)
    np.testing.assert_allclose(reduction.check.omega_full, discrete, rtol=1e-10)
    np.testing.assert_allclose(reduction.check.omega_reduced, discrete, rtol=1e-5)
    np.testing.assert_allclose(reduction.check.omega_reduced, fe_models.bar_omega(k), rtol=1e-5)
    beam = fe_models.cantilever(60)
    reduction = craig_bampton(beam, keep=["node 61 z", "node 31 z"], n_modes=20, n_check=4)
    exact = fe_models.cantilever_omega(np.arange(1, 5))
    np.testing.assert_allclose(reduction.check.omega_full, exact, rtol=1e-6)
    np.testing.assert_allclose(reduction.check.omega_reduced, exact, rtol=1e-5)
    assert reduction.check.min_mac > 1 - 1e-6


def _jointed_beam(n_elements=12):
    """A cantilever with a Jenkins joint from its tip to ground in z and one between two interior nodes."""
    beam = fe_models.cantilever(n_elements)
    joints = (JenkinsJoint("tip", 50.0, 0.02), JenkinsJoint("mid", 20.0, 0.01))
    b = np.zeros((2, beam.n_dof))
    b[0, beam.dof_map.find(f"node {n_elements + 1} z")] = 1.0
    b[1, beam.dof_map.find("node 5 z")] = 1.0
    b[1, beam.dof_map.find("node 9 z")] = -1.0
    return beam, joints, b


def test_keeping_every_interior_mode_reproduces_the_full_model():
    beam, joints, b = _jointed_beam()
    beam = beam.with_rayleigh_damping(0.05, 1e-4)
    n_interior = beam.n_dof - 3
    reduction = craig_bampton(beam, joints, b, n_modes=n_interior, n_check=5)
    full = Structure(beam.mass.toarray(), beam.stiffness.toarray(), beam.damping.toarray(), joints, b,
                     beam.dof_map.names())
    np.testing.assert_allclose(_eigenvalues(reduction.structure), _eigenvalues(full), rtol=1e-9)
    np.testing.assert_allclose(_eigenvalues(reduction.structure, stuck=False), _eigenvalues(full, stuck=False),
                               rtol=1e-9, atol=1e-9)
    assert reduction.check.max_relative_error < 1e-9 and reduction.check.min_mac > 1 - 1e-12
    # and so does a transient with slipping joints: released from the same displacement of the boundary DOFs
    x0_full = np.linalg.solve(full.stuck_stiffness(), 0.2 * full.connections[0])
    x0_reduced = np.linalg.solve(reduction.basis, x0_full)
    t_end = 3 * 2 * np.pi / np.sqrt(_eigenvalues(full)[0])
    tip = full.dof_index("n13.z")
    response_full = simulate(Model(full, x0_full), t_end, extrema_dofs=[tip])
    response_reduced = simulate(Model(reduction.structure, x0_reduced), t_end, extrema_dofs=["n13.z"])
    extrema_full = response_full.extrema[tip]
    extrema_reduced = response_reduced.extrema[reduction.structure.dof_index("n13.z")]
    assert response_full.n_events > 4 and len(extrema_full) == len(extrema_reduced) > 4
    np.testing.assert_allclose(extrema_reduced.values, extrema_full.values, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(extrema_reduced.times, extrema_full.times, rtol=1e-7)


def test_damping_is_projected():
    beam, joints, b = _jointed_beam()
    damped = beam.with_rayleigh_damping(0.5, 2e-3)
    reduction = craig_bampton(damped, joints, b, n_modes=6, n_check=0)
    basis = reduction.basis
    expected = 0.5 * basis.T @ (beam.mass @ basis) + 2e-3 * basis.T @ (beam.stiffness @ basis)
    np.testing.assert_allclose(reduction.structure.damping, expected, atol=1e-12 * np.abs(expected).max())


def test_reduced_frequencies_are_upper_bounds_that_converge_with_the_number_of_modes():
    bar = fe_models.bar(400)
    joint = JenkinsJoint("J", 0.8, 0.01)
    b = np.zeros((1, bar.n_dof))
    b[0, bar.dof_map.find("node 201 x")] = 1.0
    previous = None
    errors = []
    for n_modes in (0, 1, 2, 4, 8, 16, 32):
        check = craig_bampton(bar, [joint], b, keep=["node 401 x"], n_modes=n_modes, n_check=2).check
        assert np.all(check.omega_reduced >= check.omega_full * (1 - 1e-12))  # Rayleigh-Ritz
        if previous is not None:
            assert np.all(check.omega_reduced <= previous * (1 + 1e-12))  # nested subspaces
        previous = check.omega_reduced
        errors.append(check.relative_error[1])
    assert errors[-1] < 5e-5 and np.all(np.diff(errors) < 0)


def test_a_static_load_on_boundary_dofs_gives_the_full_static_response_exactly():
    beam, joints, b = _jointed_beam(40)
    load_dofs = ["node 41 z", "node 21 ry"]
    reduction = craig_bampton(beam, joints, b, keep=load_dofs, n_modes=3, n_check=0)
    force = np.zeros(beam.n_dof)
    force[beam.dof_map.find("node 41 z")] = 1.5
    force[beam.dof_map.find("node 21 ry")] = -0.4
    stuck = beam.stiffness + sparse.csr_matrix(b.T * np.array([50.0, 20.0])) @ sparse.csr_matrix(b)
    x_full = sparse_linalg.spsolve(stuck.tocsc(), force)
    x_reduced = np.linalg.solve(reduction.structure.stuck_stiffness(), reduction.basis.T @ force)
    np.testing.assert_allclose(x_reduced[:reduction.n_boundary], x_full[reduction.boundary], rtol=1e-10)
    np.testing.assert_allclose(x_reduced[reduction.n_boundary:], 0.0, atol=1e-10 * np.abs(x_full).max())
    np.testing.assert_allclose(reduction.expand(x_reduced), x_full, rtol=1e-9, atol=1e-12 * np.abs(x_full).max())


def test_reduced_model_names_and_connections():
    beam, joints, b = _jointed_beam()
    reduction = craig_bampton(beam, joints, b, n_modes=4, n_check=0)
    structure = reduction.structure
    assert structure.dof_names == ("n5.z", "n9.z", "n13.z", "q1", "q2", "q3", "q4")
    np.testing.assert_array_equal(structure.connections, [[0, 0, 1, 0, 0, 0, 0], [1, -1, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(reduction.structure.stiffness[3:, 3:], np.diag(reduction.fixed_interface_omega ** 2),
                               rtol=1e-10, atol=1e-8 * reduction.fixed_interface_omega[-1] ** 2)
    np.testing.assert_allclose(reduction.structure.mass[3:, 3:], np.eye(4), atol=1e-12)
    assert "Craig-Bampton 24 -> 7 DOFs (3 boundary + 4 fixed-interface modes)" in reduction.summary()


def test_refusals():
    beam, joints, b = _jointed_beam()
    with pytest.raises(ValueError, match="give exactly one of `n_modes` and `cutoff_omega`"):
        craig_bampton(beam, joints, b)
    with pytest.raises(ValueError, match="give exactly one of `n_modes` and `cutoff_omega`"):
        craig_bampton(beam, joints, b, n_modes=2, cutoff_omega=10.0)
    with pytest.raises(ReductionError, match="`n_modes` = 30 exceeds the 21 interior DOFs"):
        craig_bampton(beam, joints, b, n_modes=30)
    with pytest.raises(ValueError, match="unknown node 99"):
        craig_bampton(beam, joints, b, keep=["node 99 z"], n_modes=2)
    with pytest.raises(ValueError, match="`connections` must have shape \\(n_joints, n_dof\\) = \\(2, 24\\)"):
        craig_bampton(beam, joints, b[:, :10], n_modes=2)
    with pytest.raises(ValueError, match="`cutoff_omega` must be positive"):
        craig_bampton(beam, joints, b, cutoff_omega=-1.0)
    bar = fe_models.bar(500)
    with pytest.raises(ReductionError, match="lies above 497 of the 499 interior modes"):
        craig_bampton(bar, keep=[499], cutoff_omega=1e9, n_check=0)
    # a free body that the boundary does not hold: a second bar, unconstrained and unconnected
    bar = fe_models.bar(4)
    free = sparse.block_diag([bar.stiffness, sparse.csr_matrix([[1.0, -1.0], [-1.0, 1.0]])]).tocsr()
    mass = sparse.block_diag([bar.mass, sparse.identity(2)]).tocsr()
    model = FEMatrices(mass, free, None, DofMap(np.arange(1, 7), np.ones(6, dtype=int)))
    with pytest.raises(ReductionError, match="the interior stiffness K_ii is singular"):
        craig_bampton(model, keep=[3], n_modes=1)


def test_a_1e5_dof_plane_model_reduces(record_property):
    """110,000 DOFs (a 2500 x 21 plane-stress strip), four joints to ground: reduce, check, time (reported)."""
    nx, ny = 2500, 21
    start = time.perf_counter()
    strip = fe_models.plane_strip(nx, ny)
    build = time.perf_counter() - start
    joints = [JenkinsJoint(f"J{k}", 1e-3, 1e-5) for k in range(4)]
    rows = [strip.dof_map.index(fe_models.strip_node(i, ny, ny), "z") for i in (nx // 4, nx // 2, 3 * nx // 4, nx)]
    b = sparse.csr_matrix((np.ones(4), (np.arange(4), rows)), shape=(4, strip.n_dof))
    reduction = craig_bampton(strip, joints, b, n_modes=20, n_check=6)
    assert strip.n_dof == 110_000 and reduction.structure.n_dof == 24
    assert reduction.check.max_relative_error < 1e-3 and reduction.check.min_mac > 0.9999
    record_property("build_and_check_s", build)
    record_property("reduction_s", reduction.wall_time_s)
    record_property("summary", reduction.summary())
    print(f"\n{strip.n_dof} DOFs: built and checked in {build:.2f} s; {reduction.summary()}")
