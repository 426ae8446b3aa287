"""Every method against the exact reference on one model.

Two error measures, both against ``simulate(model, method="exact")``, both on
swing amplitudes ``a_k`` (half peak-to-peak, :mod:`jointdyn.decay`, so a
shifted rest position is not counted as error):

extrema (pairs the k-th extremum of the method with the k-th exact one)
    ``amplitude_error = max_k |a_k - a_k,exact| / scale`` (and its RMS) and
    ``time_error = max_k |t_k - t_k,exact| / T`` over the first ``n`` swings
    both have up to ``t_end``; ``T`` the stuck period of the DOF or mode.
envelope (no pairing, robust to an extremum more or less)
    ``envelope_error = max_k |A(t_k) - a_k,exact| / scale`` (and RMS) over
    every exact swing, ``t_k`` its mid-time and ``A`` the method's envelope
    (the predicted envelope of an estimate, the log-linear interpolation of
    the swing amplitudes of a time integration).

``scale`` is ``|x0|`` of the DOF for a single DOF. Multi-DOF models are
compared per DOF for the time integrators and per mode for modal estimates,
on the exact response projected on that estimate's own modes (Figs. 6-7);
there ``scale = ||y0||`` (the mass norm of ``x0``, the same for every mode),
so a weakly excited mode is not judged relative to its own tiny start.

Each row also carries the designer's measures
(:func:`jointdyn.decay.designer_measures`) of the method and their errors
against exact: the times to fall to 50% and 20% of the initial amplitude
about each one's own final rest position, the rest offset, the first
half-swing and the lock-in plateau. The rest position of a time integration
is its certified rest position, else the stuck equilibrium of its final
sliders; its lock-in time is that of its last stick/slip event. An estimate
without a rest position (Half-Cycle, AA) decays about 0 and predicts no
lock-in.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from jointdyn import _face, _validate, decay
from jointdyn.estimate import estimate
from jointdyn.modes import default_t_end, lowest_stuck_period
from jointdyn.results import Comparison, Extrema, MethodError
from jointdyn.simulate import simulate
from jointdyn.structure import Model

DEFAULT_METHODS = ("exact", "rk4", "half-cycle", "amplitude-averaging", "backbone", "swing-map")


def swing_errors(reference: Extrema, other: Extrema, initial: float, period: float, scale: float | None = None):
    """``(n, max amplitude error, rms amplitude error, max time error)`` by extremum pairing."""
    scale = abs(initial) if scale is None else scale
    n = min(len(reference), len(other))
    if n == 0 or initial == 0.0 or scale == 0.0:
        return 0, 0.0, 0.0, 0.0
    _, a_ref = decay.half_swings(reference, initial)
    _, a_other = decay.half_swings(other, initial)
    amplitude = np.abs(a_other[:n] - a_ref[:n]) / scale
    timing = np.abs(other.times[:n] - reference.times[:n]) / period
    return n, float(amplitude.max()), float(np.sqrt(np.mean(amplitude**2))), float(timing.max())


def envelope_errors(reference: Extrema, initial: float, envelope_time, envelope, scale: float):
    """``(max, rms)`` of ``|A(t_k) - a_k,exact| / scale`` over the exact swings within the envelope's span."""
    mid, a_ref = decay.half_swings(reference, initial)
    keep = mid <= envelope_time[-1]
    if not np.any(keep) or scale == 0.0:
        return 0.0, 0.0
    predicted = np.interp(mid[keep], envelope_time, envelope)
    error = np.abs(predicted - a_ref[keep]) / scale
    return float(error.max()), float(np.sqrt(np.mean(error**2)))


def _swing_envelope(extrema: Extrema, initial: float):
    """Swing amplitudes of a time response as an envelope ``(times, amplitudes)`` from ``t = 0``."""
    mid, amplitude = decay.half_swings(extrema, initial)
    return np.concatenate([[0.0], mid]), np.concatenate([[abs(initial)], amplitude])


def default_methods(model: Model) -> tuple:
    """Exact, RK4, Half-Cycle, AA, the backbone's slow flow and the swing map; for several DOF, AA in both modal variants."""
    if model.structure.n_dof == 1:
        return DEFAULT_METHODS
    from jointdyn.estimate import AmplitudeAveraging

    return ("exact", "rk4", "half-cycle", AmplitudeAveraging(variant="appendix"), AmplitudeAveraging(variant="physical"),
            "backbone", "swing-map")


def compare(model: Model, t_end: float | None = None, methods=None, reference="exact", dofs="all") -> Comparison:
    """Run `methods` on `model` up to `t_end` and measure each against the exact response.

    Parameters
    ----------
    model : Model
    t_end : float or None
        End time (time), > 0; None: the default span (:func:`jointdyn.modes.default_t_end`).
    methods : sequence or None
        Names or configured method objects of :mod:`jointdyn.simulate` and
        :mod:`jointdyn.estimate`; default :func:`default_methods`.
        The reference is always run.
    reference : str or method object
        The reference integrator, ``"exact"`` (default) or e.g.
        ``"stuck-modal"`` for a structure too large for the exact method;
        its rows are labelled by its name.
    dofs : "all" or sequence of str or int
        DOFs whose extrema the time integrations locate and compare
        (``extrema_dofs`` of :func:`~jointdyn.simulate.simulate`); ``[]``
        compares the modal estimates only.

    Returns
    -------
    Comparison
    """
    from jointdyn import estimate as estimate_module
    from jointdyn import simulate as simulate_module

    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    t_end = default_t_end(model.structure) if t_end is None else _validate.positive("t_end", t_end)
    methods = default_methods(model) if methods is None else tuple(methods)
    structure = model.structure
    period = lowest_stuck_period(structure)
    estimates, integrators = {}, []
    for method in methods:
        if _is_method(method, simulate_module.METHODS):
            integrators.append(_validate.method("methods", method, simulate_module.METHODS, "time integration"))
        elif _is_method(method, estimate_module.METHODS):
            result = estimate(model, t_end, method=method)
            estimates[result.key] = result
        else:
            known = sorted(simulate_module.METHODS) + sorted(estimate_module.METHODS)
            raise ValueError(f"`methods` entries must be one of {known} or their method objects, got {method!r}")
    modal = [result for result in estimates.values() if result.modes]
    shapes = np.column_stack([mode.shape for result in modal for mode in result.modes]) if modal else None
    reference = _validate.method("reference", reference, simulate_module.METHODS, "time integration")
    integrators = [m for m in integrators if m.name != reference.name]
    integrators.insert(0, reference)
    results = {m.name: simulate(model, t_end, method=m, modes=shapes, extrema_dofs=dofs) for m in integrators}
    reference = results[reference.name]
    ref_rest, ref_lock = _integration_rest(model, reference), _last_event(reference)
    rows = []
    x0 = model.initial_displacement
    for key, result in results.items():
        rest, lock = _integration_rest(model, result), _last_event(result)
        for i, (label, ref, other, start) in enumerate(zip(structure.dof_names, reference.extrema, result.extrema, x0)):
            if ref is None or other is None:
                continue
            env_t, env = _swing_envelope(other, float(start))
            rows.append(_row(key, label, ref, other, float(start), abs(float(start)), period, env_t, env,
                             result.wall_time_s, reference.wall_time_s,
                             (ref_rest[i], ref_lock, rest[i], lock)))
    offset = 0
    modal_scale = float(np.sqrt(x0 @ structure.mass @ x0))
    for key, result in estimates.items():
        rest = getattr(result, "rest_position", None)
        rest = np.zeros(structure.n_dof) if rest is None else rest
        lock = getattr(result, "lock_in_time", None)
        if result.modes:
            for i, (mode, other) in enumerate(zip(result.modes, result.extrema)):
                ref = reference.modal_extrema[offset]
                offset += 1
                weights = structure.mass @ mode.shape
                rows.append(_row(key, mode.label, ref, other, float(mode.modal_initial_displacement), modal_scale,
                                 2.0 * np.pi / mode.stuck.omega, result.envelope_time, result.envelope[i],
                                 result.wall_time_s, reference.wall_time_s,
                                 (float(weights @ ref_rest), ref_lock, float(weights @ rest), lock)))
        else:
            for i, (label, ref, other, start) in enumerate(zip(structure.dof_names, reference.extrema,
                                                               result.extrema, x0)):
                if ref is None:
                    continue
                rows.append(_row(key, label, ref, other, float(start), abs(float(start)), period,
                                 result.envelope_time, result.envelope[i], result.wall_time_s, reference.wall_time_s,
                                 (ref_rest[i], ref_lock, rest[i], lock)))
    results.update(estimates)
    return Comparison(model=model, t_end=float(t_end), rows=tuple(rows), results=results)


def _is_method(method, registry: dict) -> bool:
    return method in registry if isinstance(method, str) else isinstance(method, tuple(registry.values()))


def _integration_rest(model: Model, response) -> np.ndarray:
    """Rest position of a time response: the certified one, else the stuck equilibrium of its final sliders."""
    if response.rest_position is not None:
        return np.asarray(response.rest_position, dtype=float)
    structure = model.structure
    elements = structure.joint_elements()
    load = elements.connections.T @ (elements.stiffness * np.asarray(response.final_sliders, dtype=float))
    return np.linalg.solve(structure.stuck_stiffness(), load)


def _last_event(response) -> float:
    """Time of the last stick/slip event of a time response (0 without any)."""
    return max((event.time for event in response.events), default=0.0)


def _row(key, label, ref, other, initial, scale, period, env_t, env, wall_time, reference_time,
         rests=None) -> MethodError:
    n, amp, rms, terr = swing_errors(ref, other, initial, period, scale)
    env_max, env_rms = envelope_errors(ref, initial, env_t, env, scale)
    error = MethodError(key, label, n, amp, rms, terr, env_max, env_rms, wall_time,
                        reference_time / max(wall_time, 1e-12))
    if rests is None or scale == 0.0:
        return error
    ref_rest, ref_lock, rest, lock = rests
    mine = decay.designer_measures(other, initial, rest, lock)
    exact = decay.designer_measures(ref, initial, ref_rest, ref_lock)

    def relative(a, b):
        return None if a is None or b is None or b == 0.0 else a / b - 1.0

    def difference(a, b):
        return None if a is None or b is None else abs(a - b) / scale

    return replace(error, t50=mine.t50, t20=mine.t20, t50_error=relative(mine.t50, exact.t50),
                   t20_error=relative(mine.t20, exact.t20), t50_reference=exact.t50, t20_reference=exact.t20,
                   rest_offset=rest / scale,
                   rest_error=abs(rest - ref_rest) / scale,
                   first_swing=None if mine.first_swing is None else mine.first_swing / scale,
                   first_swing_error=difference(mine.first_swing, exact.first_swing),
                   plateau=None if mine.plateau is None else mine.plateau / scale,
                   plateau_error=difference(mine.plateau, exact.plateau))


_face.make_callable(__name__, compare)
