"""
Two DOF: the modal method and the normal load of one mode
=========================================================

The paper's two-DOF system (Figs. 5-8): two unit masses on springs
``k1 = k3 = 1`` and ``k2 = 2``, dampers ``c = 0.01`` to ground, and one
Jenkins joint between the masses (``k_d = 0.25``, ``mu N = 0.1``). The
paper does not print its release; ``x0 = (0, 4)`` puts both modes into
slip, with amplitudes of the scale of its Figs. 6-7.

A multi-DOF structure is split into linearised modes: each mode is a
single-DOF system with its own friction element (the joint's
participation ``phi_i = b . u_i`` in that mode), and the Amplitude
Averaging decay of each is combined. The mode shapes come from an
iteration, in one of two variants (:doc:`/theory`):

- ``"appendix"``, the paper's Appendix: it keeps the mode shapes of the
  structure *without* the joint and only shifts the frequencies;
- ``"physical"`` (default): the averaged joint stiffness goes back between
  the masses, so the shapes move with the amplitude.
"""

# %%
# The linearised modes of both variants
# -------------------------------------
import matplotlib.pyplot as plt
import numpy as np

import jointdyn
from jointdyn import decay, examples
from jointdyn.estimate import AmplitudeAveraging

t_end = 150.0
model = examples.two_dof(slip_force=0.1, initial_displacement=(0.0, 4.0))
estimates = {variant: jointdyn.estimate(model, t_end, method=AmplitudeAveraging(variant=variant))
             for variant in ("appendix", "physical")}
print(f"{'variant':<10}{'mode':<8}{'omega':>8}{'zeta':>9}{'viscous':>9}{'y0':>8}{'B0*':>8}{'passes':>8}  shape")
for variant, est in estimates.items():
    for mode in est.modes:
        print(f"{variant:<10}{mode.label:<8}{mode.omega:>8.4f}{mode.zeta:>9.5f}{mode.viscous_zeta:>9.5f}"
              f"{mode.modal_initial_displacement:>8.3f}{mode.b0_star['J1']:>8.3f}{mode.iterations:>8d}  "
              f"{np.round(mode.shape, 4)}")

# %%
# Both modes slip at release (``B0* > 1``): mode 1 barely (1.7), mode 2
# far past its slip amplitude (11.7). With the friction, mode 2's damping
# ratio is 5.5 times its viscous one (0.0144 against 0.0026), mode 1's 1.4
# times (0.0061 against 0.0042).
# The appendix variant converges in two passes with the shapes of the
# joint-free structure, ``(0.851, 0.526)``; the physical variant turns them
# slightly, to ``(0.846, 0.534)``.
#
# Exact response in modal coordinates (Fig. 6)
# ---------------------------------------------
# The exact response is projected on the converged modes,
# ``y_i = u_i^T M x``, and compared with each mode's predicted envelope.
times = np.linspace(0.0, t_end, 4001)
exact = jointdyn.simulate(model, t_end, output_times=times)
shapes = np.column_stack([mode.shape for mode in estimates["physical"].modes])
modal = shapes.T @ model.structure.mass @ exact.displacement

fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, layout="constrained")
for i, ax in enumerate(axes):
    ax.plot(times, modal[i], color="0.3", lw=0.7, label="exact, projected on the physical modes")
    for (variant, est), color in zip(estimates.items(), ("tab:blue", "tab:red")):
        ax.plot(est.envelope_time, est.envelope[i], color=color, lw=1.3, label=f"AA envelope ({variant})")
        ax.plot(est.envelope_time, -est.envelope[i], color=color, lw=1.3)
    ax.set_ylabel(f"y{i + 1}")
    ax.set_title(f"mode {i + 1}", fontsize=10)
axes[0].legend(fontsize=8, loc="upper right")
axes[-1].set_xlabel("time")
plt.show()

# %%
# How close, per mode, with :func:`jointdyn.compare` (errors relative to the
# mass norm of ``x0``, the exact response projected on each estimate's own
# modes):
comparison = jointdyn.compare(model, t_end, methods=(
    "exact", "half-cycle", AmplitudeAveraging(variant="appendix"), AmplitudeAveraging(variant="physical")))
for row in comparison.rows:
    if row.method != "exact":
        print(f"{row.method:<32}{row.label:<8} max envelope error {row.envelope_error:.3f}"
              f"  rms {row.envelope_rms:.3f}")

# %%
# All estimates are within 9 % of ``||x0||`` of the exact modal envelopes.
# The physical variant is the closer AA on mode 1, the appendix variant on
# mode 2; neither is uniformly better, and the Half-Cycle steps, which
# follow the amplitude swing by swing, are the closest on mode 2 here.

# %%
# Choosing the normal load for mode 2 (Figs. 7-8)
# ------------------------------------------------
# :func:`jointdyn.optimize` moves the slip force and redoes the modal
# linearisation at every trial, because the modes, their releases and the
# joint's ``B0*`` in each mode all move with it.
optimum_2 = jointdyn.optimize(model, "J1", "friction-damping-ratio", mode=2)
print(optimum_2.summary())

# %%
# The optimum for mode 2 is ``mu N = 0.348``, close to the paper's 0.35
# (Fig. 7). It raises mode 2's predicted friction damping ratio from 0.012
# to 0.017, and the joint's ``B0*`` in mode 1 falls below 1: the
# linearisation leaves mode 1 only its viscous damping. Damping one mode
# optimally detunes the other. The exact responses at the two loads, mode
# by mode, scaled by each mode's release:
fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), layout="constrained")
left, sticks = {}, {}  # scaled exact swing amplitudes at t = 30 and 60; when the joint sticks for good
for label, slip_force in (("mu N = 0.1", 0.1), (f"mu N = {optimum_2.slip_forces[0]:.3f} (mode-2 optimum)",
                                                 float(optimum_2.slip_forces[0]))):
    case = examples.two_dof(slip_force, (0.0, 4.0))
    est = jointdyn.estimate(case, t_end)
    response = jointdyn.simulate(case, t_end, modes=np.column_stack([m.shape for m in est.modes]),
                                 extrema_dofs=[])
    for i, ax in enumerate(axes):
        y0 = est.modes[i].modal_initial_displacement
        mid, amplitude = decay.half_swings(response.modal_extrema[i], y0)
        line, = ax.semilogy(np.r_[0.0, mid], np.r_[1.0, amplitude / abs(y0)], "o-", ms=2, lw=0.8,
                            label=f"{label}: exact")
        ax.semilogy(est.envelope_time, est.envelope[i] / abs(y0), "--", color=line.get_color(), lw=1,
                    label=f"{label}: modal AA")
        left[slip_force, i] = np.interp([30.0, 60.0], mid, amplitude) / abs(y0)
    sticks[slip_force] = response.events[-1].time
for i, ax in enumerate(axes):
    ax.set_title(f"mode {i + 1}", fontsize=10)
    ax.set_xlabel("time")
    ax.set_ylabel("swing amplitude / |y0|")
axes[1].legend(fontsize=7)
plt.show()
for (slip_force, i), value in sorted(left.items(), key=lambda item: item[0][1]):
    print(f"mode {i + 1}, mu N = {slip_force:.3f}: exact swing amplitude / |y0| at t = 30: {value[0]:.3f},"
          f" at t = 60: {value[1]:.3f}; the joint sticks for good at t = {sticks[slip_force]:.0f}")

# %%
# The tuned joint takes mode 2 down much faster at first (0.31 of its
# release left at ``t = 30`` against 0.53), but it also sticks for good
# earlier and at a higher amplitude, so by ``t = 60`` the original load has
# caught up. As in the single-DOF example, the averaged damping while the
# joint slips is not the vibration left after a given time.
#
# Mode 1 shows the limit of the modal method: the linearisation says that
# the tuned joint no longer slips in mode 1 (``B0* = 0.46``), yet the
# exact mode 1 decays a little *faster* early on than at the original load.
# The joint is stretched by both modes together and keeps slipping while
# mode 2 is large; the modal method gives each mode its own friction
# element and misses that interaction.
tuned = float(optimum_2.slip_forces[0])
assert left[tuned, 1][0] < left[0.1, 1][0] and left[tuned, 1][1] > left[0.1, 1][1]
assert sticks[tuned] < sticks[0.1]
assert left[tuned, 0][0] < left[0.1, 0][0]
