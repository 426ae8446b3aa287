"""The ``jointdyn`` command line: parse, call one library function, write its ``to_dict()``.

Exit codes and messages, one line on stderr each:

- 2, ``jointdyn: error: ...``: the input (a bad model file, option, path);
- 1, ``jointdyn: failed: ...``: a failure during the run (a numerical
  failure, memory, an internal error);
- 130, ``jointdyn: interrupted``: Ctrl-C.

Output paths are checked before the computation; the outputs of a command
(``--json``, ``--plot``) are written together after it succeeded
(:func:`jointdyn.output.write_all`). Library warnings are printed once
each, in one line. Library modules are imported by the command that needs
them.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import sys
import warnings
from pathlib import Path

import numpy as np

from jointdyn import _validate, io, output

#: The optimiser's criteria (:data:`jointdyn.optimize.CRITERIA`, named here so that parsing needs no import).
CRITERIA = ("average-damping", "range", "first-swing", "friction-damping-ratio", "average-damping-ratio",
            "first-swing-damping-ratio")


#: Flags of the library options they set, for messages.
_FLAGS = {"dt": "--dt", "n_modes": "--n-modes", "variant": "--modal-variant", "route": "--route",
          "tolerance": "--tolerance", "damping": "--damping", "max_steps": "--max-steps",
          "max_extrema": "--max-extrema", "mode": "--mode", "n_points": "--points", "stability": "--stability",
          "dofs": "--dofs"}

#: The backbone routes (:data:`jointdyn.backbone.METHODS`, named here so that parsing needs no import).
BACKBONE_ROUTES = ("describing-function", "epmc", "qsma")

#: The sections of ``jointdyn bench`` (:data:`jointdyn.benchmark.SECTIONS`, named here so that parsing needs no import).
BENCH_SECTIONS = ("single-dof", "two-dof", "truss", "agreement", "scaling", "backbone", "speed", "swing-map", "frf")

#: The swing map's routes (:data:`jointdyn.estimate.swing_map.ROUTES`).
SWING_MAP_ROUTES = ("auto", "map", "reference")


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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _verify_points(text: str) -> int:
    from jointdyn.optimize.design import VERIFY_MAX_POINTS

    value = _positive_int(text)
    if not 3 <= value <= VERIFY_MAX_POINTS:
        raise argparse.ArgumentTypeError(f"must be 3 to {VERIFY_MAX_POINTS} (each point is a full time integration), "
                                         f"got {value}")
    return value


def _dof_names(text: str, model) -> list[str]:
    """``"a,b"`` -> ``["a", "b"]``, DOF names of `model`."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    known = model.structure.dof_names
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise ValueError(f"`--dofs` must list DOF names of the model (e.g. {known[0]!r}), got {text!r}")
    return names


def _check_outputs(args) -> None:
    """Refuse unusable output paths before any computation."""
    for option in ("json", "plot", "history"):
        path = getattr(args, option, None)
        if path is not None:
            output.check(path, f"--{option}")


def _write_outputs(args, payload: dict | None = None, figure=None, extra: dict | None = None) -> None:
    """The command's JSON, figure and `extra` ``{path: bytes}``, written together (nothing if one fails)."""
    outputs = dict(extra or {})
    if getattr(args, "plot", None) and figure is not None:
        from jointdyn.plot import figures

        outputs[args.plot] = figures.png_bytes(figure)
    if getattr(args, "json", None) and payload is not None:
        outputs[args.json] = output.json_bytes(payload)
    output.write_all(outputs)


@contextlib.contextmanager
def _progress_bar(description: str):
    """A ``progress(done, total)`` callback drawing a bar on stderr (when it is a terminal)."""
    from tqdm import tqdm

    with tqdm(desc=description, file=sys.stderr, disable=None, leave=False) as bar:
        def update(done, total):
            bar.total = total
            bar.n = done
            bar.refresh()

        yield update


class _RunProgress:
    """``progress(done, total)`` for a library run: a bar on stderr once the run has taken a few seconds."""

    DELAY = 2.0  # seconds before a bar appears

    def __init__(self, description):
        from time import perf_counter

        self.description, self.clock, self.bar = description, perf_counter, None
        self.start = perf_counter()

    def __call__(self, done, total):
        if self.bar is None:
            if self.clock() - self.start < self.DELAY:
                return
            from tqdm import tqdm

            self.bar = tqdm(total=float(total), desc=self.description, file=sys.stderr, disable=None, leave=False,
                            unit_scale=True)
        self.bar.update(float(done) - self.bar.n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.close()


def cmd_simulate(args) -> int:
    from jointdyn import simulate

    if (args.force is None) != (args.omega is None):
        raise ValueError("`--force DOF=F` and `--omega W` go together: the load F cos(W t)")
    force = None
    if args.force is not None:
        from jointdyn.forcing import HarmonicForce

        force = HarmonicForce(_force(args.force), omega=args.omega)
    model = io.load_model(args.model) if force is None else io.load_model(args.model, require_initial=False)
    if args.sample_dt and not args.history:
        raise ValueError("`--sample-dt` applies to `--history` only")
    method = _validate.configure(args.method, simulate.METHODS, {"dt": args.dt, "n_modes": args.n_modes,
                                                                 "max_steps": args.max_steps,
                                                                 "max_extrema": args.max_extrema},
                                 "time integration", labels=_FLAGS)
    modes = io.read_modes(args.modes, model) if args.modes else None
    tracked = "all" if args.dofs is None else _dof_names(args.dofs, model)
    t_end, times = args.t_end, None
    if args.plot or args.history:
        from jointdyn.modes import default_t_end

        t_end = t_end or default_t_end(model.structure)
    if args.plot:
        times = np.linspace(0.0, t_end, 2001)
    history = None
    if args.history:
        response, history = _simulate_with_history(args, model, t_end, method, modes, tracked, force)
    else:
        with _RunProgress(f"simulate ({args.method})") as progress:
            response = simulate.simulate(model, t_end, method=method, output_times=times, modes=modes,
                                         extrema_dofs=tracked, progress=progress, force=force)
    print(response.summary(model.name))
    figure = None
    if args.plot:
        from jointdyn.plot.response import new_axes

        ax = new_axes(size=(8, 4))
        for dof, extrema in enumerate(response.extrema):
            if extrema is not None:
                response.plot(ax=ax, dof=dof)
        ax.set_title(model.name)
        figure = ax.figure
    extra = {} if history is None else {args.history: history}
    _write_outputs(args, response.to_dict(), figure, extra)
    return 0


def cmd_estimate(args) -> int:
    from jointdyn import estimate

    model = io.load_model(args.model)
    dofs = None if args.dofs is None else _dof_names(args.dofs, model)
    method = _validate.configure(args.method, estimate.METHODS,
                                 {"variant": args.modal_variant, "n_modes": args.n_modes, "route": args.route,
                                  "dofs": dofs},
                                 "estimate", labels=_FLAGS)
    result = estimate.estimate(model, args.t_end, method=method)
    print(result.summary(model.name))
    figure = None
    if args.plot:
        ax = result.plot()
        ax.set_title(model.name)
        figure = ax.figure
    _write_outputs(args, result.to_dict(), figure)
    return 0


def cmd_optimize(args) -> int:
    from jointdyn import optimize

    if (args.criterion == "range") != (args.range is not None):
        raise ValueError("`--range A_LOW A_HIGH` goes with `--criterion range`, and only with it")
    model = io.load_model(args.model)
    joints = args.joints or ([args.joint] if args.joint else None)
    result = optimize.optimize(model, joints, args.criterion, mode=args.mode, amplitude_range=args.range)
    payload = result.to_dict()
    print(result.summary())
    figure = None
    if args.verify or args.plot:
        if len(result.joints) != 1:
            raise ValueError("`--verify` sweeps one joint's slip force; name it with `--joint`")
        with _progress_bar("verification sweep") as progress:
            verification = optimize.verify(result.model, result.joints[0], args.verify_points, args.t_end,
                                           args.criterion, mode=args.mode, amplitude_range=args.range,
                                           progress=progress)
        payload["verification"] = verification.to_dict()
        print(f"{verification.integrator} sweep: best slip_force = {verification.best_measured:.6g} "
              f"(predicted {verification.best_predicted:.6g})")
        if args.plot:
            figure = verification.plot().figure
    _write_outputs(args, payload, figure)
    return 0


def cmd_compare(args) -> int:
    from jointdyn.compare import compare

    model = io.load_model(args.model)
    comparison = compare(model, args.t_end)
    print(comparison.table())
    _write_outputs(args, comparison.to_dict(), comparison.plot().figure if args.plot else None)
    return 0


def _harmonics(text):
    """``--harmonics``: an integer >= 1 or ``auto``."""
    if text is None or text == "auto":
        return text
    try:
        value = int(text)
    except ValueError:
        raise ValueError(f"`--harmonics` must be an integer >= 1 or 'auto', got {text!r}") from None
    if value < 1:
        raise ValueError(f"`--harmonics` must be an integer >= 1 or 'auto', got {text!r}")
    return value


def cmd_backbone(args) -> int:
    from jointdyn import backbone as backbones

    model = io.load_model(args.model, require_initial=False)
    amplitudes = _log_grid("--amplitudes", args.amplitudes) if args.amplitudes else None
    harmonics = _harmonics(args.harmonics)
    if (harmonics is not None or args.tolerance is not None) and "epmc" not in args.method:
        raise ValueError("`--harmonics` and `--tolerance` apply to `--method epmc` only")
    if args.damping is not None and "qsma" not in args.method:
        raise ValueError("`--damping` applies to `--method qsma` only")
    results = []
    for name in dict.fromkeys(args.method):
        options = {"damping": args.damping} if name == "qsma" else (
            {"tolerance": args.tolerance} if name == "epmc" else {})
        method = _validate.configure(name, backbones.METHODS, options, "backbone", labels=_FLAGS)
        result = backbones.backbone(model, method=method, mode=args.mode, amplitudes=amplitudes,
                                    harmonics=harmonics if name == "epmc" else None)
        print(result.summary(model.name))
        results.append(result)
    figure = None
    if args.plot:
        from jointdyn.plot.backbone import plot_backbones

        figure = plot_backbones(results, title=f"{model.name or 'model'}, mode {args.mode}")[0].figure
    payload = results[0].to_dict() if len(results) == 1 else {"backbones": [r.to_dict() for r in results]}
    _write_outputs(args, payload, figure)
    return 0


def _force(items, option: str = "--force") -> dict:
    """``["x1=0.5", "x2=-1"]`` -> ``{"x1": 0.5, "x2": -1.0}`` (each DOF once)."""
    out = {}
    for item in items:
        name, sep, text = item.rpartition("=")
        name = name.strip()
        try:
            value = float(text)
        except ValueError:
            value = None
        if not sep or not name or value is None or not np.isfinite(value):
            raise ValueError(f"`{option}` must be DOF=F with a finite number F (force), got {item!r}")
        if name in out:
            raise ValueError(f"`{option}` names DOF {name!r} twice")
        out[name] = value
    return out


def cmd_frf(args) -> int:
    from jointdyn import forced
    from jointdyn.forcing import HarmonicForce

    model = io.load_model(args.model, require_initial=False)
    base = HarmonicForce(_force(args.force))
    force = base if not args.levels else [base.scaled(level) for level in args.levels]
    if args.stability is not None and args.method != "hb":
        raise ValueError("`--stability` applies to `--method hb` only (a synthesis uses its slow flow)")
    options = {"mode": args.mode, "route": args.route, "n_modes": args.n_modes, "n_points": args.points,
               "stability": None if args.stability == "none" else args.stability}
    method = _validate.configure(args.method, forced.METHODS, options, "forced-response", labels=_FLAGS)
    if args.stability == "none":
        method = dataclasses.replace(method, stability=None)
    harmonics = None if args.harmonics is None else _harmonics(args.harmonics)
    if harmonics == "auto":
        raise ValueError("`--harmonics` must be an integer >= 1 for `jointdyn frf`, got 'auto'")
    if args.dof is not None and args.dof not in model.structure.dof_names:
        raise ValueError(f"`--dof`: unknown DOF {args.dof!r}; DOFs are {list(model.structure.dof_names)[:10]}")
    result = forced.forced_response(model, force=force, omega=tuple(args.omega), harmonics=harmonics, method=method)
    print(result.summary(model.name))
    figure = None
    if args.plot:
        ax = result.plot(dof=args.dof)
        ax.set_title(f"{model.name or 'model'}: {result.label}", fontsize=10)
        figure = ax.figure
    _write_outputs(args, result.to_dict(), figure)
    return 0


def cmd_fit_iwan(args) -> int:
    from jointdyn.joints import iwan
    from jointdyn.joints.loops_csv import read_loops_csv

    loops = read_loops_csv(args.loops)
    fit = iwan.fit_loops(args.name, loops, sliders=args.sliders)
    joint = fit.joint
    print(f"[[joint]]\nname = \"{joint.name}\"\ntype = \"iwan\"\nstiffness = {joint.stiffness:.10g}\n"
          f"slip_force = {joint.slip_force:.10g}\nchi = {joint.chi:.10g}\nbeta = {joint.beta:.10g}\n"
          f"sliders = {joint.sliders}")
    print(f"# fit residual: {fit.residual:.3e} (RMS over the {len(fit.amplitudes)} loops of the RMS force error "
          f"over each loop's peak-to-peak force); dissipation error per loop: "
          + ", ".join(f"{e:+.2e}" for e in fit.energy_errors))
    _write_outputs(args, fit.to_dict())
    return 0


def cmd_reproduce(args) -> int:
    from jointdyn import report

    path = report.reproduce(Path(args.out), progress=True)
    print(f"report written to {path}")
    return 0


def cmd_demo(args) -> int:
    from jointdyn import report

    if args.example == "backbones":
        from jointdyn import report_backbones

        path = report_backbones.backbones_report(Path(args.out), progress=True, reference=args.reference)
        print(f"report written to {path}")
        return 0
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
    from jointdyn import sweep

    model = io.load_model(args.model)
    grids = {"slip_factors": args.slip_factors, "slip_forces": args.slip_forces, "normal_loads": args.normal_loads}
    option = {"slip_factors": "--slip-factors", "slip_forces": "--slip-forces", "normal_loads": "--normal-loads"}
    grids = {kind: _log_grid(option[kind], values) for kind, values in grids.items() if values is not None}
    if args.scheduler and args.workers is not None:
        raise ValueError("give `--scheduler` or `--workers`, not both")
    if (args.frf_force is None) != (args.frf_omega is None) or (args.frf_harmonics and not args.frf_force):
        raise ValueError("`--frf-force` and `--frf-omega` go together (and `--frf-harmonics` with them)")
    peak = None if args.frf_force is None else sweep.ForcedPeak(
        force=_force(args.frf_force, "--frf-force"), omega=tuple(args.frf_omega), harmonics=args.frf_harmonics or 3)
    spec = sweep.SweepSpec(model=model, t_end=args.t_end, **grids, amplitude_factors=args.amplitudes,
                           joints=args.joints, modes=tuple(args.mode), variant=args.modal_variant, method=args.method,
                           forced_response=peak)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            with _progress_bar("sweep") as progress:
                table = sweep.run_sweep(spec, args.out, executor=args.scheduler, workers=args.workers,
                                        progress=progress, max_points=args.max_points)
        except ImportError as error:  # an optional dependency the options need
            raise ValueError(str(error)) from None
    _print_warnings(caught)
    state = "complete" if table.complete else f"{len(table.rows)} of {table.n_points} points, run again to resume"
    print(f"{args.out}: {state}; {table.n_computed} computed, {table.n_resumed} resumed, "
          f"{table.n_errors} with empty cells (see `error`), {table.wall_time_s:.3g} s")
    if args.plot and table.rows:
        ax = table.plot()
        ax.set_title(model.name or "sweep", fontsize=10)
        _write_outputs(args, figure=ax.figure)
    return 0


def _simulate_with_history(args, model, t_end, method, modes, tracked, force=None):
    """``simulate --history FILE --sample-dt DT``: the response and the sampled history's file contents."""
    from jointdyn import history

    suffix = Path(args.history).suffix
    if suffix not in history.FORMATS:
        raise ValueError(f"`--history` must end in {', '.join(history.FORMATS)}, got {args.history!r}")
    sample_dt = args.sample_dt or t_end / 1000
    response, sampled = history.sample_history(model, t_end, sample_dt, method=method, modes=modes,
                                               extrema_dofs=tracked, force=force)
    try:
        data = sampled.encode(suffix, dofs=None if isinstance(tracked, str) else tracked)
    except ImportError as error:  # pyarrow for .parquet
        raise ValueError(str(error)) from None
    print(f"history: {sampled.n_times} samples every {sample_dt:.6g} written to {args.history}")
    return response, data


def cmd_reduce(args) -> int:
    """``jointdyn reduce MODEL --modes N --out reduced.npz``: Craig-Bampton reduction written for reuse."""
    from jointdyn import fe
    from jointdyn.fe.model_file import read_fe_model

    if (args.modes is None) == (args.cutoff_omega is None):
        raise ValueError("give exactly one of `--modes N` and `--cutoff-omega W`")
    if args.modes is not None and args.modes < 0:
        raise ValueError(f"`--modes` must be at least 0, got {args.modes}")
    if args.check_modes is not None and args.check_modes < 0:
        raise ValueError(f"`--check-modes` must be at least 0, got {args.check_modes}")
    if Path(args.out).suffix != ".npz":
        raise ValueError(f"`--out` must be a .npz file, got {args.out!r}")
    output.check(args.out, "--out")
    spec = read_fe_model(args.model)
    reduction = spec.reduce(n_modes=args.modes, cutoff_omega=args.cutoff_omega, n_check=args.check_modes)
    print(f"{spec.name or 'model'}: {reduction.summary()}; written to {args.out}")
    archive = {args.out: fe.encode_npz(reduction.matrices, info=reduction.info())}
    _write_outputs(args, reduction.to_dict(), extra=archive)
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

    default_span = "default: 30 periods of the lowest stuck mode"
    p = sub.add_parser("simulate", help="time integration (exact event-driven, RK4 or stuck-modal)")
    p.add_argument("model", help="model file (TOML)")
    p.add_argument("--method", choices=["exact", "rk4", "stuck-modal"], default="exact")
    p.add_argument("--t-end", type=_positive, help=f"end time ({default_span})")
    p.add_argument("--dt", type=_positive, help="time step of rk4 or stuck-modal")
    p.add_argument("--n-modes", type=_positive_int, metavar="N", help="stuck-modal: a reduced basis of the lowest N stuck modes "
                   "plus the static joint responses (default: all modes; on a few hundred DOF and more, a reduced "
                   "basis is much faster)")
    p.add_argument("--modes", metavar="FILE.json", help="also report extrema of these modes (from estimate --json)")
    p.add_argument("--dofs", metavar="NAMES", help="comma-separated DOF names whose extrema are located and plotted "
                   "(default: all; on a large model the extrema search of every DOF costs more than the integration)")
    p.add_argument("--history", metavar="FILE", help="write the sampled displacements, velocities, slider positions "
                   "and joint forces (.csv, .npz, or .parquet with pyarrow; only the --dofs DOFs if given)")
    p.add_argument("--sample-dt", type=_positive, metavar="DT", help="sampling step of --history (default: t_end/1000)")
    p.add_argument("--max-steps", type=_positive_int, metavar="N", help="rk4, stuck-modal: refuse a run of more than "
                   "N steps (t_end / dt; default 10000000)")
    p.add_argument("--max-extrema", type=_positive_int, metavar="N", help="exact: bound on the extrema recorded "
                   "(default 1000000; an undamped run predicted to exceed it is refused)")
    p.add_argument("--force", action="append", metavar="DOF=F",
                   help="harmonic load F cos(W t) on DOF (force), repeatable; with --omega. The model may then "
                   "leave out [initial] (released from rest)")
    p.add_argument("--omega", type=_positive, metavar="W", help="angular frequency of the --force load (rad/time)")
    outputs(p)
    p.set_defaults(run=cmd_simulate)

    p = sub.add_parser("estimate", help="Half-Cycle, Amplitude Averaging or swing-map estimate")
    p.add_argument("model")
    p.add_argument("--method", choices=["half-cycle", "amplitude-averaging", "backbone", "swing-map"], required=True)
    p.add_argument("--t-end", type=_positive, help=f"end time ({default_span})")
    p.add_argument("--modal-variant", choices=["physical", "appendix"],
                   help="how the modes of a multi-DOF model are found (default: physical)")
    p.add_argument("--route", choices=BACKBONE_ROUTES + SWING_MAP_ROUTES,
                   help="backbone: how each mode's backbone is computed (default: describing-function); "
                        "swing-map: auto (default), or force map or reference")
    p.add_argument("--n-modes", type=_positive_int, metavar="N", help="modes kept (default: all up to 50 DOF, else the lowest 10)")
    p.add_argument("--dofs", metavar="NAMES", help="swing-map: also locate the extrema of these comma-separated DOFs "
                   "(a single DOF is always tracked)")
    outputs(p)
    p.set_defaults(run=cmd_estimate)

    p = sub.add_parser("backbone", help="a mode's frequency and damping ratio against its amplitude",
                       description="Backbone of one mode by the describing function, the EPMC (multi-harmonic "
                                   "balance) or quasi-static modal analysis; several --method values go on one "
                                   "plot and into one JSON. The model needs no [initial] table.")
    p.add_argument("model")
    p.add_argument("--method", nargs="+", choices=BACKBONE_ROUTES, default=["describing-function"])
    p.add_argument("--mode", type=_positive_int, default=1, help="mode number (1 = lowest, the default)")
    p.add_argument("--harmonics", metavar="H", help="epmc: highest (odd) harmonic, or 'auto' (default: 7)")
    p.add_argument("--tolerance", type=_positive,
                   help="epmc --harmonics auto: relative change of omega and zeta from H to H+2 accepted "
                        "(default 1e-4)")
    p.add_argument("--damping", choices=["loop", "masing"], help="qsma: dissipation from the simulated loop "
                   "(default) or Masing's rule")
    p.add_argument("--amplitudes", nargs=3, metavar=("LO", "HI", "N"),
                   help="N log-spaced modal amplitudes from LO to HI (default: 61 from 0.1 to 100 times the "
                        "amplitude at which the mode first slips a joint)")
    outputs(p)
    p.set_defaults(run=cmd_backbone)

    p = sub.add_parser("frf", help="steady-state forced response against frequency (harmonic balance or backbone)",
                       description="Steady response to F cos(omega t) on named DOFs over LO <= omega <= HI: "
                                   "harmonic balance with arclength continuation through folds and the stability "
                                   "of every point, or the synthesis of one mode's resonance from its backbone. "
                                   "The model needs no [initial] table.")
    p.add_argument("model")
    p.add_argument("--force", action="append", required=True, metavar="DOF=F",
                   help="force amplitude F on DOF (repeat for several DOFs, all in phase)")
    p.add_argument("--omega", nargs=2, type=_positive, required=True, metavar=("LO", "HI"),
                   help="forcing frequency range (rad/s)")
    p.add_argument("--harmonics", metavar="H", help="highest harmonic of the balance (default 7); with "
                   "--method backbone --route epmc, the backbone's")
    p.add_argument("--method", choices=["hb", "backbone"], default="hb")
    p.add_argument("--levels", nargs="+", type=_positive, metavar="FACTOR",
                   help="several force levels: factors on the --force amplitudes, one curve each")
    p.add_argument("--stability", choices=["auto", "monodromy", "hill", "none"],
                   help="hb: how the stability is found (default auto: the exact monodromy for joints with "
                        "force laws, Hill's method otherwise)")
    p.add_argument("--points", type=_positive_int, metavar="N", help="hb: points aimed at per curve (default 200)")
    p.add_argument("--n-modes", type=_positive_int, metavar="N",
                   help="hb: reduce to the lowest N stuck modes plus the static joint and load responses")
    p.add_argument("--mode", type=_positive_int, help="backbone: the mode synthesised (1 = lowest, the default)")
    p.add_argument("--route", choices=BACKBONE_ROUTES, help="backbone: how the backbone is computed "
                   "(default: describing-function)")
    p.add_argument("--dof", metavar="NAME", help="the DOF plotted (default: the first forced DOF)")
    outputs(p)
    p.set_defaults(run=cmd_frf)

    p = sub.add_parser("fit-iwan", help="fit a four-parameter Iwan joint to measured hysteresis loops")
    p.add_argument("loops", help="loops CSV (amplitude, displacement, force)")
    p.add_argument("--name", default="J1", help="name of the fitted joint (default J1)")
    p.add_argument("--sliders", type=_positive_int, default=80, help="sliders of its discretisation (default 80)")
    outputs(p, plot=False)
    p.set_defaults(run=cmd_fit_iwan)

    p = sub.add_parser("optimize", help="slip force / normal load that maximises damping")
    p.add_argument("model")
    p.add_argument("--joint", help="joint to tune")
    p.add_argument("--joints", nargs="+", metavar="NAME", help="several joints to tune (default: every joint)")
    p.add_argument("--mode", type=int, default=1, help="mode to damp (1 = lowest, the default)")
    p.add_argument("--criterion", required=True, choices=CRITERIA)
    p.add_argument("--range", nargs=2, type=_non_negative, metavar=("A_LOW", "A_HIGH"),
                   help="amplitude range of criterion `range` (in the mode's coordinate; length for one DOF)")
    p.add_argument("--verify", action="store_true", help="check by exact integration over a slip-force sweep")
    p.add_argument("--verify-points", type=_verify_points, default=25)
    p.add_argument("--t-end", type=_positive,
                   help="integration time per verification point (default: 120 periods of the lowest stuck mode)")
    outputs(p)
    p.set_defaults(run=cmd_optimize)

    p = sub.add_parser("compare", help="exact, RK4, Half-Cycle and AA on one model")
    p.add_argument("model")
    p.add_argument("--t-end", type=_positive, help=f"end time ({default_span})")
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
    p.add_argument("--mode", nargs="+", type=int, default=[1], metavar="I",
                   help="modes to tabulate (1 = lowest; default 1); the plot shows the first")
    p.add_argument("--t-end", type=_positive,
                   help="integration time per point (default: 120 periods of the lowest stuck mode)")
    p.add_argument("--modal-variant", choices=["physical", "appendix"], default="physical")
    p.add_argument("--method", choices=["exact", "rk4"], default="exact", help="integrator of the reference")
    p.add_argument("--out", required=True, metavar="FILE", help="table, .csv (or .parquet with pyarrow)")
    p.add_argument("--plot", metavar="FILE", help="write a PNG figure of the first mode")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="run on this Dask cluster")
    p.add_argument("--workers", type=_positive_int, metavar="N", help="local processes (default: all cores; 1: in this process)")
    p.add_argument("--max-points", type=_positive_int, metavar="K", help="compute at most K missing points, then stop")
    p.add_argument("--frf-force", action="append", metavar="DOF=F", help="also tabulate each point's forced-response "
                   "peak under this load (repeat for several DOFs): columns frf_peak_amplitude.DOF, frf_peak_omega.DOF")
    p.add_argument("--frf-omega", nargs=2, type=_positive, metavar=("LO", "HI"),
                   help="frequency range of the forced response (rad/s)")
    p.add_argument("--frf-harmonics", type=_positive_int, metavar="H", help="harmonics of the forced response (default 3)")
    p.set_defaults(run=cmd_sweep)

    _add_reduce_parser(sub)

    p = sub.add_parser("reproduce", help="regenerate the paper's figures and a report")
    p.add_argument("--out", default="jointdyn-out", help="output folder (default: jointdyn-out)")
    p.set_defaults(run=cmd_reproduce)

    p = sub.add_parser("demo", help="worked examples beyond the paper")
    p.add_argument("example", choices=["truss", "backbones"],
                   help="truss: the built-in 20-bay, 40-joint deployable mast; backbones: the three backbone "
                        "routes against each other and their slow-flow transients against exact integration")
    p.add_argument("--out", default="jointdyn-out", help="output folder (default: jointdyn-out)")
    p.add_argument("--reference", choices=["stuck-modal", "exact"], default="stuck-modal",
                   help="reference integrator for the transient (default: stuck-modal)")
    p.set_defaults(run=cmd_demo)

    p = sub.add_parser("bench", help="wall time and accuracy of every method, ratios measured in one run")
    p.add_argument("--out", default="jointdyn-bench", help="output folder (default: jointdyn-bench)")
    p.add_argument("--sections", nargs="+",
                   choices=list(BENCH_SECTIONS), default=list(BENCH_SECTIONS))
    p.set_defaults(run=cmd_bench)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        _check_outputs(args)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            code = args.run(args)
        _print_warnings(caught)
        return code
    except _UsageError as error:
        print(str(error), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("jointdyn: interrupted", file=sys.stderr)
        return 130
    except (ValueError, TypeError, OSError) as error:  # the input: model, options, paths
        print(f"jointdyn: error: {_one_line(error)}", file=sys.stderr)
        return 2
    except MemoryError:
        print("jointdyn: failed: out of memory (a smaller model, fewer tracked DOFs, or a shorter --t-end)",
              file=sys.stderr)
        return 1
    except (RuntimeError, ArithmeticError) as error:  # a numerical failure during the run
        print(f"jointdyn: failed: {_one_line(error)}", file=sys.stderr)
        return 1
    except Exception as error:  # anything else is a defect: still one line
        print(f"jointdyn: failed: internal error ({type(error).__name__}): {_one_line(error)}", file=sys.stderr)
        return 1


def _print_warnings(caught) -> None:
    """Each distinct warning once, one line; numpy's floating-point warnings summed up in one line."""
    seen = {}
    for warning in caught:
        text = _one_line(warning.message)
        if issubclass(warning.category, RuntimeWarning) and "encountered" in text:
            text = f"floating-point trouble in the run ({text}); results may not be finite"
        seen[text] = seen.get(text, 0) + 1
    for text, count in seen.items():
        suffix = f" ({count} times)" if count > 1 else ""
        print(f"jointdyn: warning: {text}{suffix}", file=sys.stderr)
    caught.clear()


def _one_line(error) -> str:
    return " ".join(str(error).split())


if __name__ == "__main__":
    sys.exit(main())
