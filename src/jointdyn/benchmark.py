"""``jointdyn bench``: wall time and accuracy of every method, with ratios measured in the same run.

Every time is the best of several repetitions (``time.perf_counter``) in
this process, the methods of a case taking turns (:func:`interleaved_best`),
so ratios compare like with like. Accuracy is measured
against the exact event-driven integrator:

- RK4 is run at the largest step ``dt = T / 2^k`` (``T`` the stuck period)
  whose extrema error ``max_k |x_k - x_k,exact| / |x0|`` is at most the
  requested tolerance (1e-6 by default); its time at that step is compared;
- estimates are timed as they run, their accuracy is the swing-amplitude
  error of :mod:`jointdyn.compare`;
- the ``swing-map`` section measures the swing map against the targets of
  its issue (single-DOF grid, chains, trusses): extrema, rest position, the
  designer's measures (t50, t20, rest offset, lock-in plateau) and the modal
  envelope, against exact (stuck-modal for the trusses), beside AA and
  Half-Cycle.
"""

from __future__ import annotations

import os
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jointdyn import examples
from jointdyn.compare import compare
from jointdyn.estimate import AmplitudeAveraging, HalfCycle
from jointdyn.modes import stuck_eigenvalues, stuck_modes
from jointdyn.simulate import RK4, simulate

RK4_TOLERANCE = 1e-6


@dataclass
class Row:
    """One line of the benchmark table."""

    case: str
    method: str
    wall_time_s: float
    accuracy: str
    ratio: str = ""
    target: str = ""
    met: str = ""
    extra: dict = field(default_factory=dict)


def best_time(run, repeat: int = 3):
    """``(best wall time, last result)`` over `repeat` calls of `run`."""
    best, result = np.inf, None
    for _ in range(repeat):
        start = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - start)
    return best, result


def extrema_error(reference, other, scale: float) -> float:
    """``max |x_k - x_k,ref| / scale`` over paired extrema of every DOF; inf if counts differ by more than one."""
    worst = 0.0
    for ref, ext in zip(reference.extrema, other.extrema):
        if abs(len(ref) - len(ext)) > 1:
            return np.inf
        n = min(len(ref), len(ext))
        if n:
            worst = max(worst, float(np.max(np.abs(ext.values[:n] - ref.values[:n]))) / scale)
    return worst


def shortest_stuck_period(model) -> float:
    """Period of the highest all-stuck mode (time): the scale of RK4's step."""
    return float(2 * np.pi / np.sqrt(stuck_eigenvalues(model.structure)[-1]))


def first_mode(model) -> tuple[float, np.ndarray]:
    """Period (time) and mass-normalised shape, shape (n_dof, 1), of the lowest all-stuck mode."""
    values, shapes = stuck_modes(model.structure, 1)
    return float(2 * np.pi / np.sqrt(values[0])), shapes


def interleaved_best(runs: dict, rounds: int = 3) -> dict:
    """Best wall time per call of each ``name: (callable, calls per round)``.

    The runs take turns, round after round, so that a change of the
    machine's speed during the benchmark (other jobs, clock scaling) hits
    every method alike and the ratios stay fair.
    """
    best = {name: np.inf for name in runs}
    for _ in range(rounds):
        for name, (run, calls) in runs.items():
            start = time.perf_counter()
            for _ in range(calls):
                run()
            best[name] = min(best[name], (time.perf_counter() - start) / calls)
    return best


def rk4_at_tolerance(model, t_end, exact, tolerance=RK4_TOLERANCE, max_halvings=14):
    """Largest ``dt = T/2^k`` (T the shortest stuck period, k >= 4) meeting `tolerance`; returns (dt, error)."""
    scale = float(np.max(np.abs(model.initial_displacement)))
    period = shortest_stuck_period(model)
    for k in range(4, 4 + max_halvings):
        dt = period / 2**k
        error = extrema_error(exact, simulate(model, t_end, method=RK4(dt=dt)), scale)
        if error <= tolerance:
            break
    return dt, error


def single_dof_rows(t_end: float = 100.0, progress=None) -> list[Row]:
    """The Fig. 2 cases: exact vs RK4 at 1e-6, and AA / Half-Cycle vs exact (timings interleaved)."""
    rows = []
    for eps in examples.FIGURE_2_EPS:
        model = examples.single_dof(eps)
        case = f"SDF eps={eps:g}"
        exact = simulate(model, t_end)
        dt, error = rk4_at_tolerance(model, t_end, exact)
        estimators = (HalfCycle(), AmplitudeAveraging())
        runs = {"exact": (lambda: simulate(model, t_end), 1),
                "rk4": (lambda: simulate(model, t_end, method=RK4(dt=dt)), 1)}
        for method in estimators:
            runs[method.name] = (lambda method=method: method.estimate(model, t_end), 100)
        times = interleaved_best(runs)
        t_exact = times["exact"]
        rows.append(Row(case, "exact", t_exact, f"energy residual {exact.energy.relative_residual:.1e}"))
        ratio = times["rk4"] / t_exact
        rows.append(Row(case, f"rk4 dt={dt:.3g}", times["rk4"], f"extrema err {error:.1e} x0",
                        f"exact {ratio:.0f}x faster", ">= 20x", "yes" if ratio >= 20 else "no"))
        for method in estimators:
            accuracy = compare(model, t_end, methods=(method,)).rows[-1]
            ratio = t_exact / times[method.name]
            rows.append(Row(case, method.name, times[method.name], f"swing amp err {accuracy.amplitude_error:.1e} x0",
                            f"{ratio:.0f}x faster than exact", ">= 1000x", "yes" if ratio >= 1000 else "no"))
        rows.append(vectorised_aa_row(t_exact, case))
        if progress:
            progress()
    return rows


def vectorised_aa_row(t_exact: float, case: str, n_points: int = 100_000) -> Row:
    """AA as a parametric tool: ``kbar_e*, cbar_e*`` and the averaged damping ratio for many ``B0*`` at once."""
    from jointdyn.joints import jenkins

    b0_star = np.geomspace(1.01, 100.0, n_points)

    def run():
        kbar = jenkins.average_stiffness_star(b0_star)
        cbar = jenkins.average_damping_star(b0_star)
        return cbar / (1.0 + kbar)  # friction damping ratio for k = k_d

    t_all, _ = best_time(run, repeat=5)
    per_point = t_all / n_points
    ratio = t_exact / per_point
    return Row(case, "AA, vectorised per point", per_point, f"closed form, {n_points} B0* values",
               f"{ratio:.0f}x faster than exact", ">= 1000x", "yes" if ratio >= 1000 else "no")


def two_dof_rows(t_end: float = 150.0, progress=None) -> list[Row]:
    """Fig. 6: exact vs RK4 at matched accuracy, modal AA vs exact."""
    model = examples.two_dof(0.1, (0.0, 4.0))
    case = "2-DOF Fig. 6"
    exact = simulate(model, t_end)
    dt, error = rk4_at_tolerance(model, t_end, exact)
    variants = {variant: AmplitudeAveraging(variant=variant) for variant in ("appendix", "physical")}
    runs = {"exact": (lambda: simulate(model, t_end), 1), "rk4": (lambda: simulate(model, t_end, method=RK4(dt=dt)), 1)}
    for variant, method in variants.items():
        runs[variant] = (lambda method=method: method.estimate(model, t_end), 20)
    times = interleaved_best(runs)
    t_exact = times["exact"]
    rows = [Row(case, "exact", t_exact, f"energy residual {exact.energy.relative_residual:.1e}"),
            Row(case, f"rk4 dt={dt:.3g}", times["rk4"], f"extrema err {error:.1e} x0",
                f"exact {times['rk4'] / t_exact:.0f}x faster")]
    for variant, method in variants.items():
        comparison = compare(model, t_end, methods=(method,))
        worst = max(row.envelope_error for row in comparison.rows if row.method.startswith("amplitude-averaging"))
        rows.append(Row(case, f"modal AA ({variant})", times[variant], f"modal envelope err {worst:.1e} ||y0||",
                        f"{t_exact / times[variant]:.0f}x faster than exact"))
    if progress:
        progress()
    return rows


def peak_memory(run):
    """``(result, peak bytes allocated by Python and numpy during run)`` via tracemalloc."""
    tracemalloc.start()
    try:
        result = run()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return result, peak


def format_table(rows: list[Row]) -> str:
    """Plain-text table of `rows`, each column as wide as its longest entry."""
    head = ("case", "method", "wall [s]", "accuracy", "ratio", "target", "met")
    body = [(row.case, row.method, "" if np.isnan(row.wall_time_s) else f"{row.wall_time_s:.3e}", row.accuracy,
             row.ratio, row.target, row.met) for row in rows]
    widths = [max(len(line[k]) for line in [head, *body]) for k in range(len(head))]

    def line(cells):
        return "  ".join(cell.rjust(w) if k == 2 else cell.ljust(w) for k, (cell, w) in enumerate(zip(cells, widths))).rstrip()

    text = [line(head)]
    text.append("-" * len(text[0]))
    text += [line(cells) for cells in body]
    return "\n".join(text)


def truss_rows(progress=None) -> list[Row]:
    """The default truss: modal AA of the lowest 10 modes, reference integration of 20 first-mode periods."""
    from jointdyn.simulate import StuckModal

    model = examples.truss()
    structure = model.structure
    case = f"truss {structure.n_dof} DOF/{structure.n_joints} J"
    period, shapes = first_mode(model)
    t_end = 20 * period
    rows = []
    for variant in ("appendix", "physical"):
        method = AmplitudeAveraging(variant=variant, n_modes=10)
        wall, est = best_time(lambda: method.estimate(model, t_end), repeat=1)
        rows.append(Row(case, f"modal AA {variant}, 10 modes", wall, f"{est.modes[0].iterations} iterations",
                        "", "< 2 s", "yes" if wall < 2.0 else "no"))
    if progress:
        progress()
    wall, response = best_time(lambda: simulate(model, t_end, method=StuckModal(), modes=shapes), repeat=1)
    dt = response.diagnostics["dt"]
    rows.append(Row(case, "stuck-modal, 20 periods", wall,
                    f"energy residual {response.energy.relative_residual:.1e}, {len(response.events)} events",
                    f"dt = {dt:.3g} s", "< 120 s", "yes" if wall < 120.0 else "no"))
    if progress:
        progress()
    fine_wall, fine = best_time(lambda: simulate(model, t_end, method=StuckModal(dt=dt / 2), modes=shapes), repeat=1)
    rows.append(Row(case, "stuck-modal, dt/2", fine_wall, f"dt/2 as reference: {_paired_accuracy(fine, response, model)}"))
    if progress:
        progress()
    return rows


def _paired_accuracy(reference, other, model) -> str:
    """Mode-1 extrema error over ``max |y_ref|``; DOFs whose extrema pair up, and their error over ``max |x0|``.

    DOFs whose extrema counts differ (high-frequency wiggles resolved by one
    method and not the other) are counted, not compared.
    """
    y_ref, y = reference.modal_extrema[0], other.modal_extrema[0]
    if len(y_ref) == len(y) and len(y):
        mode_error = f"{float(np.max(np.abs(y.values - y_ref.values)) / np.max(np.abs(y_ref.values))):.1e}"
    else:
        mode_error = f"{len(y)} vs {len(y_ref)} extrema"
    scale = float(np.max(np.abs(model.initial_displacement)))
    paired = [(a, b) for a, b in zip(reference.extrema, other.extrema) if len(a) == len(b)]
    dof_error = max((float(np.max(np.abs(a.values - b.values))) for a, b in paired if len(a)), default=0.0)
    return f"mode 1 err {mode_error}; DOFs paired {len(paired)}/{len(reference.extrema)}, err {dof_error / scale:.1e} x0"


#: (label, model builder, periods) of the stuck-modal against exact comparison
AGREEMENT_CASES = (
    ("chain 30 DOF/5 J", lambda: _chain(30, 5), 5.0),
    ("chain 100 DOF/20 J", lambda: _chain(100, 20), 2.0),
    ("truss 4 bays", lambda: _truss(4, 4, tip_load=300.0), 5.0),
    ("truss 6 bays", lambda: _truss(6, 6, tip_load=200.0), 5.0),
)


def agreement_rows(progress=None) -> list[Row]:
    """The scalable reference (stuck-modal, default step T1/400) against exact where both run.

    Accuracy: first-mode extrema (``max |y - y_exact| / max |y_exact|``), the
    fraction of DOFs whose extrema pair up and their worst error over
    ``max |x0|``, stick/slip event counts, energy residuals.
    """
    from jointdyn.simulate import StuckModal

    rows = []
    for label, build, periods in AGREEMENT_CASES:
        model = build()
        period, shapes = first_mode(model)
        t_end = periods * period
        case = f"{label}, {periods:g} T1"
        t_exact, exact = best_time(lambda: simulate(model, t_end, modes=shapes), repeat=1)
        t_modal, other = best_time(lambda: simulate(model, t_end, method=StuckModal(), modes=shapes), repeat=1)
        rows.append(Row(case, "exact", t_exact, f"energy residual {exact.energy.relative_residual:.1e}, "
                                                f"{len(exact.events)} events"))
        rows.append(Row(case, "stuck-modal", t_modal,
                        f"{_paired_accuracy(exact, other, model)}; {len(other.events)} events; energy residual "
                        f"{other.energy.relative_residual:.1e}", f"{t_exact / t_modal:.1f}x faster than exact"))
        if progress:
            progress()
    return rows


def _chain(n_dof: int, n_joints: int):
    """A chain with `n_joints` joints spread along it, released from a ramp that stretches every
    spring by 2 x_crit of the default joint (every joint is at its slip force at release), with
    mass-proportional damping of 1% in the first stuck mode (a fixed damping coefficient would
    make the first mode of a long chain overdamped)."""
    joints_at = tuple(sorted({int(i) for i in np.linspace(0, n_dof - 1, n_joints).round().astype(int)}))
    ramp = 2.0 * 0.2 / 0.5 * np.arange(1, n_dof + 1)
    period, _ = first_mode(examples.chain(n_dof=n_dof, joints_at=joints_at, initial_displacement=ramp))
    damping = 2.0 * 0.01 * (2 * np.pi / period)
    return examples.chain(n_dof=n_dof, joints_at=joints_at, damping=damping, initial_displacement=ramp)


def _truss(n_bays: int, jointed_bays: int, tip_load: float | None = None):
    """A truss with the longerons of its first `jointed_bays` bays jointed, released from a transverse
    tip load (N); by default the one that puts the default truss's root bending moment on it (60 N
    at 20 bays), so its joints slip."""
    from jointdyn.truss import MemberSelection, TrussSpec, build_truss

    load = 60.0 * 20 / n_bays if tip_load is None else tip_load
    spec = TrussSpec(n_bays=n_bays, jointed=MemberSelection(("longeron",), (0, jointed_bays - 1)),
                     tip_load=(load, 0.0))
    return build_truss(spec).model


SCALING_CHAINS = ((10, 1), (30, 3), (100, 10), (300, 30), (1000, 100), (2000, 200))
SCALING_TRUSSES = ((2, 2), (5, 4), (10, 8), (20, 10), (40, 20), (80, 40), (142, 50))


def scaling_rows(out=None, periods: float = 1.0, progress=None) -> tuple[list[Row], dict]:
    """Time per simulated period and peak memory of the scalable reference against size.

    Full modal basis up to 300 DOF, a reduced basis of 40 stuck modes plus the
    static joint modes above (``StuckModal(n_modes=40)``). The extrema
    tracked are those of the first stuck mode only (``extrema_dofs=[]``):
    the extrema search of every DOF would cost more than the integration.

    Returns the rows and the raw data
    ``{family: [(n_dof, n_joints, s_per_period, peak_bytes, n_events), ...]}``.
    """
    from jointdyn.simulate import StuckModal

    data = {"chain": [], "truss": []}
    for family, sizes, build in (("chain", SCALING_CHAINS, _chain), ("truss", SCALING_TRUSSES, _truss)):
        for a, b in sizes:
            model = build(a, b)
            structure = model.structure
            period, shapes = first_mode(model)
            method = StuckModal() if structure.n_dof <= 300 else StuckModal(n_modes=40)

            def run(t_end):
                return simulate(model, t_end, method=method, modes=shapes[:, :1], extrema_dofs=[])

            wall, response = best_time(lambda: run(periods * period), repeat=1)
            # peak memory on a short run, apart (tracemalloc slows allocation): the
            # decomposition and the step matrices set it, not the run length
            _, peak = peak_memory(lambda: run(0.05 * period))
            data[family].append((structure.n_dof, structure.n_joints, wall / periods, peak, len(response.events)))
            if progress:
                progress()
    rows = []
    for family, points in data.items():
        n = np.array([p[0] for p in points], dtype=float)
        t = np.array([p[2] for p in points])
        m = np.array([p[3] for p in points], dtype=float)
        big = n >= 100
        slope_t = np.polyfit(np.log(n[big]), np.log(t[big]), 1)[0]
        slope_m = np.polyfit(np.log(n[big]), np.log(m[big]), 1)[0]
        for n_dof, n_joints, per_period, peak, n_events in points:
            rows.append(Row(f"scaling {family}", f"{n_dof} DOF / {n_joints} J", per_period,
                            f"peak memory {peak / 2**20:.1f} MiB, {n_events} events", "s per simulated period"))
        rows.append(Row(f"scaling {family}", "fitted exponent (n >= 100)", float("nan"),
                        f"time ~ n^{slope_t:.2f}, memory ~ n^{slope_m:.2f}"))
    if out is not None:
        from jointdyn.plot import figures

        figures.save(figures.figure_scaling(data), Path(out) / "scaling.png")
    return rows, data


#: The sections of :func:`run`, in their default order.
SECTIONS = ("single-dof", "two-dof", "truss", "agreement", "scaling", "backbone", "speed", "swing-map", "frf")


def run(out, sections=SECTIONS,
        progress=False) -> Path:
    """Run the chosen benchmark sections, print the table and write ``benchmark.md`` into `out`."""
    import platform
    import sys

    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from jointdyn import benchmark_backbone, benchmark_frf, benchmark_speed

    counts = {"single-dof": len(examples.FIGURE_2_EPS), "two-dof": 1, "truss": 3, "agreement": len(AGREEMENT_CASES),
              "scaling": len(SCALING_CHAINS) + len(SCALING_TRUSSES), "backbone": benchmark_backbone.N_STEPS,
              "speed": sum(steps for _, steps in benchmark_speed.PARTS),
              "swing-map": len(SWING_GRID_EPS) * len(SWING_GRID_B0_STAR) + len(SWING_CASES),
              "frf": benchmark_frf.N_STEPS}
    rows = []
    with tqdm(total=sum(counts[s] for s in sections), desc="bench", disable=None if progress else True,
              file=sys.stderr, leave=False) as bar:
        runners = {"single-dof": lambda: single_dof_rows(progress=bar.update),
                   "two-dof": lambda: two_dof_rows(progress=bar.update),
                   "truss": lambda: truss_rows(progress=bar.update),
                   "agreement": lambda: agreement_rows(progress=bar.update),
                   "scaling": lambda: scaling_rows(out, progress=bar.update)[0],
                   "backbone": lambda: benchmark_backbone.backbone_rows(progress=bar.update),
                   "speed": lambda: benchmark_speed.speed_rows(progress=bar.update),
                   "swing-map": lambda: swing_map_rows(progress=bar.update),
                   "frf": lambda: benchmark_frf.frf_rows(progress=bar.update)}
        for section in sections:
            new_rows = runners[section]()
            rows += new_rows
            bar.write(format_table(new_rows), file=sys.stdout)  # each section as soon as it is done
    table = format_table(rows)
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, numpy {np.__version__}"
    path = out / "benchmark.md"
    path.write_text(f"# jointdyn benchmark\n\nMachine: {machine}.\n\n```\n{table}\n```\n"
                    + ("\n![scaling](scaling.png)\n" if "scaling" in sections else ""), encoding="utf-8")
    return path


# --------------------------------------------------------------------------------------------
# the swing map (issue targets)
# --------------------------------------------------------------------------------------------
#: The single-DOF grid of the swing-map section (Fig. 2 normalisation, c = 0.02).
SWING_GRID_EPS = (0.1, 0.3, 0.5, 0.7, 0.9)
SWING_GRID_B0_STAR = (1.5, 3.0, 6.0, 12.0)
#: Modes holding at least this share of the release's modal energy are "excited" (their measures are reported).
EXCITED_SHARE = 0.05


def _ground_chain(n_dof: int = 6, joints_at=(0, 2, 4), initial_displacement=None):
    """:func:`jointdyn.examples.ground_chain` with joints at masses 1, 3, 5 by default (k_d = 0.5, slip force
    0.2, dampers of 0.01 to ground; released from the tip ramp of 3)."""
    return examples.ground_chain(n_dof, joints_at, initial_displacement=initial_displacement)


def _dynamic_slip_chain():
    """The ground chain with joints at masses 2, 4, 6, released from the static shape of a load on mass 3
    scaled so that the most loaded joint is at 95% of its slip force: no joint slips at the release, but the
    modes add up to a slip at about half a period."""
    base = _ground_chain(6, (1, 3, 5), np.zeros(6))
    load = np.zeros(6)
    load[2] = 1.0
    x = np.linalg.solve(base.structure.stuck_stiffness(), load)
    forces = 0.5 * (base.structure.connections @ x)
    from dataclasses import replace

    return replace(base, initial_displacement=x * 0.95 * 0.2 / float(np.max(np.abs(forces))))


#: (label, model builder, reference integrator) of the multi-DOF rows.
SWING_CASES = (
    ("chain 6 DOF, joints between masses", lambda: examples.chain(n_dof=6, joints_at=(1, 3, 5)), "exact"),
    ("chain 6 DOF, joints to ground", lambda: _ground_chain(), "exact"),
    ("chain 6 DOF, joints to ground, dynamic slip", _dynamic_slip_chain, "exact"),
    ("truss 4 bays, 600 N", lambda: _truss(4, 4, tip_load=600.0), "stuck-modal"),
    ("truss 8 bays, 300 N", lambda: _truss(8, 8, tip_load=300.0), "stuck-modal"),
    ("default truss", examples.truss, "stuck-modal"),
)


def _worst(values):
    """Largest |value|; NaN (both not reached) only if nothing else."""
    values = [v for v in values if v is not None]
    known = [v for v in values if not np.isnan(v)]
    return max(known, key=abs) if known else (float("nan") if values else None)


def _fmt_pct(value) -> str:
    if value is None:
        return "n/a"
    if np.isnan(value):
        return "not reached (both)"
    return "one of the two not reached" if not np.isfinite(value) else f"{100 * value:+.0f}%"


def _fmt(value) -> str:
    return "n/a" if value is None else f"{value:.3f}"


def swing_map_sdf_rows(progress=None) -> list[Row]:
    """Single-DOF grid: extrema, rest position, t50 / t20 of the swing map, AA and Half-Cycle against exact, and
    the swing map's time per estimate; the undamped grid to round-off."""
    from jointdyn import decay
    from jointdyn.estimate import SwingMap
    from jointdyn.modes import default_t_end

    methods = {"swing-map": SwingMap(), "amplitude-averaging": AmplitudeAveraging(), "half-cycle": HalfCycle()}
    worst = {name: {"extremum": 0.0, "rest": 0.0, "t50": 0.0, "t20": 0.0} for name in methods}
    times = {name: [] for name in methods}
    undamped = 0.0
    for eps in SWING_GRID_EPS:
        for b0_star in SWING_GRID_B0_STAR:
            model = examples.single_dof(eps, b0=b0_star)
            t_end = default_t_end(model.structure)
            exact = simulate(model, t_end)
            ref = exact.extrema[0]
            ref_rest = float(exact.rest_position[0]) if exact.rest_position is not None else 0.0
            ref_measures = decay.designer_measures(ref, b0_star, ref_rest)
            best = interleaved_best({name: (lambda m=m: m.estimate(model, t_end), 20) for name, m in methods.items()})
            for name, method in methods.items():
                result = method.estimate(model, t_end)
                times[name].append(best[name])
                got = result.extrema[0]
                n = min(20, len(ref), len(got))
                w = worst[name]
                w["extremum"] = max(w["extremum"], float(np.max(np.abs(got.values[:n] - ref.values[:n]))) / b0_star)
                rest = getattr(result, "rest_position", None)
                rest = 0.0 if rest is None else float(rest[0])
                w["rest"] = max(w["rest"], abs(rest - ref_rest) / b0_star)
                mine = decay.designer_measures(got, b0_star, rest)
                for key in ("t50", "t20"):
                    a, b = getattr(mine, key), getattr(ref_measures, key)
                    error = np.inf if (a is None) != (b is None) else 0.0 if a is None else abs(a / b - 1.0)
                    w[key] = max(w[key], error)
            free = examples.single_dof(eps, b0=b0_star, damping=0.0)
            e_free, m_free = simulate(free, 40.0).extrema[0], SwingMap().estimate(free, 40.0).extrema[0]
            n = min(len(e_free), len(m_free))
            undamped = max(undamped, float(np.max(np.abs(e_free.values[:n] - m_free.values[:n]))) / b0_star,
                           np.inf if len(e_free) != len(m_free) else 0.0)
            if progress:
                progress()
    case = f"SDF grid eps {SWING_GRID_EPS[0]:g}-{SWING_GRID_EPS[-1]:g}, B0* {SWING_GRID_B0_STAR[0]:g}-" \
           f"{SWING_GRID_B0_STAR[-1]:g}, c=0.02"
    rows = []
    for name in methods:
        w = worst[name]
        ok = name == "swing-map"
        rows.append(Row(case, f"{name}: max extremum err (20)", float(np.median(times[name])),
                        f"{w['extremum']:.2e} x0", "", "<= 0.01" if ok else "", _met(ok, w["extremum"] <= 0.01)))
        rows.append(Row(case, f"{name}: rest position err", float("nan"), f"{w['rest']:.2e} x0", "",
                        "<= 0.005" if ok else "", _met(ok, w["rest"] <= 0.005)))
        worst_t = max(w["t50"], w["t20"])
        rows.append(Row(case, f"{name}: t50, t20 err", float("nan"), f"{100 * w['t50']:.2g}%, {100 * w['t20']:.2g}%",
                        "", "within 2%" if ok else "", _met(ok, worst_t <= 0.02)))
    median, top = float(np.median(times["swing-map"])), float(np.max(times["swing-map"]))
    rows.append(Row(case, "swing-map: time per estimate", median, f"median of {len(times['swing-map'])}, max "
                    f"{top * 1e6:.0f} us", f"AA median {np.median(times['amplitude-averaging']) * 1e6:.0f} us",
                    "<= 100 us", "yes" if median <= 1e-4 else "no"))
    rows.append(Row("SDF grid, c=0", "swing-map: every extremum", float("nan"), f"{undamped:.1e} x0", "",
                    "exact to 1e-10", "yes" if undamped <= 1e-10 else "no"))
    return rows


def _met(applies: bool, ok: bool) -> str:
    return ("yes" if ok else "no") if applies else ""


def swing_map_case_rows(label, build, reference, progress=None) -> list[Row]:
    """One multi-DOF case: swing map (auto route and the map forced), AA and Half-Cycle against the reference.

    Measures over the excited modes (at least :data:`EXCITED_SHARE` of the release's modal energy), worst
    case: t50 / t20 relative errors, rest offset and lock-in plateau errors and the modal envelope error
    (over ``||y0||``); the swing map's wall time against the reference's over 20 first-mode periods.
    """
    from jointdyn.estimate import SwingMap

    model = build()
    structure = model.structure
    period, _ = first_mode(model)
    t_end = 20 * period
    big = structure.n_dof > 50
    averaging = AmplitudeAveraging(n_modes=10) if big else AmplitudeAveraging()
    half = HalfCycle(n_modes=10) if big else HalfCycle()
    maps = (SwingMap(n_modes=10) if big else SwingMap(), SwingMap(n_modes=10, route="map") if big
            else SwingMap(route="map"))
    from jointdyn.estimate import ModalIterationError

    others, failed = [], []
    for method in (averaging, half):
        try:
            method.estimate(model, t_end)
            others.append(method)
        except ModalIterationError as error:
            failed.append((method.name, error))
    comparison = _quiet_compare(model, t_end, (*maps, *others), reference)
    ref_result = comparison.results[reference]
    auto = comparison.results["swing-map"]
    values, shapes = stuck_modes(structure)
    from jointdyn.modes import align_repeated

    shapes = align_repeated(values, shapes, structure.mass, model.initial_displacement)
    y0 = shapes.T @ structure.mass @ model.initial_displacement
    energy = 0.5 * values * y0**2
    excited = {f"mode {k + 1}" for k in np.flatnonzero(energy >= EXCITED_SHARE * energy.sum()) if k < 10}
    case = f"{label} ({structure.n_dof} DOF/{structure.n_joints} J)"
    rows = []
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="swing map forced")
        t_map = {key: best_time(lambda m=m: m.estimate(model, t_end), repeat=3)[0]
                 for key, m in zip(("swing-map", "swing-map (map)"), maps)}
    keys = ["swing-map", "swing-map (map)"] + [key for key in comparison.results
                                                if key.startswith(("amplitude-averaging", "half-cycle"))]
    for name, error in failed:
        rows.append(Row(case, f"{name}: modal linearisation", float("nan"),
                        f"did not converge ({error.iterations} iterations)", "", "", ""))
    for key in keys:
        picked = [row for row in comparison.rows if row.method == key and row.label in excited]
        if not picked:
            continue
        t50 = _worst(_time_error(row.t50, row.t50_reference) for row in picked)
        t20 = _worst(_time_error(row.t20, row.t20_reference) for row in picked)
        rest = max(row.rest_error for row in picked)
        plateau = _worst(row.plateau_error for row in picked)
        envelope = max(row.envelope_error for row in picked)
        swing = key.startswith("swing-map")
        ok_t = all(np.isnan(t) or abs(t) <= 0.10 for t in (t50, t20))
        ok_r = rest <= 0.05 and plateau is not None and plateau <= 0.05
        result = comparison.results[key]
        route = f" [{result.route}]" if swing else ""
        wall = t_map.get(key, result.wall_time_s)
        ratio = ref_result.wall_time_s / wall
        rows.append(Row(case, f"{key}{route}: t50, t20", wall, f"{_fmt_pct(t50)}, {_fmt_pct(t20)}",
                        f"{ratio:.1f}x faster than {reference}", "within 10%" if swing else "", _met(swing, ok_t)))
        rows.append(Row(case, f"{key}: rest offset, plateau", float("nan"), f"{rest:.3f}, {_fmt(plateau)} of y0",
                        "", "within 0.05" if swing else "", _met(swing, ok_r)))
        rows.append(Row(case, f"{key}: modal envelope err", float("nan"), f"{envelope:.3f} ||y0||", "",
                        "<= 0.05" if swing else "", _met(swing, envelope <= 0.05)))
    rows.append(Row(case, f"{reference} (reference), 20 T1", ref_result.wall_time_s,
                    f"{len(ref_result.events)} events, last at {max((e.time for e in ref_result.events), default=0):.3g}"
                    f" (lock-in), swing map: {auto.lock_in_time if auto.lock_in_time is None else f'{auto.lock_in_time:.3g}'}",
                    f"excited: {', '.join(sorted(excited))}"))
    if label == "default truss":
        for key, wall in t_map.items():
            ratio = ref_result.wall_time_s / wall
            rows.append(Row(case, f"{key}: speed", wall, f"route {comparison.results[key].route}",
                            f"{ratio:.1f}x faster than stuck-modal, 20 T1", ">= 20x", "yes" if ratio >= 20 else "no"))
    if progress:
        progress()
    return rows


def _time_error(value, reference) -> float:
    """``t / t_ref - 1``; NaN if neither reaches the level within the span (agreement), inf if only one does."""
    if value is None and reference is None:
        return float("nan")
    if value is None or reference is None:
        return np.inf
    return value / reference - 1.0


def _quiet_compare(model, t_end, methods, reference):
    """:func:`compare` with the forced-route warnings of the swing map silenced (they are the point here)."""
    import warnings

    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="swing map forced")
        return compare(model, t_end, methods=methods, reference=reference, dofs=[])


def swing_map_two_dof_rows() -> list[Row]:
    """Time per estimate of the swing map on the paper's two-DOF system (target <= 1 ms), and its route."""
    from jointdyn.estimate import SwingMap

    rows = []
    for x0 in ((1.0, -1.0), (0.0, 4.0)):
        model = examples.two_dof(0.1, x0)
        t_end = 150.0
        for method in (SwingMap(), SwingMap(route="map")):
            import warnings

            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="swing map forced")
                wall, result = best_time(lambda: method.estimate(model, t_end), repeat=5)
            key = result.key
            rows.append(Row(f"2-DOF muN=0.1, x0={x0}", f"{key}: time per estimate", wall, f"route {result.route}", "",
                            "<= 1 ms", "yes" if wall <= 1e-3 else "no"))
    return rows


def swing_map_rows(progress=None) -> list[Row]:
    """The ``swing-map`` section: the issue's target table, measured."""
    rows = swing_map_sdf_rows(progress)
    rows += swing_map_two_dof_rows()
    for label, build, reference in SWING_CASES:
        rows += swing_map_case_rows(label, build, reference, progress)
    return rows
