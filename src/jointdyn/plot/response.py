"""Time responses and decay estimates on one axes."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def new_axes(ax=None, size=(7.0, 4.0)):
    """`ax`, or the axes of a new Figure of `size` inches."""
    if ax is not None:
        return ax
    return Figure(figsize=size, layout="constrained").add_subplot()


def plot_time_response(response, ax=None, dof: int = 0, label: str | None = None, **style):
    """Displacement history (if stored) and extrema (if tracked) of DOF `dof`."""
    ax = new_axes(ax)
    name = label or f"{response.method}"
    extrema = response.extrema[dof]
    if response.displacement is None and extrema is None:
        raise ValueError(f"DOF {dof} has neither a time history nor tracked extrema to plot")
    if response.displacement is not None:
        ax.plot(response.time, response.displacement[dof], lw=1.0, label=name, **style)
    if extrema is not None:
        ax.plot(extrema.times, extrema.values, ".", ms=3, color=ax.lines[-1].get_color() if ax.lines else None,
                label=None if response.displacement is not None else name)
    if response.rest_position is not None:
        ax.axhline(response.rest_position[dof], color="0.5", lw=0.6, ls=":")
    ax.set_xlabel("time")
    ax.set_ylabel(f"displacement {response.dof_names[dof]}")
    return ax


def plot_decay_estimate(estimate, ax=None, row: int = 0, center: float = 0.0, envelope: bool = True,
                        points: bool = True, **style):
    """Predicted extrema (points) and +/- envelope (lines) of row `row`."""
    ax = new_axes(ax)
    if envelope:
        env = estimate.envelope[row]
        line, = ax.plot(estimate.envelope_time, center + env, lw=1.2, **style)
        ax.plot(estimate.envelope_time, center - env, lw=1.2, color=line.get_color())
        line.set_label(f"{estimate.method} envelope")
    if points:
        extrema = estimate.extrema[row]
        ax.plot(extrema.times, extrema.values, "o", ms=3.5, mfc="none", label=f"{estimate.method} extrema")
    ax.set_xlabel("time")
    ax.set_ylabel(estimate.labels[row])
    return ax


def amplitude_decay(ax, times, amplitudes, **style):
    """Swing amplitudes against time on a log axis."""
    ax.semilogy(times, amplitudes, **style)
    ax.set_xlabel("time")
    ax.set_ylabel("swing amplitude (half peak-to-peak)")
    return ax


__all__ = ["new_axes", "plot_time_response", "plot_decay_estimate", "amplitude_decay", "np"]
