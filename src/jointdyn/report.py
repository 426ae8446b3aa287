"""``jointdyn reproduce``: the paper's figures and a Markdown report from built-in models."""

from __future__ import annotations

import platform
import sys
import time
from pathlib import Path

import numpy as np

from jointdyn import examples, optimize
from jointdyn.compare import compare
from jointdyn.joints import jenkins

FIGURE_2_T_END = 60.0
FIGURE_4_B0_STAR = {"A (high normal load)": 1.6, "B (AA optimum)": 3.1626, "C (low normal load)": 8.0}


def _table(rows, headers) -> str:
    lines = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return "\n".join(lines)


def _figure_2(out: Path, sections: list, step):
    from jointdyn.estimate import estimate
    from jointdyn.plot import figures
    from jointdyn.simulate import simulate

    cases, rows = [], []
    times = np.linspace(0.0, FIGURE_2_T_END, 3001)
    for eps in examples.FIGURE_2_EPS:
        model = examples.single_dof(eps)
        comparison = compare(model, FIGURE_2_T_END)
        exact = simulate(model, FIGURE_2_T_END, output_times=times)
        cases.append((f"eps = {eps:g} (B0* = {examples.FIGURE_2_B0:g})", exact,
                      comparison.results["half-cycle"], comparison.results["amplitude-averaging"]))
        for row in comparison.rows:
            rows.append((f"{eps:g}", row.method, row.n_compared, f"{row.amplitude_error:.2e}",
                         f"{row.amplitude_rms:.2e}", f"{row.time_error:.2e}", f"{row.wall_time_s * 1e3:.3f}",
                         f"{row.speedup:.3g}"))
        energy = comparison.results["exact"].energy
        rows.append((f"{eps:g}", "exact: energy residual", "", f"{energy.relative_residual:.1e}", "", "", "", ""))
        if exact.rest_position is not None:
            rows.append((f"{eps:g}", "exact: rest position", "", f"{exact.rest_position[0]:.4f}", "", "", "", ""))
        step()
    figures.save(figures.figure_2(cases), out / "figure_2.png")
    sections.append("## Fig. 2: free decay of the single-DOF system\n\n"
                    f"`m = k + k_d = mu N / k_d = 1`, `c = 0.02`, `B0 = {examples.FIGURE_2_B0:g}` "
                    f"(`B0* = {examples.FIGURE_2_B0:g}`), eps = k_d/(k+k_d) in {list(examples.FIGURE_2_EPS)}, "
                    f"t_end = {FIGURE_2_T_END:g}.\n\n![Fig. 2](figure_2.png)\n\n"
                    "Errors are measured on swing amplitudes (half peak-to-peak, so a shifted rest position "
                    "does not count as error) relative to `B0`, and on extremum times relative to the stuck "
                    "period; speed-up is the exact integrator's wall time over the method's.\n\n"
                    + _table(rows, ["eps", "method", "swings", "max amp err", "rms amp err", "max time err",
                                    "wall [ms]", "speed-up vs exact"]))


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
        measured = optimize.measured_objective(model, response, "average-damping")
        rows.append((label, f"{slip_force:.4f}", f"{b0_star:.4g}", f"{jenkins.average_damping_star(b0_star):.4f}",
                     f"{measured:.4f}"))
        step()
    base = examples.single_dof(eps, b0=b0)
    forces = eps * b0 / np.geomspace(1.3, 20.0, 31)[::-1]
    verification = optimize.verify(base, "J1", "average-damping", forces, t_end, progress=step)
    figures.save(figures.figure_4(responses, verification), out / "figure_4.png")
    best_star_measured = eps * b0 / verification.best_measured
    ratio = optimize.optimize_joint(base, "J1", "average-damping-ratio")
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
        f"`B0* = {ratio.b0_star:.3f}` for this `k/k_d = 1`, `c = 0.02`.")


def reproduce(out: Path, progress: bool = False) -> Path:
    """Write the figures and ``report.md`` into `out`; returns the report's path."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    sections = []
    total = len(examples.FIGURE_2_EPS) + len(FIGURE_4_B0_STAR) + 31
    with tqdm(total=total, desc="reproduce", disable=not progress, file=sys.stderr, leave=False) as bar:
        _figure_2(out, sections, bar.update)
        _figure_3(out, sections)
        _figure_4(out, sections, bar.update)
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
