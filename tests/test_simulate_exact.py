"""The exact (event-driven) integrator against references independent of it.

References, none taken from the code's own output:

- the closed-form damped linear oscillator (``slip_force -> inf``: stuck for
  ever, stiffness ``k + kd``), in all damping regimes;
- the piecewise closed form of the undamped SDF Jenkins system (harmonic
  stuck and slip phases, switch times from ``arccos`` / ``atan2``);
- ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-12) restarted phase by phase
  at every stick/slip switch (written here, not shared with the package);
- energy identities of the Jenkins element (NOTES.md §4).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.simulate import METHODS, Exact, _phase, simulate
from jointdyn.structure import Model, Structure


# --------------------------------------------------------------------------
# models
# --------------------------------------------------------------------------
def sdf_model(mass, stiffness, damping, joint_stiffness, slip_force, b0):
    joint = JenkinsJoint("joint", joint_stiffness, slip_force)
    return Model(Structure.single_dof(mass, stiffness, damping, joint), [b0])


def fig2_model(eps, damping=0.02, b0=5.0):
    """Paper Fig. 2: m = k + kd = muN / kd = 1, eps = kd / (k + kd)."""
    return sdf_model(1.0, 1.0 - eps, damping, eps, eps, b0)


def chain_model():
    """3-DOF chain, joint 'a' from DOF 1 to ground, joint 'b' between DOFs 2 and 3."""
    mass = np.diag([1.0, 1.5, 0.8])
    stiffness = np.array([[3.0, -1.2, 0.0], [-1.2, 2.5, -1.3], [0.0, -1.3, 1.3]])
    damping = 0.01 * stiffness + 0.02 * mass
    joints = [JenkinsJoint("a", 1.5, 0.6), JenkinsJoint("b", 0.8, 0.3)]
    connections = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 1.0]])
    structure = Structure(mass, stiffness, damping, joints, connections)
    return Model(structure, [2.0, -1.0, 3.0])


def free_free_model():
    """Two masses joined by a spring, a damper and a joint; no ground (rigid-body mode)."""
    relative = np.array([[1.0, -1.0], [-1.0, 1.0]])
    structure = Structure(
        np.diag([1.0, 2.0]), 0.5 * relative, 0.02 * relative, [JenkinsJoint("j", 0.5, 0.5)], [[1.0, -1.0]]
    )
    return Model(structure, [3.0, -2.0])


# --------------------------------------------------------------------------
# independent references
# --------------------------------------------------------------------------
def linear_displacement(mass, damping, stiffness, x0, t):
    """Free response from rest of ``m x'' + c x' + k x = 0``, all damping regimes."""
    t = np.asarray(t, dtype=float)
    omega = math.sqrt(stiffness / mass)
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    if zeta < 1.0:
        omega_d = omega * math.sqrt(1.0 - zeta**2)
        return x0 * np.exp(-zeta * omega * t) * (np.cos(omega_d * t) + zeta * omega / omega_d * np.sin(omega_d * t))
    if zeta == 1.0:
        return x0 * np.exp(-omega * t) * (1.0 + omega * t)
    root = math.sqrt(zeta**2 - 1.0)
    r1, r2 = -omega * (zeta - root), -omega * (zeta + root)
    return x0 * (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)


def linear_extrema(mass, damping, stiffness, x0, t_end):
    """Extrema of the underdamped free response from rest: ``v = 0`` at ``n pi / omega_d``."""
    omega = math.sqrt(stiffness / mass)
    zeta = damping / (2.0 * math.sqrt(stiffness * mass))
    omega_d = omega * math.sqrt(1.0 - zeta**2)
    times = np.pi / omega_d * np.arange(1, int(t_end * omega_d / np.pi) + 1)
    return times, x0 * (-1.0) ** np.arange(1, times.size + 1) * np.exp(-zeta * omega * times)


def undamped_sdf_closed_form(mass, stiffness, joint_stiffness, slip_force, b0, t_end):
    """Extrema of the undamped SDF Jenkins system, phase by phase in closed form.

    Returns the extrema times and values, and the rest position (the centre
    of the final stuck oscillation) or None if still slipping at `t_end`.

    From an extremum ``x_s`` (``v = 0``, stuck, slider ``y``) the stuck motion is
    ``x_p + (x_s - x_p) cos(w1 t)``. If the force at the other turning point stays
    below the slip force the motion is periodic for ever; otherwise the joint
    slips where ``kd (x - y) = s muN`` and the slip phase is harmonic about
    ``-s muN / k`` until the velocity vanishes.
    """
    k, kd, mun = stiffness, joint_stiffness, slip_force
    x_crit = mun / kd
    w1, w2 = math.sqrt((k + kd) / mass), math.sqrt(k / mass)
    t, x_s, y = 0.0, b0, b0 - x_crit
    times, values = [], []
    while True:
        x_p = kd * y / (k + kd)
        amplitude = x_s - x_p
        x_other = x_p - amplitude
        force_other = kd * (x_other - y)
        if abs(force_other) <= mun:  # stuck for ever
            turning = [x_other, x_s]
            n = 0
            while t + (n + 1) * math.pi / w1 <= t_end:
                times.append(t + (n + 1) * math.pi / w1)
                values.append(turning[n % 2])
                n += 1
            return np.array(times), np.array(values), x_p
        s = math.copysign(1.0, force_other)
        x_slip = y + s * x_crit
        tau_1 = math.acos((x_slip - x_p) / amplitude) / w1
        v_slip = -amplitude * w1 * math.sin(w1 * tau_1)
        x_e = -s * mun / k
        a2 = math.hypot(x_slip - x_e, v_slip / w2)
        theta0 = math.atan2(-v_slip / w2, x_slip - x_e)
        m = math.floor(theta0 / math.pi) + 1
        tau_2 = (m * math.pi - theta0) / w2
        t = t + tau_1 + tau_2
        if t > t_end:
            return np.array(times), np.array(values), None
        x_s = x_e + a2 * math.cos(m * math.pi)
        times.append(t)
        values.append(x_s)
        y = x_s - s * x_crit


def solve_ivp_reference(model, t_end):
    """Event-driven reference with ``solve_ivp``, restarted at every switch.

    Joints at the slip limit slip when their stretch rate (or, if zero, its
    acceleration) points outward. ``max_step`` of 1/40 of the shortest stuck
    period so that short slips are not stepped over.

    Returns extrema (times, values per DOF), friction energy, final sliders.
    """
    structure = model.structure
    mass, damping, stiffness = structure.mass, structure.damping, structure.stiffness
    b = structure.connections
    kd = np.array([j.stiffness for j in structure.joints])
    mun = np.array([j.slip_force for j in structure.joints])
    n, nj = structure.n_dof, len(kd)
    inverse_mass = np.linalg.inv(mass)
    omega_max = math.sqrt(np.max(np.linalg.eigvals(inverse_mass @ structure.stuck_stiffness()).real))
    max_step = 2.0 * math.pi / omega_max / 40.0
    x = np.array(model.initial_displacement, dtype=float)
    v = np.zeros(n)
    stretch = b @ x
    y = np.sign(stretch) * np.maximum(np.abs(stretch) - mun / kd, 0.0)
    state = np.zeros(nj, dtype=int)

    def forces(x):
        return np.where(state == 0, kd * (b @ x - y), state * mun)

    def rhs(t, z):
        return np.concatenate([z[n:], inverse_mass @ (-damping @ z[n:] - stiffness @ z[:n] - b.T @ forces(z[:n]))])

    def decide(x, v):
        f = kd * (b @ x - y)
        a = inverse_mass @ (-damping @ v - stiffness @ x - b.T @ forces(x))
        for j in range(nj):
            if state[j] == 0 and abs(abs(f[j]) - mun[j]) <= 1e-9 * mun[j]:
                s = np.sign(f[j])
                rate = s * b[j] @ v
                if rate > 1e-9 or (abs(rate) <= 1e-9 and s * b[j] @ a > 0):
                    state[j] = s

    decide(x, v)
    t = 0.0
    ext_t = [[] for _ in range(n)]
    ext_x = [[] for _ in range(n)]
    friction = 0.0
    while t < t_end:
        events, kinds = [], []
        for j in range(nj):
            if state[j] == 0:
                for s in (1, -1):
                    g = lambda t, z, j=j, s=s: kd[j] * (b[j] @ z[:n] - y[j]) - s * mun[j]  # noqa: E731
                    g.terminal, g.direction = True, s
                    events.append(g)
                    kinds.append(("slip", j, s))
            else:
                g = lambda t, z, j=j: b[j] @ z[n:]  # noqa: E731
                g.terminal, g.direction = True, -state[j]
                events.append(g)
                kinds.append(("stick", j, 0))
        for i in range(n):
            g = lambda t, z, i=i: z[n + i]  # noqa: E731
            g.terminal = False
            events.append(g)
            kinds.append(("extremum", i, 0))
        sol = solve_ivp(
            rhs, (t, t_end), np.concatenate([x, v]), method="DOP853",
            rtol=1e-12, atol=1e-14, events=events, max_step=max_step,
        )
        for k, (kind, i, _) in enumerate(kinds):
            if kind == "extremum":
                for te, ze in zip(sol.t_events[k], sol.y_events[k]):
                    if te > t + 1e-9:
                        ext_t[i].append(te)
                        ext_x[i].append(ze[i])
        z = sol.y[:, -1]
        x_new, v = z[:n], z[n:]
        for j in np.flatnonzero(state):
            friction += mun[j] * abs(b[j] @ (x_new - x))
        x, t = x_new, sol.t[-1]
        if sol.status == 1:
            for k, (kind, j, s) in enumerate(kinds):
                if kind == "slip" and len(sol.t_events[k]) and abs(sol.t_events[k][-1] - t) < 1e-12 * max(1.0, t):
                    state[j] = s
            for j in range(nj):  # every slipping joint whose stretch rate vanished sticks
                if state[j] != 0 and abs(b[j] @ v) < 1e-9:
                    y[j] = b[j] @ x - state[j] * mun[j] / kd[j]
                    state[j] = 0
            for i in range(n):  # an extremum exactly at the switch
                if abs(v[i]) < 1e-9 and not (ext_t[i] and abs(ext_t[i][-1] - t) < 1e-9):
                    ext_t[i].append(t)
                    ext_x[i].append(x[i])
            decide(x, v)
    return [np.array(a) for a in ext_t], [np.array(a) for a in ext_x], friction, y


def assert_extrema_match(result, times, values, tol):
    for dof, (ref_t, ref_x) in enumerate(zip(times, values)):
        got = result.extrema[dof]
        assert len(got) == len(ref_t), f"DOF {dof}: {len(got)} extrema, reference {len(ref_t)}"
        np.testing.assert_allclose(got.times, ref_t, rtol=0, atol=tol)
        np.testing.assert_allclose(got.values, ref_x, rtol=0, atol=tol)


# --------------------------------------------------------------------------
# linear limits
# --------------------------------------------------------------------------
@pytest.mark.parametrize("damping", [0.0, 0.02, 0.7, 2.0, 5.0], ids=["c0", "under", "under07", "critical", "over"])
def test_stuck_for_ever_is_the_linear_oscillator_with_k_plus_kd(damping):
    # slip force far above anything reached: stiffness k + kd = 1, critical damping at c = 2
    model = sdf_model(1.0, 0.4, damping, 0.6, 1e9, 2.0)
    t_end = 40.0
    t_out = np.linspace(0.0, t_end, 801)
    result = simulate(model, t_end, output_times=t_out)
    np.testing.assert_allclose(result.displacement[0], linear_displacement(1.0, damping, 1.0, 2.0, t_out), atol=1e-12)
    assert result.n_events == 0 and result.n_steps == 1
    if damping < 2.0:
        times, values = linear_extrema(1.0, damping, 1.0, 2.0, t_end)
        assert_extrema_match(result, [times], [values], 1e-11)
    else:
        assert len(result.extrema[0]) == 0
    if damping == 2.0:  # defective state matrix: the matrix-exponential path
        assert result.diagnostics["n_fallback_phases"] == 1
    energy = result.energy
    assert abs(energy.relative_residual) < 1e-12
    np.testing.assert_allclose(result.rest_position, [0.0], atol=1e-15)


def test_tiny_slip_force_approaches_the_linear_oscillator_with_k():
    # muN -> 0: a free system with stiffness k and a friction force of size muN
    model = sdf_model(1.0, 0.5, 0.05, 0.5, 1e-5, 2.0)
    result = simulate(model, 30.0)
    times, values, _, _ = solve_ivp_reference(model, 30.0)
    assert_extrema_match(result, times, values, 1e-8)
    _, lin_x = linear_extrema(1.0, 0.05, 0.5, 2.0, 30.0)
    # friction of 1e-5 moves the turning points by O(muN / k) per half cycle
    np.testing.assert_allclose(result.extrema[0].values, lin_x[: len(result.extrema[0])], atol=1e-3)
    assert abs(result.energy.relative_residual) < 1e-11


# --------------------------------------------------------------------------
# closed form of the undamped Jenkins system
# --------------------------------------------------------------------------
@pytest.mark.parametrize("samples", [16, 9])
@pytest.mark.parametrize("eps", [0.3, 0.5, 0.8, 0.9])
def test_undamped_sdf_against_piecewise_closed_form(eps, samples):
    # eps = 0.5 has a slip of 0.02 time units at t = 21.03 where the stuck
    # oscillation overshoots the slip force by 8e-5: with 9 samples per period
    # no sample falls into it, so only the local-minimum check finds it
    model = fig2_model(eps, damping=0.0)
    t_end = 60.0
    times, values, rest = undamped_sdf_closed_form(1.0, 1.0 - eps, eps, eps, 5.0, t_end)
    result = simulate(model, t_end, method=Exact(samples_per_period=samples))
    assert_extrema_match(result, [times], [values], 1e-10)
    assert abs(result.energy.relative_residual) < 1e-12
    assert result.energy.viscous == 0.0
    # c = 0: the final stuck oscillation goes on for ever, touching the slip force
    if rest is None:
        assert result.rest_position is None
    else:
        assert result.rest_position[0] == pytest.approx(rest, abs=1e-12)


# --------------------------------------------------------------------------
# against solve_ivp
# --------------------------------------------------------------------------
@pytest.mark.parametrize("eps", [0.1, 0.5, 0.8, 0.9])
def test_fig2_cases_against_solve_ivp(eps):
    model = fig2_model(eps)
    t_end = 40.0
    result = simulate(model, t_end)
    times, values, friction, sliders = solve_ivp_reference(model, t_end)
    assert_extrema_match(result, times, values, 1e-8)
    np.testing.assert_allclose(result.final_sliders, sliders, atol=1e-8)
    energy = result.energy
    np.testing.assert_allclose(energy.friction, friction, rtol=1e-9)
    assert abs(energy.relative_residual) < 1e-11
    assert energy.friction > 0.1 * energy.initial
    assert energy.viscous > 0.0


def test_chain_against_solve_ivp():
    model = chain_model()
    result = simulate(model, 40.0)
    times, values, friction, sliders = solve_ivp_reference(model, 40.0)
    assert_extrema_match(result, times, values, 1e-8)
    np.testing.assert_allclose(result.final_sliders, sliders, atol=1e-8)
    assert abs(result.energy.relative_residual) < 1e-11
    np.testing.assert_allclose(result.energy.friction, friction, rtol=1e-9)
    assert {event.joint for event in result.events} == {0, 1}


def test_free_free_structure_against_solve_ivp():
    # rigid-body mode with K u = C u = b u = 0: removed, every phase stays on the eigen path
    model = free_free_model()
    result = simulate(model, 40.0)
    times, values, _, _ = solve_ivp_reference(model, 40.0)
    assert_extrema_match(result, times, values, 1e-8)
    assert result.diagnostics["n_fallback_phases"] == 0
    assert abs(result.energy.relative_residual) < 1e-11
    # the mass centre does not move
    mass = np.diag([1.0, 2.0])
    centre = np.sum(mass @ result.rest_position) / 3.0
    assert centre == pytest.approx(np.sum(mass @ [3.0, -2.0]) / 3.0, abs=1e-12)


@pytest.mark.parametrize("seed", [11, 12])
def test_random_three_dof_systems_against_solve_ivp(seed):
    rng = np.random.default_rng(seed)
    n, nj = 3, 3
    a = rng.normal(size=(n, n))
    stiffness = 0.5 * a @ a.T + 0.1 * np.eye(n)
    mass = np.diag(rng.uniform(0.5, 2.0, n))
    damping = 0.02 * stiffness + 0.01 * mass
    connections = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -1.0], [-1.0, 0.0, 1.0]])
    joints = [JenkinsJoint(f"j{i}", rng.uniform(0.3, 2.0), rng.uniform(0.1, 1.0)) for i in range(nj)]
    model = Model(Structure(mass, stiffness, damping, joints, connections), rng.normal(size=n) * 3.0)
    result = simulate(model, 30.0)
    times, values, _, _ = solve_ivp_reference(model, 30.0)
    assert_extrema_match(result, times, values, 1e-8)
    assert abs(result.energy.relative_residual) < 1e-11


# --------------------------------------------------------------------------
# energy identities of the Jenkins element
# --------------------------------------------------------------------------
def test_friction_energy_per_half_cycle_and_cycle():
    eps = 0.5
    model = fig2_model(eps)
    x_crit, slip_force = 1.0, eps
    first = simulate(model, 20.0).extrema[0]
    t1, x1 = first.times[0], first.values[0]
    t2, x2 = first.times[1], first.values[1]
    assert x1 < -x_crit and x2 > x_crit  # slips in both half-cycles
    # half-cycle: the slider travels B0 + |x1| - 2 x_crit
    half = simulate(model, t1).energy
    assert half.friction == pytest.approx(slip_force * (5.0 + abs(x1) - 2 * x_crit), rel=1e-12)
    # cycle: 4 muN (B - x_crit) with B the mean of the four half-amplitudes,
    # which is the describing-function loss -pi B F_s(B) (linear in B)
    full = simulate(model, t2).energy
    b_mean = (5.0 + 2 * abs(x1) + x2) / 4.0
    _, quadrature = JenkinsJoint("j", eps, eps).fourier_coefficients(b_mean)
    assert full.friction == pytest.approx(4 * slip_force * (b_mean - x_crit), rel=1e-12)
    assert full.friction == pytest.approx(-math.pi * b_mean * quadrature, rel=1e-12)


def test_undamped_first_half_cycle_from_energy_balance():
    # c = 0: 0.5 k (B0^2 - a^2) = muN (B0 + a - 2 x_crit) with a = |x1|
    k, kd, mun, b0 = 0.4, 0.6, 0.3, 5.0
    x_crit = mun / kd
    a = np.roots([0.5 * k, mun, mun * (b0 - 2 * x_crit) - 0.5 * k * b0**2])
    a = float(np.max(a.real))
    result = simulate(sdf_model(1.0, k, 0.0, kd, mun, b0), 10.0)
    assert result.extrema[0].values[0] == pytest.approx(-a, abs=1e-12)


# --------------------------------------------------------------------------
# switches at the same instant, cache, paths
# --------------------------------------------------------------------------
def test_symmetric_two_dof_equals_sdf_with_doubled_joint():
    m, k, c, kd, mun, coupling = 1.0, 0.5, 0.02, 0.5, 0.5, 0.7
    stiffness = np.array([[k + coupling, -coupling], [-coupling, k + coupling]])
    joints = [JenkinsJoint("left", kd, mun), JenkinsJoint("right", kd, mun)]
    structure = Structure(m * np.eye(2), stiffness, c * np.eye(2), joints, np.eye(2))
    modes = np.array([[1.0, 1.0], [1.0, -1.0]]) / math.sqrt(2 * m)
    pair = simulate(Model(structure, [5.0, 5.0]), 60.0, modes=modes)
    # the symmetric motion: total mass 2m, stiffness 2k, damping 2c, one joint 2kd, 2muN
    single = simulate(sdf_model(2 * m, 2 * k, 2 * c, 2 * kd, 2 * mun, 5.0), 60.0)
    reference = single.extrema[0]
    assert len(reference) > 10
    for dof in range(2):
        np.testing.assert_allclose(pair.extrema[dof].times, reference.times, atol=1e-12)
        np.testing.assert_allclose(pair.extrema[dof].values, reference.values, atol=1e-12)
    # both joints switch together, in the same events as the single joint
    assert pair.n_events == 2 * single.n_events
    for left, right in zip(pair.events[::2], pair.events[1::2]):
        assert left.time == right.time and left.kind == right.kind and {left.joint, right.joint} == {0, 1}
    np.testing.assert_allclose(pair.modal_extrema[0].values, math.sqrt(2 * m) * reference.values, atol=1e-11)
    assert len(pair.modal_extrema[1]) == 0  # antisymmetric mode never excited
    assert pair.energy.friction == pytest.approx(single.energy.friction, rel=1e-12)


def test_two_identical_joints_on_one_dof():
    joints = [JenkinsJoint("a", 0.5, 0.5), JenkinsJoint("b", 0.5, 0.5)]
    structure = Structure([[2.0]], [[1.0]], [[0.04]], joints, [[1.0], [1.0]])
    pair = simulate(Model(structure, [5.0]), 60.0)
    single = simulate(sdf_model(2.0, 1.0, 0.04, 1.0, 1.0, 5.0), 60.0)
    np.testing.assert_allclose(pair.extrema[0].times, single.extrema[0].times, atol=1e-12)
    np.testing.assert_allclose(pair.extrema[0].values, single.extrema[0].values, atol=1e-12)


def test_patterns_are_factorised_once():
    result = simulate(fig2_model(0.1), 100.0)
    assert result.n_steps > 30  # many stick and slip phases ...
    assert result.diagnostics["n_factorizations"] == 2  # ... of only two linear systems
    assert result.diagnostics["n_patterns"] == 2


def test_matrix_exponential_path_agrees_with_eigen_path(monkeypatch):
    model = fig2_model(0.5)
    eigen = simulate(model, 30.0)
    monkeypatch.setattr(_phase, "CONDITION_LIMIT", 0.0)  # force the fallback everywhere
    fallback = simulate(model, 30.0)
    assert fallback.diagnostics["n_fallback_phases"] == fallback.n_steps
    np.testing.assert_allclose(fallback.extrema[0].times, eigen.extrema[0].times, atol=1e-12)
    np.testing.assert_allclose(fallback.extrema[0].values, eigen.extrema[0].values, atol=1e-12)
    assert abs(fallback.energy.relative_residual) < 1e-12
    assert fallback.energy.viscous == pytest.approx(eigen.energy.viscous, rel=1e-11)


# --------------------------------------------------------------------------
# outputs
# --------------------------------------------------------------------------
def test_history_at_extrema_and_shapes():
    model = chain_model()
    probe = simulate(model, 20.0)
    t_ext = probe.extrema[1].times
    t_out = np.sort(np.concatenate([[0.0, 20.0], t_ext, np.linspace(0.1, 19.9, 37)]))
    result = simulate(model, 20.0, output_times=t_out)
    assert result.displacement.shape == (3, t_out.size) and result.velocity.shape == (3, t_out.size)
    np.testing.assert_array_equal(result.time, t_out)
    at = np.searchsorted(t_out, t_ext)
    np.testing.assert_allclose(result.displacement[1, at], probe.extrema[1].values, atol=1e-12)
    np.testing.assert_allclose(result.velocity[1, at], 0.0, atol=1e-10)
    np.testing.assert_allclose(result.displacement[:, 0], model.initial_displacement, atol=1e-14)
    np.testing.assert_allclose(result.velocity[:, 0], 0.0, atol=1e-14)
    assert not result.displacement.flags.writeable and not result.extrema[0].times.flags.writeable
    assert simulate(model, 20.0).time is None


def test_rest_position_and_long_runs():
    model = fig2_model(0.8)
    start = time.perf_counter()
    result = simulate(model, 5000.0)
    elapsed = time.perf_counter() - start
    assert elapsed < 2.0
    assert result.rest_position is not None
    # equilibrium of the all-stuck system for the final slider position
    slider = result.final_sliders[0]
    assert result.rest_position[0] == pytest.approx(0.8 * slider / 1.0, abs=1e-14)
    # extrema continue until the amplitude about rest is round-off
    extrema = result.extrema[0]
    amplitude = np.abs(extrema.values - result.rest_position[0])
    assert amplitude[-1] < 1e-10 and amplitude.min() > 1e-13 * 5.0
    assert extrema.times[-1] < 5000.0
    # slipping at t_end: no rest position
    assert simulate(fig2_model(0.5), 3.0).rest_position is None


def test_result_fields():
    result = simulate(fig2_model(0.5), 30.0, method=Exact(samples_per_period=32))
    assert result.method == "exact" and result.dof_names == ("x1",) and result.t_end == 30.0
    assert all(b.time >= a.time for a, b in zip(result.events, result.events[1:]))
    assert result.events[0].kind == "slip" and result.events[0].direction == -1
    assert all(np.all(np.diff(e.times) > 0) and np.all(e.times > 0) for e in result.extrema)
    assert result.wall_time_s > 0 and result.modal_extrema is None


# --------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------
class _DescribedJoint(Joint):
    """A joint known only by its describing function (like a measured one)."""

    name = "measured"
    stuck_stiffness = 1.0
    linear_limit = 0.1
    slip_force = 0.1

    def fourier_coefficients(self, amplitude):
        return np.asarray(amplitude), -0.1 * np.asarray(amplitude)

    def with_slip_force(self, slip_force):
        return self


def test_bad_input():
    structure = Structure.single_dof(1.0, 1.0, 0.0, _DescribedJoint())
    with pytest.raises(TypeError, match="time integration needs a force law; joint 'measured' \\(_DescribedJoint\\)"):
        simulate(Model(structure, [1.0]), 10.0)
    model = fig2_model(0.5)
    for t_end in (0.0, -1.0):
        with pytest.raises(ValueError, match="t_end"):
            simulate(model, t_end)
    with pytest.raises(ValueError, match=r"`method`.*\['exact', 'rk4'"):
        simulate(model, 1.0, method="euler")
    assert {"exact", "rk4"} <= set(METHODS)
    with pytest.raises(ValueError, match="output_times"):
        simulate(model, 1.0, output_times=[0.5, 2.0])
    with pytest.raises(ValueError, match="output_times"):
        simulate(model, 1.0, output_times=[0.5, 0.2])
    with pytest.raises(ValueError, match="modes"):
        simulate(chain_model(), 1.0, modes=np.ones((2, 1)))
    with pytest.raises(ValueError, match="samples_per_period"):
        Exact(samples_per_period=4)


def test_max_events_guard():
    with pytest.raises(RuntimeError, match=r"max_events = 5 .* t = "):
        simulate(fig2_model(0.1), 100.0, method=Exact(max_events=5))


@pytest.mark.parametrize("method", ["exact", "rk4", "stuck-modal"])
def test_tracked_dofs_give_the_same_extrema(method):
    """Tracking a subset of DOFs changes nothing for those DOFs and leaves the others None."""
    model = chain_model()
    n = model.structure.n_dof
    _, modes = scipy.linalg.eigh(model.structure.stiffness, model.structure.mass)
    times = np.linspace(0.0, 8.0, 41)
    full = simulate(model, 8.0, method=method, modes=modes[:, :1], output_times=times)
    name = model.structure.dof_names[n - 1]
    part = simulate(model, 8.0, method=method, modes=modes[:, :1], output_times=times, extrema_dofs=[0, name])
    assert len(full.extrema[0]) > 3 and len(full.extrema[n - 1]) > 3
    for i in (0, n - 1):
        np.testing.assert_allclose(part.extrema[i].times, full.extrema[i].times, rtol=0, atol=1e-12)
        np.testing.assert_allclose(part.extrema[i].values, full.extrema[i].values, rtol=0, atol=1e-12)
    assert all(part.extrema[i] is None for i in range(1, n - 1))
    np.testing.assert_allclose(part.modal_extrema[0].values, full.modal_extrema[0].values, rtol=0, atol=1e-12)
    np.testing.assert_allclose(part.displacement, full.displacement, rtol=0, atol=1e-12)
    none = simulate(model, 8.0, method=method, extrema_dofs=[])
    assert all(e is None for e in none.extrema)
    assert none.energy.initial == full.energy.initial


def test_tracked_dofs_validated():
    model = chain_model()
    for bad, error, text in (
        ("some", ValueError, "'all'"), (5, TypeError, "sequence"), ([99], ValueError, "outside"),
        (["nope"], ValueError, "no DOF named"), ([0, 0], ValueError, "repeat"), ([True], TypeError, "entries"),
        ([1.5], TypeError, "entries"),
    ):
        with pytest.raises(error, match=text):
            simulate(model, 1.0, extrema_dofs=bad)


def test_joints_released_at_their_slip_force_far_from_the_load():
    """A 6-bay truss pushed at the tip until 8 longeron joints slip, then released.

    At release only the loaded nodes are out of balance, so the force of a
    joint far from the tip moves at high order in time (like ``t^(2k)``)
    while it sits at its slip force: its Taylor terms are round-off, yet the
    force later creeps past the limit. The integrator must let such a joint
    slip (it once stopped with "exceeds its slip force"). Independent check:
    the stuck-modal method (fixed steps, one decomposition, a different
    switch logic) gives the same first-mode extrema and, after the onset,
    the same stick/slip events.
    """
    from jointdyn.simulate import StuckModal
    from jointdyn.truss import MemberSelection, TrussSpec, build_truss

    spec = TrussSpec(n_bays=6, jointed=MemberSelection(("longeron",), (0, 5)), tip_load=(200.0, 0.0))
    model = build_truss(spec).model
    s = model.structure
    sliders = s.release_sliders(model.initial_displacement)
    forces = np.array([j.stiffness for j in s.joints]) * (s.connections @ model.initial_displacement - sliders)
    assert np.sum(np.isclose(np.abs(forces), 300.0, rtol=1e-9)) == 8  # at the slip force at release
    _, modes = scipy.linalg.eigh(s.stuck_stiffness(), s.mass, subset_by_index=[0, 1])
    exact = simulate(model, 0.1, modes=modes)
    other = simulate(model, 0.1, method=StuckModal(dt=2e-5), modes=modes)
    assert abs(exact.energy.relative_residual) < 1e-10
    for a, b in zip(exact.modal_extrema, other.modal_extrema):
        assert len(a) == len(b) >= 2
        np.testing.assert_allclose(b.values, a.values, rtol=0, atol=1e-7 * np.max(np.abs(a.values)))
        np.testing.assert_allclose(b.times, a.times, rtol=0, atol=1e-9)

    def after_onset(result):  # simultaneous events (to 1e-5 s) in joint order
        events = sorted((round(e.time, 5), e.joint, e.kind, e.direction, e.time) for e in result.events
                        if e.time > 5e-4)
        return [e[1:4] for e in events], np.array([e[4] for e in events])

    labels, times = after_onset(exact)
    other_labels, other_times = after_onset(other)
    assert len(labels) >= 16 and labels == other_labels
    np.testing.assert_allclose(other_times, times, rtol=0, atol=1e-8)
