"""Backbones: frequency and damping ratio against amplitude, several routes on one figure."""

from __future__ import annotations

from matplotlib.figure import Figure


def new_backbone_axes(size=(8.0, 6.0)):
    """Two stacked axes sharing a log amplitude axis: ``omega(a)`` above, ``zeta(a)`` below."""
    fig = Figure(figsize=size, layout="constrained")
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.set_xscale("log")
    top.set_ylabel("omega [rad/s]")
    bottom.set_ylabel("zeta [-]")
    bottom.set_xlabel("modal amplitude a (mass-normalised)")
    return top, bottom


def plot_backbone(backbone, axes=None, label: str | None = None, **style):
    """One backbone on `axes` (a pair from :func:`new_backbone_axes`, or new ones); returns the pair."""
    top, bottom = new_backbone_axes() if axes is None else axes
    name = label or backbone.label
    top.plot(backbone.amplitude, backbone.omega, label=name, **style)
    bottom.plot(backbone.amplitude, backbone.zeta, label=name, **style)
    return top, bottom


def plot_backbones(backbones, title: str = "", axes=None):
    """Every backbone of `backbones` on one figure (``omega`` and ``zeta`` panels); returns the pair of axes."""
    axes = new_backbone_axes() if axes is None else axes
    styles = ("-", "--", ":", "-.")
    for index, backbone in enumerate(backbones):
        plot_backbone(backbone, axes=axes, linestyle=styles[index % len(styles)], lw=1.4)
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title, fontsize=10)
    return axes


def figure_backbones(panels, title: str = "") -> Figure:
    """Several cases side by side: ``panels`` is a list of ``(title, [Backbone, ...])``; omega above, zeta below."""
    fig = Figure(figsize=(3.6 * len(panels) + 1.0, 6.0), layout="constrained")
    axes = fig.subplots(2, len(panels), sharex="col", squeeze=False)
    for column, (name, backbones) in enumerate(panels):
        pair = (axes[0, column], axes[1, column])
        pair[0].set_xscale("log")
        plot_backbones(backbones, title=name, axes=pair)
        pair[1].set_xlabel("modal amplitude a")
    axes[0, 0].set_ylabel("omega [rad/s]")
    axes[1, 0].set_ylabel("zeta [-]")
    if title:
        fig.suptitle(title)
    return fig


def figure_slow_flow(title: str, time, reference, estimates: dict, reference_label: str = "reference") -> Figure:
    """A modal (or DOF) history against predicted envelopes ``{label: (envelope_time, envelope)}``."""
    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(time, reference, lw=0.8, color="0.3", label=reference_label)
    colors = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for (label, (envelope_time, envelope)), color in zip(estimates.items(), colors):
        ax.plot(envelope_time, envelope, color=color, lw=1.3, label=label)
        ax.plot(envelope_time, -envelope, color=color, lw=1.3)
    ax.set_xlabel("time")
    ax.set_ylabel("modal coordinate")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title, fontsize=10)
    return fig
