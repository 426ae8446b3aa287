"""The stuck-modal integrator (``"stuck-modal"``) against references independent of it, and against the exact one.

- ``phi`` functions: closed forms ``(e^z - 1) / z`` etc. where they are
  accurate, and their limits at ``z = 0``;
- nothing slips (large slip force): the motion is linear with the stuck
  stiffness, so it must equal ``scipy.linalg.expm`` of the state matrix to
  round-off whatever the step, and the viscous dissipation must equal the
  trapezoidal quadrature of ``v^T C v`` on a fine history;
- the exact event-driven integrator on the paper's models and on chains,
  within tolerances measured here (stated at each test);
- convergence order: fitted slope of log error against log step;
- the energy balance: its residual is the error of the held joint law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from jointdyn import examples
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.simulate import METHODS, StuckModal, simulate
from jointdyn.simulate.stuck_modal import phi_functions
from jointdyn.structure import Model, Structure

TWO_PI = 2.0 * math.pi


def lowest_period(model) -> float:
    s = model.structure
    return TWO_PI / math.sqrt(scipy.linalg.eigvalsh(s.stuck_stiffness(), s.mass)[0])


def chain_model(n_dof, n_joints, b0_star=3.0, zeta1=0.01):
    """Chain with evenly spread joints, released in its first stuck mode (largest joint stretch ``b0_star x_crit``).

    Mass-proportional damping scaled to ``zeta1`` in the first mode (the
    example's default damping overdamps long chains).
    """
    joints_at = tuple(int(i) for i in np.unique(np.linspace(0, n_dof - 1, n_joints).round()))
    structure = examples.chain(n_dof, joints_at=joints_at).structure
    squares, shapes = scipy.linalg.eigh(structure.stuck_stiffness(), structure.mass)
    structure = Structure(structure.mass, structure.stiffness, 2 * zeta1 * math.sqrt(squares[0]) * structure.mass,
                          structure.joints, structure.connections, structure.dof_names)
    mode = shapes[:, 0] * np.sign(shapes[-1, 0])
    x0 = mode * b0_star * structure.joints[0].x_crit / np.max(np.abs(structure.connections @ mode))
    return Model(structure, x0)


def extrema_error(reference, other):
    """``max |x_k - x_k,ref|`` and ``max |t_k - t_k,ref|`` over signals with equal extremum counts; and how many differ."""
    value_error = time_error = 0.0
    mismatched = 0
    for ref, ext in zip(reference, other):
        if len(ref) != len(ext):
            mismatched += 1
            continue
        if len(ref):
            value_error = max(value_error, float(np.max(np.abs(ref.values - ext.values))))
            time_error = max(time_error, float(np.max(np.abs(ref.times - ext.times))))
    return value_error, time_error, mismatched


def fitted_order(steps, errors) -> float:
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])


# --------------------------------------------------------------------------
# building blocks
# --------------------------------------------------------------------------
def test_phi_functions_against_closed_forms():
    rng = np.random.default_rng(7)
    # where the closed forms lose nothing: |z| in [0.5, 40], Re z <= 1
    z = rng.uniform(-40, 1, 200) + 1j * rng.uniform(-40, 40, 200)
    z = z[np.abs(z) > 0.5]
    phi = phi_functions(z, 3)
    e = np.exp(z)
    np.testing.assert_allclose(phi[0], e, rtol=1e-14)
    np.testing.assert_allclose(phi[1], (e - 1) / z, rtol=1e-13)
    np.testing.assert_allclose(phi[2], (e - 1 - z) / z**2, rtol=1e-12)
    np.testing.assert_allclose(phi[3], (e - 1 - z - z**2 / 2) / z**3, rtol=1e-11)
    # the limits 1/k! at z = 0, and continuity across the series radius |z| = 4
    np.testing.assert_allclose(phi_functions(np.zeros(1), 7)[:, 0], [1 / math.factorial(k) for k in range(8)], rtol=1e-15)
    inside, outside = phi_functions(np.array([3.999999999 - 0.5j, 4.000000001 - 0.5j]), 7).T
    np.testing.assert_allclose(inside, outside, rtol=1e-8)
    # a very fast overdamped mode: no overflow, phi_1 = -1/z
    np.testing.assert_allclose(phi_functions(np.array([-1e6 + 0j]), 2)[1, 0], 1e-6, rtol=1e-12)


def test_registered_and_validated():
    assert METHODS["stuck-modal"] is StuckModal
    result = simulate(examples.single_dof(0.5), 3.0, method="stuck-modal")
    assert result.method == "stuck-modal"
    assert result.diagnostics["dt"] == pytest.approx(3.0 / math.ceil(3.0 / (TWO_PI / 400)))  # default: T1 / 400
    for bad, error in (
        (dict(dt=-1.0), ValueError), (dict(dt="a"), TypeError), (dict(hold="quintic"), ValueError),
        (dict(hold=3), TypeError), (dict(hold="cubic", locate_switches=False), ValueError),
        (dict(locate_switches=1), TypeError), (dict(n_modes=0), ValueError), (dict(n_modes=2.5), TypeError),
        (dict(n_modes=True), TypeError),
    ):
        with pytest.raises(error):
            StuckModal(**bad)


# --------------------------------------------------------------------------
# nothing slips: the linear solution to round-off, whatever the step
# --------------------------------------------------------------------------
def stuck_chain():
    """5-DOF chain, nonproportional damping, joints that never slip (slip force far above any joint force)."""
    model = examples.chain(5, joints_at=(0, 2, 4), slip_force=1e6, initial_displacement=[0.3, -0.2, 0.5, 0.1, -0.4])
    s = model.structure
    damping = 0.02 * s.mass + 0.01 * s.stiffness + 0.05 * np.outer([1, 0, 0, 0, -1], [1, 0, 0, 0, -1])
    return Model(Structure(s.mass, s.stiffness, damping, s.joints, s.connections), model.initial_displacement)


@pytest.mark.parametrize("hold, locate", [("cubic", True), ("linear", True), ("linear", False)])
def test_all_stuck_equals_linear_solution(hold, locate):
    model = stuck_chain()
    s = model.structure
    t_end = 60.0
    times = np.linspace(0.0, t_end, 241)
    # dt far above the highest period (~3.2): the linear part is exact whatever the step
    result = simulate(model, t_end, method=StuckModal(dt=7.3, hold=hold, locate_switches=locate), output_times=times)
    n = s.n_dof
    minv = np.linalg.inv(s.mass)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ s.stuck_stiffness(), -minv @ s.damping]])
    z0 = np.concatenate([model.initial_displacement, np.zeros(n)])
    step = scipy.linalg.expm(a * (times[1] - times[0]))
    reference = np.empty((2 * n, times.size))
    reference[:, 0] = z0
    for k in range(1, times.size):
        reference[:, k] = step @ reference[:, k - 1]
    scale = np.max(np.abs(model.initial_displacement))
    assert np.max(np.abs(result.displacement - reference[:n])) < 1e-12 * scale
    assert np.max(np.abs(result.velocity - reference[n:])) < 1e-12 * scale
    assert result.events == () and result.energy.friction == 0.0
    assert abs(result.energy.relative_residual) < 1e-12
    # extrema: steps this long miss many (as documented), but those found are exact
    first = result.extrema[0]
    assert len(first) >= 3
    for t_k, x_k in zip(first.times, first.values):
        z = scipy.linalg.expm(a * t_k) @ z0
        assert abs(z[n]) < 1e-12 * scale  # velocity zero at the extremum
        assert abs(z[0] - x_k) < 1e-12 * scale
    # with a step below the shortest period every extremum is found: those of the exact method
    fine = simulate(model, t_end, method=StuckModal(dt=0.5, hold=hold, locate_switches=locate))
    exact = simulate(model, t_end)
    value_error, time_error, mismatched = extrema_error(exact.extrema, fine.extrema)
    assert mismatched == 0 and value_error < 1e-12 * scale and time_error < 1e-9
    assert result.rest_position is not None


def test_viscous_energy_against_quadrature():
    """``viscous`` (closed form) against the trapezoidal rule on a fine history, with slip."""
    model = examples.two_dof(0.1, (0.0, 4.0))
    t_end = 30.0
    times = np.linspace(0.0, t_end, 30001)
    result = simulate(model, t_end, method=StuckModal(dt=lowest_period(model) / 100), output_times=times)
    v = result.velocity
    power = np.einsum("it,ij,jt->t", v, model.structure.damping, v)
    quadrature = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(times)))
    assert result.energy.friction > 0.1 * result.energy.initial  # the joint slips
    assert abs(result.energy.viscous - quadrature) < 1e-6 * result.energy.viscous  # trapezoid error ~ h^2


# --------------------------------------------------------------------------
# against the exact integrator
# --------------------------------------------------------------------------
@pytest.mark.parametrize("eps", examples.FIGURE_2_EPS)
def test_single_dof_figure_2_against_exact(eps):
    """Fig. 2 cases, 20 periods, dt = 1/100 of the stuck period: extrema to 1e-7 of B0.

    Measured: 2e-8 (eps 0.1), 1.6e-8 (0.5), 2e-9 (0.9).
    """
    model = examples.single_dof(eps)
    t_end = 20 * TWO_PI
    exact = simulate(model, t_end)
    result = simulate(model, t_end, method=StuckModal(dt=TWO_PI / 100))
    value_error, time_error, mismatched = extrema_error(exact.extrema, result.extrema)
    assert mismatched == 0
    assert value_error < 1e-7 * 5.0 and time_error < 2e-7 * TWO_PI
    assert [(e.joint, e.kind, e.direction) for e in result.events] == [(e.joint, e.kind, e.direction) for e in exact.events]
    assert max(abs(a.time - b.time) for a, b in zip(result.events, exact.events)) < 1e-6
    assert abs(result.energy.relative_residual) < 5e-8
    assert abs(result.energy.friction - exact.energy.friction) < 1e-7 * exact.energy.initial
    np.testing.assert_allclose(result.final_sliders, exact.final_sliders, atol=1e-7)
    assert (result.rest_position is None) == (exact.rest_position is None)
    if exact.rest_position is not None:
        np.testing.assert_allclose(result.rest_position, exact.rest_position, atol=1e-7)


def test_two_dof_against_exact_with_modes():
    """Paper's two-DOF system released at (0, 4), modal extrema too, dt = T1/200.

    Measured: 1.2e-7 of |x0| at T1/100, 2e-9 at T1/400; tolerance 1e-7 at T1/200.
    """
    model = examples.two_dof(0.1, (0.0, 4.0))
    s = model.structure
    _, modes = scipy.linalg.eigh(s.stiffness, s.mass)
    t_end = 15 * lowest_period(model)
    exact = simulate(model, t_end, modes=modes)
    result = simulate(model, t_end, method=StuckModal(dt=lowest_period(model) / 200), modes=modes)
    value_error, time_error, mismatched = extrema_error(exact.extrema + exact.modal_extrema,
                                                        result.extrema + result.modal_extrema)
    assert mismatched == 0
    assert value_error < 1e-7 * 4.0 and time_error < 1e-6
    assert len(result.events) == len(exact.events)
    assert abs(result.energy.relative_residual) < 1e-6


@pytest.mark.parametrize("n_dof, n_joints, steps", [(5, 3, 200), (20, 5, 400)])
def test_chain_against_exact(n_dof, n_joints, steps):
    """Chains, 5 first-mode periods. Step T1/steps resolves the joints' motion.

    Measured (DOF extrema / |x0|): 5/3: 3e-7; 20/5: 5e-7; tolerance 1e-5.
    """
    model = chain_model(n_dof, n_joints)
    period = lowest_period(model)
    t_end = 5 * period
    exact = simulate(model, t_end)
    result = simulate(model, t_end, method=StuckModal(dt=period / steps))
    scale = np.max(np.abs(model.initial_displacement))
    value_error, time_error, mismatched = extrema_error(exact.extrema, result.extrema)
    assert mismatched == 0
    assert value_error < 1e-5 * scale and time_error < 1e-4 * period
    assert len(result.events) == len(exact.events)
    assert abs(result.energy.friction - exact.energy.friction) < 1e-5 * exact.energy.initial
    assert abs(result.energy.relative_residual) < 1e-5


def test_free_free_structure():
    """A rigid-body mode that nothing acts on is removed first, as in the exact method."""
    relative = np.array([[1.0, -1.0], [-1.0, 1.0]])
    structure = Structure(np.diag([1.0, 2.0]), 0.5 * relative, 0.02 * relative, [JenkinsJoint("j", 0.5, 0.5)], [[1.0, -1.0]])
    model = Model(structure, [3.0, -2.0])
    exact = simulate(model, 60.0)
    result = simulate(model, 60.0, method=StuckModal(dt=0.02))
    value_error, _, mismatched = extrema_error(exact.extrema, result.extrema)
    assert mismatched == 0 and value_error < 1e-6


def test_defective_stuck_system_raises():
    """A critically damped stuck system has no modal basis: the error names the cause and the way out."""
    model = Model(Structure.single_dof(1.0, 0.5, 2.0, JenkinsJoint("j", 0.5, 10.0)), [1.0])  # c = 2 sqrt(m k_s)
    with pytest.raises(ValueError, match="defective.*method='exact'"):
        simulate(model, 5.0, method="stuck-modal")


# --------------------------------------------------------------------------
# convergence order and energy balance
# --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "options, low, high",
    [
        (dict(hold="cubic"), 3.5, 4.5),  # measured 4.0
        (dict(hold="linear"), 1.8, 2.3),  # measured 2.0
        (dict(hold="linear", locate_switches=False), 1.7, 2.4),  # measured 2.0-2.2
    ],
)
def test_convergence_order(options, low, high):
    """Fitted slope of the extrema error (SDF, eps = 0.5, 6 periods) against dt = T/25 .. T/200."""
    model = examples.single_dof(0.5)
    t_end = 6 * TWO_PI
    exact = simulate(model, t_end)
    steps = np.array([TWO_PI / 25, TWO_PI / 50, TWO_PI / 100, TWO_PI / 200])
    errors = []
    for dt in steps:
        result = simulate(model, t_end, method=StuckModal(dt=float(dt), **options))
        value_error, _, mismatched = extrema_error(exact.extrema, result.extrema)
        assert mismatched == 0
        errors.append(value_error)
    assert low <= fitted_order(steps, errors) <= high


def test_energy_residual_converges_with_the_joint_law():
    """The residual is the held joint law's error: 4th order for the cubic hold (measured 4.0-4.2)."""
    model = chain_model(5, 3)
    period = lowest_period(model)
    steps = np.array([period / 50, period / 100, period / 200])
    residuals = [abs(simulate(model, 3 * period, method=StuckModal(dt=float(dt))).energy.residual) for dt in steps]
    assert 3.3 <= fitted_order(steps, residuals) <= 4.7
    assert residuals[-1] < 1e-6 * simulate(model, 1.0, method="stuck-modal").energy.initial


# --------------------------------------------------------------------------
# reduced basis
# --------------------------------------------------------------------------
def test_reduced_basis():
    """Lowest modes + static joint modes + x0: an approximation, converging with the number of modes.

    30-DOF chain, 5 joints, 2 periods: history error against the full basis
    (measured, / |x0|): 5 modes 1.0e-2, 15 modes 5.0e-3 (slips excite the
    whole, gapless spectrum of a chain). All modes: no reduction.
    """
    model = chain_model(30, 5)
    period = lowest_period(model)
    t_end = 2 * period
    times = np.linspace(0.0, t_end, 201)
    method = StuckModal(dt=period / 100)
    full = simulate(model, t_end, method=method, output_times=times)
    scale = np.max(np.abs(model.initial_displacement))
    errors = []
    for n_modes in (5, 15):
        reduced = simulate(model, t_end, method=StuckModal(dt=period / 100, n_modes=n_modes), output_times=times)
        assert n_modes + 5 <= reduced.diagnostics["n_modes"] <= n_modes + 6  # modes, static joint responses, x0 (here a mode)
        np.testing.assert_allclose(reduced.displacement[:, 0], model.initial_displacement, atol=1e-12 * scale)
        errors.append(np.max(np.abs(reduced.displacement - full.displacement)) / scale)
    assert errors[1] < errors[0] < 2e-2
    same = simulate(model, 0.1 * period, method=StuckModal(dt=period / 100, n_modes=24))
    assert same.diagnostics["n_modes"] == full.diagnostics["n_modes"]


@pytest.mark.parametrize("case", ["sdf", "two-dof, modes and history", "chain", "truss, reduced basis"])
def test_stuck_blocks_agree_with_single_steps(case):
    from jointdyn.benchmark import _chain, _truss, first_mode

    if case == "sdf":
        model, t_end, kwargs, method = examples.single_dof(0.5), 80.0, {}, {}
    elif case.startswith("two-dof"):
        model = examples.two_dof(0.1, (0.0, 4.0))
        kwargs = dict(modes=first_mode(model)[1], output_times=np.linspace(0.0, 60.0, 301))
        t_end, method = 60.0, {}
    elif case == "chain":
        model, method, kwargs = _chain(30, 5), {}, {}
        t_end = 3 * first_mode(model)[0]
    else:
        model, method, kwargs = _truss(4, 4, tip_load=300.0), {"n_modes": 8}, {}
        t_end = 5 * first_mode(model)[0]
        kwargs = dict(modes=first_mode(model)[1])
    blocks = simulate(model, t_end, method=StuckModal(**method), **kwargs)
    single = simulate(model, t_end, method=StuckModal(batched=False, **method), **kwargs)
    scale = float(np.max(np.abs(model.initial_displacement)))
    assert [(e.joint, e.kind, e.direction) for e in blocks.events] == [(e.joint, e.kind, e.direction) for e in single.events]
    np.testing.assert_allclose([e.time for e in blocks.events], [e.time for e in single.events], rtol=0, atol=1e-11 * t_end)
    for a, b in zip(blocks.extrema + (blocks.modal_extrema or ()), single.extrema + (single.modal_extrema or ())):
        assert len(a) == len(b)
        np.testing.assert_allclose(a.times, b.times, rtol=0, atol=1e-10 * t_end)
        np.testing.assert_allclose(a.values, b.values, rtol=0, atol=1e-10 * scale)
    for field in ("remaining", "viscous", "friction"):
        assert getattr(blocks.energy, field) == pytest.approx(getattr(single.energy, field), abs=1e-10 * single.energy.initial)
    if blocks.displacement is not None:
        np.testing.assert_allclose(blocks.displacement, single.displacement, rtol=0, atol=1e-11 * scale)
        np.testing.assert_allclose(blocks.velocity, single.velocity, rtol=0, atol=1e-10 * scale)
    assert blocks.n_steps == single.n_steps
    with pytest.raises(TypeError, match="batched"):
        StuckModal(batched="yes")
