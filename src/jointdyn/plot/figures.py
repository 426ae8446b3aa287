"""The figures of the paper and of the reproduction report."""

from __future__ import annotations

import io

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter, ScalarFormatter

from jointdyn import decay
from jointdyn.joints import jenkins
from jointdyn.plot.response import new_axes, plot_decay_estimate, plot_time_response


def figure_2_panel(ax, response, half_cycle, averaging, title: str, swing_map=None):
    """Exact response, Half-Cycle extrema and AA envelope (one panel of Fig. 2); swing-map extrema if given."""
    plot_time_response(response, ax=ax, label="exact", color="0.2")
    plot_decay_estimate(averaging, ax=ax, points=False, color="tab:red")
    plot_decay_estimate(half_cycle, ax=ax, envelope=False, color="tab:blue")
    if swing_map is not None:
        extrema = swing_map.extrema[0]
        ax.plot(extrema.times, extrema.values, "x", ms=4, color="tab:green", label="swing-map extrema")
    ax.set_title(title, fontsize=10)
    ax.set_ylabel("x / x_crit")
    return ax


def figure_2(cases) -> Figure:
    """Fig. 2: a 2 x 2 grid of :func:`figure_2_panel`; `cases` is a list of (title, exact, hc, aa[, swing map])."""
    fig = Figure(figsize=(11.0, 7.5), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    for ax, case in zip(axes, cases):
        figure_2_panel(ax, *case[1:4], case[0], *case[4:5])
    axes[0].legend(fontsize=8, loc="upper right")
    fig.suptitle("Free decay: exact (line), Half-Cycle extrema (circles), Amplitude Averaging envelope (red)"
                 + (", swing map (crosses)" if any(len(case) > 4 for case in cases) else ""))
    return fig


def figure_3(points: dict) -> Figure:
    """Fig. 3: ``k_e*``, ``c_e*``, ``kbar_e*``, ``cbar_e*`` against ``B0*``, with labelled points.

    `points` maps a label (``"A"``...) to a ``B0*`` value on the ``cbar_e*`` curve,
    ``"D"`` to the instantaneous optimum on ``c_e*``.
    """
    b = np.linspace(1.0, 10.0, 2000)
    fig = Figure(figsize=(7.5, 5.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(b, jenkins.stiffness_star(b), "--", color="tab:blue", label="k_e* (instantaneous)")
    ax.plot(b, jenkins.average_stiffness_star(b), "-", color="tab:blue", label="kbar_e* (averaged)")
    ax.plot(b, jenkins.damping_star(b), "--", color="tab:red", label="c_e* (instantaneous)")
    ax.plot(b, jenkins.average_damping_star(b), "-", color="tab:red", label="cbar_e* (averaged)")
    for label, value in points.items():
        curve = jenkins.damping_star if label == "D" else jenkins.average_damping_star
        y = float(curve(value))
        ax.plot([value], [y], "ko", ms=4)
        ax.annotate(f"{label} ({value:.3g}, {y:.4f})", (value, y), textcoords="offset points", xytext=(4, 6),
                    fontsize=8)
    ax.set_xlabel("B0* = B0 k_d / (mu N)")
    ax.set_ylabel("nondimensional stiffness and damping")
    ax.set_ylim(0.0, 1.05)
    ax.legend(fontsize=8)
    ax.set_title("Instantaneous and averaged joint stiffness and damping (Jenkins joint)")
    return fig


def figure_4(responses: dict, verification=None) -> Figure:
    """Fig. 4: decay envelopes (swing amplitude vs time) of systems differing in normal load.

    `responses` maps a label to ``(TimeResponse, B0, x_crit)``; `verification`
    (optional) adds a panel with the exact-measured and AA-predicted criterion
    against ``B0*``.
    """
    ncols = 2 if verification is not None else 1
    fig = Figure(figsize=(6.0 * ncols, 4.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, ncols))
    ax = axes[0]
    for label, (response, x0, x_crit) in responses.items():
        mid, amp = decay.half_swings(response.extrema[0], x0)
        line, = ax.plot(np.concatenate([[0.0], mid]), np.concatenate([[abs(x0)], amp]), "-o", ms=2.5, lw=1.0,
                        label=label)
        ax.axhline(x_crit, color=line.get_color(), lw=0.6, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("time")
    ax.set_ylabel("swing amplitude (half peak-to-peak)")
    ax.set_title("Exact decay envelopes (dotted: x_crit of each)", fontsize=10)
    ax.legend(fontsize=8)
    if verification is not None:
        plot_verification(verification, ax=axes[1])
    return fig


def plot_verification(verification, ax=None):
    """Criterion from AA (line) and measured on exact responses (points) against ``B0*``."""
    ax = new_axes(ax)
    order = np.argsort(verification.b0_star)
    ax.plot(verification.b0_star[order], verification.predicted[order], "-", color="tab:red",
            label="AA prediction")
    ax.plot(verification.b0_star[order], verification.measured[order], "o", ms=3.5, color="0.2",
            label="measured on exact response")
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks([t for t in (1, 1.5, 2, 3, 5, 10, 20, 50, 100)
                   if verification.b0_star.min() <= t <= verification.b0_star.max()])
    ax.set_xlabel("B0* of the tuned joint")
    ax.set_ylabel(verification.criterion)
    ax.set_title(f"Slip-force sweep, criterion '{verification.criterion}'", fontsize=10)
    ax.legend(fontsize=8)
    return ax


def plot_comparison(comparison, ax=None, row: int = 0):
    """Swing amplitudes of every method in a comparison, on a log axis."""
    ax = new_axes(ax)
    x0 = float(comparison.model.initial_displacement[row])
    for name, result in comparison.results.items():
        mid, amp = decay.half_swings(result.extrema[row], x0)
        ax.semilogy(mid, amp, "-" if name in ("exact", "rk4") else "o", ms=3, lw=1.0, label=name)
    ax.set_xlabel("time")
    ax.set_ylabel("swing amplitude (half peak-to-peak)")
    ax.legend(fontsize=8)
    ax.set_title(comparison.model.name or "comparison", fontsize=10)
    return ax


def save(fig: Figure, path) -> None:
    """Save `fig` as PNG at 130 dpi."""
    fig.savefig(path, dpi=130)


def png_bytes(fig: Figure) -> bytes:
    """`fig` as PNG at 130 dpi, in memory (so that it can be written with the command's other outputs)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=130)
    return buffer.getvalue()


def figure_modal(title: str, time, exact_modal, estimates: dict, reference: str = "exact") -> Figure:
    """Figs. 6-7: exact modal responses (projected on the converged modes) against modal estimate envelopes.

    Parameters
    ----------
    title : str
    time : ndarray, shape (n_times,)
    exact_modal : dict
        Estimate label -> exact modal history, shape (n_modes, n_times), projected
        on that estimate's modes.
    estimates : dict
        Label (e.g. ``"appendix"``) -> modal DecayEstimate (AA, or the swing
        map, whose envelope is drawn about its rest position).
    reference : str
        The reference integrator's name, for the legend.
    """
    first = next(iter(estimates.values()))
    n_modes = len(first.labels)
    fig = Figure(figsize=(11.0, 3.6 * n_modes), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n_modes, 1))
    colors = ("tab:red", "tab:blue", "tab:green")
    for i, ax in enumerate(axes):
        for (label, history), color in zip(exact_modal.items(), ("0.2", "0.6", "0.4")):
            ax.plot(time, history[i], lw=0.9, color=color, label=f"{reference}, projected on {label} modes")
        for (label, est), color in zip(estimates.items(), colors):
            env = est.envelope[i]
            rest = getattr(est, "row_rest", ())
            centre = rest[i] if rest else 0.0
            name = "modal AA" if est.method == "amplitude-averaging" else est.method
            ax.plot(est.envelope_time, centre + env, color=color, lw=1.3, label=f"{name} envelope ({label})")
            ax.plot(est.envelope_time, centre - env, color=color, lw=1.3)
        ax.set_title(f"{first.labels[i]}", fontsize=10)
        ax.set_xlabel("time")
        ax.set_ylabel("modal displacement y")
    axes[0].legend(fontsize=8, loc="upper right")
    fig.suptitle(title)
    return fig


def figure_8(cases: dict) -> Figure:
    """Fig. 8: exact modal decay envelopes scaled by the initial modal displacement.

    `cases` maps a mode label to ``{system label: (Extrema, y0, AA DecayEstimate row envelope (t, env))}``.
    """
    fig = Figure(figsize=(6.0 * len(cases), 4.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(cases)))
    for ax, (mode_label, systems) in zip(axes, cases.items()):
        for system, (extrema, y0, (t_env, env)) in systems.items():
            mid, amp = decay.half_swings(extrema, y0)
            line, = ax.plot(np.concatenate([[0.0], mid]), np.concatenate([[1.0], amp / abs(y0)]), "o-", ms=2.5,
                            lw=0.8, label=f"{system}: exact")
            ax.plot(t_env, env / abs(y0), "--", color=line.get_color(), lw=1.0, label=f"{system}: modal AA")
        ax.set_yscale("log")
        ax.set_xlabel("time")
        ax.set_ylabel("swing amplitude / |y0|")
        ax.set_title(mode_label, fontsize=10)
        ax.legend(fontsize=8)
    fig.suptitle("Scaled modal decay envelopes: non-optimised against optimised normal load")
    return fig


def figure_truss_modes(truss, frequencies, shapes, n_show: int = 4) -> Figure:
    """Side views (x-y plane) of the lowest stuck mode shapes of a truss."""
    fig = Figure(figsize=(11.0, 2.2 * n_show), layout="constrained")
    axes = np.atleast_1d(fig.subplots(n_show, 1))
    positions = truss.node_positions
    span = float(np.ptp(positions[:, 0]))
    for ax, k in zip(axes, range(n_show)):
        shape = shapes[:, k]
        moved = positions.copy()
        for node, dofs in enumerate(truss.node_dofs):
            for axis, dof in enumerate(dofs):
                if dof >= 0:
                    moved[node, axis] += 0.1 * span * shape[dof] / np.max(np.abs(shape))
        for member in truss.members:
            a, b = member.nodes
            ax.plot(positions[[a, b], 0], positions[[a, b], 1], color="0.85", lw=0.6)
            ax.plot(moved[[a, b], 0], moved[[a, b], 1], color="tab:red" if member.joint else "0.3",
                    lw=1.0 if member.joint else 0.6)
        ax.set_aspect("equal")
        ax.set_title(f"stuck mode {k + 1}: {frequencies[k]:.3f} Hz (red: jointed members)", fontsize=9)
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    return fig


def figure_scaling(data: dict) -> Figure:
    """Time per simulated period and peak memory against DOF count (log-log)."""
    fig = Figure(figsize=(11.0, 4.2), layout="constrained")
    left, right = fig.subplots(1, 2)
    for family, points in data.items():
        n = [p[0] for p in points]
        left.loglog(n, [p[2] for p in points], "o-", label=family)
        right.loglog(n, [p[3] / 2**20 for p in points], "o-", label=family)
    left.set_xlabel("DOF")
    left.set_ylabel("wall time per simulated first-mode period [s]")
    right.set_xlabel("DOF")
    right.set_ylabel("peak memory (tracemalloc) [MiB]")
    for ax in (left, right):
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Scalable reference integrator (stuck-modal)")
    return fig
