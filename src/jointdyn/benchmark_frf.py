"""``jointdyn bench --sections frf``: the forced response's targets, measured in this process.

Timings are the best of several runs (``time.perf_counter``, with the
process CPU time of that run beside it: a loaded machine stretches the
wall time) and ratios compare runs of this process. Accuracies are against
independent references: the single-DOF describing-function equation solved
by bracketing, the two-DOF describing-function fixed point, and an
event-driven time integration with ``scipy.integrate.solve_ivp``
(:func:`steady_state_reference`, written apart from the package's
integrators) run to steady state; and the package's exact integrator under
the same load (:func:`exact_steady_state`, item 5 of the forced-response
issue).
"""

from __future__ import annotations

import os

import numpy as np
from scipy import integrate, optimize

from jointdyn import examples
from jointdyn.backbone import backbone
from jointdyn.benchmark import Row
from jointdyn.benchmark_backbone import timed
from jointdyn.forced import BackboneSynthesis, HarmonicBalance, forced_response
from jointdyn.forcing import HarmonicForce
from jointdyn.simulate import simulate
from jointdyn.structure import Model

#: Progress steps of :func:`frf_rows`.
N_STEPS = 8

#: The single-DOF curve of the speed target: eps = 0.5, c = 0.02, F = 0.3 mu N over 0.5 .. 1.3 rad/s.
SDF_CASE = {"force": {"x1": 0.15}, "omega": (0.5, 1.3)}

#: The paper's two-DOF system (mu N = 0.1) driven at its first mass over both resonances.
TWO_DOF_CASE = {"force": {"x1": 0.05}, "omega": (0.6, 2.4)}

#: The default truss: 1 N transverse (y) at the tip, shared by its four nodes, around the first bending mode.
TRUSS_CASE = {"force": {f"n{k}.y": 0.25 for k in (80, 81, 82, 83)}, "omega": (10.0, 12.5)}


def steady_state_reference(structure, load, omega, transient_periods=150, periods=8):
    """First-harmonic amplitude per DOF at steady state by event-driven ``solve_ivp`` (one Jenkins joint).

    Stuck: ``M x'' + C x' + K x + b k_d (b.x - y) = F cos(omega t)`` with the slider held; slipping in
    direction ``s``, the joint force is ``s F_slip``. Stick -> slip where ``k_d (b.x - y) = +-F_slip``,
    slip -> stick where ``b.x'`` reverses. From rest, `transient_periods` periods, then ``x cos(omega t)``
    and ``x sin(omega t)`` integrated over `periods` periods (DOP853, rtol 1e-10). Also returns the
    third-harmonic amplitude.
    """
    mass, damping, stiffness = structure.mass, structure.damping, structure.stiffness
    joint = structure.joints[0]
    b = structure.connections[0]
    kd, slip = joint.stiffness, joint.slip_force
    n = structure.n_dof
    inverse = np.linalg.inv(mass)
    period = 2 * np.pi / omega
    t_start, t_stop = transient_periods * period, (transient_periods + periods) * period

    def rhs(mode, slider):
        def f(t, y):
            x, v = y[:n], y[n:2 * n]
            force = kd * (b @ x - slider) if mode == 0 else mode * slip
            accel = inverse @ (load * np.cos(omega * t) - damping @ v - stiffness @ x - b * force)
            c1, s1, c3, s3 = np.cos(omega * t), np.sin(omega * t), np.cos(3 * omega * t), np.sin(3 * omega * t)
            return np.r_[v, accel, x * c1, x * s1, x * c3, x * s3]
        return f

    y, t, mode, slider, start = np.zeros(6 * n), 0.0, 0, 0.0, None
    while t < t_stop:
        end = t_start if t < t_start else t_stop
        if mode == 0:
            def up(t, y):
                return kd * (b @ y[:n] - slider) - slip

            def down(t, y):
                return kd * (b @ y[:n] - slider) + slip

            up.terminal = down.terminal = True
            up.direction, down.direction = 1, -1
            events = [up, down]
        else:
            def reverse(t, y):
                return b @ y[n:2 * n]

            reverse.terminal, reverse.direction = True, -mode
            events = [reverse]
        solution = integrate.solve_ivp(rhs(mode, slider), (t, end), y, method="DOP853", rtol=1e-10, atol=1e-12,
                                       events=events)
        t, y = solution.t[-1], solution.y[:, -1].copy()
        if solution.status == 1:
            if mode == 0:
                mode = 1 if solution.t_events[0].size else -1
            else:
                slider, mode = float(b @ y[:n] - mode * slip / kd), 0
        elif start is None:
            start = y[2 * n:].copy()
    q = (y[2 * n:] - start).reshape(4, n) * (2.0 / (t_stop - t_start))
    return np.hypot(q[0], q[1]), np.hypot(q[2], q[3])


#: Load periods of the exact integration from rest in the steady-state rows (the last four averaged).
EXACT_PERIODS = 200


def exact_steady_state(structure, force, omega, periods=EXACT_PERIODS):
    """``(A1, max |x|)`` per DOF at steady state by the package's exact integrator (``simulate(force=...)``).

    From rest, `periods` load periods; the first harmonic and the peak over
    the last four (:meth:`~jointdyn.results.TimeResponse.steady_state`, 256
    samples per period).
    """
    period = 2 * np.pi / omega
    t_end = periods * period
    result = simulate(Model(structure, np.zeros(structure.n_dof)), t_end=t_end,
                      force=HarmonicForce(force, omega=omega),
                      output_times=np.linspace(t_end - 4 * period, t_end, 4 * 256 + 1))
    steady = result.steady_state(periods=4)
    return (np.array([steady["A1"][d] for d in structure.dof_names]),
            np.array([steady["max"][d] for d in structure.dof_names]))


def describing_function_error(model, curve, damping) -> float:
    """Max relative difference of a single-DOF curve's A1 from the describing-function equation's root near it."""
    joint = model.structure.joints[0]
    k = float(model.structure.stiffness[0, 0])
    force = float(curve.force.vector(model.structure.dof_names)[0])
    worst = 0.0
    for w, a in zip(curve.omega, curve.first_harmonic[0]):
        def gap(b, w=w):
            f_c, f_s = joint.fourier_coefficients(b)
            return abs((k + f_c / b - w**2) + 1j * (damping * w - f_s / b)) * b - force

        root = optimize.brentq(gap, a * (1 - 1e-3), a * (1 + 1e-3), xtol=1e-15, rtol=1e-15)
        worst = max(worst, abs(a / root - 1))
    return worst


def two_dof_describing_function_error(structure, curve) -> float:
    """Max relative difference of a two-DOF curve's A1 from the describing-function fixed point (every 5th point)."""
    joint = structure.joints[0]
    b = structure.connections[0]
    load = curve.force.vector(structure.dof_names).astype(complex)
    worst = 0.0
    for index in range(0, len(curve), 5):
        w = curve.omega[index]

        def response(amplitude, w=w):
            f_c, f_s = joint.fourier_coefficients(amplitude)
            impedance = structure.stiffness - w**2 * structure.mass + 1j * w * structure.damping + (
                (f_c - 1j * f_s) / amplitude) * np.outer(b, b)
            return np.linalg.solve(impedance, load)

        stretch = abs(b @ (curve.coefficients[index, 0] - 1j * curve.coefficients[index, 1]))
        fixed = optimize.brentq(lambda a: abs(b @ response(a)) - a, stretch * (1 - 1e-3), stretch * (1 + 1e-3),
                                xtol=1e-15, rtol=1e-15)
        worst = max(worst, float(np.max(np.abs(np.abs(response(fixed)) / curve.first_harmonic[:, index] - 1))))
    return worst


def _damped_two_dof():
    """The paper's two-DOF system (mu N = 0.1) with dampers of 0.03: transients decay in 150 periods."""
    from dataclasses import replace

    structure = examples.two_dof(0.1).structure
    return replace(structure, damping=0.03 * np.eye(2))


def frf_rows(progress=None) -> list[Row]:
    """The frf section: one harmonic against the describing function, speed, time integration, superharmonics."""
    rows = []
    step = progress or (lambda: None)
    # H = 1 against the describing function
    worst = 0.0
    for eps in (0.1, 0.5, 0.9):
        model = examples.single_dof(eps)
        curve = forced_response(model, force={"x1": 0.3 * eps}, omega=(0.3, 1.3), harmonics=1).curves[0]
        worst = max(worst, describing_function_error(model, curve, 0.02))
    rows.append(Row("SDF eps 0.1/0.5/0.9, F = 0.3 muN", "hb H=1 vs describing function", float("nan"),
                    f"max rel diff A1 {worst:.1e}", "", "<= 1e-6", "yes" if worst <= 1e-6 else "no"))
    paper = examples.two_dof(0.1).structure
    curve = forced_response(paper, force=TWO_DOF_CASE["force"], omega=TWO_DOF_CASE["omega"], harmonics=1).curves[0]
    error = two_dof_describing_function_error(paper, curve)
    rows.append(Row("paper 2-DOF, x1 = 0.05", "hb H=1 vs describing function", float("nan"),
                    f"max rel diff A1 {error:.1e} ({len(curve)} pts, every 5th checked)", "", "<= 1e-6",
                    "yes" if error <= 1e-6 else "no"))
    step()
    # speed: single DOF, 250 points, H = 7
    sdf = examples.single_dof(0.5)
    options = HarmonicBalance(n_points=250)
    wall1, cpu1, one = timed(lambda: forced_response(sdf, harmonics=1, method=options, **SDF_CASE), repeat=3)
    wall, cpu, seven = timed(lambda: forced_response(sdf, harmonics=7, method=options, **SDF_CASE), repeat=3)
    curve = seven.curves[0]
    rows.append(Row(f"SDF eps 0.5, {len(curve)} pts", "hb H=7, monodromy stability", wall,
                    f"cpu {cpu:.3f} s, {seven.iterations} Jacobians; peak A1 {curve.peak(0)[1]:.6f} at "
                    f"{curve.peak(0)[0]:.5f} rad/s", f"{wall / wall1:.1f}x the H=1 curve ({wall1:.3f} s)",
                    "<= 0.5 s", "yes" if wall <= 0.5 else f"no (cpu {cpu:.2f} s)"))
    no_stability = HarmonicBalance(n_points=250, stability=None)
    wall_n, cpu_n, _ = timed(lambda: forced_response(sdf, harmonics=7, method=no_stability, **SDF_CASE), repeat=3)
    rows.append(Row(f"SDF eps 0.5, {len(curve)} pts", "hb H=7, no stability", wall_n, f"cpu {cpu_n:.3f} s",
                    f"stability costs {wall / wall_n - 1:.0%}"))
    step()
    wall2, cpu2, two = timed(lambda: forced_response(paper, harmonics=7, method=options, **TWO_DOF_CASE), repeat=3)
    curve2 = two.curves[0]
    rows.append(Row(f"paper 2-DOF, {len(curve2)} pts", "hb H=7, monodromy stability", wall2,
                    f"cpu {cpu2:.3f} s, {two.iterations} Jacobians, {int(np.sum(~curve2.stable))} unstable",
                    f"{wall2 / wall:.1f}x the SDF curve", "<= 1 s", "yes" if wall2 <= 1.0 else f"no (cpu {cpu2:.2f} s)"))
    step()
    # the truss's first resonance
    truss = examples.truss()
    structure = truss.structure
    tip = structure.dof_names.index("n80.y")
    reduced = HarmonicBalance(n_modes=10, n_points=100)
    wall_t, cpu_t, result = timed(lambda: forced_response(truss, harmonics=5, method=reduced, **TRUSS_CASE), repeat=1)
    curve_t = result.curves[0]
    omega_t, peak_t, _ = curve_t.peak(tip)
    size = result.details["reduction"]["size"]
    rows.append(Row(f"truss {structure.n_dof} DOF/{structure.n_joints} J, 1 N tip, {len(curve_t)} pts",
                    f"hb H=5, Ritz basis of {size} (10 modes + joint and load statics), monodromy", wall_t,
                    f"cpu {cpu_t:.2f} s, {result.iterations} Jacobians; peak n80.y A1 {peak_t * 1e3:.4f} mm at "
                    f"{omega_t:.4f} rad/s; {int(np.sum(~curve_t.stable))} unstable", "", "<= 30 s",
                    "yes" if wall_t <= 30.0 else f"no (cpu {cpu_t:.1f} s)"))
    checks = []
    for label, h, n_modes in (("H=7", 7, 10), ("H=3", 3, 10), ("20 modes", 5, 20)):
        wall_c, _, other = timed(lambda: forced_response(truss, harmonics=h, method=HarmonicBalance(
            n_modes=n_modes, n_points=100, stability=None), **TRUSS_CASE), repeat=1)
        omega_c, peak_c, _ = other.curves[0].peak(tip)
        checks.append(f"{label} {peak_c / peak_t - 1:+.1e} (omega {omega_c / omega_t - 1:+.1e}, {wall_c:.1f} s)")
    rows.append(Row("truss, same case", "peak against H=5, 10 modes (no stability)", float("nan"), "; ".join(checks)))
    hill = HarmonicBalance(n_modes=10, n_points=30, stability="hill")
    mono = HarmonicBalance(n_modes=10, n_points=30)
    counts = {}
    for label, method in (("hill", hill), ("monodromy", mono)):
        c = forced_response(truss, harmonics=1, method=method, **TRUSS_CASE).curves[0]
        counts[label] = (int(np.sum(~c.stable)), len(c), float(c.growth_rate.max()))
    rows.append(Row("truss, same case, H=1, 30 pts", "stability: Hill vs monodromy", float("nan"),
                    f"unstable points: hill {counts['hill'][0]}/{counts['hill'][1]} (growth rate up to "
                    f"{counts['hill'][2]:+.2f} 1/s), monodromy {counts['monodromy'][0]}/{counts['monodromy'][1]} "
                    f"(up to {counts['monodromy'][2]:+.4f} 1/s)", "", "passive joints: none unstable",
                    "monodromy yes, hill no" if counts["monodromy"][0] == 0 else "no"))
    step()
    # against time integration at steady state
    cases = (("SDF eps 0.5, c 0.05, F 0.15", examples.single_dof(0.5, damping=0.05).structure, {"x1": 0.15},
              (0.6, 1.2), (0.75, 0.93, 1.0)),
             ("paper 2-DOF with c 0.03, x1 = 0.08", _damped_two_dof(), {"x1": 0.08}, (0.8, 1.6), (1.05, 1.18, 1.3)))
    for label, system, force, omega_range, targets in cases:
        curve = forced_response(system, force=force, omega=omega_range, harmonics=7).curves[0]
        load = curve.force.vector(system.dof_names)
        errors, exact_errors, peak_errors, walls = [], [], [], []
        for target in targets:
            index = int(np.argmin(np.abs(curve.omega - target)))
            omega = float(curve.omega[index])
            first, _ = steady_state_reference(system, load, omega)
            errors.append(float(np.max(np.abs(curve.first_harmonic[:, index] / first - 1))))
            wall_e, _, steady = timed(lambda: exact_steady_state(system, force, omega), repeat=1)
            walls.append(wall_e)
            exact_errors.append(float(np.max(np.abs(curve.first_harmonic[:, index] / steady[0] - 1))))
            peak_errors.append(float(np.max(np.abs(curve.maximum[:, index] / steady[1] - 1))))
        rows.append(Row(label, "hb H=7 vs event-driven solve_ivp at steady state", float("nan"),
                        "A1 rel diff " + ", ".join(f"{e:.1e} at {t:g}" for e, t in zip(errors, targets)), "",
                        "<= 0.5 %", "yes" if max(errors) <= 5e-3 else "no"))
        rows.append(Row(label, f"hb H=7 vs exact integrator, {EXACT_PERIODS} periods from rest", sum(walls),
                        "A1 rel diff " + ", ".join(f"{e:.1e} at {t:g}" for e, t in zip(exact_errors, targets))
                        + "; max|x| " + ", ".join(f"{e:.1e}" for e in peak_errors),
                        "wall: the three exact runs", "<= 0.5 %", "yes" if max(exact_errors) <= 5e-3 else "no"))
    step()
    # superharmonic resonance
    model = examples.single_dof(0.5, damping=0.01)
    peaks = {}
    for h in (1, 7):
        curve = forced_response(model, force={"x1": 1.2}, omega=(0.2, 0.5), harmonics=h).curves[0]
        a = curve.first_harmonic[0]
        peaks[h] = (curve, [i for i in range(1, len(a) - 1) if a[i] >= a[i - 1] and a[i] > a[i + 1]])
    curve, found = peaks[7]
    if found:
        i = found[0]
        omega, amplitude, maximum = curve.omega[i], curve.first_harmonic[0, i], curve.maximum[0, i]
        bb = backbone(model, amplitudes=[amplitude, maximum]).omega
        first, third = steady_state_reference(model.structure, np.array([1.2]), float(omega), transient_periods=100)
        orders = forced_response(model, force={"x1": 1.2}, omega=(0.2, 0.5), harmonics=7).orders
        cos3, sin3 = np.flatnonzero(orders == 3)
        a3 = float(np.hypot(curve.coefficients[i, cos3, 0], curve.coefficients[i, sin3, 0]))
        text = (f"local A1 max at {omega:.4f} rad/s: 3 Omega = {3 * omega:.4f}, backbone omega {bb.min():.4f}.."
                f"{bb.max():.4f} at A1..max|x| = {amplitude:.3f}..{maximum:.3f}; solve_ivp there: A1 "
                f"{amplitude / first[0] - 1:+.1e}, A3 {a3:.4f} ({a3 / third[0] - 1:+.1e}); {curve.corners} corner(s); "
                f"H=1: {len(peaks[1][1])} local maxima")
        met = "yes" if bb.min() * 0.97 < 3 * omega < bb.max() * 1.03 and not peaks[1][1] else "no"
    else:
        text, met = "no local maximum of A1 found", "no"
    rows.append(Row("SDF eps 0.5, c 0.01, F 1.2 (2.4 muN), 0.2..0.5", "hb H=7 superharmonic of order 3", float("nan"),
                    text, "", "found", met))
    step()
    # synthesis from a backbone against the full balance
    for label, system, case in (("SDF eps 0.5", sdf, SDF_CASE), ("paper 2-DOF", paper, TWO_DOF_CASE)):
        wall_h, _, hb = timed(lambda: forced_response(system, harmonics=7, **case), repeat=1)
        wall_s, cpu_s, synthesis = timed(lambda: forced_response(system, method=BackboneSynthesis(), **case),
                                         repeat=3)
        omega_h, peak_h, _ = hb.curves[0].peak(0)
        omega_s, peak_s, _ = synthesis.curves[0].peak(0)
        rows.append(Row(f"{label}, mode 1", "synthesis from the describing-function backbone", wall_s,
                        f"peak A1 {peak_s / peak_h - 1:+.1e}, omega {omega_s / omega_h - 1:+.1e} vs hb H=7",
                        f"{wall_h / wall_s:.0f}x faster than hb H=7"))
    step()
    threads = os.environ.get("OMP_NUM_THREADS", "unset")
    rows.append(Row("machine", f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}, OMP_NUM_THREADS {threads}",
                    float("nan"), "wall times are the best of several runs (truss: one); cpu = process time of that "
                                  "run"))
    step()
    return rows
