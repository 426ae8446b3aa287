"""
A deployable truss with 40 friction joints
==========================================

The built-in mast (:func:`jointdyn.truss.build_truss`, the same as
``examples/truss.toml``): 20 cubic bays of 0.5 m, four longerons, battens
and diagonals of aluminium tube, the root clamped; a Jenkins joint in
series with each longeron of the ten root bays (40 joints, 280 DOF). It is
released from a quasi-static transverse tip load of 60 N.

For a structure of this size the exact event-driven integrator decomposes
the system once per stick/slip pattern, and 40 joints make many patterns;
the ``"stuck-modal"`` integrator is the reference that scales (one
decomposition, exact in the stuck modes, sliders held within a step). Only
the modal coordinate of interest is tracked, which keeps the run short.
"""

# %%
# The structure and its stuck modes
# ---------------------------------
import matplotlib.pyplot as plt
import numpy as np

import jointdyn
from jointdyn import decay
from jointdyn.estimate import AmplitudeAveraging
from jointdyn.modes import stuck_modes
from jointdyn.truss import build_truss

truss = build_truss()
model = truss.model
structure = model.structure
values, shapes = stuck_modes(structure, 4)
frequencies = np.sqrt(values) / (2 * np.pi)
print(f"{structure.n_dof} DOF, {structure.n_joints} joints; {truss.n_slipped} joints have slipped at release "
      f"under the tip load {truss.tip_load} N")
print("stuck frequencies [Hz]:", np.round(frequencies, 3))

fig, axes = plt.subplots(2, 1, figsize=(10, 4.5), layout="constrained")
positions = truss.node_positions
for ax, k in zip(axes, (0, 2)):
    shape = shapes[:, k] / np.max(np.abs(shapes[:, k]))
    moved = positions.copy()
    for node, dofs in enumerate(truss.node_dofs):
        for axis, dof in enumerate(dofs):
            if dof >= 0:
                moved[node, axis] += 1.0 * shape[dof]
    for member in truss.members:
        a, b = member.nodes
        ax.plot(positions[[a, b], 0], positions[[a, b], 1], color="0.85", lw=0.5)
        ax.plot(moved[[a, b], 0], moved[[a, b], 1], color="tab:red" if member.joint else "0.3",
                lw=1.2 if member.joint else 0.6)
    ax.set_aspect("equal")
    ax.set_title(f"stuck mode {k + 1}: {frequencies[k]:.2f} Hz (red: members with a joint)", fontsize=9)
    ax.set_ylabel("y [m]")
axes[-1].set_xlabel("x [m]")
plt.show()

# %%
# The modes come in pairs (bending in y and in z have the same frequency),
# so the tip load in y excites one member of each pair. The first bending
# mode bends the root bays most, where the joints are.
#
# Modal Amplitude Averaging
# -------------------------
# The ten lowest modes are linearised together; both variants for
# comparison.
period = 1.0 / frequencies[0]
t_end = 12 * period
estimates = {variant: jointdyn.estimate(model, t_end, method=AmplitudeAveraging(variant=variant, n_modes=10))
             for variant in ("appendix", "physical")}
for variant, est in estimates.items():
    first = est.modes[0]
    print(f"{variant:<9} mode 1: {first.omega / (2 * np.pi):.4f} Hz, zeta {first.zeta:.4f} "
          f"(viscous {first.viscous_zeta:.4f}), y0 = {first.modal_initial_displacement:.4f}, "
          f"{first.iterations} passes, {est.wall_time_s:.2f} s")

# %%
# Reference transient
# -------------------
# The stuck-modal reference over 12 periods of the first mode, its response
# projected on the physical variant's first mode (``modes=``; no DOF
# extrema tracked), and the tip displacement sampled for a plot.
physical = estimates["physical"]
times = np.linspace(0.0, t_end, 2001)
reference = jointdyn.simulate(model, t_end, method="stuck-modal", output_times=times,
                              modes=physical.modes[0].shape[:, None], extrema_dofs=[])
print(f"reference: {reference.n_steps} steps, {reference.n_events} stick/slip events, "
      f"energy residual {reference.energy.relative_residual:.1e}, {reference.wall_time_s:.1f} s")
tip = truss.tip_displacement(reference.displacement)
y0 = physical.modes[0].modal_initial_displacement
mid, amplitude = decay.half_swings(reference.modal_extrema[0], y0)
fig, (top, bottom) = plt.subplots(2, 1, figsize=(10, 6.5), layout="constrained")
top.plot(times, 1e3 * tip[1], lw=0.8, color="0.2")
top.set_ylabel("tip y [mm]")
top.set_title("Tip displacement after release (stuck-modal reference)", fontsize=10)
bottom.semilogy(mid, amplitude / abs(y0), "o", ms=3, color="0.2", label="reference, mode 1")
for (variant, est), color in zip(estimates.items(), ("tab:blue", "tab:red")):
    bottom.semilogy(est.envelope_time, est.envelope[0] / abs(est.modes[0].modal_initial_displacement),
                    color=color, label=f"modal AA ({variant})")
bottom.set_ylabel("mode-1 swing amplitude / |y0|")
bottom.set_xlabel("time [s]")
bottom.legend(fontsize=8)
plt.show()

last_slip = reference.events[-1].time
print(f"tip: {1e3 * tip[1][0]:.1f} mm at release, {1e3 * tip[1].min():.1f} mm at the first swing back;"
      f" the joints stick for good at t = {last_slip:.2f} s")
t_late = 6.0
late_reference = float(np.interp(t_late, mid, amplitude)) / abs(y0)
late_aa = float(np.interp(t_late, physical.envelope_time, physical.envelope[0])) / abs(y0)
print(f"mode-1 amplitude / |y0| at t = {t_late:g} s: reference {late_reference:.3f}, physical AA {late_aa:.3f}")

# %%
# The first swing does almost all of the work. Most joints are slipping at
# release; the tip swings back to about half its release displacement and
# the joints stick for good after about one period (0.55 s). From then on
# the mast rings down on its member damping (``zeta = 0.002``) alone.
#
# The physical variant averages that into a damping ratio of 0.039 down to
# its handover amplitude, then hands over to the stuck decay. It hands over
# too low, so it underestimates the vibration left (by about 20 % at
# ``t = 6`` s). The reason is the handover amplitude: the slip limit of the
# joints, ``min_j x_crit,j / |phi_j|``, is computed with their
# participation ``phi_j`` in the averaged mode, in which the slipping joints
# are softer and stretch more per unit modal amplitude than in the stuck
# mode that the structure rings in once they stick:
_, stuck_shape = stuck_modes(structure, 1)
x_crit = np.array([joint.x_crit for joint in structure.joints])
for name, shape in (("averaged mode 1", physical.modes[0].shape), ("stuck mode 1", stuck_shape[:, 0])):
    phi = structure.connections @ shape
    print(f"slip limit in the {name}: {np.min(x_crit / np.abs(phi)) / abs(y0):.3f} of |y0|")

# %%
# The reference sticks near the stuck-mode limit. The appendix variant,
# with the mode shapes of the mast *without* its joints (the jointed
# longerons missing from the load path), puts mode 1 at 1.95 Hz, above even
# the stuck frequency of 1.82 Hz, and predicts a damping ratio of 0.15: on a
# structure whose joints sit in series with load-carrying members it is not
# usable.
assert last_slip < 1.5 * period and late_reference > late_aa
assert estimates["appendix"].modes[0].omega > 2 * np.pi * frequencies[0]
