"""One point of a sweep: estimate, integrate and measure (:func:`evaluate_point`)."""

from __future__ import annotations

import math
import time

import numpy as np

from jointdyn.optimize import criteria, mode_systems
from jointdyn.simulate import simulate
from jointdyn.sweep.spec import SweepSpec
from jointdyn.sweep.store import INT_COLUMNS, TEXT_COLUMNS


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())


def evaluate_point(spec: SweepSpec, point: int) -> dict:
    """Estimate, integrate and measure one grid point: its table row.

    Parameters
    ----------
    spec : SweepSpec
    point : int
        Grid index, ``0 <= point < spec.n_points``.

    Returns
    -------
    dict
        Column name -> value (float, int, str, or None for an empty cell
        whose reason is in ``"error"``).

    Notes
    -----
    The prediction is ``spec.variant.estimate`` (Amplitude Averaging); its
    converged shapes project the response of
    :func:`jointdyn.simulate.simulate`. For each tabulated mode, on its
    single-DOF system (:func:`jointdyn.optimize.mode_systems`), the
    predicted and measured ratios are the optimiser's criteria
    ``"friction-damping-ratio"`` and ``"average-damping-ratio"``
    (:func:`jointdyn.optimize.criteria.predicted` and
    :func:`~jointdyn.optimize.criteria.measured`: ``cbar_e / (2 omegabar)``
    and ``(c + cbar_e) / (2 omegabar)`` predicted, ``(sigma - c / (2 m)) /
    omega_n`` and ``sigma / omega_n`` measured over the mode's averaging
    range).

    A failed estimate (no convergence, non-finite value), integration or
    measurement leaves its cells empty and says why in ``"error"``; a
    ``TypeError`` (e.g. a joint the integrator cannot handle) propagates.
    """
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"`spec` must be a SweepSpec, got {type(spec).__name__}")
    row = dict.fromkeys(spec.columns)
    row.update(spec.point_values(point))
    model = spec.point_model(point)
    errors = []
    modes = systems = None
    start = time.perf_counter()
    try:
        modes, systems = mode_systems(model, spec.variant)
        row["wall_time_estimate_s"] = time.perf_counter() - start
    except (ValueError, ArithmeticError, RuntimeError) as error:
        errors.append(f"estimate: {_one_line(error)}")
    single = model.structure.n_dof == 1
    shapes = None if modes is None or single else np.column_stack([mode.shape for mode in modes])
    response = None
    try:
        response = simulate(model, spec.t_end, method=spec.method, modes=shapes)
        row["n_events"] = response.n_events
        row["energy_relative_residual"] = response.energy.relative_residual
        row["wall_time_response_s"] = response.wall_time_s
    except (ValueError, ArithmeticError, RuntimeError) as error:
        errors.append(f"response: {_one_line(error)}")
    if modes is not None:
        frequency = spec.variant.frequency
        for mode_number, label in zip(spec.modes, spec.mode_labels):
            mode = modes[mode_number - 1]
            sdf, release = systems[mode_number - 1]
            row[f"zeta_friction_predicted.{label}"] = criteria.predicted("friction-damping-ratio", sdf, release,
                                                                         frequency=frequency)
            row[f"zeta_predicted.{label}"] = criteria.predicted("average-damping-ratio", sdf, release,
                                                                frequency=frequency)
            for joint in model.structure.joints:
                row[f"b0_star.{label}.{joint.name}"] = mode.b0_star[joint.name]
            if response is None:
                continue
            extrema = response.extrema[0] if single else response.modal_extrema[mode_number - 1]
            try:
                friction_measured = criteria.measured("friction-damping-ratio", sdf, release, extrema)
                total_measured = criteria.measured("average-damping-ratio", sdf, release, extrema)
            except ValueError as error:
                errors.append(f"{label}: {_one_line(error)}")
                continue
            row[f"zeta_friction_measured.{label}"] = friction_measured
            row[f"zeta_measured.{label}"] = total_measured
    if spec.forced_response is not None:
        _forced_peak(spec.forced_response, model, row, errors)
    for name, value in row.items():
        if isinstance(value, (float, np.floating)) and not math.isfinite(value):
            row[name] = None
            errors.append(f"{name} is {float(value)!r}")
    row["error"] = "; ".join(errors)
    return _normalized(row, spec.columns)


def _forced_peak(peak, model, row: dict, errors: list) -> None:
    """The ``frf_peak_*`` cells of `row` (:class:`~jointdyn.sweep.spec.ForcedPeak`); a failure goes to `errors`."""
    from jointdyn.forced import HarmonicBalance, forced_response

    try:
        result = forced_response(model, force=peak.force, omega=peak.omega, harmonics=peak.harmonics,
                                 method=HarmonicBalance(n_points=peak.n_points))
    except (ValueError, ArithmeticError, RuntimeError) as error:
        errors.append(f"forced response: {_one_line(error)}")
        return
    curve = result.curves[0]
    for dof in peak.dofs:
        omega, amplitude, _ = curve.peak(result.dof_index(dof))
        row[f"frf_peak_amplitude.{dof}"] = amplitude
        row[f"frf_peak_omega.{dof}"] = omega


def _normalized(row: dict, columns: tuple) -> dict:
    """Python ints, floats, str or None per column (exactly what the CSV round trip gives back)."""
    out = {}
    for name in columns:
        value = row[name]
        if name in TEXT_COLUMNS:
            out[name] = "" if value is None else str(value)
        elif value is None:
            out[name] = None
        elif name in INT_COLUMNS:
            out[name] = int(value)
        else:
            out[name] = float(value)
    return out


