"""``jointdyn bench``: wall time and accuracy of every method, with ratios measured in the same run.

Every time is the best of several repetitions (``time.perf_counter``) in
this process, so ratios compare like with like. Accuracy is measured
against the exact event-driven integrator:

- RK4 is run at the largest step ``dt = T / 2^k`` (``T`` the stuck period)
  whose extrema error ``max_k |x_k - x_k,exact| / |x0|`` is at most the
  requested tolerance (1e-6 by default); its time at that step is compared;
- estimates are timed as they run, their accuracy is the swing-amplitude
  error of :mod:`jointdyn.compare`.
"""

from __future__ import annotations

import time
import tracemalloc
from dataclasses import dataclass, field

import numpy as np

from jointdyn import examples
from jointdyn.compare import compare
from jointdyn.estimate import AmplitudeAveraging, HalfCycle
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


def stuck_period(model) -> float:
    structure = model.structure
    omega = np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(structure.mass, structure.stuck_stiffness())).real))
    return float(2 * np.pi / omega)


def rk4_at_tolerance(model, t_end, exact, tolerance=RK4_TOLERANCE, max_halvings=14):
    """Largest ``dt = T/2^k`` (T the shortest stuck period, k >= 4) meeting `tolerance`; returns (dt, error, time)."""
    scale = float(np.max(np.abs(model.initial_displacement)))
    period = stuck_period(model)
    for k in range(4, 4 + max_halvings):
        dt = period / 2**k
        wall, response = best_time(lambda: simulate(model, t_end, method=RK4(dt=dt)), repeat=1)
        error = extrema_error(exact, response, scale)
        if error <= tolerance:
            return dt, error, wall
    return dt, error, wall


def single_dof_rows(t_end: float = 100.0, progress=None) -> list[Row]:
    """The Fig. 2 cases: exact vs RK4 at 1e-6, and AA / Half-Cycle vs exact."""
    rows = []
    for eps in examples.FIGURE_2_EPS:
        model = examples.single_dof(eps)
        case = f"SDF eps={eps:g}"
        t_exact, exact = best_time(lambda: simulate(model, t_end), repeat=5)
        rows.append(Row(case, "exact", t_exact, f"energy residual {exact.energy.relative_residual:.1e}"))
        dt, error, t_rk4 = rk4_at_tolerance(model, t_end, exact)
        ratio = t_rk4 / t_exact
        rows.append(Row(case, f"rk4 dt={dt:.3g}", t_rk4, f"extrema err {error:.1e} x0", f"exact {ratio:.0f}x faster",
                        ">= 20x", "yes" if ratio >= 20 else "no"))
        comparison = compare(model, t_end, methods=("exact",))
        for method in (HalfCycle(), AmplitudeAveraging()):
            t_est, _ = best_time(lambda: method.estimate(model, t_end), repeat=200)
            accuracy = compare(model, t_end, methods=(method,)).rows[-1]
            ratio = t_exact / t_est
            rows.append(Row(case, method.name, t_est, f"swing amp err {accuracy.amplitude_error:.1e} x0",
                            f"{ratio:.0f}x faster than exact", ">= 1000x", "yes" if ratio >= 1000 else "no"))
        rows.append(vectorised_aa_row(t_exact, case))
        del comparison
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
    from jointdyn.estimate.modal import ModalAmplitudeAveraging

    model = examples.two_dof(0.1, (0.0, 4.0))
    case = "2-DOF Fig. 6"
    t_exact, exact = best_time(lambda: simulate(model, t_end), repeat=3)
    rows = [Row(case, "exact", t_exact, f"energy residual {exact.energy.relative_residual:.1e}")]
    dt, error, t_rk4 = rk4_at_tolerance(model, t_end, exact)
    rows.append(Row(case, f"rk4 dt={dt:.3g}", t_rk4, f"extrema err {error:.1e} x0",
                    f"exact {t_rk4 / t_exact:.0f}x faster"))
    for variant in ("appendix", "physical"):
        method = ModalAmplitudeAveraging(variant=variant)
        t_est, _ = best_time(lambda: method.estimate(model, t_end), repeat=20)
        comparison = compare(model, t_end, methods=(method,))
        worst = max(row.envelope_error for row in comparison.rows if row.method.startswith("modal"))
        rows.append(Row(case, f"modal AA ({variant})", t_est, f"modal envelope err {worst:.1e} ||y0||",
                        f"{t_exact / t_est:.0f}x faster than exact"))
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
    head = f"{'case':<22}{'method':<26}{'wall [s]':>11}  {'accuracy':<34}{'ratio':<30}{'target':<10}{'met':<4}"
    lines = [head, "-" * len(head)]
    for row in rows:
        lines.append(f"{row.case:<22}{row.method:<26}{row.wall_time_s:>11.3e}  {row.accuracy:<34}{row.ratio:<30}"
                     f"{row.target:<10}{row.met:<4}")
    return "\n".join(lines)
