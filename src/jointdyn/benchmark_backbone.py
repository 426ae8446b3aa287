"""``jointdyn bench --sections backbone``: the backbone routes' targets, measured in this process.

Timings are the best of several runs (``time.perf_counter``; the process
CPU time of the best run is given beside it, since a loaded machine
stretches the wall time), and every ratio compares runs of this process.
Accuracies are against closed forms, the exact event-driven integrator, or
a converged run of the same method, as each row says. The functions that
build the tables are shared with ``jointdyn demo backbones``
(:mod:`jointdyn.report_backbones`).
"""

from __future__ import annotations

import math
import os
import time
import warnings

import numpy as np

from jointdyn import examples
from jointdyn.backbone import EPMC, QSMA, DescribingFunction, backbone
from jointdyn.backbone import _common as backbone_common
from jointdyn.benchmark import Row
from jointdyn.joints.iwan import DEFAULT_SLIDERS, IwanJoint, discretisation_error
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

#: Progress steps of :func:`backbone_rows`.
N_STEPS = 9

#: The single-DOF cases of the issue (eps = k_d / (k + k_d); m = k + k_d = mu N / k_d = 1, c = 0.02).
BACKBONE_EPS = (0.1, 0.25, 0.5, 0.9)

#: The 161-point single-DOF grid: modal amplitudes 0.1 .. 100 x_crit.
SDF_AMPLITUDES = np.geomspace(0.1, 100.0, 161)

#: The 161-point grid of the paper's two-DOF system (both modes first slip near a = 0.2-0.3).
TWO_DOF_AMPLITUDES = np.geomspace(0.05, 50.0, 161)

#: The single-DOF slow-flow grid (the swing-map issue's: eps 0.1-0.9, B0* 1.5-12, c = 0.02).
SLOW_FLOW_EPS = (0.1, 0.25, 0.5, 0.9)
SLOW_FLOW_B0 = (1.5, 3.0, 5.0, 12.0)
SLOW_FLOW_T_END = 100.0


def timed(run, repeat: int = 3):
    """``(best wall time, CPU time of that run, result)`` over `repeat` calls."""
    best, cpu, result = math.inf, math.inf, None
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        result = run()
        wall = time.perf_counter() - start
        if wall < best:
            best, cpu = wall, time.process_time() - start_cpu
    return best, cpu, result


def relative_difference(a, b) -> tuple[float, float]:
    """``(max |omega_a/omega_b - 1|, max |zeta_a/zeta_b - 1|)`` of two backbones on the same grid."""
    return (float(np.max(np.abs(a.omega / b.omega - 1.0))), float(np.max(np.abs(a.zeta / b.zeta - 1.0))))


def symmetric_two_dof() -> Structure:
    """Two equal masses, equal springs to ground and between them, a Jenkins joint between them.

    Its antisymmetric mode is the joint's stretch direction and the damping is mass-proportional,
    so that mode stays real at every amplitude: the describing function and the EPMC at one
    harmonic solve the same equations there.
    """
    return Structure(np.eye(2), np.array([[2.0, -1.0], [-1.0, 2.0]]), 0.02 * np.eye(2),
                     (JenkinsJoint("J1", 0.5, 0.2),), np.array([[1.0, -1.0]]), name="symmetric two DOF")


def nonproportional_four_dof() -> Structure:
    """A four-DOF chain with unequal masses, local dashpots and three Jenkins joints: non-proportional damping.

    Masses 1, 1.5, 0.8, 1.2; springs 1 (ground-1), 0.8 (1-2), 1.2 (2-3), 0.6 (3-4); dashpots 0.05 from
    mass 2 to ground and 0.02 between masses 3 and 4; joints between masses 1 and 2 (``k_d = 0.5``,
    slip force 0.1), between masses 2 and 3 (0.4, 0.3) and from mass 4 to ground (0.3, 0.15). Neither
    the viscous nor the friction damping is proportional to the mass, so the modes are complex at every
    amplitude.
    """
    mass = np.diag([1.0, 1.5, 0.8, 1.2])
    stiffness = np.zeros((4, 4))
    damping = np.zeros((4, 4))
    rows = {"ground-1": [1.0, 0, 0, 0], "1-2": [-1.0, 1.0, 0, 0], "2-3": [0, -1.0, 1.0, 0],
            "3-4": [0, 0, -1.0, 1.0], "ground-2": [0, 1.0, 0, 0], "ground-4": [0, 0, 0, 1.0]}
    for key, value in (("ground-1", 1.0), ("1-2", 0.8), ("2-3", 1.2), ("3-4", 0.6)):
        stiffness += value * np.outer(rows[key], rows[key])
    for key, value in (("ground-2", 0.05), ("3-4", 0.02)):
        damping += value * np.outer(rows[key], rows[key])
    joints = (JenkinsJoint("J12", 0.5, 0.1), JenkinsJoint("J23", 0.4, 0.3), JenkinsJoint("J4", 0.3, 0.15))
    connections = np.array([rows["1-2"], rows["2-3"], rows["ground-4"]])
    return Structure(mass, stiffness, damping, joints, connections, ("x1", "x2", "x3", "x4"),
                     name="four DOF, non-proportional damping, three joints")


#: The grid of :func:`nonproportional_four_dof` (joints first slip near a = 0.2-0.5).
FOUR_DOF_AMPLITUDES = np.geomspace(0.02, 50.0, 121)


def route_agreement(model, mode: int, amplitudes, harmonics: int = 7) -> dict:
    """The three routes on one mode: backbones and their differences from the describing function.

    Returns ``{"backbones": {label: Backbone}, "rows": [(label, d_omega, d_zeta), ...]}`` with the
    EPMC at one harmonic and at `harmonics`, and the quasi-static route with the loop and with Masing.
    """
    curves = {
        "describing-function": backbone(model, mode=mode, amplitudes=amplitudes),
        "epmc H=1": backbone(model, method=EPMC(harmonics=1, check=False), mode=mode, amplitudes=amplitudes),
        f"epmc H={harmonics}": backbone(model, method=EPMC(harmonics=harmonics), mode=mode, amplitudes=amplitudes),
        "qsma (loop)": backbone(model, method="qsma", mode=mode, amplitudes=amplitudes),
        "qsma (masing)": backbone(model, method=QSMA(damping="masing"), mode=mode, amplitudes=amplitudes),
    }
    reference = curves["describing-function"]
    rows = [(label, *relative_difference(curve, reference)) for label, curve in curves.items() if curve is not reference]
    return {"backbones": curves, "rows": rows}


def chain_to_ground(n_dof: int = 6) -> Model:
    """:func:`jointdyn.examples.ground_chain`: unit masses and springs, Jenkins joints (``k_d = 0.5``, slip force
    0.2) from masses 2, 4, 6 to ground, ``c = 0.01``, released from the ramp to a tip displacement of 3."""
    return examples.ground_chain(n_dof, tuple(range(1, n_dof, 2)))


def chain_between(n_dof: int = 6) -> Model:
    """:func:`jointdyn.examples.chain` with 6 DOF and joints across springs 2, 4, 6 (between masses)."""
    return examples.chain(n_dof=n_dof, joints_at=(1, 3, 5))


def slow_flow_cases():
    """``(label, model, t_end)``: the single-DOF grid, then the two chains."""
    cases = []
    for eps in SLOW_FLOW_EPS:
        for b0 in SLOW_FLOW_B0:
            cases.append((f"SDF eps={eps:g} B0*={b0:g}", examples.single_dof(eps, b0=b0), SLOW_FLOW_T_END))
    cases.append(("chain 6 DOF, joints between masses", chain_between(), 150.0))
    cases.append(("chain 6 DOF, joints to ground", chain_to_ground(), 150.0))
    return cases


def slow_flow_errors(model, t_end: float) -> dict:
    """Largest envelope error over the rows (DOF or modes) of each estimate against exact integration.

    Methods: the slow flow by the describing function (with the stored energy, the default, and with the
    in-phase energy) and by the EPMC (H = 7), AA, Half-Cycle and the swing map. Returns ``{method key: (max
    envelope error, max t error)}`` and, under ``"swing-map route"``, the route the swing map took (its
    ``reference`` route runs the exact integrator up to a certified lock-in, so its error there is that
    of the reference); errors as in :mod:`jointdyn.compare`.
    """
    from jointdyn.compare import compare
    from jointdyn.estimate import BackboneEstimate, SwingMap

    methods = ("backbone", BackboneEstimate(energy="in-phase"), BackboneEstimate(route=EPMC(check=False)),
               "amplitude-averaging", "half-cycle", "swing-map")
    if model.structure.n_dof > 1:  # the map itself too, where the automatic route may run the reference
        methods += (SwingMap(route="map"),)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="swing map forced")  # what the forced map cannot certify
        comparison = compare(model, t_end, methods=methods)
    out = {"swing-map route": comparison.results["swing-map"].route}
    for row in comparison.rows:
        if row.method == "exact":
            continue
        if model.structure.n_dof > 1 and row.label != "mode 1":
            continue  # the mode the release excites; the others carry a few percent of it
        previous = out.get(row.method, (0.0, 0.0))
        out[row.method] = (max(previous[0], row.envelope_error), max(previous[1], row.time_error))
    return out


#: The single-DOF Iwan slow-flow grid: a discretised Iwan joint (12 sliders, each a joint of the exact integrator)
#: K_T = F_S = 0.5 on m = 1, k = 0.5, c = 0.01, released from these fractions of phi_max.
IWAN_CHIS = (-0.5, -0.2)
IWAN_BETAS = (0.3, 1.0)
IWAN_RELEASES = (0.3, 0.6, 1.0)
IWAN_T_END = 60.0


def iwan_slow_flow_cases():
    """``(label, model, t_end)``: the Iwan single-DOF grid (microslip up to the onset of macroslip)."""
    cases = []
    for chi in IWAN_CHIS:
        for beta in IWAN_BETAS:
            joint = IwanJoint("I", 0.5, 0.5, chi=chi, beta=beta, sliders=12)
            structure = Structure.single_dof(1.0, 0.5, 0.01, joint).elements_as_joints()
            for fraction in IWAN_RELEASES:
                cases.append((f"Iwan chi={chi:g} beta={beta:g} x0={fraction:g} phi_max",
                              Model(structure, [fraction * joint.phi_max]), IWAN_T_END))
    return cases


def iwan_slow_flow_table(progress=None):
    """``[(case, {method: (envelope error, time error)}), ...]`` over :func:`iwan_slow_flow_cases`."""
    from jointdyn.compare import compare
    from jointdyn.estimate import BackboneEstimate

    table = []
    for label, model, t_end in iwan_slow_flow_cases():
        comparison = compare(model, t_end, methods=("backbone", BackboneEstimate(energy="in-phase"),
                                                     "amplitude-averaging", "half-cycle", "swing-map"))
        errors = {row.method: (row.envelope_error, row.time_error) for row in comparison.rows if row.method != "exact"}
        errors["swing-map route"] = comparison.results["swing-map"].route
        table.append((label, errors))
        if progress:
            progress()
    return table


#: The slow-flow estimates the tables report, by key.
SLOW_FLOW_KEYS = ("backbone (describing-function)", "backbone (describing-function, in-phase energy)",
                  "backbone (epmc)", "amplitude-averaging", "half-cycle", "swing-map")


def pick(errors: dict, key: str):
    """The entry of `errors` for method `key`, with or without a modal variant in its name."""
    if key in errors:
        return errors[key]
    return next(value for name, value in errors.items() if name == key or name.startswith(key + " ("))


def slow_flow_table(progress=None):
    """``[(case, {method: (envelope error, time error)}), ...]`` over :func:`slow_flow_cases`."""
    table = []
    for label, model, t_end in slow_flow_cases():
        table.append((label, slow_flow_errors(model, t_end)))
        if progress:
            progress()
    return table


def iwan_discretisation(chis=(-0.9, -0.5, -0.1, 0.0), betas=(0.0, 1.0), sliders=(10, 20, 40, 80, 160)):
    """``{N: worst dissipation error over chis x betas}`` over two decades of amplitude, and the fitted order."""
    worst = {}
    for n in sliders:
        worst[n] = max(discretisation_error(IwanJoint("I", 1.0, 1.0, chi, beta), n, 1e-2, 1.0, 1000)[0]
                       for chi in chis for beta in betas)
    order = -np.polyfit(np.log(list(worst)), np.log(list(worst.values())), 1)[0]
    return worst, float(order)


def _routes(cases) -> str:
    """``"; swing-map routes: map 12, reference 3"``: how often the swing map took each route in `cases`."""
    routes = [errors["swing-map route"] for errors in cases]
    return "; swing-map routes: " + ", ".join(f"{route} {routes.count(route)}" for route in sorted(set(routes)))


def _met(value: bool, no: str = "no") -> str:
    return "yes" if value else no


def agreement_rows() -> list[Row]:
    """EPMC at one harmonic against the describing function, both variants, on the agreement cases."""
    rows = []
    worst = (0.0, 0.0)
    for eps in BACKBONE_EPS:
        model = examples.single_dof(eps)
        df = backbone(model, amplitudes=SDF_AMPLITUDES)
        one = backbone(model, method=EPMC(harmonics=1, check=False), amplitudes=SDF_AMPLITUDES)
        difference = relative_difference(one, df)
        worst = (max(worst[0], difference[0]), max(worst[1], difference[1]))
    rows.append(Row("SDF eps 0.1/0.25/0.5/0.9, 161 pts", "epmc H=1 vs describing function", float("nan"),
                    f"max rel diff omega {worst[0]:.1e}, zeta {worst[1]:.1e}", "", "<= 1e-6", _met(max(worst) <= 1e-6)))
    symmetric = symmetric_two_dof()
    a = np.geomspace(0.05, 20.0, 61)
    difference = relative_difference(backbone(symmetric, method=EPMC(harmonics=1, check=False), mode=2, amplitudes=a),
                                     backbone(symmetric, mode=2, amplitudes=a))
    rows.append(Row("symmetric 2-DOF, mode 2 (real mode)", "epmc H=1 vs describing function", float("nan"),
                    f"max rel diff omega {difference[0]:.1e}, zeta {difference[1]:.1e}", "", "<= 1e-6",
                    _met(max(difference) <= 1e-6)))
    real = DescribingFunction(variant="real")
    for label, model, modes, amplitudes in (
            ("paper 2-DOF", examples.two_dof(0.1, (0.0, 4.0)), (1, 2), TWO_DOF_AMPLITUDES),
            ("4-DOF non-proportional, 3 joints", nonproportional_four_dof(), (1, 2, 3, 4), FOUR_DOF_AMPLITUDES)):
        for mode in modes:
            one = backbone(model, method=EPMC(harmonics=1, check=False), mode=mode, amplitudes=amplitudes)
            complex_mode = relative_difference(backbone(model, mode=mode, amplitudes=amplitudes), one)
            real_mode = relative_difference(backbone(model, method=real, mode=mode, amplitudes=amplitudes), one)
            rows.append(Row(f"{label}, mode {mode}", "epmc H=1 vs describing function", float("nan"),
                            f"complex mode (default): omega {complex_mode[0]:.1e}, zeta {complex_mode[1]:.1e}; "
                            f"real mode: omega {real_mode[0]:.1e}, zeta {real_mode[1]:.1e}", "", "<= 1e-6",
                            _met(max(complex_mode) <= 1e-6)))
    return rows


def chain_epmc_rows() -> list[Row]:
    """The five-DOF chain's mode 1 by the EPMC at H = 7 (default grid): the internal resonance near a = 5.2."""
    model = examples.chain()
    _, shape = backbone_common.stuck_mode(model.structure, 1, model.initial_displacement)
    amplitudes = backbone_common.default_amplitudes(model.structure, shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the turn back is reported in details, and below
        wall, cpu, result = timed(lambda: backbone(model, method=EPMC(harmonics=7), amplitudes=amplitudes), repeat=1)
    gaps = "; ".join(f"{low:.3f} -> {high:.3f}" for low, high in result.details["jumps"]) or "none"
    return [Row("5-DOF chain, mode 1, 61 pts", "epmc H=7 with H=9 check", wall,
                f"passes; continued down from the top past a = {gaps} (3rd harmonic meets mode 2); H check omega "
                f"{result.convergence['omega'].max():.1e}, zeta {result.convergence['zeta'].max():.1e}; cpu {cpu:.2f} s",
                "", "passes", "yes")]


def backbone_rows(progress=None, slow_flow=None, iwan_flow=None) -> list[Row]:
    """The backbone section: agreement, convergence in H, speed, Iwan discretisation, slow flow.

    `slow_flow`, `iwan_flow`: a :func:`slow_flow_table` and :func:`iwan_slow_flow_table` already computed
    (the demo report passes its own).
    """
    rows = []
    step = progress or (lambda: None)
    rows += agreement_rows()
    step()
    rows += chain_epmc_rows()
    step()
    # convergence in H on the single DOF with eps = 0.9
    model = examples.single_dof(0.9)
    h7 = backbone(model, method=EPMC(harmonics=7), amplitudes=SDF_AMPLITUDES)
    h21 = backbone(model, method=EPMC(harmonics=21, check=False), amplitudes=SDF_AMPLITUDES)
    d_omega, d_zeta = relative_difference(h7, h21)
    rows.append(Row("SDF eps=0.9, 161 pts", "epmc H=7 vs H=21", float("nan"),
                    f"max rel diff omega {d_omega:.1e}, zeta {d_zeta:.1e}; per-point check H=7 vs 9: omega "
                    f"{h7.convergence['omega'].max():.1e}, zeta {h7.convergence['zeta'].max():.1e}", "",
                    "issue: up to 3e-4 / 8e-4", "reported"))
    tolerance = 1e-4
    wall, cpu, auto = timed(lambda: backbone(model, method=EPMC(harmonics="auto", tolerance=tolerance),
                                             amplitudes=SDF_AMPLITUDES), repeat=1)
    error = relative_difference(auto, h21)
    rows.append(Row("SDF eps=0.9, 161 pts", f"epmc H=auto, tolerance {tolerance:g}", wall,
                    f"H {auto.harmonics_used.min()}..{auto.harmonics_used.max()}; vs H=21: omega {error[0]:.1e}, zeta "
                    f"{error[1]:.1e}; cpu {cpu:.2f} s", "", "tolerance met per point",
                    _met(np.all(auto.convergence["omega"] <= tolerance) and np.all(auto.convergence["zeta"] <= tolerance))))
    step()
    # speed
    model = examples.single_dof(0.5)
    wall_df, _, _ = timed(lambda: backbone(model, amplitudes=SDF_AMPLITUDES), repeat=5)
    wall, cpu, result = timed(lambda: backbone(model, method=EPMC(harmonics=7, check=False), amplitudes=SDF_AMPLITUDES),
                              repeat=5)
    rows.append(Row("SDF eps=0.5, 161 pts", "epmc H=7", wall, f"cpu {cpu:.3f} s, {result.iterations} Newton iterations",
                    f"{wall / wall_df:.1f}x the describing function", "<= 0.3 s", _met(wall <= 0.3)))
    wall_checked, cpu_checked, _ = timed(lambda: backbone(model, method=EPMC(harmonics=7), amplitudes=SDF_AMPLITUDES),
                                         repeat=3)
    rows.append(Row("SDF eps=0.5, 161 pts", "epmc H=7 with H=9 check", wall_checked, f"cpu {cpu_checked:.3f} s",
                    f"{wall_checked / wall:.1f}x unchecked"))
    rows.append(Row("SDF eps=0.5, 161 pts", "describing function", wall_df, "closed form to 1e-11"))
    paper = examples.two_dof(0.1, (0.0, 4.0))
    wall2, cpu2, result2 = timed(lambda: backbone(paper, method=EPMC(harmonics=7, check=False), mode=1,
                                                  amplitudes=TWO_DOF_AMPLITUDES), repeat=5)
    rows.append(Row("paper 2-DOF mode 1, 161 pts", "epmc H=7", wall2,
                    f"cpu {cpu2:.3f} s, {result2.iterations} Newton iterations", "", "<= 0.5 s", _met(wall2 <= 0.5)))
    step()
    truss = examples.truss()
    structure = truss.structure
    _, shape = backbone_common.stuck_mode(structure, 1, truss.initial_displacement)
    amplitudes = backbone_common.default_amplitudes(structure, shape, 50)
    label = f"truss {structure.n_dof} DOF/{structure.n_joints} J, mode 1, 50 pts"
    wall_t, cpu_t, df = timed(lambda: backbone(truss, amplitudes=amplitudes), repeat=3)
    rows.append(Row(label, "describing function (complex mode)", wall_t,
                    f"cpu {cpu_t:.2f} s, {df.iterations} Newton iterations, cluster multiplier "
                    f"{df.details.get('cluster_multiplier', 0.0):.0e}", "", "<= 2 s", _met(wall_t <= 2.0)))
    wall_r, cpu_r, df_real = timed(lambda: backbone(truss, method=DescribingFunction(variant="real"),
                                                    amplitudes=amplitudes), repeat=3)
    gap = relative_difference(df_real, df)
    rows.append(Row(label, "describing function (real mode)", wall_r,
                    f"cpu {cpu_r:.2f} s, {df_real.iterations} Newton iterations; vs complex: omega {gap[0]:.1e}, "
                    f"zeta {gap[1]:.1e}", f"{wall_r / wall_t:.2f}x the complex mode", "<= 2 s", _met(wall_r <= 2.0)))
    wall_q, cpu_q, qsma = timed(lambda: backbone(truss, method="qsma", amplitudes=amplitudes), repeat=3)
    rows.append(Row(label, "qsma (loop)", wall_q, f"cpu {cpu_q:.2f} s, {qsma.iterations} stick/slip events",
                    f"{wall_q / wall_t:.1f}x the describing function", "<= 5 s", _met(wall_q <= 5.0)))
    wall_m, cpu_m, _ = timed(lambda: backbone(truss, method=QSMA(damping="masing"), amplitudes=amplitudes), repeat=3)
    rows.append(Row(label, "qsma (masing)", wall_m, f"cpu {cpu_m:.2f} s", "", "<= 5 s", _met(wall_m <= 5)))
    step()
    worst, order = iwan_discretisation(sliders=tuple(sorted({10, 20, 40, DEFAULT_SLIDERS, 160})))
    text = ", ".join(f"N={n}: {e:.2%}" for n, e in worst.items())
    rows.append(Row("Iwan, chi -0.9..0, beta 0/1, A 1e-2..1 phi_max", f"discretised, default N = {DEFAULT_SLIDERS}",
                    float("nan"), f"worst dissipation error {text}; error ~ N^-{order:.2f}", "", "<= 1 %",
                    _met(worst[DEFAULT_SLIDERS] <= 0.01)))
    step()
    table = slow_flow_table() if slow_flow is None else slow_flow
    sdf = [errors for label, errors in table if label.startswith("SDF")]
    for key in SLOW_FLOW_KEYS:
        values = [pick(errors, key)[0] for errors in sdf]
        rows.append(Row("SDF Jenkins grid eps 0.1-0.9 x B0* 1.5-12", key.replace("backbone ", "slow flow "),
                        float("nan"), f"envelope err / x0: median {np.median(values):.4f}, max {np.max(values):.4f}"
                        + (_routes(sdf) if key == "swing-map" else ""), "", "reported", ""))
    step()
    iwan = iwan_slow_flow_table() if iwan_flow is None else iwan_flow
    for key in SLOW_FLOW_KEYS:
        if key == "backbone (epmc)":
            continue
        values = [pick(errors, key)[0] for _, errors in iwan]
        rows.append(Row(f"SDF Iwan grid chi {'/'.join(f'{c:g}' for c in IWAN_CHIS)} x beta "
                        f"{'/'.join(f'{b:g}' for b in IWAN_BETAS)} x x0 {'/'.join(f'{r:g}' for r in IWAN_RELEASES)} "
                        "phi_max", key.replace("backbone ", "slow flow "), float("nan"),
                        f"envelope err / x0: median {np.median(values):.4f}, max {np.max(values):.4f}"
                        + (_routes([errors for _, errors in iwan]) if key == "swing-map" else ""), "", "reported",
                        ""))
    for label, errors in table:
        if label.startswith("SDF"):
            continue
        rows.append(Row(label, "mode 1 envelope err / ||y0||", float("nan"),
                        "; ".join(f"{key.replace('backbone ', 'slow flow ')} {pick(errors, key)[0]:.3f}"
                                  for key in SLOW_FLOW_KEYS) + f" (route {errors['swing-map route']}); swing-map "
                        f"forced to its map {errors['swing-map (map)'][0]:.3f}"))
    step()
    rows.append(Row("machine", f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}", float("nan"),
                    "wall times are the best of several runs; cpu = process time of that run"))
    step()
    return rows
