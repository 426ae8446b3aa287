"""Design sweeps: a grid of joint normal loads and releases, each point integrated and estimated.

A :class:`SweepSpec` is a base :class:`~jointdyn.structure.Model`, the joints
whose slip force is swept, a grid of slip forces (factors on the base slip
forces, i.e. on the normal loads, or absolute slip forces or normal loads),
and a grid of releases (factors on the model's initial displacement, or
explicit initial displacements). :func:`run_sweep` evaluates the Cartesian
product; every point is an independent task (:func:`evaluate_point`):

1. the Amplitude Averaging linearisation (one DOF is the one-mode case)
   gives the predicted friction and total damping ratio of each tabulated
   mode and the joints' ``B0*`` in it;
2. the response (``"exact"`` by default) is integrated and projected on the
   converged mode shapes;
3. the same damping ratios are measured on the response's modal extrema
   (:func:`jointdyn.optimize.criteria.measured`, the measure of
   :func:`jointdyn.optimize.verify`).

The points run in local processes by default, on a
``concurrent.futures.Executor`` or on a Dask cluster (a
``dask.distributed.Client`` or a scheduler address); the rows go to one
table (CSV, or Parquet with pyarrow) as they complete, so an interrupted
sweep resumes without redoing finished points.

Table (one row per point, sorted by ``point`` once the sweep is complete;
``L`` is a tabulated mode, ``"mode1"`` for mode 1, or the DOF name of a
single-DOF model; ``J`` a joint; ``X`` a DOF)::

    point                           grid index, load_index * n_amplitudes + amplitude_index
    slip_factor                     swept joints' slip forces / their base values (-)
    slip_force.J                    slip force of swept joint J (force)
    normal_load.J                   its normal load (force); empty without a friction coefficient
    amplitude_factor                release / model's initial displacement (-); empty for explicit releases
    initial_displacement.X          release (length)
    zeta_friction_predicted.L       AA friction damping ratio cbar_e,i / (2 omegabar_i) (-)
    zeta_friction_measured.L        the same measured on the response (-)
    zeta_predicted.L                AA total damping ratio (c_i + cbar_e,i) / (2 omegabar_i) (-)
    zeta_measured.L                 the same measured, sigma / omega_n (-)
    b0_star.L.J                     B0* of joint J in mode L (-)
    frf_peak_amplitude.X            with `forced_response`: peak first-harmonic amplitude of DOF X (length)
    frf_peak_omega.X                and its forcing frequency (rad/s) (:class:`~jointdyn.sweep.spec.ForcedPeak`)
    n_events                        stick/slip events of the response
    energy_relative_residual        energy balance residual / initial energy (-)
    wall_time_response_s            wall time of the integration (s)
    wall_time_estimate_s            wall time of the estimate (s)
    error                           why a cell is empty; empty when the row is whole

A cell is empty only where ``error`` says why (e.g. "mode1: the response
does not decay from amplitude 5 to 1 within its extrema; integrate longer
(`t_end`)"); nothing is written as NaN.
"""

from __future__ import annotations

import time
import warnings
from io import StringIO
from pathlib import Path


from jointdyn.output import write as write_output
from jointdyn import _validate
from jointdyn._progress import Steps
from jointdyn.results.sweep import SweepTable
from jointdyn.sweep.executors import check_executor, connect, results
from jointdyn.sweep.point import evaluate_point
from jointdyn.sweep.spec import WALL_TIME_COLUMNS, ForcedPeak, SweepSpec
from jointdyn.sweep.store import prepare_output, write_parquet, write_rows

__all__ = ["SweepSpec", "SweepTable", "run_sweep", "evaluate_point", "WALL_TIME_COLUMNS", "ForcedPeak"]


def run_sweep(spec: SweepSpec, output, executor=None, workers: int | None = None, progress=None,
              max_points: int | None = None) -> SweepTable:
    """Evaluate every point of `spec`, appending rows to `output` as they finish; resume an interrupted run.

    Parameters
    ----------
    spec : SweepSpec
    output : str or Path
        The table: ``.csv``, or ``.parquet`` (needs pyarrow; the rows are
        then logged to ``<output>.rows.csv`` while running and the Parquet
        file written once the sweep is complete). The spec's fingerprint is
        kept in ``<output>.sweep.json``.
    executor : None, str, concurrent.futures.Executor or dask.distributed.Client
        Where points run. None: a process pool on this machine (`workers`
        processes); ``"serial"``: one after the other in this process; a
        scheduler address (``"tcp://HOST:PORT"``): a Dask cluster, through a
        client opened (before any output is written, with a timeout of
        :data:`~jointdyn.sweep.executors.SCHEDULER_TIMEOUT_S` s) and closed
        here; an Executor or a Dask Client: used as given (not shut down).
        Workers must have this package installed.
    workers : int or None
        Processes of the default pool, >= 1; None: ``os.cpu_count()``. 1
        runs in this process.
    progress : callable or None
        ``progress(done, total)`` after each point (resumed points count as
        done); see :mod:`jointdyn._progress`.
    max_points : int or None
        Compute at most this many of the missing points (the lowest point
        numbers first) and return; the next call resumes.

    Returns
    -------
    SweepTable
        All finished rows (resumed and new), sorted by point.

    Raises
    ------
    ValueError
        If `output` holds a sweep of a different spec (or a file without
        the sidecar), or for bad `workers`, `executor`, `max_points`.
    ImportError
        For Parquet without pyarrow or a scheduler address without
        dask.distributed.

    Warns
    -----
    UserWarning
        If some rows have empty cells (their ``error`` gives the reason).

    Notes
    -----
    Resume: each finished row is appended to the CSV row log and flushed,
    keyed by its ``point``; a new call reads the finished points back and
    submits only the others. A row cut short by a crash is dropped and
    recomputed. The sidecar's fingerprint (a hash of the full spec) must
    match, so that rows of different specs never mix. When the last point
    is in, the CSV is rewritten (atomically) sorted by point. Two
    concurrent runs on the same `output` are not guarded against.

    An exception raised by a point (only ``TypeError`` and unexpected
    errors: numerical and measurement failures go into ``error``) stops the
    sweep after cancelling the points not started; the rows already written
    stay for the resume.
    """
    start = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"`spec` must be a SweepSpec, got {type(spec).__name__}")
    if max_points is not None:
        _validate.integer("max_points", max_points, 1)
    check_executor(executor, workers)
    output = Path(output)
    parquet = output.suffix.lower() == ".parquet"
    if parquet:
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise ImportError(f"writing {output.name} needs pyarrow (pip install 'jointdyn[parquet]'); or use a .csv "
                              "`output`") from None
    elif output.suffix.lower() != ".csv":
        raise ValueError(f"`output` must end in .csv or .parquet, got {output.name!r}")
    log = output.with_name(output.name + ".rows.csv") if parquet else output
    sidecar = output.with_name(output.name + ".sweep.json")
    columns = spec.columns
    client = connect(executor) if isinstance(executor, str) and executor != "serial" else None
    try:
        finished = prepare_output(spec, log, sidecar)
        n_resumed = len(finished)
        pending = [point for point in range(spec.n_points) if point not in finished]
        if max_points is not None:
            pending = pending[:max_points]
        n_computed = 0
        step = Steps(spec.n_points, progress, done=n_resumed)
        if pending:
            new_file = not log.exists() or log.stat().st_size == 0
            with open(log, "a", newline="", encoding="utf-8") as stream:
                if new_file:
                    write_rows(stream, columns, [], header=True)
                    stream.flush()
                rows = results(executor if client is None else client, workers, spec, pending)
                try:
                    for row in rows:
                        values = tuple(row[name] for name in columns)
                        write_rows(stream, columns, [values])
                        stream.flush()
                        finished[values[0]] = values
                        n_computed += 1
                        step()
                finally:
                    rows.close()
    finally:
        if client is not None:
            client.close()
    table = SweepTable(
        columns=columns,
        rows=tuple(finished[point] for point in sorted(finished)),
        n_points=spec.n_points,
        n_amplitudes=spec.n_amplitudes,
        joints=spec.joints,
        modes=spec.modes,
        mode_labels=spec.mode_labels,
        method=spec.method.name,
        path=output,
        n_computed=n_computed,
        n_resumed=n_resumed,
        wall_time_s=time.perf_counter() - start,
    )
    if table.complete:
        text = StringIO()
        write_rows(text, columns, table.rows, header=True)
        write_output(log, text.getvalue().encode("utf-8"))
        if parquet:
            write_parquet(output, table)
    if table.n_errors:
        warnings.warn(f"{table.n_errors} of {len(table.rows)} sweep points have empty cells; the `error` column of "
                      f"{log} says why", UserWarning, stacklevel=2)
    return table
