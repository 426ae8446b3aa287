"""``jointdyn reproduce``: the paper's figures and a Markdown report from built-in models."""

from __future__ import annotations

import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from jointdyn import decay, examples, optimize
from jointdyn.compare import compare
from jointdyn.joints import jenkins

FIGURE_2_T_END = 60.0
FIGURE_4_B0_STAR = {"A (high normal load)": 1.6, "B (AA optimum)": 3.1626, "C (low normal load)": 8.0}


def _table(rows, headers) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _figure_2(out: Path, sections: list, step):
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate

    cases, rows = [], []
    times = np.linspace(0.0, FIGURE_2_T_END, 3001)
    for eps in examples.FIGURE_2_EPS:
        model = examples.single_dof(eps)
        comparison = compare(model, FIGURE_2_T_END)
        exact = simulate(model, FIGURE_2_T_END, output_times=times)
        cases.append((f"eps = {eps:g} (B0* = {examples.FIGURE_2_B0:g})", exact,
                      comparison.results["half-cycle"], comparison.results["amplitude-averaging"],
                      comparison.results["swing-map"]))
        for row in comparison.rows:
            rows.append((f"{eps:g}", row.method, row.n_compared, f"{row.amplitude_error:.2e}",
                         f"{row.amplitude_rms:.2e}", f"{row.time_error:.2e}", *_measure_cells(row),
                         f"{row.wall_time_s * 1e3:.3f}", f"{row.speedup:.3g}"))
        energy = comparison.results["exact"].energy
        blank = ("",) * 5
        rows.append((f"{eps:g}", "exact: energy residual", "", f"{energy.relative_residual:.1e}", "", "", *blank, "", ""))
        if exact.rest_position is not None:
            rows.append((f"{eps:g}", "exact: rest position", "", f"{exact.rest_position[0]:.4f}", "", "", *blank, "",
                         ""))
        step()
    figures.save(figures.figure_2(cases), out / "figure_2.png")
    sections.append("## Fig. 2: free decay of the single-DOF system\n\n"
                    f"`m = k + k_d = mu N / k_d = 1`, `c = 0.02`, `B0 = {examples.FIGURE_2_B0:g}` "
                    f"(`B0* = {examples.FIGURE_2_B0:g}`), eps = k_d/(k+k_d) in {list(examples.FIGURE_2_EPS)}, "
                    f"t_end = {FIGURE_2_T_END:g}.\n\n![Fig. 2](figure_2.png)\n\n"
                    "Errors are measured on swing amplitudes (half peak-to-peak, so a shifted rest position "
                    "does not count as error) relative to `B0`, and on extremum times relative to the stuck "
                    "period; speed-up is the exact integrator's wall time over the method's. The designer's "
                    "measures: `t50`, `t20` the times the amplitude about each method's own final rest position "
                    "falls to 50% and 20% of its start (errors relative to exact's), the rest offset and the "
                    "first half-swing's amplitude over `B0` (Half-Cycle and AA assume the rest at 0).\n\n"
                    + _table(rows, ["eps", "method", "swings", "max amp err", "rms amp err", "max time err",
                                    "t50", "t50 err", "t20 err", "rest / B0", "1st swing / B0",
                                    "wall [ms]", "speed-up vs exact"]))


def _measure_cells(row) -> tuple:
    """Designer's measures of a comparison row: t50, t50 error, t20 error, rest offset, first swing."""
    def pct(value):
        return "n/a" if value is None else f"{100 * value:+.1f}%"

    return ("n/a" if row.t50 is None else f"{row.t50:.4g}", pct(row.t50_error), pct(row.t20_error),
            f"{row.rest_offset:+.3f}", "n/a" if row.first_swing is None else f"{row.first_swing:.3f}")


def _figure_3(out: Path, sections: list):
    from scipy import optimize as scipy_optimize

    from jointdyn.plot import figures

    best = scipy_optimize.minimize_scalar(lambda b: -jenkins.average_damping_star(b), bounds=(1.01, 20.0),
                                          method="bounded", options={"xatol": 1e-10})
    points = {"A": 1.6, "B": float(best.x), "C": 8.0, "D": 2.0}
    figures.save(figures.figure_3(points), out / "figure_3.png")
    sections.append(
        "## Fig. 3: instantaneous and averaged stiffness and damping\n\n![Fig. 3](figure_3.png)\n\n"
        f"The averaged damping `cbar_e*` (Eq. 27 as corrected) peaks at `B0* = {best.x:.4f}` with "
        f"`cbar_e* = {-best.fun:.5f}` (point B); the instantaneous `c_e*` peaks at `B* = 2` with "
        f"`1/(2 pi) = {jenkins.damping_star(2.0):.5f}` (point D, first-swing optimum). A and C are systems "
        "with a higher and a lower normal load than B at the same release displacement.")


def _figure_4(out: Path, sections: list, step):
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate

    eps = 0.5
    b0 = examples.FIGURE_2_B0
    t_end = 150.0
    responses, rows = {}, []
    for label, b0_star in FIGURE_4_B0_STAR.items():
        slip_force = eps * b0 / b0_star
        model = examples.single_dof(eps, b0=b0, slip_force=slip_force)
        response = simulate(model, t_end)
        responses[f"{label}: B0* = {b0_star:g}"] = (response, b0, slip_force / eps)
        measured = optimize.measured("average-damping", model.structure, b0, response.extrema[0])
        rows.append((label, f"{slip_force:.4f}", f"{b0_star:.4g}", f"{jenkins.average_damping_star(b0_star):.4f}",
                     f"{measured:.4f}"))
        step()
    base = examples.single_dof(eps, b0=b0)
    forces = eps * b0 / np.geomspace(1.3, 20.0, 31)[::-1]
    verification = optimize.verify(base, "J1", forces, t_end, "average-damping",
                                   progress=lambda done, total: step() if done else None)
    figures.save(figures.figure_4(responses, verification), out / "figure_4.png")
    best_star_measured = eps * b0 / verification.best_measured
    ratio = optimize.optimize(base, "J1", "average-damping-ratio")
    sections.append(
        "## Fig. 4: decay envelopes for three normal loads\n\n"
        f"Single DOF with eps = {eps:g} (`k = k_d = 0.5`, `c = 0.02`), `B0 = {b0:g}`; only the slip force "
        "differs.\n\n![Fig. 4](figure_4.png)\n\n"
        + _table(rows, ["system", "slip force", "B0*", "cbar_e* (AA)", "cbar_e* measured (exact)"])
        + "\n\nMeasured `cbar_e*` is the constant damping that takes the exact response from `B0` down to "
        "`x_crit` in the same time, made nondimensional like Eq. (20): "
        "`(2 m sigma - c) omega* / c_o`, `sigma = ln(B0/x_crit) / T`, `T` when the swing amplitude reaches "
        f"`x_crit`. Over a sweep of {len(forces)} slip forces the exact optimum is at `B0* = "
        f"{best_star_measured:.3f}` (AA: 3.1626). Maximising the averaged damping *ratio* instead gives "
        f"`B0* = {ratio.b0_star['J1']:.3f}` for this `k/k_d = 1`, `c = 0.02`.")


TWO_DOF_X0 = (0.0, 4.0)
TWO_DOF_T_END = 150.0
MODAL_CASES = (
    ("two DOF, muN = 0.1, x0 = (0, 4)", lambda: examples.two_dof(0.1, (0.0, 4.0))),
    ("two DOF, muN = 0.35, x0 = (0, 4)", lambda: examples.two_dof(0.35, (0.0, 4.0))),
    ("two DOF, muN = 0.1, x0 = (1, -1)", lambda: examples.two_dof(0.1, (1.0, -1.0))),
    ("two DOF, muN = 0.1, x0 = (3, 3)", lambda: examples.two_dof(0.1, (3.0, 3.0))),
    ("two DOF, muN = 0.1, x0 = (4, 1)", lambda: examples.two_dof(0.1, (4.0, 1.0))),
    ("chain 5 DOF / 3 joints, tip-loaded shape", lambda: examples.chain()),
    ("chain 5 DOF / 3 joints, alternating x0", lambda: examples.chain(initial_displacement=[1, -1, 1, -1, 1])),
    ("chain 5 DOF / 3 joints, 3x tip-loaded", lambda: examples.chain(initial_displacement=[1.8, 3.6, 5.4, 7.2, 9.0])),
)


def _modal_histories(model, estimates: dict, times):
    """Exact response and its projection on each estimate's modes, ``y = U^T M x``."""
    from jointdyn.simulate import simulate

    exact = simulate(model, times[-1], output_times=times)
    mass = model.structure.mass
    projected = {label: np.array([mode.shape for mode in est.modes]) @ mass @ exact.displacement
                 for label, est in estimates.items()}
    return exact, projected


def _figures_6_to_8(out: Path, sections: list, step):
    from jointdyn.estimate import AmplitudeAveraging, estimate
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate

    times = np.linspace(0.0, TWO_DOF_T_END, 4001)
    variants = {name: AmplitudeAveraging(variant=name) for name in ("appendix", "physical")}
    figure_8_cases = {"mode 1": {}, "mode 2": {}}
    criterion = "friction-damping-ratio"
    optimum_2 = optimize.optimize(examples.two_dof(0.1, TWO_DOF_X0), "J1", criterion, mode=2)
    optimum_1 = optimize.optimize(examples.two_dof(0.1, TWO_DOF_X0), "J1", criterion, mode=1)
    mode_rows = []
    for number, slip_force in ((6, 0.1), (7, 0.35)):
        model = examples.two_dof(slip_force, TWO_DOF_X0)
        estimates = {name: estimate(model, TWO_DOF_T_END, method=method) for name, method in variants.items()}
        exact, projected = _modal_histories(model, estimates, times)
        fig = figures.figure_modal(f"Fig. {number}: modal response, muN = {slip_force:g}, x0 = {TWO_DOF_X0}",
                                   times, projected, estimates)
        figures.save(fig, out / f"figure_{number}.png")
        for name, est in estimates.items():
            for mode in est.modes:
                mode_rows.append((f"{slip_force:g}", name, mode.label, f"{mode.omega:.4f}", f"{mode.zeta:.5f}",
                                  f"{mode.viscous_zeta:.5f}", f"{mode.modal_initial_displacement:.3f}",
                                  f"{mode.b0_star['J1']:.3f}", mode.iterations))
        step()
    for label, slip_force in (("original", 0.1), ("mode-2 optimum", optimum_2.slip_forces[0]),
                              ("mode-1 optimum", optimum_1.slip_forces[0])):
        model = examples.two_dof(float(slip_force), TWO_DOF_X0)
        est = estimate(model, TWO_DOF_T_END, method=variants["physical"])
        shapes = np.column_stack([mode.shape for mode in est.modes])
        response = simulate(model, TWO_DOF_T_END, modes=shapes)
        for i, key in enumerate(("mode 1", "mode 2")):
            if label == "mode-1 optimum" and key == "mode 2" or label == "mode-2 optimum" and key == "mode 1":
                continue
            figure_8_cases[key][f"{label}, muN = {float(slip_force):.3g}"] = (
                response.modal_extrema[i], est.modes[i].modal_initial_displacement,
                (est.envelope_time, est.envelope[i]))
        step()
    figures.save(figures.figure_8(figure_8_cases), out / "figure_8.png")
    forces = optimum_2.slip_forces[0] * np.geomspace(0.4, 2.5, 15)
    check = optimize.verify(examples.two_dof(0.1, TWO_DOF_X0), "J1", forces, TWO_DOF_T_END, criterion, mode=2)
    step()
    sections.append(
        "## Figs. 6-8: the two-DOF system, modal Amplitude Averaging\n\n"
        "`m1 = m2 = k1 = k3 = 1`, `k2 = 2`, `c1 = c2 = 0.01` to ground, Jenkins joint between the masses with "
        f"`k_d = 0.25`. The paper does not print its initial displacements; here `x0 = {TWO_DOF_X0}` "
        "(released from a quasi-static push). With it, at `muN = 0.1` both modes slip and neither is "
        "optimally damped (Fig. 6); the modal AA optimum of mode 2's friction damping ratio is at "
        f"`muN = {optimum_2.slip_forces[0]:.3f}`, close to the paper's 0.35 (Fig. 7), because the optimum puts "
        f"mode 2's `B0*` at {optimum_2.b0_star['J1']:.2f} and `B0*` of mode 2 is "
        "`|phi_2 y_20| k_d / muN`, so the optimal `muN` is proportional to the mode-2 content of `x0`: "
        "`x0 = (0, 4)` gives `|y_20| = 3.4`, the amplitude scale of the paper's Figs. 6-7.\n\n"
        "![Fig. 6](figure_6.png)\n\n![Fig. 7](figure_7.png)\n\n"
        + _table(mode_rows, ["muN", "variant", "mode", "omega", "zeta", "viscous zeta", "y0", "B0* (J1)",
                             "iterations"])
        + "\n\nThe appendix iteration as printed changes only the eigenvalues (its mode shapes are those of "
        "`K_o`, NOTES.md §3); the physical variant moves the shapes with the amplitude.\n\n"
        "**Modal optimisation** (physical variant, friction damping ratio of the target mode):\n\n```\n"
        + optimum_2.summary() + "\n\n" + optimum_1.summary() + "\n```\n\n"
        f"Exact check of the mode-2 optimum (sweep of {len(forces)} slip forces, friction damping ratio "
        "measured on the exact modal response from `|y_20|` down to the mode's handover amplitude): exact "
        f"optimum `muN = {check.best_measured:.3f}`, AA `muN = {check.best_predicted:.3f}`.\n\n"
        "![Fig. 8](figure_8.png)\n\n"
        "Fig. 8: exact modal swing amplitudes scaled by `|y0|` (points) and the modal AA envelopes (dashed) "
        "for the original and the optimised normal loads. Damping one mode optimally detunes the other.")


def _modal_accuracy(sections: list, step):
    from jointdyn.compare import compare

    rows, wins = [], {"appendix": 0, "physical": 0}
    for name, build in MODAL_CASES:
        comparison = compare(build(), TWO_DOF_T_END)
        summary = {}
        for variant in ("appendix", "physical"):
            picked = [row for row in comparison.rows if row.method.endswith(f"({variant})")]
            summary[variant] = (max(row.envelope_error for row in picked),
                                float(np.mean([row.envelope_rms for row in picked])), picked[0].wall_time_s)
        exact = next(row for row in comparison.rows if row.method == "exact")
        rk4 = next(row for row in comparison.rows if row.method == "rk4")
        better = min(summary, key=lambda v: summary[v][1])
        physical = comparison.results["amplitude-averaging (physical)"]
        slipping = [mode.label for mode in physical.modes if max(mode.b0_star.values()) > 1.0]
        wins[better] += 1
        swing = comparison.results["swing-map"]
        mapped = [row for row in comparison.rows if row.method == "swing-map"]
        excited = _excited_rows(mapped, swing)
        aa_excited = _excited_rows([row for row in comparison.rows if row.method.endswith("(physical)")], physical)
        rows.append((name, ", ".join(slipping) or "none", f"{summary['appendix'][0]:.3f}", f"{summary['appendix'][1]:.4f}",
                     f"{summary['physical'][0]:.3f}", f"{summary['physical'][1]:.4f}", better,
                     f"{max(row.envelope_error for row in mapped):.3f}", swing.route,
                     _worst_cell(aa_excited), _worst_cell(excited),
                     f"{exact.wall_time_s * 1e3:.1f}", f"{rk4.wall_time_s * 1e3:.1f}",
                     f"{summary['physical'][2] * 1e3:.2f}", f"{swing.wall_time_s * 1e3:.2f}",
                     f"{exact.wall_time_s / summary['physical'][2]:.0f}"))
        step()
    sections.append(
        "## Which modal variant is closer to exact integration\n\n"
        f"Envelope error of each mode (predicted modal envelope against the exact swing amplitudes of the "
        f"exact response projected on the variant's own modes, divided by the mass norm of `x0`), t_end = "
        f"{TWO_DOF_T_END:g}; max over modes and mean over modes of the RMS over swings. Wall times: exact "
        "event-driven integration, RK4 at its default step (1/200 of the shortest stuck period), and the "
        "physical modal AA.\n\n"
        + _table(rows, ["case", "modes that slip (B0* > 1)", "appendix max", "appendix mean rms", "physical max", "physical mean rms",
                        "closer (mean rms)", "swing map max", "swing map route",
                        "AA (physical): t50 / t20 err, rest err", "swing map: t50 / t20 err, rest err",
                        "exact [ms]", "RK4 [ms]", "modal AA [ms]", "swing map [ms]", "exact / AA"])
        + f"\n\nThe physical variant is closer in {wins['physical']} of {len(rows)} cases, the appendix in "
        f"{wins['appendix']}: neither is uniformly better on these cases. The designer's measures are the worst "
        "over the modes that hold at least 5% of the release's modal energy (t50, t20 about each method's own "
        "rest position; rest error over the mass norm of `x0`). The swing map's route: `map` (pushover "
        "half-swings), `reference` (a joint can slip again in the multi-mode ringing after the map's lock-in, "
        "so the exact integrator runs to a certified lock-in), `stuck` (no joint can slip).")


def _excited_rows(rows, estimate, share: float = 0.05) -> list:
    """The rows of the modes that hold at least `share` of the release's modal energy."""
    energy = {mode.label: 0.5 * mode.stuck.omega**2 * mode.modal_initial_displacement**2 for mode in estimate.modes}
    total = sum(energy.values())
    return [row for row in rows if total > 0 and energy.get(row.label, 0.0) >= share * total]


def _worst_cell(rows) -> str:
    """``t50 err / t20 err, rest err`` of the worst row (largest |error|)."""
    def worst(values):
        values = [v for v in values if v is not None]
        return None if not values else max(values, key=abs)

    def pct(value):
        return "n/a" if value is None else f"{100 * value:+.0f}%"

    if not rows:
        return ""
    return (f"{pct(worst(r.t50_error for r in rows))} / {pct(worst(r.t20_error for r in rows))}, "
            f"{max(r.rest_error for r in rows):.3f}")


def reproduce(out: Path, progress: bool = False) -> Path:
    """Write the figures and ``report.md`` into `out`; returns the report's path."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    sections = []
    total = len(examples.FIGURE_2_EPS) + len(FIGURE_4_B0_STAR) + 31 + 6 + len(MODAL_CASES)
    with tqdm(total=total, desc="reproduce", disable=None if progress else True, file=sys.stderr,
              leave=False) as bar:
        _figure_2(out, sections, bar.update)
        _figure_3(out, sections)
        _figure_4(out, sections, bar.update)
        _figures_6_to_8(out, sections, bar.update)
        _modal_accuracy(sections, bar.update)
    header = (
        "# jointdyn reproduction report\n\n"
        "Foelsche, Griffin and Bielak, *Transient Response of Joint-Dominated Space Structures: A New "
        "Linearization Technique*: Half-Cycle and Amplitude Averaging estimates against exact "
        "(event-driven, closed-form) time integration.\n\n"
        f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}. "
        f"Total run time {time.perf_counter() - start:.1f} s.\n"
    )
    path = out / "report.md"
    path.write_text(header + "\n\n" + "\n\n".join(sections) + "\n", encoding="utf-8")
    return path


TRUSS_PERIODS = 20
TRUSS_MODES = 10


def truss_report(out: Path, progress: bool = False, reference: str = "stuck-modal") -> Path:
    """``jointdyn demo truss``: the default truss, its modes, modal AA against the reference transient,
    the best common normal load of the jointed members for the first bending mode, and timings.

    Writes ``truss.md`` and figures into `out`; returns the report's path.
    """
    from tqdm import tqdm

    from jointdyn.estimate import AmplitudeAveraging
    from jointdyn.modes import stuck_modes
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate
    from jointdyn.truss import build_truss

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    truss = build_truss()
    model = truss.model
    structure = model.structure
    values, shapes = stuck_modes(structure, TRUSS_MODES)
    frequencies = np.sqrt(values) / (2 * np.pi)
    figures.save(figures.figure_truss_modes(truss, frequencies, shapes), out / "truss_modes.png")
    period = 1.0 / frequencies[0]
    t_end = TRUSS_PERIODS * period
    sections = []
    n_slipped = int(np.count_nonzero(truss.sliders))
    sections.append(
        "## The structure\n\n"
        f"{truss.spec.n_bays} cubic bays of side {truss.spec.side:g} m, EA = {truss.spec.axial_rigidity:.3g} N, "
        f"{structure.n_dof} DOF, {structure.n_joints} Jenkins joints (k_d = {truss.spec.joint.stiffness:.3g} N/m, "
        f"slip force {truss.spec.joint.slip_force:.3g} N) in series with the longerons of the root bays. "
        f"Released from a quasi-static transverse tip load of {np.linalg.norm(truss.tip_load):.3g} N: "
        f"{n_slipped} of {structure.n_joints} joints have slipped at release.\n\n"
        + _table([(k + 1, f"{f:.4f}") for k, f in enumerate(frequencies)], ["stuck mode", "frequency [Hz]"])
        + "\n\n![modes](truss_modes.png)")
    steps = 6
    with tqdm(total=steps, desc="truss demo", disable=None if progress else True, file=sys.stderr,
              leave=False) as bar:
        from jointdyn import compare as compare_module
        from jointdyn.estimate import SwingMap

        estimates, est_times = {}, {}
        methods = {"appendix": AmplitudeAveraging(variant="appendix", n_modes=TRUSS_MODES),
                   "physical": AmplitudeAveraging(variant="physical", n_modes=TRUSS_MODES),
                   "swing map": SwingMap(n_modes=TRUSS_MODES)}
        for label, method in methods.items():
            start = time.perf_counter()
            estimates[label] = method.estimate(model, t_end)
            est_times[label] = time.perf_counter() - start
        bar.update()
        times = np.linspace(0.0, t_end, 4001)
        mass = structure.mass
        shapes = np.column_stack([mode.shape for est in estimates.values() for mode in est.modes])
        start = time.perf_counter()
        response = simulate(model, t_end, method=reference, output_times=times, modes=shapes, extrema_dofs=[])
        reference_time = time.perf_counter() - start
        bar.update()
        projected = {label: np.array([mode.shape for mode in est.modes]) @ mass @ response.displacement
                     for label, est in estimates.items()}
        excited = sorted({i for est in estimates.values() for i in _excited_modes(est)})
        fig = figures.figure_modal(f"Truss tip release: {reference} reference projected on each estimate's modes "
                                   f"(excited modes)", times, {k: v[excited] for k, v in projected.items()},
                                   {k: _rows(v, excited) for k, v in estimates.items()}, reference=reference)
        figures.save(fig, out / "truss_modal.png")
        ref_rest = compare_module._integration_rest(model, response)
        ref_lock = compare_module._last_event(response)
        scale = float(np.sqrt(model.initial_displacement @ mass @ model.initial_displacement))
        rows, offset = [], 0
        for label, est in estimates.items():
            rest = getattr(est, "rest_position", None)
            rest = np.zeros(structure.n_dof) if rest is None else rest
            lock = getattr(est, "lock_in_time", None)
            for i, mode in enumerate(est.modes):
                if i in excited:
                    weights = mass @ mode.shape
                    row = compare_module._row(
                        label, mode.label, response.modal_extrema[offset + i], est.extrema[i],
                        float(mode.modal_initial_displacement), scale, 2.0 * np.pi / mode.stuck.omega,
                        est.envelope_time, est.envelope[i], est_times[label], reference_time,
                        (float(weights @ ref_rest), ref_lock, float(weights @ rest), lock))
                    rows.append((label, mode.label, f"{mode.omega / (2 * np.pi):.4f}",
                                 f"{mode.modal_initial_displacement:.4g}", f"{row.envelope_error:.3f}",
                                 *_truss_measure_cells(row), f"{est_times[label]:.3f}"))
            offset += len(est.modes)
        energy = response.energy
        swing = estimates["swing map"]
        sections.append(
            "## Modal estimates against the reference transient\n\n"
            f"Reference: `{reference}` integration over {TRUSS_PERIODS} first-mode periods ({t_end:.3f} s) in "
            f"{reference_time:.1f} s, {response.n_steps} steps, {response.n_events} stick/slip events (the last at "
            f"{ref_lock:.3f} s), energy residual {energy.relative_residual:.1e} of the initial energy. Estimates of "
            f"the lowest {TRUSS_MODES} modes: modal AA appendix {est_times['appendix']:.3f} s, physical "
            f"{est_times['physical']:.3f} s ({reference_time / est_times['physical']:.0f}x faster than the "
            f"reference); swing map {est_times['swing map']:.3f} s "
            f"({reference_time / est_times['swing map']:.1f}x faster), route `{swing.route}`: {swing.route_reason}.\n\n"
            "![modal](truss_modal.png)\n\n"
            + _table(rows, ["estimate", "mode", "f [Hz]", "y0", "max envelope err / ||y0||", "t50 err", "t20 err",
                            "rest err", "plateau err", "1st swing err", "wall [s]"])
            + f"\n\nOnly the excited modes (at least 5% of the release's modal energy) are shown. Errors against the "
            f"`{reference}` reference projected on each estimate's own modes: the envelope (half-swing amplitudes, "
            "over the mass norm of `x0`), the times to fall to 50% and 20% of the start about each one's own rest "
            "position (relative), and the rest offset, lock-in plateau and first half-swing over the mass norm of "
            "`x0` (AA assumes the rest at 0 and predicts no plateau). The appendix iteration "
            "keeps the mode shapes of `K_o`, the structure *without* its joints; in this truss the joints "
            "sit in series with load-carrying longerons, so `K_o` misses part of the load path and its "
            "shapes and frequencies are wrong; the physical variant puts the linearised joints back where "
            "they are.")
        physical = AmplitudeAveraging(variant="physical", n_modes=TRUSS_MODES)
        optimum = optimize.optimize(model, [[j.name for j in structure.joints]], "friction-damping-ratio", mode=1,
                                    method=physical)
        bar.update()
        factor = float(optimum.slip_forces[0] / optimum.slip_forces_before[0])
        check_rows = []
        candidates = sorted({float(optimum.slip_forces[0]) * f for f in (0.25, 0.5, 1.0, 2.0)}
                            | {float(optimum.slip_forces_before[0])})
        for slip_force in candidates:
            trial = replace(model, structure=replace(structure, joints=tuple(
                joint.with_slip_force(slip_force) for joint in structure.joints)))
            est = physical.estimate(trial, t_end)
            mode = est.modes[0]
            run = simulate(trial, t_end, method=reference, modes=mode.shape[:, None], extrema_dofs=[])
            _, swings = decay.half_swings(run.modal_extrema[0], mode.modal_initial_displacement)
            y0 = abs(mode.modal_initial_displacement)
            measured = float(np.mean(swings[-3:])) / y0
            predicted = float(est.envelope[0][-1]) / y0
            check_rows.append((f"{slip_force:.4g}", f"{mode.zeta - mode.viscous_zeta:.4f}", f"{predicted:.3f}",
                               f"{measured:.3f}"))
        best_measured = min(check_rows, key=lambda row: float(row[3]))[0]
        same_order = (np.argsort([float(r[2]) for r in check_rows]).tolist()
                      == np.argsort([float(r[3]) for r in check_rows]).tolist())
        sections.append(
            "## Best common normal load of the jointed members for the first bending mode\n\n"
            "One factor on all 40 slip forces (one normal load for every jointed member), maximising the "
            "averaged friction damping ratio of mode 1 (physical modal AA, 10 modes):\n\n```\n"
            + _mode_lines(optimum.summary())
            + f"\n```\n\nOptimal slip force {optimum.slip_forces[0]:.4g} N per joint ({factor:.3g} x the "
            f"default {optimum.slip_forces_before[0]:.4g} N), found in {optimum.wall_time_s:.1f} s.\n\n"
            f"Check against the reference integration ({reference}): the mode-1 swing amplitude left after "
            f"{TRUSS_PERIODS} periods (mean of the last three half swings of the reference projected on mode 1, "
            "over `|y_10|`), against the AA envelope there:\n\n"
            + _table(check_rows, ["slip force [N]", "AA friction zeta, mode 1", "AA amplitude left",
                                  "reference amplitude left"])
            + f"\n\nLeast vibration left in the reference among these: slip force {best_measured} N. The "
            "averaged-damping optimum is not the design with the least vibration left: a Jenkins joint stops "
            "damping below its slip amplitude, which falls with the slip force, so over a fixed horizon a "
            "looser joint can leave less vibration even though it damps less on average. Which criterion "
            "to optimise is a design decision. On the amplitude left, AA ranks these candidates "
            + ("in the same order as the reference." if same_order else "in a different order from the reference."))
        bar.update()
        from jointdyn import benchmark

        sections.append(
            "## Benchmark (the truss section of `jointdyn bench`)\n\n"
            "Wall times measured in this run; the reference's accuracy is its self-convergence (extrema at "
            "`dt` against `dt/2`) and its energy residual. `jointdyn bench` gives the other sections.\n\n"
            "```\n" + benchmark.format_table(benchmark.truss_rows()) + "\n```")
        bar.update()
    header = ("# jointdyn: joint-dominated truss demo\n\n"
              f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}.\n")
    path = out / "truss.md"
    path.write_text(header + "\n\n" + "\n\n".join(sections) + "\n", encoding="utf-8")
    return path


def _rows(estimate, rows: list):
    """A modal DecayEstimate cut to the modes `rows` (indices, for plotting)."""
    picked = replace(estimate, labels=tuple(estimate.labels[i] for i in rows),
                     extrema=tuple(estimate.extrema[i] for i in rows), envelope=estimate.envelope[rows],
                     modes=tuple(estimate.modes[i] for i in rows))
    rest = getattr(estimate, "row_rest", ())
    return replace(picked, row_rest=tuple(rest[i] for i in rows)) if rest else picked


def _excited_modes(estimate, share: float = 0.05) -> list:
    """Indices of the modes holding at least `share` of the release's modal energy."""
    energy = np.array([mode.stuck.omega**2 * mode.modal_initial_displacement**2 for mode in estimate.modes])
    return [int(i) for i in np.flatnonzero(energy >= share * energy.sum())] if energy.sum() > 0 else [0]


def _truss_measure_cells(row) -> tuple:
    def pct(value):
        return "n/a" if value is None else f"{100 * value:+.0f}%"

    def fixed(value):
        return "n/a" if value is None else f"{value:.3f}"

    return (pct(row.t50_error), pct(row.t20_error), f"{row.rest_error:.3f}", fixed(row.plateau_error),
            fixed(row.first_swing_error))


def _mode_lines(text: str) -> str:
    """The headline and the per-mode lines of an optimum's summary (not one line per joint)."""
    lines = text.splitlines()
    return "\n".join(lines[:1] + [line for line in lines[1:] if line.lstrip().startswith("mode")][:4])
