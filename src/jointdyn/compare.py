"""Every method against the exact reference on one model.

Error measure (for each method, against ``simulate(model, method="exact")``):
the swing amplitudes ``a_k`` (half peak-to-peak, :mod:`jointdyn.decay`) of
the first ``n`` swings both responses have up to ``t_end``,

- ``amplitude_error = max_k |a_k - a_k,exact| / |B0|`` (and its RMS),
- ``time_error = max_k |t_k - t_k,exact| / T`` with ``T`` the stuck period
  ``2 pi / omega_stuck``, ``t_k`` the time of the k-th extremum.

For multi-DOF models the same is done per mode on the modal coordinates
(projections of the exact response on the estimate's modes).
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
    """Accuracy and cost of one method on one model.

    Attributes
    ----------
    method : str
    label : str
        DOF or mode compared.
    n_compared : int
        Number of swings compared.
    amplitude_error, amplitude_rms : float
        Max and RMS of ``|a_k - a_k,exact| / |B0|`` (-).
    time_error : float
        Max ``|t_k - t_k,exact| / T_stuck`` (-).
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
        head = f"{'method':<22}{'label':<10}{'swings':>7}{'max amp err':>13}{'rms amp err':>13}{'max t err':>11}{'wall [s]':>11}{'speed-up':>10}"
        lines = [head, "-" * len(head)]
        for row in self.rows:
            lines.append(
                f"{row.method:<22}{row.label:<10}{row.n_compared:>7d}{row.amplitude_error:>13.3e}"
                f"{row.amplitude_rms:>13.3e}{row.time_error:>11.3e}{row.wall_time_s:>11.3e}{row.speedup:>10.1f}"
            )
        return "\n".join(lines)

    def plot(self, ax=None, row: int = 0):
        from jointdyn.plot import figures

        return figures.plot_comparison(self, ax=ax, row=row)


def swing_errors(reference: Extrema, other: Extrema, initial: float, period: float):
    """``(n, max amplitude error, rms amplitude error, max time error)``, see module doc."""
    n = min(len(reference), len(other))
    if n == 0 or initial == 0.0:
        return 0, 0.0, 0.0, 0.0
    _, a_ref = decay.half_swings(reference, initial)
    _, a_other = decay.half_swings(other, initial)
    amplitude = np.abs(a_other[:n] - a_ref[:n]) / abs(initial)
    timing = np.abs(other.times[:n] - reference.times[:n]) / period
    return n, float(amplitude.max()), float(np.sqrt(np.mean(amplitude**2))), float(timing.max())


def default_methods(model: Model) -> tuple:
    """Exact, RK4, Half-Cycle and AA for a single DOF; exact, RK4 and both modal AA variants otherwise."""
    if model.structure.n_dof == 1:
        return DEFAULT_METHODS
    from jointdyn.estimate.modal import ModalAmplitudeAveraging

    return ("exact", "rk4", ModalAmplitudeAveraging(variant="appendix"), ModalAmplitudeAveraging(variant="physical"))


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
        Time integrators are compared per DOF; modal estimates per mode, on
        the exact response projected on that estimate's own modes.
    """
    from jointdyn import estimate as estimate_module
    from jointdyn import simulate as simulate_module

    methods = default_methods(model) if methods is None else tuple(methods)
    structure = model.structure
    omega_stuck = float(np.sqrt(np.linalg.eigvalsh(np.linalg.solve(structure.mass, structure.stuck_stiffness())).real.min()))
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
    bases = [result.modes for result in estimates.values() if result.modes]
    shapes = np.column_stack([mode.shape for modes in bases for mode in modes]) if bases else None
    results = {}
    if "exact" not in [method_key(m) for m in integrators]:
        integrators.insert(0, "exact")
    for method in integrators:
        results[method_key(method)] = simulate(model, t_end, method=method, modes=shapes)
    reference = results["exact"]
    rows = []
    for key, result in results.items():
        for label, ref, other, x0 in zip(structure.dof_names, reference.extrema, result.extrema,
                                         model.initial_displacement):
            rows.append(_row(key, label, ref, other, float(x0), period, result.wall_time_s, reference.wall_time_s))
    offset = 0
    for key, result in estimates.items():
        if result.modes:
            for mode, other in zip(result.modes, result.extrema):
                ref = reference.modal_extrema[offset]
                offset += 1
                rows.append(_row(key, mode.label, ref, other, float(mode.modal_initial_displacement),
                                 2.0 * np.pi / mode.stuck.omega, result.wall_time_s, reference.wall_time_s))
        else:
            for label, ref, other, x0 in zip(structure.dof_names, reference.extrema, result.extrema,
                                             model.initial_displacement):
                rows.append(_row(key, label, ref, other, float(x0), period, result.wall_time_s, reference.wall_time_s))
    results.update(estimates)
    return Comparison(model=model, t_end=float(t_end), rows=tuple(rows), results=results)


def _row(key, label, ref, other, initial, period, wall_time, reference_time) -> MethodError:
    n, amp, rms, terr = swing_errors(ref, other, initial, period)
    return MethodError(key, label, n, amp, rms, terr, wall_time, reference_time / max(wall_time, 1e-12))
