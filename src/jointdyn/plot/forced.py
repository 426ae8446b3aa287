"""Forced responses: first-harmonic amplitude against forcing frequency, stable solid and unstable dashed."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:gray")


def new_forced_axes(size=(8.0, 4.5)):
    """One axes: ``omega`` [rad/s] across, first-harmonic amplitude up."""
    fig = Figure(figsize=size, layout="constrained")
    ax = fig.add_subplot()
    ax.set_xlabel("forcing frequency omega [rad/s]")
    ax.set_ylabel("first-harmonic amplitude")
    return ax


def _runs(mask: np.ndarray):
    """``(start, stop)`` of the maximal runs of equal values of `mask` (stop exclusive, runs overlapping by one point)."""
    edges = np.flatnonzero(mask[1:] != mask[:-1]) + 1
    starts = np.r_[0, edges]
    stops = np.r_[edges, mask.size]
    return [(int(a), int(min(b + 1, mask.size))) for a, b in zip(starts, stops)]


def plot_forced(response, dof=None, ax=None, label: str | None = None, linestyle_unstable: str = "--",
                colors=_COLORS, linewidth: float = 1.4):
    """Every curve of `response` (one per force level) on `ax`; returns the axes.

    Stable stretches are drawn solid, unstable ones dashed, turning points
    marked with a cross; unknown stability is drawn solid. The legend names
    the method and each force level.

    Parameters
    ----------
    response : ForcedResponse
    dof : str, int or None
        The DOF shown (name or index); None: the first forced DOF.
    ax : matplotlib axes or None
    label : str or None
        Legend prefix (default: the method's label).
    """
    ax = new_forced_axes() if ax is None else ax
    index = response.default_dof() if dof is None else response.dof_index(dof)
    name = label or response.label
    for number, curve in enumerate(response.curves):
        color = colors[number % len(colors)]
        amplitude = curve.first_harmonic[index]
        stable = np.ones(len(curve), dtype=bool) if curve.stable is None else curve.stable
        text = f"{name}, {curve.force.label(response.dof_names)}"
        first = True
        for start, stop in _runs(stable):
            style = "-" if stable[start] else linestyle_unstable
            ax.plot(curve.omega[start:stop], amplitude[start:stop], linestyle=style, color=color, lw=linewidth,
                    label=text if first else None)
            first = False
        for point in curve.turning_points:
            i = point.index
            ax.plot([curve.omega[i]], [amplitude[i]], marker="x", color=color, ms=6, linestyle="none")
    if not any(curve.stable is None for curve in response.curves) and any(
            not curve.stable.all() for curve in response.curves):
        ax.plot([], [], color="0.4", linestyle=linestyle_unstable, label="unstable")
    ax.legend(fontsize=8)
    ax.set_ylabel(f"first-harmonic amplitude of {response.dof_names[index]}")
    return ax


def plot_forced_responses(responses, dof=None, title: str = "", ax=None):
    """Several responses (e.g. the balance and a synthesis) on one axes, a line style each; returns the axes."""
    ax = new_forced_axes() if ax is None else ax
    widths = (1.6, 1.0, 1.0, 1.0)
    for number, response in enumerate(responses):
        palette = _COLORS[number:] + _COLORS[:number] if len(response.curves) == 1 else _COLORS
        plot_forced(response, dof=dof, ax=ax, colors=palette, linewidth=widths[number % len(widths)],
                    linestyle_unstable="--" if number == 0 else ":")
    if title:
        ax.set_title(title, fontsize=10)
    return ax
