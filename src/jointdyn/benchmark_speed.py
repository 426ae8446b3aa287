"""``jointdyn bench --sections speed``: the cost of each method against its previous implementation and a bound.

Everything is measured in this process, in one run, the compared variants
taking turns (:func:`jointdyn.benchmark.interleaved_best`, best of several
rounds), so that the ratios compare like with like on a shared machine:

- *previous*: the implementation the fast paths replaced, kept callable as
  the reference they are tested against: ``Exact(kernel="general")`` (the
  n-DOF event machinery), ``RK4(batched=False)`` and
  ``StuckModal(batched=False)`` (one step at a time), and the modal
  linearisation with a full eigen-solve per pass and no Anderson mixing (``warm_start=False``,
  ``anderson_depth=0``);
- *bound*: the same closed forms in plain Python floats without any of the
  round-off safeguards (:func:`closed_form_bound`, single DOF), the cost
  floor of an interpreted implementation;
- *OpenSees*: a Newmark (average acceleration) integration of the same
  single-DOF system, if the ``opensees`` package is installed (optional;
  the row says so when it is absent), at the step that reaches 1e-4 of
  ``x0`` on the extrema.

The command-line start-up is timed in subprocesses (best of 5), against
``python -c "import numpy"``, the floor of any numpy program.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from jointdyn import examples
from jointdyn.benchmark import Row, extrema_error, first_mode, interleaved_best
from jointdyn.simulate import RK4, Exact, simulate

#: (target per single-DOF exact run, 2-DOF run, RK4 step, CLI start, estimate call, truss tip, truss all DOFs,
#: truss modal AA), from the speed issue.
TARGETS = {"sdf": 0.2e-3, "two_dof": 5e-3, "rk4_step": 2e-6, "cli": 0.3, "estimate": 10e-6, "truss_tip": 1.0,
           "truss_all": 2.0, "truss_aa": 0.06}

T_END = 400.0


def closed_form_bound(mass, stiffness, damping, joint_stiffness, slip_force, x0, t_end):
    """Extrema ``[(t, x), ...]`` of the single-DOF Jenkins system in plain floats: the cost floor.

    The same phases as :mod:`jointdyn.simulate._closed_form` (velocity zeros
    in closed form, the slip onset by Newton's method on the monotone
    segment), without its round-off safeguards: released from rest, one
    joint to ground. Not a reference (no tests of its own beyond agreeing
    with the exact method here); the floor an interpreted solver can reach.
    """
    m, k, c, kd, mun = mass, stiffness, damping, joint_stiffness, slip_force
    sigma = 0.5 * c / m
    x_crit = mun / kd
    t, x, v = 0.0, x0, 0.0
    y = math.copysign(max(abs(x) - x_crit, 0.0), x)
    slip = 0  # released from rest after a push: the motion reverses, so the joint unloads (sticks)
    out = []
    while t < t_end:
        big_k, force = (k, -slip * mun) if slip else (k + kd, kd * y)
        w = math.sqrt(big_k / m - sigma * sigma)
        xe = force / big_k
        a, b = x - xe, (v + sigma * (x - xe)) / w
        cc, dd = v, -(big_k / m * (x - xe) + sigma * v) / w
        base = (math.atan2(dd, cc) + 0.5 * math.pi) / math.pi
        first = math.floor(-base) + 1 if v != 0.0 else round(-base) + 1
        half = math.pi / w

        def u_at(tau):
            e = math.exp(-sigma * tau)
            co, si = math.cos(w * tau), math.sin(w * tau)
            return e * (a * co + b * si), e * (cc * co + dd * si)

        if slip:  # sticks at the first velocity zero, an extremum
            tau = (first + base) * half
            if t + tau > t_end:
                break
            u, _ = u_at(tau)
            t, x, v = t + tau, xe + u, 0.0
            out.append((t, x))
            y, slip = x - slip * x_crit, 0
            continue
        low, high = y - x_crit - xe, y + x_crit - xe
        left, u_left, crossing = 0.0, a, None
        for n in (first, first + 1):
            right = (n + base) * half
            u_right, _ = u_at(right)
            if u_right > high or u_right < low:
                level = high if u_right > high else low
                lo, hi = left, right  # u - level changes sign on [lo, hi]: Newton kept inside, else bisection
                f_lo = u_left - level
                tau = lo + (hi - lo) * f_lo / (f_lo - (u_right - level))
                for _ in range(60):
                    u, du = u_at(tau)
                    f = u - level
                    if (f < 0.0) == (f_lo < 0.0):
                        lo = tau
                    else:
                        hi = tau
                    new_tau = tau - f / du if du != 0.0 else -1.0
                    if not min(lo, hi) < new_tau < max(lo, hi):
                        new_tau = 0.5 * (lo + hi)
                    if abs(new_tau - tau) <= 4e-16 * (t + hi):
                        tau = new_tau
                        break
                    tau = new_tau
                crossing = (tau, 1 if level == high else -1)
                break
            out.append((t + right, xe + u_right))
            left, u_left = right, u_right
        if crossing is None:  # stuck for ever: the remaining extrema
            n = first + 2
            while t + (n + base) * half <= t_end:
                tau = (n + base) * half
                out.append((t + tau, xe + u_at(tau)[0]))
                n += 1
            break
        tau, slip = crossing
        u, du = u_at(tau)
        t, x, v = t + tau, xe + u, du
    return [item for item in out if item[0] <= t_end]


def _sdf_parameters(model):
    s = model.structure
    joint = s.joints[0]
    return (float(s.mass[0, 0]), float(s.stiffness[0, 0]), float(s.damping[0, 0]), joint.stiffness,
            joint.slip_force, float(model.initial_displacement[0]))


def _opensees():
    """A callable making a new OpenSees model (``opensees`` from PyPI), or None if it is not installed."""
    try:
        import opensees.openseespy as ops  # the PyPI 'opensees' package
    except ImportError:
        return None
    return lambda: ops.Model("basic", "-ndm", 1, "-ndf", 1)


def opensees_extrema(ops, mass, stiffness, damping, joint_stiffness, slip_force, x0, t_end, dt):
    """Extrema of the single-DOF system by OpenSees (Newmark, average acceleration) at step `dt`.

    A zeroLength element with an elastic spring, an elastic-perfectly-plastic
    material (the Jenkins joint: ``E = k_d``, yield at ``x_crit``) and a
    viscous material in parallel, released from ``x0`` by a static push
    (the quasi-static release of the model) and then free.
    """
    ops = ops()
    ops.node(1, 0.0)
    ops.node(2, 0.0)
    ops.fix(1, 1)
    ops.mass(2, mass)
    ops.uniaxialMaterial("Elastic", 1, stiffness)
    ops.uniaxialMaterial("ElasticPP", 2, joint_stiffness, slip_force / joint_stiffness)
    ops.uniaxialMaterial("Viscous", 3, damping, 1.0)
    ops.element("zeroLength", 1, 1, 2, "-mat", 1, 2, 3, "-dir", 1, 1, 1)
    # quasi-static push to x0 (displacement control), then free vibration
    ops.timeSeries("Linear", 1)
    ops.pattern("Plain", 1, 1)
    ops.load(2, 1.0)
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1e-12, 50)
    ops.algorithm("Newton")
    steps = 100
    ops.integrator("DisplacementControl", 2, 1, x0 / steps)
    ops.analysis("Static")
    ops.analyze(steps)
    ops.remove("loadPattern", 1)
    ops.loadConst("-time", 0.0)
    ops.wipeAnalysis()
    ops.constraints("Plain")
    ops.numberer("Plain")
    ops.system("BandGeneral")
    ops.test("NormDispIncr", 1e-12, 50)
    ops.algorithm("Newton")
    ops.integrator("Newmark", 0.5, 0.25)
    ops.analysis("Transient")
    n = int(math.ceil(t_end / dt))
    h = t_end / n
    with tempfile.TemporaryDirectory() as folder:
        disp, vel = Path(folder) / "disp.out", Path(folder) / "vel.out"
        ops.recorder("Node", "-file", str(disp), "-time", "-node", 2, "-dof", 1, "disp")
        ops.recorder("Node", "-file", str(vel), "-node", 2, "-dof", 1, "vel")
        ops.analyze(n, h)
        ops.wipe()
        history = np.loadtxt(disp, ndmin=2)
        velocity = np.loadtxt(vel, ndmin=2)[:, -1]
    t, x = history[:, 0], history[:, 1]
    # extrema: velocity sign changes, the time by linear interpolation of the velocity, the value on the
    # parabola through the three nearest displacements
    change = np.flatnonzero(np.signbit(velocity[1:]) != np.signbit(velocity[:-1]))
    change = change[(change >= 1) & (change + 1 < t.size)]
    fraction = velocity[change] / (velocity[change] - velocity[change + 1])
    times = t[change] + fraction * (t[change + 1] - t[change])
    s_ = (times - t[change]) / h  # in units of h from t[change]
    x0_, x1_, xm = x[change], x[change + 1], x[change - 1]
    values = x0_ + 0.5 * s_ * (x1_ - xm) + 0.5 * s_**2 * (x1_ - 2 * x0_ + xm)
    return times, values


def opensees_at_accuracy(make, parameters, t_end, reference, tolerance=1e-4):
    """``(dt, error)``: the largest ``T_stuck / 2^k`` whose extrema are within `tolerance` of ``x0``."""
    scale = abs(parameters[-1])
    omega = math.sqrt((parameters[1] + parameters[3]) / parameters[0])
    for k in range(4, 14):
        dt = 2 * math.pi / omega / 2**k
        times, values = opensees_extrema(make, *parameters, t_end, dt)
        if len(times) == len(reference) and float(np.max(np.abs(values - reference.values))) <= tolerance * scale:
            break
    return dt, (float(np.max(np.abs(values - reference.values))) / scale if len(times) == len(reference) else math.inf)


def _tracked_agreement(reference, other, scale) -> float:
    """``max |x - x_ref| / scale`` over the extrema of the tracked DOFs and modes; inf if a count differs."""
    worst = 0.0
    pairs = list(zip(reference.extrema, other.extrema)) + list(zip(reference.modal_extrema or (), other.modal_extrema or ()))
    for ref, ext in pairs:
        if ref is None:
            continue
        if len(ref) != len(ext):
            return math.inf
        if len(ref):
            worst = max(worst, float(np.max(np.abs(ext.values - ref.values))) / scale)
    return worst


def _wall(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def _extrema_agreement(a_times, a_values, b_times, b_values, scale):
    if len(a_times) != len(b_times):
        return f"{len(a_times)} vs {len(b_times)} extrema"
    if not len(a_times):
        return "no extrema"
    return f"max |dx| {float(np.max(np.abs(np.asarray(a_values) - b_values))) / scale:.1e} x0"


def exact_single_dof_rows(progress=None) -> list[Row]:
    rows = []
    ops = _opensees()
    for eps in examples.FIGURE_2_EPS:
        model = examples.single_dof(eps)
        case = f"exact SDF eps={eps:g}, t={T_END:g}"
        new = simulate(model, T_END)
        previous = simulate(model, T_END, method=Exact(kernel="general"))
        parameters = _sdf_parameters(model)
        bound = closed_form_bound(*parameters, T_END)
        runs = {"new": (lambda: simulate(model, T_END), 20),
                "previous": (lambda: simulate(model, T_END, method=Exact(kernel="general")), 1),
                "bound": (lambda: closed_form_bound(*parameters, T_END), 50)}
        times = interleaved_best(runs, rounds=5)
        scale = abs(parameters[-1])
        ext, ref = new.extrema[0], previous.extrema[0]
        rows.append(Row(case, f"closed form ({new.n_steps} phases, {len(ext)} extrema)", times["new"],
                        f"vs previous: {extrema_error(previous, new, scale):.1e} x0",
                        f"{times['previous'] / times['new']:.0f}x faster than previous", f"<= {TARGETS['sdf'] * 1e3:g} ms",
                        "yes" if times["new"] <= TARGETS["sdf"] else "no"))
        rows.append(Row(case, "previous: Exact(kernel='general')", times["previous"], f"{len(ref)} extrema"))
        bt, bv = np.array([b[0] for b in bound]), np.array([b[1] for b in bound])
        rows.append(Row(case, "bound: plain-float closed forms", times["bound"],
                        f"vs exact: {_extrema_agreement(bt, bv, ext.times, ext.values, scale)}",
                        f"exact at {times['new'] / times['bound']:.1f}x the bound"))
        if ops is not None:
            dt, error = opensees_at_accuracy(ops, parameters, T_END, ext)
            wall = min(_wall(lambda: opensees_extrema(ops, *parameters, T_END, dt)) for _ in range(3))
            rows.append(Row(case, f"OpenSees Newmark dt={dt:.3g}", wall, f"extrema err {error:.1e} x0 (target 1e-4)",
                            f"exact {wall / times['new']:.0f}x faster"))
        if progress:
            progress()
    if ops is None:
        rows.append(Row("exact SDF", "OpenSees", float("nan"), "not installed (pip install opensees): row skipped"))
    return rows


def exact_two_dof_rows(progress=None) -> list[Row]:
    rows = []
    for label, model in (("2-DOF Fig. 6", examples.two_dof(0.1, (0.0, 4.0))), ("2-DOF Fig. 7", examples.two_dof(0.35))):
        case = f"exact {label}, t={T_END:g}"
        new = simulate(model, T_END)
        runs = {"new": (lambda: simulate(model, T_END), 1),
                "previous": (lambda: simulate(model, T_END, method=Exact(kernel="general")), 1)}
        times = interleaved_best(runs, rounds=3)
        n_extrema = sum(len(e) for e in new.extrema)
        rows.append(Row(case, f"general path ({new.n_steps} phases, {n_extrema} extrema)", times["new"],
                        f"energy residual {new.energy.relative_residual:.1e}",
                        f"{times['previous'] / times['new']:.2f}x previous", f"<= {TARGETS['two_dof'] * 1e3:g} ms",
                        "yes" if times["new"] <= TARGETS["two_dof"] else "no"))
        if progress:
            progress()
    return rows


def rk4_rows(progress=None) -> list[Row]:
    rows = []
    for label, model, t_end in (("SDF eps=0.5", examples.single_dof(0.5), 100.0),
                                ("SDF eps=0.1", examples.single_dof(0.1), 100.0),
                                ("2-DOF Fig. 6", examples.two_dof(0.1, (0.0, 4.0)), 100.0)):
        from jointdyn.benchmark import shortest_stuck_period

        dt = shortest_stuck_period(model) / 256
        new = simulate(model, t_end, method=RK4(dt=dt))
        previous = simulate(model, t_end, method=RK4(dt=dt, batched=False))
        runs = {"new": (lambda: simulate(model, t_end, method=RK4(dt=dt)), 1),
                "previous": (lambda: simulate(model, t_end, method=RK4(dt=dt, batched=False)), 1)}
        times = interleaved_best(runs, rounds=3)
        steps = new.n_steps
        scale = float(np.max(np.abs(model.initial_displacement)))
        per_step = times["new"] / steps
        rows.append(Row(f"RK4 {label}, T/256, t={t_end:g}", f"batched ({steps} steps, {len(new.events)} events)",
                        per_step, f"vs one at a time: {extrema_error(previous, new, scale):.1e} x0 (per step)",
                        f"{times['previous'] / times['new']:.0f}x faster than previous",
                        f"<= {TARGETS['rk4_step'] * 1e6:g} us/step", "yes" if per_step <= TARGETS["rk4_step"] else "no"))
        rows.append(Row(f"RK4 {label}, T/256, t={t_end:g}", "previous: RK4(batched=False)", times["previous"] / steps,
                        "per step"))
        if progress:
            progress()
    return rows


def estimate_rows(progress=None) -> list[Row]:
    from jointdyn.estimate import AmplitudeAveraging, HalfCycle

    model = examples.single_dof(0.5)
    aa, hc = AmplitudeAveraging(), HalfCycle()
    mass, stiffness, damping, _, _, x0 = _sdf_parameters(model)
    joint = model.structure.joints[0]

    def bound():  # the AA linearisation in plain floats: the joint's closed-form means, omega and zeta
        k_mean, d_mean = joint.mean_coefficients(joint.linear_limit, x0)
        total = stiffness + k_mean
        omega = math.sqrt(total / mass)
        return omega, (damping + d_mean / omega) / (2.0 * math.sqrt(mass * total))

    runs = {"aa": (lambda: aa.estimate(model, 100.0), 200), "hc": (lambda: hc.estimate(model, 100.0), 200),
            "bound": (bound, 2000)}
    times = interleaved_best(runs, rounds=5)
    rows = []
    for key, name in (("aa", "Amplitude Averaging"), ("hc", "Half-Cycle")):
        rows.append(Row("estimate SDF eps=0.5, t=100", f"{name} per call", times[key], "",
                        f"{times[key] / times['bound']:.0f}x the bound", f"<= {TARGETS['estimate'] * 1e6:g} us",
                        "yes" if times[key] <= TARGETS["estimate"] else "no"))
    rows.append(Row("estimate SDF eps=0.5, t=100", "bound: AA linearisation in plain floats", times["bound"],
                    "no extrema or envelope arrays"))
    if progress:
        progress()
    return rows


def cli_rows(progress=None, repeat: int = 5) -> list[Row]:
    model = Path(tempfile.mkdtemp()) / "sdf.toml"
    model.write_text(
        'name = "sdf"\n[[dof]]\nname = "x1"\nmass = 1.0\n[[spring]]\nbetween = ["x1", "ground"]\nstiffness = 0.5\n'
        '[[damper]]\nbetween = ["x1", "ground"]\ndamping = 0.02\n[[joint]]\nname = "J1"\ntype = "jenkins"\n'
        'between = ["x1", "ground"]\nstiffness = 0.5\nslip_force = 0.5\n[initial]\ndisplacement = { x1 = 5.0 }\n',
        encoding="utf-8")
    commands = {"cli": [sys.executable, "-m", "jointdyn.cli", "simulate", str(model)],
                "numpy": [sys.executable, "-c", "import numpy"]}
    best = {key: math.inf for key in commands}
    env = dict(os.environ, OMP_NUM_THREADS="1")
    for _ in range(repeat):
        for key, command in commands.items():
            start = time.perf_counter()
            subprocess.run(command, check=True, capture_output=True, env=env)
            best[key] = min(best[key], time.perf_counter() - start)
    if progress:
        progress()
    return [Row("CLI simulate SDF, end to end", "python -m jointdyn.cli simulate", best["cli"],
                "subprocess, best of 5", f"{best['cli'] / best['numpy']:.1f}x 'import numpy'",
                f"<= {TARGETS['cli']:g} s", "yes" if best["cli"] <= TARGETS["cli"] else "no"),
            Row("CLI simulate SDF, end to end", "bound: python -c 'import numpy'", best["numpy"], "")]


def truss_rows(progress=None) -> list[Row]:
    from jointdyn.estimate import AmplitudeAveraging
    from jointdyn.simulate import StuckModal
    from jointdyn.truss import build_truss

    built = build_truss()
    model = built.model
    case = f"truss {model.structure.n_dof} DOF/{model.structure.n_joints} J"
    period, shapes = first_mode(model)
    t_end = 20 * period
    rows = []
    method = AmplitudeAveraging(variant="physical", n_modes=10)
    previous = AmplitudeAveraging(variant="physical", n_modes=10, warm_start=False, anderson_depth=0)
    times = interleaved_best({"aa": (lambda: method.estimate(model, t_end), 1),
                              "previous": (lambda: previous.estimate(model, t_end), 1)}, rounds=3)
    new, old = method.estimate(model, t_end), previous.estimate(model, t_end)
    error = max(abs(a.omega - b.omega) / b.omega for a, b in zip(new.modes, old.modes))
    rows.append(Row(case, f"modal AA physical, 10 modes ({new.modes[0].iterations} passes)", times["aa"],
                    f"omega vs previous {error:.1e} (rel)", f"{times['previous'] / times['aa']:.1f}x faster than previous",
                    f"<= {TARGETS['truss_aa'] * 1e3:g} ms", "yes" if times["aa"] <= TARGETS["truss_aa"] else "no"))
    rows.append(Row(case, f"previous: plain passes, full solves ({old.modes[0].iterations} passes)",
                    times["previous"], ""))
    if progress:
        progress()
    tip_dofs = np.flatnonzero(np.any(built.tip_matrix() != 0.0, axis=0))
    tip = [int(tip_dofs[np.argmax(np.abs(model.initial_displacement[tip_dofs]))])]  # the tip DOF that moves most
    for label, dofs, target in (("tip DOF", tip, TARGETS["truss_tip"]), ("all DOFs", "all", TARGETS["truss_all"])):
        results = {}

        def run(batched):
            results[batched] = simulate(model, t_end, method=StuckModal(batched=batched), modes=shapes,
                                        extrema_dofs=dofs)

        times = interleaved_best({True: (lambda: run(True), 1), False: (lambda: run(False), 1)}, rounds=1)
        scale = float(np.max(np.abs(model.initial_displacement)))
        agreement = _tracked_agreement(results[False], results[True], scale)
        rows.append(Row(case, f"stuck-modal 20 periods, {label}", times[True],
                        f"{len(results[True].events)} events; vs single steps {agreement:.1e} x0",
                        f"{times[False] / times[True]:.1f}x faster than previous", f"<= {target:g} s",
                        "yes" if times[True] <= target else "no"))
        rows.append(Row(case, f"previous: StuckModal(batched=False), {label}", times[False], ""))
        if progress:
            progress()
    return rows


#: Section parts and how many progress steps each reports.
PARTS = ((exact_single_dof_rows, len(examples.FIGURE_2_EPS)), (exact_two_dof_rows, 2), (rk4_rows, 3),
         (estimate_rows, 1), (cli_rows, 1), (truss_rows, 3))


def speed_rows(progress=None) -> list[Row]:
    """Every part of the speed table, in one run."""
    rows = []
    for part, _ in PARTS:
        rows += part(progress)
    return rows
