"""A design sweep: damping ratio of one mode against slip force, AA prediction and measurement."""

from __future__ import annotations

import numpy as np
from matplotlib.ticker import LogLocator, NullFormatter, ScalarFormatter

from jointdyn.plot.response import new_axes

QUANTITIES = {"zeta_friction": "friction damping ratio", "zeta": "damping ratio"}


def plot_sweep(table, ax=None, mode: int | None = None, quantity: str = "zeta_friction"):
    """Predicted (lines) and measured (markers) damping ratio of `mode`, one colour per release.

    The x axis is the slip force of the swept joint (force), or the common
    slip-force (normal-load) factor when several joints are swept together;
    log scale. Empty measured cells (see the table's ``error`` column) are
    left out.

    Parameters
    ----------
    table : SweepTable
    ax : Axes or None
    mode : int or None
        One of ``table.modes`` (1 = lowest); None for the first.
    quantity : {"zeta_friction", "zeta"}
        Friction share or total damping ratio.

    Returns
    -------
    Axes
    """
    if quantity not in QUANTITIES:
        raise ValueError(f"`quantity` must be one of {sorted(QUANTITIES)}, got {quantity!r}")
    if mode is None:
        mode = table.modes[0]
    if mode not in table.modes:
        raise ValueError(f"`mode` must be one of the tabulated modes {list(table.modes)}, got {mode!r}")
    if not table.rows:
        raise ValueError("the sweep table has no rows to plot")
    label = table.mode_labels[table.modes.index(mode)]
    ax = new_axes(ax)
    if len(table.joints) == 1:
        x = table.column(f"slip_force.{table.joints[0]}")
        ax.set_xlabel(f"slip force of {table.joints[0]}")
    else:
        x = table.column("slip_factor")
        ax.set_xlabel(f"slip-force (normal-load) factor of {', '.join(table.joints)}")
    predicted = table.column(f"{quantity}_predicted.{label}")
    measured = table.column(f"{quantity}_measured.{label}")
    release = table.column("point").astype(int) % table.n_amplitudes
    factors = table.column("amplitude_factor")
    colors = [f"C{i % 10}" for i in range(table.n_amplitudes)]
    for case in np.unique(release):
        rows = np.flatnonzero(release == case)
        rows = rows[np.argsort(x[rows])]
        factor = factors[rows[0]]
        name = f"release x {factor:g}" if np.isfinite(factor) else f"release {case + 1}"
        color = colors[case]
        ax.plot(x[rows], predicted[rows], "-", color=color, lw=1.2, label=f"AA, {name}")
        ax.plot(x[rows], measured[rows], "o", color=color, ms=4, mfc="none", label=f"{table.method}, {name}")
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    mode_name = f"mode {mode}" if label == f"mode{mode}" else f"{label} (single DOF)"
    ax.set_ylabel(f"{QUANTITIES[quantity]} of {mode_name}")
    ax.set_title("Sweep: AA prediction (lines) and measured on the response (markers)", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    return ax
