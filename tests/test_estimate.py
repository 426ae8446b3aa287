"""Half-Cycle and Amplitude Averaging against closed forms, limits and each other."""

import dataclasses

import numpy as np
import pytest
from scipy import integrate

from jointdyn import examples
from jointdyn.estimate import AmplitudeAveraging, HalfCycle, estimate, instantaneous_properties, linearize
from jointdyn.joints import jenkins
from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure


def linear_extrema(k, c, m, x0, t_end):
    """Closed-form extrema of m x'' + c x' + k x = 0 released from rest at x0."""
    omega_n = np.sqrt(k / m)
    zeta = c / (2 * np.sqrt(m * k))
    omega_d = omega_n * np.sqrt(1 - zeta**2)
    n = int(t_end * omega_d / np.pi)
    kk = np.arange(1, n + 1)
    t = kk * np.pi / omega_d
    return t, x0 * (-1.0) ** kk * np.exp(-zeta * omega_n * t)


@dataclasses.dataclass(frozen=True)
class OpaqueJoint(Joint):
    """A joint known only by its Fourier coefficients (forces the quadrature path)."""

    inner: JenkinsJoint
    name: str = "J1"

    @property
    def stuck_stiffness(self):
        return self.inner.stuck_stiffness

    @property
    def linear_limit(self):
        return self.inner.linear_limit

    @property
    def slip_force(self):
        return self.inner.slip_force

    def fourier_coefficients(self, amplitude):
        return self.inner.fourier_coefficients(amplitude)

    def with_slip_force(self, slip_force):
        return OpaqueJoint(self.inner.with_slip_force(slip_force), self.name)


@pytest.mark.parametrize("method", [HalfCycle(), AmplitudeAveraging()])
def test_huge_slip_force_is_the_stuck_linear_system(method):
    model = examples.single_dof(0.5, b0=5.0, slip_force=1e9)
    result = estimate(model, 80.0, method=method)
    t, x = linear_extrema(1.0, 0.02, 1.0, 5.0, 80.0)
    np.testing.assert_allclose(result.extrema[0].times, t, rtol=1e-12)
    np.testing.assert_allclose(result.extrema[0].values, x, rtol=1e-12)


@pytest.mark.parametrize("method", [HalfCycle(), AmplitudeAveraging()])
def test_tiny_slip_force_tends_to_the_free_system(method):
    # F_c/B -> 0 and the friction damping -> 0 as muN -> 0 at fixed B.
    model = examples.single_dof(0.5, b0=5.0, slip_force=1e-9)
    result = estimate(model, 40.0, method=method)
    t, x = linear_extrema(0.5, 0.02, 1.0, 5.0, 40.0)
    np.testing.assert_allclose(result.extrema[0].times, t, rtol=1e-6)
    np.testing.assert_allclose(result.extrema[0].values, x, rtol=1e-6, atol=1e-6)


def test_half_cycle_first_step_follows_eqs_14_15():
    eps, b0 = 0.5, 5.0
    model = examples.single_dof(eps, b0=b0)
    result = estimate(model, 10.0, method="half-cycle")
    # independent evaluation of Eqs. (4)-(6), (8)-(15) at B = 5, x_crit = 1
    theta = np.arccos(1 - 2 / b0)
    f_c = eps * b0 / np.pi * (theta - 0.5 * np.sin(2 * theta))
    f_s = -(4 * eps / np.pi) * (1 - 1 / b0)
    k_eff = (1 - eps) + f_c / b0
    omega = np.sqrt(k_eff)
    c_eff = 0.02 - f_s / (omega * b0)
    zeta = c_eff / (2 * np.sqrt(k_eff))
    omega_d = omega * np.sqrt(1 - zeta**2)
    assert result.extrema[0].times[0] == pytest.approx(np.pi / omega_d, rel=1e-13)
    assert result.extrema[0].values[0] == pytest.approx(-b0 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)), rel=1e-13)


def test_aa_matches_the_paper_nondimensional_form():
    # Eqs. (19)-(22): kbar_e = kd kbar*, cbar_e = c_o cbar* / omegabar*, omegabar* = sqrt(k/kd + kbar*)
    for eps in (0.2, 0.5, 0.8):
        for b0_star in (1.5, 3.0, 12.0):
            model = examples.single_dof(eps, b0=b0_star)
            lin = linearize(model.structure, b0_star)
            k_bar_star = float(integrate.quad(jenkins.stiffness_star, 1, b0_star)[0] / (b0_star - 1))
            c_bar_star = float(integrate.quad(jenkins.damping_star, 1, b0_star)[0] / (b0_star - 1))
            omega_star = np.sqrt((1 - eps) / eps + k_bar_star)
            assert lin.friction_stiffness == pytest.approx(eps * k_bar_star, rel=1e-10)
            assert lin.friction_damping == pytest.approx(2 * np.sqrt(eps) * c_bar_star / omega_star, rel=1e-10)
            assert lin.b0_star["J1"] == pytest.approx(b0_star)


def test_closed_form_averages_equal_quadrature_of_the_describing_function():
    joint = JenkinsJoint("J1", stiffness=0.7, slip_force=0.3)
    closed = Structure.single_dof(2.0, 0.4, 0.05, joint)
    opaque = Structure.single_dof(2.0, 0.4, 0.05, OpaqueJoint(joint))
    for b0 in (0.5, 1.0, 4.0):
        a, b = linearize(closed, b0), linearize(opaque, b0)
        assert a.stiffness == pytest.approx(b.stiffness, rel=1e-9)
        assert a.damping == pytest.approx(b.damping, rel=1e-9)


def test_instantaneous_frequency_variant_is_the_literal_eq_16():
    model = examples.single_dof(0.5, b0=5.0)
    lin = linearize(model.structure, 5.0, frequency="instantaneous")

    def c_e(b):
        return instantaneous_properties(model.structure, b)["damping"] - 0.02

    expected = integrate.quad(c_e, 1.0, 5.0)[0] / 4.0
    assert lin.friction_damping == pytest.approx(expected, rel=1e-9)
    # the two readings differ, but only by the frequency weighting
    averaged = linearize(model.structure, 5.0).friction_damping
    assert 0.9 < lin.friction_damping / averaged < 1.1


def test_aa_hands_over_to_the_stuck_system_at_x_crit():
    model = examples.single_dof(0.5, b0=5.0)
    result = estimate(model, 400.0, method="amplitude-averaging")
    env = result.envelope[0]
    t = result.envelope_time
    lin = result.linearized
    t_handover = np.log(5.0) / (lin.zeta * lin.omega)
    assert np.interp(t_handover, t, env) == pytest.approx(1.0, rel=1e-3)
    late = t > t_handover + 1
    # stuck decay rate c / (2 m) afterwards
    rate = -np.diff(np.log(env[late])) / np.diff(t[late])
    np.testing.assert_allclose(rate, 0.01, rtol=1e-9)
    # extrema lie on the envelope
    ext = result.extrema[0]
    np.testing.assert_allclose(np.abs(ext.values), np.interp(ext.times, t, env), rtol=2e-3)


def test_several_joints_in_parallel_add_up():
    # two identical joints to ground behave as one with doubled stiffness and slip force
    one = JenkinsJoint("J", 0.5, 0.4)
    pair = Structure(mass=[[1.0]], stiffness=[[0.3]], damping=[[0.01]],
                     joints=(JenkinsJoint("A", 0.25, 0.2), JenkinsJoint("B", 0.25, 0.2)),
                     connections=[[1.0], [1.0]])
    single = Structure.single_dof(1.0, 0.3, 0.01, one)
    for method in ("half-cycle", "amplitude-averaging"):
        a = estimate(Model(pair, [3.0]), 30.0, method=method)
        b = estimate(Model(single, [3.0]), 30.0, method=method)
        np.testing.assert_allclose(a.extrema[0].values, b.extrema[0].values, rtol=1e-12)


def test_connection_factor_scales_the_joint():
    # a joint seeing stretch 2 x acts like stiffness 4 kd and slip force 2 muN seen by x
    scaled = Structure(mass=[[1.0]], stiffness=[[0.5]], damping=[[0.02]], joints=(JenkinsJoint("J", 0.1, 0.1),),
                       connections=[[2.0]])
    plain = Structure.single_dof(1.0, 0.5, 0.02, JenkinsJoint("J", 0.4, 0.2))
    a, b = linearize(scaled, 3.0), linearize(plain, 3.0)
    assert a.stiffness == pytest.approx(b.stiffness, rel=1e-12)
    assert a.damping == pytest.approx(b.damping, rel=1e-12)


def test_bad_input():
    model = examples.single_dof(0.5)
    with pytest.raises(ValueError, match="t_end"):
        estimate(model, -1.0)
    with pytest.raises(ValueError, match="method"):
        estimate(model, 1.0, method="nonsense")
    with pytest.raises(ValueError, match="frequency"):
        AmplitudeAveraging(frequency="wrong")
    with pytest.raises(TypeError, match="model"):
        estimate("model.toml", 1.0)
    free = Model(Structure.single_dof(1.0, 0.0, 0.02), [1.0])  # no stiffness, no joint: nothing oscillates
    for method in ("half-cycle", "amplitude-averaging"):
        with pytest.raises(ValueError, match="positive stiffness with the joints stuck"):
            estimate(free, 10.0, method=method)


def test_modal_half_cycle_of_uncoupled_dofs_is_the_single_dof_half_cycle():
    # two uncoupled oscillators, the joint on the stiffer one: its mode is that DOF
    joint = JenkinsJoint("J1", 0.5, 0.5)
    two = Structure(mass=np.diag([1.0, 2.0]), stiffness=np.diag([0.3, 1.0]), damping=np.diag([0.01, 0.04]),
                    joints=(joint,), connections=[[0.0, 1.0]], dof_names=("a", "b"))
    result = estimate(Model(two, [0.0, 4.0]), 60.0, method="half-cycle")
    single = estimate(Model(Structure.single_dof(2.0, 1.0, 0.04, joint), [4.0]), 60.0, method="half-cycle")
    # mode 2 (the stiffer one, mass-normalised: y = sqrt(2) b); times identical, values scaled by sqrt(2)
    np.testing.assert_allclose(result.extrema[1].times, single.extrema[0].times, rtol=1e-12)
    np.testing.assert_allclose(result.extrema[1].values, np.sqrt(2.0) * single.extrema[0].values, rtol=1e-12)


@pytest.mark.parametrize("eps", examples.FIGURE_2_EPS)
def test_half_cycle_stuck_steps_in_closed_form_equal_the_step_by_step_loop(eps):
    # below x_crit a Jenkins joint is exactly stuck, so the closed-form tail must equal
    # Eqs. (14)-(15) applied swing by swing (what an opaque joint gets)
    model = examples.single_dof(eps)
    joint = model.structure.joints[0]
    opaque = Model(model.structure.with_joint("J1", OpaqueJoint(joint)), model.initial_displacement)
    fast, slow = HalfCycle().estimate(model, 100.0), HalfCycle().estimate(opaque, 100.0)
    np.testing.assert_allclose(fast.extrema[0].times, slow.extrema[0].times, rtol=1e-13)
    np.testing.assert_allclose(fast.extrema[0].values, slow.extrema[0].values, rtol=1e-13)
    np.testing.assert_allclose(fast.envelope, slow.envelope, rtol=1e-13)


@pytest.mark.parametrize("t_end", [15.0, 100.0])  # the last extremum still slips / is in the stuck phase
def test_half_cycle_max_extrema_is_a_sharp_limit(t_end):
    model = examples.single_dof(0.5, b0=5.0)
    n = len(HalfCycle().estimate(model, t_end).extrema[0])
    assert n >= 1
    assert len(HalfCycle(max_extrema=n).estimate(model, t_end).extrema[0]) == n
    with pytest.raises(RuntimeError, match=f"more than {n - 1} extrema"):
        HalfCycle(max_extrema=n - 1).estimate(model, t_end)


def test_aa_envelope_is_the_piecewise_decay_on_the_grid_plus_the_handover_time():
    model = examples.single_dof(0.5, b0=5.0)
    result = AmplitudeAveraging(n_envelope=50).estimate(model, 100.0)
    lin = result.linearized
    sigma, sigma_stuck = lin.zeta * lin.omega, 0.01
    t_handover = np.log(5.0) / sigma
    t = np.unique(np.concatenate([np.linspace(0.0, 100.0, 50), [t_handover]]))
    expected = np.where(t <= t_handover, 5.0 * np.exp(-sigma * t), np.exp(-sigma_stuck * (t - t_handover)))
    np.testing.assert_allclose(result.envelope_time, t, rtol=1e-15)
    np.testing.assert_allclose(result.envelope[0], expected, rtol=1e-13)
    # each result owns its arrays (the uniform grid is cached between calls)
    again = AmplitudeAveraging(n_envelope=50).estimate(model, 100.0)
    assert not np.shares_memory(result.envelope_time, again.envelope_time)
    result.envelope_time[0] = -1.0
    assert again.envelope_time[0] == 0.0


def test_linear_extrema_stop_where_the_values_underflow():
    from jointdyn.estimate import _decay

    times, values = _decay.linear_extrema(0.0, 1.0, 50.0, 1.0, 100.0)
    assert 0 < len(times) < int(100.0 / np.pi)
    assert np.all(values != 0.0)
    np.testing.assert_allclose(times, np.pi * np.arange(1, len(times) + 1), rtol=1e-15)
    np.testing.assert_allclose(values, (-1.0) ** np.arange(1, len(times) + 1) * np.exp(-50.0 * times), rtol=1e-13)
