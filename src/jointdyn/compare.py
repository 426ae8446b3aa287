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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn import decay
from jointdyn.estimate import estimate
from jointdyn.results import Extrema
from jointdyn.simulate import simulate
from jointdyn.structure import Model

DEFAULT_METHODS = ("exact", "rk4", "half-cycle", "amplitude-averaging")


@dataclass(frozen=True)
class MethodError:
    """Accuracy and cost of one method on one DOF or mode.

    Attributes
    ----------
    method : str
    label : str
        DOF or mode compared.
    n_compared : int
        Number of swings compared by extremum pairing.
    amplitude_error, amplitude_rms : float
        Max and RMS of ``|a_k - a_k,exact| / scale`` (-).
    time_error : float
        Max ``|t_k - t_k,exact| / T`` (-).
    envelope_error, envelope_rms : float
        Max and RMS of ``|A(t_k) - a_k,exact| / scale`` (-).
    wall_time_s : float
        Wall time of the method (s).
    speedup : float
        ``wall_time(exact) / wall_time(method)`` (-).
    """

    method: str
    label: str
    n_compared: int
    amplitude_error: float
    amplitude_rms: float
    time_error: float
    envelope_error: float
    envelope_rms: float
    wall_time_s: float
    speedup: float


@dataclass(frozen=True)
class Comparison:
    """Result of :func:`compare`.

    Attributes
    ----------
    model : Model
    t_end : float
    rows : tuple of MethodError
    results : dict
        Method name -> its TimeResponse or DecayEstimate.
    """

    model: Model
    t_end: float
    rows: tuple
    results: dict

    def table(self) -> str:
        """The rows as a fixed-width text table."""
        head = (f"{'method':<40}{'label':<8}{'swings':>7}{'max amp err':>13}{'max t err':>11}"
                f"{'max env err':>13}{'rms env err':>13}{'wall [s]':>11}{'speed-up':>10}")
        lines = [head, "-" * len(head)]
        for row in self.rows:
            lines.append(
                f"{row.method:<40}{row.label:<8}{row.n_compared:>7d}{row.amplitude_error:>13.3e}"
                f"{row.time_error:>11.3e}{row.envelope_error:>13.3e}{row.envelope_rms:>13.3e}"
                f"{row.wall_time_s:>11.3e}{row.speedup:>10.1f}"
            )
        return "\n".join(lines)

    def plot(self, ax=None, row: int = 0):
        from jointdyn.plot import figures

        return figures.plot_comparison(self, ax=ax, row=row)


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
    """Exact, RK4, Half-Cycle and AA for a single DOF; exact, RK4, modal Half-Cycle and both modal AA variants otherwise."""
    if model.structure.n_dof == 1:
        return DEFAULT_METHODS
    from jointdyn.estimate.modal import ModalAmplitudeAveraging

    return ("exact", "rk4", "half-cycle", ModalAmplitudeAveraging(variant="appendix"),
            ModalAmplitudeAveraging(variant="physical"))


def method_key(method) -> str:
    """Display name of a method: its registry name, plus the modal variant."""
    if isinstance(method, str):
        return method
    variant = getattr(method, "variant", None)
    return f"{method.name} ({variant})" if variant else method.name


def compare(model: Model, t_end: float, methods=None) -> Comparison:
    """Run `methods` on `model` up to `t_end` and measure each against the exact response.

    Parameters
    ----------
    model : Model
    t_end : float
        End time (time), > 0.
    methods : sequence or None
        Names or configured method objects of :mod:`jointdyn.simulate` and
        :mod:`jointdyn.estimate`; default :func:`default_methods`.
        ``"exact"`` is always run as the reference.

    Returns
    -------
    Comparison
    """
    from jointdyn import estimate as estimate_module
    from jointdyn import simulate as simulate_module

    methods = default_methods(model) if methods is None else tuple(methods)
    structure = model.structure
    omega_stuck = float(np.sqrt(np.linalg.eigvals(np.linalg.solve(structure.mass, structure.stuck_stiffness())).real.min()))
    period = 2.0 * np.pi / omega_stuck
    estimates, integrators = {}, []
    for method in methods:
        name = method if isinstance(method, str) else getattr(method, "name", None)
        if name in simulate_module.METHODS:
            integrators.append(method)
        elif name in estimate_module.METHODS:
            estimates[method_key(method)] = estimate(model, t_end, method=method)
        else:
            known = sorted(simulate_module.METHODS) + sorted(estimate_module.METHODS)
            raise ValueError(f"`methods` entries must be one of {known} or their method objects, got {method!r}")
    modal = [result for result in estimates.values() if result.modes]
    shapes = np.column_stack([mode.shape for result in modal for mode in result.modes]) if modal else None
    if "exact" not in [method_key(m) for m in integrators]:
        integrators.insert(0, "exact")
    results = {method_key(m): simulate(model, t_end, method=m, modes=shapes) for m in integrators}
    reference = results["exact"]
    rows = []
    x0 = model.initial_displacement
    for key, result in results.items():
        for label, ref, other, start in zip(structure.dof_names, reference.extrema, result.extrema, x0):
            env_t, env = _swing_envelope(other, float(start))
            rows.append(_row(key, label, ref, other, float(start), abs(float(start)), period, env_t, env,
                             result.wall_time_s, reference.wall_time_s))
    offset = 0
    modal_scale = float(np.sqrt(x0 @ structure.mass @ x0))
    for key, result in estimates.items():
        if result.modes:
            for i, (mode, other) in enumerate(zip(result.modes, result.extrema)):
                ref = reference.modal_extrema[offset]
                offset += 1
                rows.append(_row(key, mode.label, ref, other, float(mode.modal_initial_displacement), modal_scale,
                                 2.0 * np.pi / mode.stuck.omega, result.envelope_time, result.envelope[i],
                                 result.wall_time_s, reference.wall_time_s))
        else:
            for i, (label, ref, other, start) in enumerate(zip(structure.dof_names, reference.extrema,
                                                               result.extrema, x0)):
                rows.append(_row(key, label, ref, other, float(start), abs(float(start)), period,
                                 result.envelope_time, result.envelope[i], result.wall_time_s, reference.wall_time_s))
    results.update(estimates)
    return Comparison(model=model, t_end=float(t_end), rows=tuple(rows), results=results)


def _row(key, label, ref, other, initial, scale, period, env_t, env, wall_time, reference_time) -> MethodError:
    n, amp, rms, terr = swing_errors(ref, other, initial, period, scale)
    env_max, env_rms = envelope_errors(ref, initial, env_t, env, scale)
    return MethodError(key, label, n, amp, rms, terr, env_max, env_rms, wall_time,
                       reference_time / max(wall_time, 1e-12))
