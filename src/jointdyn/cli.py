"""The ``jointdyn`` command line: parse, call one library function, write results.

Every failure caused by the input (bad model file, bad option) is one line
on stderr and exit code 2; outputs are written only after the computation
succeeded.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from jointdyn import io


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message):
        raise _UsageError(f"{self.prog}: {message}")


class _UsageError(Exception):
    pass


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not np.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not np.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative finite number, got {text!r}")
    return value


def _default_t_end(model) -> float:
    """30 periods of the lowest stuck mode."""
    structure = model.structure
    omega = np.sqrt(np.min(np.linalg.eigvals(np.linalg.solve(structure.mass, structure.stuck_stiffness())).real))
    return float(30 * 2 * np.pi / omega)


def _extrema_json(labels, extrema) -> dict:
    return {label: e.as_pairs() for label, e in zip(labels, extrema)}


def _save_figure(fig, path):
    from jointdyn.plot import figures

    Path(path).parent.mkdir(parents=True, exist_ok=True)
    figures.save(fig, path)


def cmd_simulate(args) -> int:
    from jointdyn.simulate import RK4, StuckModal, simulate

    model = io.load_model(args.model)
    t_end = args.t_end or _default_t_end(model)
    if args.dt and args.method == "exact":
        raise ValueError("`--dt` applies to `--method rk4` or `stuck-modal` only")
    if args.n_modes is not None and args.method != "stuck-modal":
        raise ValueError("`--n-modes` applies to `--method stuck-modal` only")
    if args.n_modes is not None and args.n_modes < 1:
        raise ValueError(f"`--n-modes` must be at least 1, got {args.n_modes}")
    if args.sample_dt and not args.history:
        raise ValueError("`--sample-dt` applies to `--history` only")
    method = args.method
    if args.method == "rk4" and args.dt:
        method = RK4(dt=args.dt)
    elif args.method == "stuck-modal":
        method = StuckModal(dt=args.dt or None, n_modes=args.n_modes)
    modes = io.read_modes(args.modes, model) if args.modes else None
    times = np.linspace(0.0, t_end, 2001) if args.plot else None
    names = model.structure.dof_names
    tracked = "all"
    if args.dofs is not None:
        tracked = [name.strip() for name in args.dofs.split(",") if name.strip()]
        unknown = [name for name in tracked if name not in names]
        if unknown or not tracked:
            raise ValueError(f"`--dofs` must list DOF names of the model (e.g. {names[0]!r}), got {args.dofs!r}")
    if args.history:
        response = _simulate_with_history(args, model, t_end, method, modes, tracked)
    else:
        response = simulate(model, t_end, method=method, output_times=times, modes=modes, extrema_dofs=tracked)
    kept = [(name, e) for name, e in zip(names, response.extrema) if e is not None]
    payload = {
        "method": response.method,
        "dofs": list(names),
        "extrema": _extrema_json([name for name, _ in kept], [e for _, e in kept]),
        "rest_position": None if response.rest_position is None
        else {name: float(x) for name, x in zip(names, response.rest_position)},
        "n_events": response.n_events,
        "energy": response.energy.as_dict(),
        "wall_time_s": response.wall_time_s,
    }
    if response.modal_extrema is not None:
        payload["modal_extrema"] = {str(i): e.as_pairs() for i, e in enumerate(response.modal_extrema)}
    _print_summary(model, payload)
    if args.plot:
        from jointdyn.plot.response import new_axes

        ax = new_axes(size=(8, 4))
        for dof in range(model.structure.n_dof):
            if response.extrema[dof] is not None:
                response.plot(ax=ax, dof=dof)
        ax.set_title(model.name)
        _save_figure(ax.figure, args.plot)
    if args.json:
        io.write_json(args.json, payload)
    return 0


def _print_summary(model, payload):
    energy = payload.get("energy")
    line = f"{model.name or 'model'}: {payload['method']}"
    if "extrema" in payload:
        extrema = payload["extrema"]
        if len(extrema) <= 6:
            line += "; " + ", ".join(f"{k}: {len(v)} extrema" for k, v in extrema.items())
        else:
            line += f"; {len(extrema)} DOFs, {sum(len(v) for v in extrema.values())} extrema in all"
    if energy:
        residual = energy["initial"] - energy["remaining"] - energy["viscous"] - energy["friction"]
        line += f"; energy residual {residual:.2e} of {energy['initial']:.4g}"
    print(line)


def cmd_estimate(args) -> int:
    from jointdyn.estimate import AmplitudeAveraging, HalfCycle, estimate

    model = io.load_model(args.model)
    t_end = args.t_end or _default_t_end(model)
    if args.n_modes is not None and args.n_modes < 1:
        raise ValueError(f"`--n-modes` must be at least 1, got {args.n_modes}")
    if args.modal_variant and args.method != "amplitude-averaging":
        raise ValueError("`--modal-variant` applies to `--method amplitude-averaging` only")
    if args.method == "half-cycle":
        method = HalfCycle()
    elif model.structure.n_dof > 1:
        from jointdyn.estimate.modal import ModalAmplitudeAveraging

        n_modes = args.n_modes if args.n_modes else (10 if model.structure.n_dof > 50 else None)
        method = ModalAmplitudeAveraging(variant=args.modal_variant or "appendix", n_modes=n_modes)
    else:
        method = AmplitudeAveraging()
    result = estimate(model, t_end, method=method)
    payload = {"method": args.method, "extrema": _extrema_json(result.labels, result.extrema)}
    if result.linearized is not None:
        lin = result.linearized
        payload.update({"stiffness": lin.stiffness, "damping": lin.damping, "omega": lin.omega, "zeta": lin.zeta,
                        "B0_star": lin.b0_star})
    if result.modes:
        payload["modes"] = [io.mode_json(mode, model.structure) for mode in result.modes]
    print(f"{model.name or 'model'}: {args.method}; " + ", ".join(
        f"{label}: {len(e)} extrema" for label, e in zip(result.labels, result.extrema)))
    if args.plot:
        ax = result.plot()
        ax.set_title(model.name)
        _save_figure(ax.figure, args.plot)
    if args.json:
        io.write_json(args.json, payload)
    return 0


def cmd_optimize(args) -> int:
    from jointdyn import optimize

    model = io.load_model(args.model)
    if args.criterion == "range" and not args.range:
        raise ValueError("`--range A_low A_high` is required with `--criterion range`")
    if args.range and args.criterion != "range":
        raise ValueError("`--range` applies to `--criterion range` only")
    if model.structure.n_dof > 1 or args.mode is not None or args.joints:
        return _optimize_modal(args, model)
    if not args.joint:
        raise ValueError("`--joint NAME` is required")
    if args.verify_points < 3:
        raise ValueError(f"`--verify-points` must be at least 3, got {args.verify_points}")
    result = optimize.optimize_joint(model, args.joint, args.criterion, amplitude_range=args.range)
    payload = {"criterion": result.criterion, "joint": result.joint, "slip_force": result.slip_force,
               "B0_star": result.b0_star, "objective": result.objective}
    if result.normal_load is not None:
        payload["normal_load"] = result.normal_load
    print(f"{args.joint}: slip_force = {result.slip_force:.6g}, B0* = {result.b0_star:.5g}, "
          f"{args.criterion} = {result.objective:.6g}")
    if args.verify or args.plot:
        forces = result.slip_force * np.geomspace(0.25, 4.0, args.verify_points)
        t_end = args.t_end or 4 * _default_t_end(model)
        verification = _with_progress(args.verify_points, "exact sweep", lambda step: optimize.verify(
            model, args.joint, args.criterion, forces, t_end, amplitude_range=args.range, progress=step))
        payload["verification"] = {
            "slip_force": verification.slip_force.tolist(), "B0_star": verification.b0_star.tolist(),
            "predicted": verification.predicted.tolist(), "measured": verification.measured.tolist(),
            "best_slip_force_predicted": verification.best_predicted,
            "best_slip_force_measured": verification.best_measured,
        }
        print(f"exact sweep: best slip_force = {verification.best_measured:.6g} "
              f"(predicted {verification.best_predicted:.6g})")
        if args.plot:
            ax = verification.plot()
            _save_figure(ax.figure, args.plot)
    if args.json:
        io.write_json(args.json, payload)
    return 0


def _optimize_modal(args, model) -> int:
    from jointdyn import optimize

    if not hasattr(optimize, "optimize_modal"):
        raise ValueError("multi-DOF optimisation is not available in this version")
    joints = args.joints or ([args.joint] if args.joint else [j.name for j in model.structure.joints])
    result = optimize.optimize_modal(model, joints, mode=args.mode or 0, criterion=args.criterion)
    payload = result.as_dict()
    print(result.summary())
    if args.json:
        io.write_json(args.json, payload)
    return 0


def _with_progress(total, description, run):
    from tqdm import tqdm

    with tqdm(total=total, desc=description, file=sys.stderr, disable=None, leave=False) as bar:
        return run(bar.update)


def cmd_compare(args) -> int:
    from jointdyn.compare import compare

    model = io.load_model(args.model)
    t_end = args.t_end or _default_t_end(model)
    comparison = compare(model, t_end)
    print(comparison.table())
    payload = {"model": model.name, "t_end": t_end, "rows": [row.__dict__ for row in comparison.rows]}
    if args.plot:
        ax = comparison.plot()
        _save_figure(ax.figure, args.plot)
    if args.json:
        io.write_json(args.json, payload)
    return 0


def cmd_reproduce(args) -> int:
    from jointdyn import report

    path = report.reproduce(Path(args.out), progress=True)
    print(f"report written to {path}")
    return 0


def cmd_demo(args) -> int:
    from jointdyn import report

    path = report.truss_report(Path(args.out), progress=True, reference=args.reference)
    print(f"report written to {path}")
    return 0


def cmd_bench(args) -> int:
    from jointdyn import benchmark

    path = benchmark.run(Path(args.out), sections=args.sections, progress=True)
    print(f"benchmark table written to {path}")
    return 0


def _log_grid(option: str, values) -> np.ndarray:
    """``START STOP COUNT`` -> COUNT log-spaced values from START to STOP."""
    start, stop, count = values
    for label, text in (("START", start), ("STOP", stop)):
        try:
            _positive(text)
        except argparse.ArgumentTypeError as error:
            raise ValueError(f"`{option}` {label} {error}") from None
    try:
        count = int(count)
    except ValueError:
        raise ValueError(f"`{option}` COUNT must be an integer, got {count!r}") from None
    if count < 1:
        raise ValueError(f"`{option}` COUNT must be at least 1, got {count}")
    return np.geomspace(float(start), float(stop), count)


def cmd_sweep(args) -> int:
    import warnings

    from jointdyn import sweep

    model = io.load_model(args.model)
    grids = {"slip_factors": args.slip_factors, "slip_forces": args.slip_forces, "normal_loads": args.normal_loads}
    option = {"slip_factors": "--slip-factors", "slip_forces": "--slip-forces", "normal_loads": "--normal-loads"}
    grids = {kind: _log_grid(option[kind], values) for kind, values in grids.items() if values is not None}
    if args.scheduler and args.workers is not None:
        raise ValueError("give `--scheduler` or `--workers`, not both")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"`--workers` must be at least 1, got {args.workers}")
    if args.max_points is not None and args.max_points < 1:
        raise ValueError(f"`--max-points` must be at least 1, got {args.max_points}")
    spec = sweep.SweepSpec(model=model, t_end=args.t_end or 4 * _default_t_end(model), **grids,
                           amplitude_factors=args.amplitudes, joints=args.joints, modes=tuple(args.mode),
                           variant=args.modal_variant, method=args.method)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UserWarning)
        try:
            table = sweep.run_sweep(spec, args.out, executor=args.scheduler, workers=args.workers,
                                    progress=True, max_points=args.max_points)
        except ImportError as error:  # an optional dependency the options need
            raise ValueError(str(error)) from None
    for warning in caught:
        print(f"jointdyn: warning: {_one_line(warning.message)}", file=sys.stderr)
    state = "complete" if table.complete else f"{len(table.rows)} of {table.n_points} points, run again to resume"
    print(f"{args.out}: {state}; {table.n_computed} computed, {table.n_resumed} resumed, "
          f"{table.n_errors} with empty cells (see `error`), {table.wall_time_s:.3g} s")
    if args.plot and table.rows:
        ax = table.plot()
        ax.set_title(model.name or "sweep", fontsize=10)
        _save_figure(ax.figure, args.plot)
    return 0


def _simulate_with_history(args, model, t_end, method, modes, tracked):
    """``simulate --history FILE --sample-dt DT``: integrate, write the sampled history, return the response."""
    from jointdyn import history

    if Path(args.history).suffix not in history.FORMATS:
        raise ValueError(f"`--history` must end in {', '.join(history.FORMATS)}, got {args.history!r}")
    sample_dt = args.sample_dt or t_end / 1000
    response, sampled = history.sample_history(model, t_end, sample_dt, method=method, modes=modes,
                                               extrema_dofs=tracked)
    dofs = None if isinstance(tracked, str) else tracked
    try:
        sampled.write(args.history, dofs=dofs)
    except ImportError as error:  # pyarrow for .parquet
        raise ValueError(str(error)) from None
    print(f"history: {sampled.n_times} samples every {sample_dt:.6g} written to {args.history}")
    return response


def cmd_reduce(args) -> int:
    """``jointdyn reduce MODEL --modes N --out reduced.npz``: Craig-Bampton reduction written for reuse."""
    from jointdyn import fe

    if (args.modes is None) == (args.cutoff_omega is None):
        raise ValueError("give exactly one of `--modes N` and `--cutoff-omega W`")
    if args.modes is not None and args.modes < 0:
        raise ValueError(f"`--modes` must be at least 0, got {args.modes}")
    if args.check_modes is not None and args.check_modes < 0:
        raise ValueError(f"`--check-modes` must be at least 0, got {args.check_modes}")
    if Path(args.out).suffix != ".npz":
        raise ValueError(f"`--out` must be a .npz file, got {args.out!r}")
    spec = io.read_fe_model(args.model)
    reduction = spec.reduce(n_modes=args.modes, cutoff_omega=args.cutoff_omega, n_check=args.check_modes)
    fe.write_npz(args.out, reduction.matrices, info=reduction.info())
    print(f"{spec.name or 'model'}: {reduction.summary()}; written to {args.out}")
    if args.json:
        payload = {"n_full": reduction.n_full, "n_reduced": reduction.structure.n_dof,
                   "boundary": list(reduction.matrices.dof_map.names()[:reduction.n_boundary]),
                   "fixed_interface_omega": reduction.fixed_interface_omega.tolist(),
                   "wall_time_s": reduction.wall_time_s, "timings": reduction.timings,
                   "check": None if reduction.check is None else reduction.check.as_dict()}
        io.write_json(args.json, payload)
    return 0


def _add_reduce_parser(sub) -> None:
    p = sub.add_parser("reduce", help="Craig-Bampton reduction of an FE model, keeping its joint DOFs",
                       description="Reduce the [matrices] of MODEL to the DOFs its joints connect (and those of "
                                   "[initial] and [reduction] keep) plus the lowest fixed-interface modes; report "
                                   "the reduced stuck modes against the full model's; write the reduced matrices "
                                   "and DOF map. A model file loads them back with [matrices] file = OUT.")
    p.add_argument("model", help="model file (TOML) with FE [matrices] and a DOF map")
    p.add_argument("--modes", type=int, metavar="N", help="fixed-interface modes kept")
    p.add_argument("--cutoff-omega", type=_positive, metavar="W",
                   help="instead of --modes: keep every fixed-interface mode up to W (rad/s)")
    p.add_argument("--check-modes", type=int, metavar="K",
                   help="stuck modes compared with the full model's (default: min(10, N); 0: no check)")
    p.add_argument("--out", required=True, metavar="FILE.npz", help="the reduced model")
    p.add_argument("--json", metavar="FILE", help="write the reduction report as JSON")
    p.set_defaults(run=cmd_reduce)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="jointdyn", description="Transient response of friction-joint-dominated structures.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    def outputs(p, plot=True):
        p.add_argument("--json", metavar="FILE", help="write the result as JSON")
        if plot:
            p.add_argument("--plot", metavar="FILE", help="write a PNG figure")

    p = sub.add_parser("simulate", help="time integration (exact event-driven, RK4 or stuck-modal)")
    p.add_argument("model", help="model file (TOML)")
    p.add_argument("--method", choices=["exact", "rk4", "stuck-modal"], default="exact")
    p.add_argument("--t-end", type=_positive, help="end time (default: 30 stuck periods)")
    p.add_argument("--dt", type=_positive, help="time step of rk4 or stuck-modal")
    p.add_argument("--n-modes", type=int, metavar="N", help="stuck-modal: a reduced basis of the lowest N stuck modes "
                   "plus the static joint responses (default: all modes; on a few hundred DOF and more, a reduced "
                   "basis is much faster)")
    p.add_argument("--modes", metavar="FILE.json", help="also report extrema of these modes (from estimate --json)")
    p.add_argument("--dofs", metavar="NAMES", help="comma-separated DOF names whose extrema are located and plotted "
                   "(default: all; on a large model the extrema search of every DOF costs more than the integration)")
    p.add_argument("--history", metavar="FILE", help="write the sampled displacements, velocities, slider positions "
                   "and joint forces (.csv, .npz, or .parquet with pyarrow; only the --dofs DOFs if given)")
    p.add_argument("--sample-dt", type=_positive, metavar="DT", help="sampling step of --history (default: t_end/1000)")
    outputs(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("estimate", help="Half-Cycle or Amplitude Averaging estimate")
    p.add_argument("model")
    p.add_argument("--method", choices=["half-cycle", "amplitude-averaging"], required=True)
    p.add_argument("--t-end", type=_positive)
    p.add_argument("--modal-variant", choices=["appendix", "physical"], help="multi-DOF AA variant")
    p.add_argument("--n-modes", type=int, metavar="N",
                   help="modes kept by the modal AA (default: all up to 50 DOF, else the lowest 10)")
    outputs(p)
    p.set_defaults(run=cmd_estimate)

    p = sub.add_parser("optimize", help="slip force / normal load that maximises damping")
    p.add_argument("model")
    p.add_argument("--joint", help="joint to tune")
    p.add_argument("--joints", nargs="+", metavar="NAME", help="several joints to tune (multi-DOF)")
    p.add_argument("--mode", type=int, help="mode to damp (0-based, lowest first; multi-DOF)")
    p.add_argument("--criterion", required=True,
                   choices=["average-damping", "average-damping-ratio", "first-swing", "range"])
    p.add_argument("--range", nargs=2, type=_non_negative, metavar=("A_LOW", "A_HIGH"))
    p.add_argument("--verify", action="store_true", help="check by exact integration over a slip-force sweep")
    p.add_argument("--verify-points", type=int, default=25)
    p.add_argument("--t-end", type=_positive, help="integration time per verification point")
    outputs(p)
    p.set_defaults(run=cmd_optimize)

    p = sub.add_parser("compare", help="exact, RK4, Half-Cycle and AA on one model")
    p.add_argument("model")
    p.add_argument("--t-end", type=_positive)
    outputs(p)
    p.set_defaults(run=cmd_compare)

    p = sub.add_parser("sweep", help="grid of slip forces (normal loads) x releases: AA against exact, one table",
                       description="Each point: modal AA prediction and exact response, damping ratios predicted "
                                   "and measured. Rows are appended to --out as points finish; running the same "
                                   "command again resumes an interrupted sweep.")
    p.add_argument("model")
    grid = p.add_mutually_exclusive_group(required=True)
    grid.add_argument("--slip-factors", nargs=3, metavar=("START", "STOP", "COUNT"),
                      help="log-spaced factors on the swept joints' slip forces (= normal-load factors)")
    grid.add_argument("--slip-forces", nargs=3, metavar=("START", "STOP", "COUNT"),
                      help="log-spaced absolute slip forces of the swept joints")
    grid.add_argument("--normal-loads", nargs=3, metavar=("START", "STOP", "COUNT"),
                      help="log-spaced absolute normal loads of the swept joints")
    p.add_argument("--amplitudes", nargs="+", type=_positive, default=[1.0], metavar="FACTOR",
                   help="factors on the model's initial displacement (default: 1)")
    p.add_argument("--joints", nargs="+", metavar="NAME", help="joints to sweep together (default: all)")
    p.add_argument("--mode", nargs="+", type=int, default=[0], metavar="I",
                   help="modes to tabulate (0-based, lowest first; default 0); the plot shows the first")
    p.add_argument("--t-end", type=_positive, help="integration time per point (default: 120 stuck periods)")
    p.add_argument("--modal-variant", choices=["physical", "appendix"], default="physical")
    p.add_argument("--method", choices=["exact", "rk4"], default="exact", help="integrator of the reference")
    p.add_argument("--out", required=True, metavar="FILE", help="table, .csv (or .parquet with pyarrow)")
    p.add_argument("--plot", metavar="FILE", help="write a PNG figure of the first mode")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local processes (default: all cores; 1: in this process)")
    p.add_argument("--max-points", type=int, metavar="K", help="compute at most K missing points, then stop")
    p.set_defaults(run=cmd_sweep)

    _add_reduce_parser(sub)

    p = sub.add_parser("reproduce", help="regenerate the paper's figures and a report")
    p.add_argument("--out", default="jointdyn-out", help="output folder (default: jointdyn-out)")
    p.set_defaults(run=cmd_reproduce)

    p = sub.add_parser("demo", help="worked examples beyond the paper")
    p.add_argument("example", choices=["truss"], help="truss: the built-in 20-bay, 40-joint deployable mast")
    p.add_argument("--out", default="jointdyn-out", help="output folder (default: jointdyn-out)")
    p.add_argument("--reference", choices=["stuck-modal", "exact"], default="stuck-modal",
                   help="reference integrator for the transient (default: stuck-modal)")
    p.set_defaults(run=cmd_demo)

    p = sub.add_parser("bench", help="wall time and accuracy of every method, ratios measured in one run")
    p.add_argument("--out", default="jointdyn-bench", help="output folder (default: jointdyn-bench)")
    p.add_argument("--sections", nargs="+", choices=["single-dof", "two-dof", "truss", "agreement", "scaling"],
                   default=["single-dof", "two-dof", "truss", "agreement", "scaling"])
    p.set_defaults(run=cmd_bench)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return args.run(args)
    except _UsageError as error:
        print(str(error), file=sys.stderr)
        return 2
    except (ValueError, TypeError, OSError) as error:
        print(f"jointdyn: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except RuntimeError as error:  # a numerical failure, not bad input
        print(f"jointdyn: failed: {_one_line(error)}", file=sys.stderr)
        return 1


def _one_line(error: Exception) -> str:
    return " ".join(str(error).split())


if __name__ == "__main__":
    sys.exit(main())
