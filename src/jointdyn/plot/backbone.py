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
