"""What :func:`jointdyn.compare.compare` returns: every method's error against the exact reference."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from jointdyn.structure import Model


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
    t50, t20 : float or None
        The method's times to fall to 50% and 20% of the initial amplitude
        about its final rest position (time;
        :func:`jointdyn.decay.designer_measures`); None if not reached.
    t50_error, t20_error : float or None
        ``t / t_exact - 1`` (-); None where either is missing.
    t50_reference, t20_reference : float or None
        The reference's times (time).
    rest_offset : float
        The method's final rest position (of the DOF or mode) over ``scale`` (-);
        0 for a method that assumes none.
    rest_error : float
        ``|rest - rest_exact| / scale`` (-).
    first_swing, first_swing_error : float or None
        First half-swing amplitude over ``scale`` (-), and its difference from
        the exact one (absolute, over ``scale``).
    plateau, plateau_error : float or None
        Amplitude about the rest position at the first extremum after the
        lock-in, over ``scale`` (-), and its difference from the exact one;
        None for a method that predicts no lock-in.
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
    t50: float | None = None
    t20: float | None = None
    t50_error: float | None = None
    t20_error: float | None = None
    t50_reference: float | None = None
    t20_reference: float | None = None
    rest_offset: float = 0.0
    rest_error: float = 0.0
    first_swing: float | None = None
    first_swing_error: float | None = None
    plateau: float | None = None
    plateau_error: float | None = None

    def to_dict(self) -> dict:
        """The fields as a JSON-ready dict (None stays None)."""
        return {name: (value if value is None or isinstance(value, str) else int(value) if isinstance(value, int)
                       else float(value)) for name, value in self.__dict__.items()}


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
        """The rows as a fixed-width text table: errors, then the designer's measures against exact."""
        head = (f"{'method':<40}{'label':<8}{'swings':>7}{'max amp err':>13}{'max t err':>11}"
                f"{'max env err':>13}{'rms env err':>13}{'wall [s]':>11}{'speed-up':>10}"
                f"{'t50 err':>9}{'t20 err':>9}{'rest err':>10}{'1st err':>9}{'plat err':>10}")
        lines = [head, "-" * len(head)]
        for row in self.rows:
            lines.append(
                f"{row.method:<40}{row.label:<8}{row.n_compared:>7d}{row.amplitude_error:>13.3e}"
                f"{row.time_error:>11.3e}{row.envelope_error:>13.3e}{row.envelope_rms:>13.3e}"
                f"{row.wall_time_s:>11.3e}{row.speedup:>10.1f}{_percent(row.t50_error):>9}{_percent(row.t20_error):>9}"
                f"{row.rest_error:>10.3f}{_fixed(row.first_swing_error):>9}{_fixed(row.plateau_error):>10}"
            )
        return "\n".join(lines)

    def plot(self, ax=None, row: int = 0):
        """Row `row`'s method against the exact response. Returns the axes."""
        from jointdyn.plot import figures

        return figures.plot_comparison(self, ax=ax, row=row)

    def to_dict(self) -> dict:
        """JSON-ready: ``model`` (name), ``t_end``, ``rows`` (:meth:`MethodError.to_dict` each)."""
        return {"model": self.model.name, "t_end": float(self.t_end), "rows": [row.to_dict() for row in self.rows]}


def _percent(value) -> str:
    """``+12%`` for a relative error, ``-`` for None."""
    return "-" if value is None else f"{100.0 * value:+.0f}%"


def _fixed(value) -> str:
    return "-" if value is None else f"{value:.3f}"
