"""
Single DOF: exact free decay against Half-Cycle and Amplitude Averaging
=======================================================================

The system of the paper's Fig. 1: a mass on a spring ``k`` and a damper
``c`` to ground, and a friction joint (a Jenkins element: spring ``k_d`` in
series with a Coulomb slider that slips at ``mu N``) in parallel. With the
paper's scaling of Fig. 2, ``m = k + k_d = mu N / k_d = 1`` and ``c = 0.02``,
so the stuck natural frequency is 1 rad/s, the slip amplitude
``x_crit = mu N / k_d`` is 1, and the only parameter left is the share of the
joint in the stiffness, ``eps = k_d / (k + k_d)``. Every case is released
from ``B0 = 5`` (``B0* = B0 / x_crit = 5``).

:func:`jointdyn.compare` runs every method on one model and measures it
against the exact event-driven integration.
"""

# %%
# Four joint shares, the four panels of Fig. 2
# --------------------------------------------
import matplotlib.pyplot as plt
import numpy as np

import jointdyn
from jointdyn import decay, examples

t_end = 60.0
times = np.linspace(0.0, t_end, 3001)
fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True, layout="constrained")
comparisons = {}
for ax, eps in zip(axes.ravel(), examples.FIGURE_2_EPS):
    model = examples.single_dof(eps)                    # B0 = 5, x_crit = 1
    comparison = jointdyn.compare(model, t_end, methods=("exact", "half-cycle", "amplitude-averaging"))
    comparisons[eps] = comparison
    history = jointdyn.simulate(model, t_end, output_times=times)
    history.plot(ax=ax)
    comparison.results["amplitude-averaging"].plot(ax=ax)
    comparison.results["half-cycle"].plot(ax=ax)
    ax.set_title(f"eps = {eps:g}")
    ax.set_ylabel("x / x_crit")
axes[0, 0].legend(fontsize=7, loc="upper right")
for ax in axes[0]:
    ax.set_xlabel("")
fig.suptitle("Free decay from B0* = 5: exact (line), Half-Cycle and Amplitude Averaging")
plt.show()

# %%
# How far off are the estimates?
# ------------------------------
# The errors are on swing amplitudes (half peak-to-peak, so that a shifted
# rest position is not counted), relative to ``B0``, over the swings both
# methods have up to ``t_end``.
print(f"{'eps':>5} {'method':<22}{'swings':>7}{'max amp err':>13}{'rest position':>15}")
for eps, comparison in comparisons.items():
    exact = comparison.results["exact"]
    rest = "none" if exact.rest_position is None else f"{exact.rest_position[0]:.3f}"
    for row in comparison.rows[1:]:
        print(f"{eps:>5g} {row.method:<22}{row.n_compared:>7d}{row.amplitude_error:>13.3f}{rest:>15}")

# %%
# Both estimates are close for the weakly nonlinear joint (``eps = 0.1``:
# amplitude errors of about 2 % and 3 % of ``B0``) and drift apart from the
# exact response as the joint takes a larger share of the stiffness (30 % and
# 39 % of ``B0`` at ``eps = 0.9``), as the paper reports. The Half-Cycle
# method errs on the conservative side in all four cases: every predicted
# swing is larger than the exact one. So does AA for ``eps >= 0.5``; at
# ``eps = 0.1`` some of its swings fall below the exact ones by up to about
# 1 % of ``B0``. For ``eps >= 0.5`` the slider ends away from zero, so the
# exact response oscillates about a shifted rest position (dotted line;
# 2.6 ``x_crit`` at ``eps = 0.9``), which neither estimate represents; the
# swing amplitudes are compared about it.
hc_errors = [c.rows[1].amplitude_error for c in comparisons.values()]
aa_errors = [c.rows[2].amplitude_error for c in comparisons.values()]
assert hc_errors == sorted(hc_errors) and aa_errors == sorted(aa_errors)  # worse as eps grows
for comparison in comparisons.values():  # Half-Cycle: never below the exact swing
    _, exact_swings = decay.half_swings(comparison.results["exact"].extrema[0], 5.0)
    _, hc_swings = decay.half_swings(comparison.results["half-cycle"].extrema[0], 5.0)
    n = min(len(exact_swings), len(hc_swings))
    assert np.all(hc_swings[:n] >= exact_swings[:n])

# %%
# Decay envelopes
# ---------------
# The same comparison on a log scale, the way decay is read off a test:
# swing amplitude against time. Below ``x_crit`` the joint is stuck and
# only the viscous damper acts, so every curve turns into the slow linear
# decay there.
fig, ax = plt.subplots(figsize=(7, 4.5), layout="constrained")
for eps, comparison in comparisons.items():
    exact = comparison.results["exact"]
    mid, amplitude = decay.half_swings(exact.extrema[0], 5.0)
    line, = ax.semilogy(mid, amplitude, "o", ms=3, label=f"eps = {eps:g}, exact")
    aa = comparison.results["amplitude-averaging"]
    ax.semilogy(aa.envelope_time, aa.envelope[0], "-", color=line.get_color(), lw=1, label="AA envelope")
ax.axhline(1.0, color="0.5", ls=":", lw=0.8)
ax.set_xlabel("time")
ax.set_ylabel("swing amplitude / x_crit")
ax.legend(fontsize=7, ncol=2)
plt.show()
