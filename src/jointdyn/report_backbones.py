"""``jointdyn demo backbones``: the three backbone routes against each other and their slow flows against exact.

Writes ``backbones.md`` and figures: single DOF at eps 0.1/0.25/0.5/0.9,
the paper's two-DOF system, an Iwan joint (backbone, dissipation power
law, discretised against continuous, slow flow against exact), the default
truss's first mode by QSMA and the describing function with its slow-flow
transient against the scalable reference, the slow flow against exact on
the single-DOF grid and two chains beside AA and Half-Cycle, and the
``backbone`` section of ``jointdyn bench``.
"""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

from jointdyn import benchmark, benchmark_backbone, examples
from jointdyn.backbone import EPMC, QSMA, backbone
from jointdyn.backbone import _common as backbone_common

IWAN = dict(stiffness=0.5, slip_force=0.5, chi=-0.5, beta=0.3)
TRUSS_PERIODS = 20


def _table(rows, headers) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _agreement_rows(name, result) -> list:
    rows = []
    curves = result["backbones"]
    for label, d_omega, d_zeta in result["rows"]:
        curve = curves[label]
        check = ""
        if curve.convergence is not None:
            check = (f"{curve.convergence['omega'].max():.1e} / {curve.convergence['zeta'].max():.1e}")
        rows.append((name, label, f"{d_omega:.1e}", f"{d_zeta:.1e}", check, f"{curve.wall_time_s * 1e3:.0f}"))
    df = curves["describing-function"]
    rows.append((name, "describing-function", "(reference)", "", "", f"{df.wall_time_s * 1e3:.0f}"))
    return rows


def _single_dof(out: Path, sections: list, step) -> None:
    from jointdyn.plot import backbone as plots
    from jointdyn.plot import figures

    rows, panels = [], []
    for eps in benchmark_backbone.BACKBONE_EPS:
        result = benchmark_backbone.route_agreement(examples.single_dof(eps), 1, benchmark_backbone.SDF_AMPLITUDES)
        rows += _agreement_rows(f"eps = {eps:g}", result)
        curves = result["backbones"]
        panels.append((f"eps = {eps:g}", [curves[k] for k in ("describing-function", "epmc H=7", "qsma (loop)")]))
        step()
    figures.save(plots.figure_backbones(panels, "Single DOF (m = k + k_d = mu N / k_d = 1, c = 0.02): three routes"),
                 out / "backbones_sdf.png")
    sections.append(
        "## Single DOF: the three routes\n\n"
        "The paper's single DOF (`m = k + k_d = mu N / k_d = 1`, so `x_crit = 1`, `c = 0.02`), 161 modal "
        "amplitudes from 0.1 to 100 `x_crit`. Differences are the largest over the grid of `|omega/omega_DF - 1|` "
        "and `|zeta/zeta_DF - 1|` against the describing-function route; \"H check\" is the largest change of "
        "`omega` / `zeta` from `H = 7` to `H = 9` at a point.\n\n"
        + _table(rows, ["case", "route", "max d omega", "max d zeta", "H check (omega / zeta)", "wall [ms]"])
        + "\n\n![single DOF](backbones_sdf.png)\n\n"
        "The EPMC at one harmonic is the describing function to round-off. With more harmonics the frequency "
        "hardly moves and the damping ratio changes by up to a few percent where the joint is deep in "
        "macroslip at large `eps` (the force is far from sinusoidal there). The quasi-static route's frequency is "
        "the *secant* of the static backbone, `sqrt(k + F_bb(a)/a)`, not the first harmonic `sqrt(k + F_c(a)/a)`: "
        "it differs by design, most just above the slip onset; its dissipation per cycle is the same, "
        "`4 mu N (a - x_crit)`, by Masing's rule and by the simulated loop alike (a single Jenkins element obeys "
        "Masing exactly), so its damping ratio differs from the others by the ratio of the squared frequencies "
        "only.")


def _two_dof(out: Path, sections: list, step) -> None:
    from jointdyn.plot import backbone as plots
    from jointdyn.plot import figures

    model = examples.two_dof(0.1, (0.0, 4.0))
    rows, panels, one_harmonic = [], [], []
    for mode in (1, 2):
        result = benchmark_backbone.route_agreement(model, mode, benchmark_backbone.TWO_DOF_AMPLITUDES)
        rows += _agreement_rows(f"mode {mode}", result)
        one_harmonic += [d_omega for label, d_omega, _ in result["rows"] if label == "epmc H=1"]
        curves = result["backbones"]
        panels.append((f"mode {mode}", [curves[k] for k in ("describing-function", "epmc H=7", "qsma (loop)")]))
        step()
    symmetric = benchmark_backbone.symmetric_two_dof()
    a = np.geomspace(0.05, 20.0, 61)
    d = benchmark_backbone.relative_difference(backbone(symmetric, method=EPMC(harmonics=1, check=False), mode=2,
                                                        amplitudes=a), backbone(symmetric, mode=2, amplitudes=a))
    figures.save(plots.figure_backbones(panels, "Paper's two-DOF system (muN = 0.1)"), out / "backbones_two_dof.png")
    sections.append(
        "## The paper's two-DOF system\n\n"
        "`m1 = m2 = k1 = k3 = 1`, `k2 = 2`, `c = 0.01` to ground, joint between the masses `k_d = 0.25`, "
        "`mu N = 0.1`; 161 amplitudes from 0.05 to 50.\n\n"
        + _table(rows, ["mode", "route", "max d omega", "max d zeta", "H check (omega / zeta)", "wall [ms]"])
        + "\n\n![two DOF](backbones_two_dof.png)\n\n"
        "Here the EPMC at one harmonic and the describing function differ by up to "
        f"{max(one_harmonic):.1e} in frequency: the describing-function route is the "
        "physical modal linearisation, a *real* mode of the secant stiffness with its damping from the energy "
        "balance, while the EPMC at one harmonic solves the complex balance, in which the friction damping "
        "(localised at the joint, not proportional to the mass) turns the mode shape complex and moves the "
        "frequency at second order in the damping. On a structure where the joint's stretch direction is itself a "
        "mode and the damping is mass-proportional (two equal masses and springs, mode 2) the mode stays real "
        f"and the two agree to {max(d):.0e}.")


def _iwan(out: Path, sections: list, step) -> None:
    from jointdyn.compare import compare
    from jointdyn.joints import jenkins
    from jointdyn.joints.iwan import DEFAULT_SLIDERS, IwanJoint
    from jointdyn.plot import backbone as plots
    from jointdyn.plot import figures
    from jointdyn.structure import Model, Structure

    joint = IwanJoint("bolt", **IWAN)
    structure = Structure.single_dof(1.0, 0.5, 0.01, joint, name="Iwan single DOF")
    discrete = structure.elements_as_joints()
    amplitudes = joint.phi_max * np.geomspace(1e-2, 3.0, 81)
    continuous = backbone(structure, amplitudes=amplitudes)
    by_elements = backbone(discrete, amplitudes=amplitudes)
    epmc = backbone(structure, method=EPMC(harmonics=7), amplitudes=amplitudes)
    qsma = backbone(structure, method="qsma", amplitudes=amplitudes)
    step()
    micro = amplitudes < 0.5 * joint.phi_max
    friction = continuous.dissipated_energy - np.pi * continuous.omega * amplitudes**2 * 0.01
    slope = np.polyfit(np.log(amplitudes[micro]), np.log(friction[micro]), 1)[0]
    rows = []
    for label, curve in (("describing function, discretised", by_elements), ("epmc H=7 (discretised)", epmc),
                         ("qsma loop (discretised)", qsma)):
        d = benchmark_backbone.relative_difference(curve, continuous)
        rows.append((label, f"{d[0]:.1e}", f"{d[1]:.1e}", f"{curve.wall_time_s * 1e3:.0f}"))
    convergence = []
    two_decades = amplitudes <= joint.phi_max
    for n in (10, 20, 40, DEFAULT_SLIDERS, 160):
        elements = IwanJoint("bolt", **IWAN, sliders=n).elements()
        _, quadrature = jenkins.elements_fourier_coefficients(elements, amplitudes[two_decades])
        error = np.max(np.abs(-np.pi * amplitudes[two_decades] * quadrature
                              / joint.dissipated_energy(amplitudes[two_decades]) - 1.0))
        convergence.append((n, f"{error:.2%}"))
    # slow flow against exact on a coarse discretisation (the exact integrator handles one event per slider)
    coarse = Structure.single_dof(1.0, 0.5, 0.01, IwanJoint("bolt", **IWAN, sliders=12)).elements_as_joints()
    comparison = compare(Model(coarse, [0.6 * joint.phi_max]), 60.0,
                         methods=("backbone", "amplitude-averaging", "half-cycle"))
    flow_rows = [(r.method, r.n_compared, f"{r.envelope_error:.3f}", f"{r.time_error:.3f}",
                  f"{r.wall_time_s * 1e3:.0f}") for r in comparison.rows]
    step()
    figures.save(plots.figure_backbones([("Iwan joint", [continuous, by_elements, epmc, qsma])],
                                        "Iwan single DOF"), out / "backbones_iwan.png")
    sections.append(
        "## An Iwan joint\n\n"
        f"Single DOF `m = 1`, `k = 0.5`, `c = 0.01` with a four-parameter Iwan joint `K_T = {IWAN['stiffness']}`, "
        f"`F_S = {IWAN['slip_force']}`, `chi = {IWAN['chi']}`, `beta = {IWAN['beta']}` (`phi_max = "
        f"{joint.phi_max:.4g}`), 81 amplitudes from 0.01 to 3 `phi_max`. The describing-function route uses the "
        "closed form of the continuous joint; the EPMC and QSMA routes use its force law, the discretised joint "
        f"(`{DEFAULT_SLIDERS}` sliders).\n\n"
        f"Dissipation power law in microslip (`a < phi_max / 2`): fitted exponent {slope:.4f}, `chi + 3 = "
        f"{IWAN['chi'] + 3:g}` (the viscous share removed).\n\n"
        + _table(rows, ["against the continuous describing function", "max d omega", "max d zeta", "wall [ms]"])
        + "\n\nDiscretised against continuous: largest error of the dissipation per cycle over "
        "`0.01 <= a / phi_max <= 1`:\n\n" + _table(convergence, ["sliders", "dissipation error"])
        + "\n\n![Iwan](backbones_iwan.png)\n\n"
        "Slow flow against the exact integrator (12 sliders, released from `0.6 phi_max`, t_end = 60; the "
        "exact integrator integrates each slider as a joint):\n\n"
        + _table(flow_rows, ["method", "swings", "max envelope err / x0", "max time err / T", "wall [ms]"]))


def _truss(out: Path, sections: list, step, reference: str) -> None:
    from jointdyn.compare import envelope_errors
    from jointdyn.estimate import AmplitudeAveraging, BackboneEstimate
    from jointdyn.plot import backbone as plots
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate

    model = examples.truss()
    structure = model.structure
    omega2, shape = backbone_common.stuck_mode(structure, 1, model.initial_displacement)
    amplitudes = backbone_common.default_amplitudes(structure, shape, 50)
    df = backbone(model, amplitudes=amplitudes)
    qsma = backbone(model, method="qsma", amplitudes=amplitudes)
    masing = backbone(model, method=QSMA(damping="masing"), amplitudes=amplitudes)
    step()
    rows = []
    for i in range(0, amplitudes.size, 7):
        rows.append((f"{amplitudes[i]:.4g}", f"{df.omega[i] / (2 * np.pi):.4f}", f"{df.zeta[i]:.4f}",
                     f"{qsma.omega[i] / (2 * np.pi):.4f}", f"{qsma.zeta[i]:.4f}", f"{masing.zeta[i]:.4f}"))
    masing_gap = float(np.max(np.abs(masing.zeta / qsma.zeta - 1.0)))
    figures.save(plots.figure_backbones([("truss mode 1", [df, qsma, masing])], "Default truss, mode 1"),
                 out / "backbones_truss.png")
    period = 2 * np.pi / np.sqrt(omega2)
    t_end = TRUSS_PERIODS * period
    start = time.perf_counter()
    slow = BackboneEstimate(n_modes=1).estimate(model, t_end)
    slow_time = time.perf_counter() - start
    start = time.perf_counter()
    averaging = AmplitudeAveraging(n_modes=10).estimate(model, t_end)
    aa_time = time.perf_counter() - start
    step()
    times = np.linspace(0.0, t_end, 4001)
    shapes = np.column_stack([slow.modes[0].shape, averaging.modes[0].shape])
    start = time.perf_counter()
    run = simulate(model, t_end, method=reference, modes=shapes, output_times=times, extrema_dofs=[])
    reference_time = time.perf_counter() - start
    step()
    y0 = [slow.modes[0].modal_initial_displacement, averaging.modes[0].modal_initial_displacement]
    scale = float(np.sqrt(model.initial_displacement @ structure.mass @ model.initial_displacement))
    errors = [envelope_errors(run.modal_extrema[0], y0[0], slow.envelope_time, slow.envelope[0], scale),
              envelope_errors(run.modal_extrema[1], y0[1], averaging.envelope_time, averaging.envelope[0], scale)]
    projected = shapes[:, 0] @ structure.mass @ run.displacement
    fig = plots.figure_slow_flow(f"Default truss, mode 1: {reference} reference against the slow flow and AA",
                                 times, projected, {"slow flow (describing function)":
                                                    (slow.envelope_time, slow.envelope[0]),
                                                    "modal AA (physical)": (averaging.envelope_time,
                                                                            averaging.envelope[0])},
                                 reference_label=f"{reference}, projected on the stuck mode 1")
    figures.save(fig, out / "backbones_truss_transient.png")
    sections.append(
        "## The default truss, mode 1\n\n"
        f"{structure.n_dof} DOF, {structure.n_joints} Jenkins joints; 50 modal amplitudes from 0.1 to 100 times "
        f"the slip amplitude {amplitudes[0] * 10:.4g} of mode 1. Describing function {df.wall_time_s:.2f} s "
        f"({df.iterations} Newton iterations), QSMA with the loop {qsma.wall_time_s:.2f} s ({qsma.iterations} "
        f"stick/slip events), with Masing {masing.wall_time_s:.2f} s.\n\n"
        + _table(rows, ["a", "f DF [Hz]", "zeta DF", "f QSMA [Hz]", "zeta QSMA loop", "zeta QSMA Masing"])
        + f"\n\n![truss backbones](backbones_truss.png)\n\n"
        f"Masing's rule and the simulated loop agree to {masing_gap:.1e} here: no joint element stops slipping "
        "while the truss is loaded along its mode, so Masing holds exactly. The secant frequency of QSMA lies "
        "above the describing function's in the slipping range, as on a single DOF.\n\n"
        f"**Slow flow against the reference.** Released from the default tip load, {TRUSS_PERIODS} periods "
        f"({t_end:.2f} s): reference `{reference}` in {reference_time:.1f} s; slow flow of mode 1 (describing-"
        f"function backbone, 121 points) {slow_time:.2f} s; modal AA (10 modes) {aa_time:.2f} s. Envelope error "
        "of mode 1 over `||y0||` (max, rms over the reference's swings, each on its own stuck or converged mode):\n\n"
        + _table([("slow flow (describing function)", f"{errors[0][0]:.3f}", f"{errors[0][1]:.3f}"),
                  ("modal AA (physical)", f"{errors[1][0]:.3f}", f"{errors[1][1]:.3f}")],
                 ["method", "max", "rms"])
        + "\n\n![truss transient](backbones_truss_transient.png)")


def _slow_flow(sections: list, table) -> None:
    keys = ("backbone (describing-function)", "backbone (epmc)", "amplitude-averaging", "half-cycle")
    rows, best, small, onset, swing = [], {key: 0 for key in keys}, [], [], []
    for label, errors in table:
        values = [benchmark_backbone.pick(errors, key)[0] for key in keys]
        swing_error = benchmark_backbone.pick(errors, "swing-map")[0]
        forced = f"; map route {errors['swing-map (map)'][0]:.3f}" if "swing-map (map)" in errors else ""
        rows.append((label, *(f"{value:.3f}" for value in values),
                     f"{swing_error:.3f} ({errors['swing-map route']}{forced})"))
        if label.startswith("SDF"):
            swing.append(swing_error)
            best[keys[int(np.argmin(values))]] += 1
            if " eps=0.1 " in label or " eps=0.25 " in label:
                small.append((values[0], values[2], values[3]))
            if label.endswith("B0*=1.5"):
                onset.append(values[3] < values[0])
    n_sdf = sum(best.values())
    small = np.array(small)
    summary = (f"Over the {n_sdf} single-DOF cases the smallest error is the slow flow's (either route) in "
               f"{best[keys[0]] + best[keys[1]]}, AA's in {best[keys[2]]}, Half-Cycle's in {best[keys[3]]}. At "
               f"eps 0.1-0.25 the slow flow (describing function) is at most {small[:, 0].max():.3f} of `x0`, "
               f"against {small[:, 1].max():.3f} for AA and {small[:, 2].max():.3f} for Half-Cycle.")
    if onset and all(onset):
        summary += (" Just above the slip onset (B0* = 1.5) Half-Cycle is better in every case: one extremum-to-"
                    "extremum step with the instantaneous damping follows the abrupt loss of damping at `x_crit` "
                    "more closely than an average over the cycle.")
    sections.append(
        "## Slow flow against exact integration\n\n"
        "Largest envelope error (over `|x0|` for a single DOF, over `||y0||` for mode 1 of a chain) against the "
        f"exact integrator: the single-DOF grid eps 0.1-0.9 x B0* 1.5-12 (`c = 0.02`, t_end = "
        f"{benchmark_backbone.SLOW_FLOW_T_END:g}), and two 6-DOF chains (t_end = 150). The slow flow takes "
        "the energy stored at a turning point (the default); the swing map's route is in brackets (`single-dof`: "
        "the exact single-DOF map, closed-form phases, so its error is round-off; `reference`: the map could "
        "not certify its lock-in and the reference integrator ran up to a certified one, so its error there is "
        "the reference's own; then the map forced, `SwingMap(route=\"map\")`, is given too).\n\n"
        + _table(rows, ["case", "slow flow (DF)", "slow flow (EPMC H=7)", "AA", "Half-Cycle", "swing map (route)"])
        + "\n\n" + summary + f" The swing map's largest single-DOF error is {max(swing):.1e} of `x0`. "
        "Where the first swing takes the joint from deep macroslip to below its slip amplitude (eps 0.5-0.9, "
        "B0* 3-12) the amplitude changes too fast for a description averaged over a cycle, and the slider offset "
        "left after lock-in (a shifted rest position) is outside single-mode theory: there the averaged estimates "
        "are off by up to 0.4-0.5 of `x0` and the slow flow by up to 0.1, while the swing map follows the "
        "stick/slip path itself. On the chain with joints to ground the forced map (its quasi-static "
        "half-swings) is worse than the slow flow: the release slips dynamically, which the map does not "
        "model and its automatic route detects.")


def backbones_report(out: Path, progress: bool = False, reference: str = "stuck-modal") -> Path:
    """Write ``backbones.md`` and its figures into `out`; returns the report's path."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    sections = []
    cases = benchmark_backbone.slow_flow_cases()
    total = len(benchmark_backbone.BACKBONE_EPS) + 2 + 2 + 3 + len(cases) + benchmark_backbone.N_STEPS
    with tqdm(total=total, desc="demo backbones", disable=None if progress else True, file=sys.stderr,
              leave=False) as bar:
        _single_dof(out, sections, bar.update)
        _two_dof(out, sections, bar.update)
        _iwan(out, sections, bar.update)
        _truss(out, sections, bar.update, reference)
        table = benchmark_backbone.slow_flow_table(progress=bar.update)
        _slow_flow(sections, table)
        rows = benchmark_backbone.backbone_rows(progress=bar.update, slow_flow=table)
    sections.append("## Benchmark (the backbone section of `jointdyn bench`)\n\n```\n" + benchmark.format_table(rows)
                    + "\n```")
    header = ("# jointdyn: backbones by three routes, and their slow flows\n\n"
              f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}. Total run "
              f"time {time.perf_counter() - start:.0f} s.\n\n"
              "Definitions (every route): `a` is the mass-normalised modal amplitude (the first harmonic's, or for "
              "QSMA the static modal coordinate), `omega` the fundamental frequency (QSMA: the secant), `zeta` the "
              "EPMC damping ratio, at one harmonic `E_d / (2 pi omega^2 a^2)` with `E_d` the energy dissipated per "
              "cycle.\n")
    path = out / "backbones.md"
    path.write_text(header + "\n\n".join(sections) + "\n", encoding="utf-8")
    return path
