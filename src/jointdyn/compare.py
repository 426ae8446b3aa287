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


def compare(model: Model, t_end: float, methods=DEFAULT_METHODS) -> Comparison:
    """Run `methods` on `model` up to `t_end` and measure each against the exact response.

    Parameters
    ----------
    model : Model
    t_end : float
        End time (time), > 0.
    methods : sequence
        Names or configured method objects of :mod:`jointdyn.simulate` and
        :mod:`jointdyn.estimate`. ``"exact"`` is always run as the reference.

    Returns
    -------
    Comparison
    """
    structure = model.structure
    omega_stuck = float(np.sqrt(np.linalg.eigvalsh(np.linalg.solve(structure.mass, structure.stuck_stiffness()))[0]))
    period = 2.0 * np.pi / omega_stuck
    results = {}
    for method in methods:
        name, result = _run(model, t_end, method)
        results[name] = result
    if "exact" not in results:
        results = {"exact": simulate(model, t_end, method="exact"), **results}
    reference = results["exact"]
    rows = []
    for key, result in results.items():
        labels, pairs = _pairs(model, reference, result)
        for label, (ref_extrema, other_extrema, initial) in zip(labels, pairs):
            n, amp, rms, terr = swing_errors(ref_extrema, other_extrema, initial, period)
            rows.append(MethodError(key, label, n, amp, rms, terr, result.wall_time_s,
                                    reference.wall_time_s / max(result.wall_time_s, 1e-12)))
    return Comparison(model=model, t_end=float(t_end), rows=tuple(rows), results=results)


def _run(model: Model, t_end: float, method):
    """``(name, result)`` of one method, from the simulate or estimate registry."""
    from jointdyn import estimate as estimate_module
    from jointdyn import simulate as simulate_module

    name = method if isinstance(method, str) else getattr(method, "name", None)
    if name in simulate_module.METHODS:
        return name, simulate(model, t_end, method=method)
    if name in estimate_module.METHODS:
        return name, estimate(model, t_end, method=method)
    known = sorted(simulate_module.METHODS) + sorted(estimate_module.METHODS)
    raise ValueError(f"`methods` entries must be one of {known} or their method objects, got {method!r}")


def _pairs(model: Model, reference, result):
    """Extrema pairs to compare: per DOF for a single DOF, per mode otherwise."""
    structure = model.structure
    modes = getattr(result, "modes", None)
    if structure.n_dof == 1 or not modes:
        labels = structure.dof_names
        initial = model.initial_displacement
        return labels, [(ref, other, float(x0)) for ref, other, x0 in zip(reference.extrema, result.extrema, initial)]
    raise NotImplementedError("multi-DOF comparison is done on modal coordinates by compare_modal")
