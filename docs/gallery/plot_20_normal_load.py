"""
Single DOF: the normal load that damps best
===========================================

A friction joint damps nothing while it sticks and little when it slips
freely, so for a given release there is a best normal load in between. In
the paper's nondimensional form everything depends on one number,
``B0* = B0 k_d / (mu N)``: how far the release stretches the joint past its
slip amplitude. This example draws the curves of the paper's Fig. 3, checks
the optimum on exact time integration (Fig. 4), and shows that the answer
depends on which damping quantity is maximised.
"""

# %%
# Instantaneous and averaged joint stiffness and damping (Fig. 3)
# ----------------------------------------------------------------
# :mod:`jointdyn.joints.jenkins` has the closed forms: ``k_e*`` and ``c_e*``
# at one amplitude ``B*``, and their averages ``kbar_e*`` and ``cbar_e*``
# over the amplitudes the decay passes through, ``[1, B0*]`` (Eq. 27 as
# corrected; see :doc:`/theory`).
import matplotlib.pyplot as plt
import numpy as np
from scipy import optimize as scipy_optimize

import jointdyn
from jointdyn import decay, examples
from jointdyn.joints import jenkins

b_star = np.linspace(1.0, 10.0, 1000)
best = scipy_optimize.minimize_scalar(lambda b: -jenkins.average_damping_star(b), bounds=(1.01, 20.0),
                                      method="bounded", options={"xatol": 1e-10})
points = {"A": 1.6, "B": float(best.x), "C": 8.0}

fig, ax = plt.subplots(figsize=(7.5, 4.8), layout="constrained")
ax.plot(b_star, jenkins.stiffness_star(b_star), "--", color="tab:blue", label="k_e* (instantaneous)")
ax.plot(b_star, jenkins.average_stiffness_star(b_star), color="tab:blue", label="kbar_e* (averaged)")
ax.plot(b_star, jenkins.damping_star(b_star), "--", color="tab:red", label="c_e* (instantaneous)")
ax.plot(b_star, jenkins.average_damping_star(b_star), color="tab:red", label="cbar_e* (averaged)")
for label, value in points.items():
    y = float(jenkins.average_damping_star(value))
    ax.plot(value, y, "ko", ms=4)
    ax.annotate(f"{label}: B0* = {value:.3g}", (value, y), xytext=(4, 6), textcoords="offset points", fontsize=8)
ax.plot(2.0, jenkins.damping_star(2.0), "ks", ms=4)
ax.annotate("D: first-swing optimum", (2.0, float(jenkins.damping_star(2.0))), xytext=(4, 6),
            textcoords="offset points", fontsize=8)
ax.set_xlabel("B0* = B0 k_d / (mu N)")
ax.set_ylabel("nondimensional stiffness and damping")
ax.set_ylim(0.0, 1.05)
ax.legend(fontsize=8)
plt.show()
print(f"cbar_e* is largest at B0* = {best.x:.4f}: {-best.fun:.5f};"
      f" c_e* is largest at B* = 2: {jenkins.damping_star(2.0):.5f} = 1/(2 pi)")

# %%
# The averaged damping peaks at ``B0* = 3.1626``, point B. Point D, where
# the damping of the *first* swing is largest, is a tighter joint
# (``B0* = 2``) and damps less on average, because the amplitude soon falls
# to where that joint hardly slips.
#
# Three normal loads on the exact response (Fig. 4)
# --------------------------------------------------
# The single-DOF system with ``eps = 0.5`` (``k = k_d = 0.5``, ``c = 0.02``)
# released from ``B0 = 5``; only the slip force ``mu N = k_d B0 / B0*``
# differs between systems A, B and C.
eps, b0, t_end = 0.5, 5.0, 150.0
fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
last_slip, left = {}, {}
for label, value in points.items():
    slip_force = eps * b0 / value
    model = examples.single_dof(eps, b0=b0, slip_force=slip_force)
    response = jointdyn.simulate(model, t_end)
    mid, amplitude = decay.half_swings(response.extrema[0], b0)
    line, = ax.semilogy(np.r_[0.0, mid], np.r_[b0, amplitude], "-o", ms=2.5, lw=1,
                        label=f"{label}: B0* = {value:.3g}, mu N = {slip_force:.3f}")
    ax.axhline(slip_force / eps, color=line.get_color(), ls=":", lw=0.8)  # x_crit of that joint
    last_slip[label] = response.events[-1].time
    left[label] = amplitude[-1]
    print(f"{label}: x_crit = {slip_force / eps:.3f}, joint sticks for good at t = {last_slip[label]:.1f},"
          f" swing amplitude at t = {t_end:g}: {left[label]:.3f}")
ax.set_xlabel("time")
ax.set_ylabel("swing amplitude")
ax.set_title("Exact decay for three normal loads (dotted: each joint's x_crit)")
ax.legend(fontsize=8)
plt.show()

# %%
# A, the tightest joint, stops slipping first, at its high ``x_crit``, and
# then decays only through the viscous damper. C, the loosest, slips
# longest and leaves the least vibration at ``t = 150``. B maximises the
# averaged damping ``cbar_e*`` *while the joint slips*; it is not the
# design that leaves the least vibration after a given time, because a
# Jenkins joint stops damping below its ``x_crit``, and ``x_crit`` falls
# with the slip force. Which of the two counts is a design decision.
assert last_slip["A"] < last_slip["B"] < last_slip["C"]
assert left["C"] < left["B"] < left["A"]

# %%
# The optimum, predicted and measured
# -----------------------------------
# :func:`jointdyn.optimize` maximises a criterion of the linearised model;
# :func:`jointdyn.verify` sweeps the slip force and measures the same
# criterion on exact time integration. ``"average-damping"`` is the paper's
# ``cbar_e*``; measured, it is the constant damping that takes the exact
# response from ``B0`` down to ``x_crit`` in the same time.
base = examples.single_dof(eps, b0=b0)
optimum = jointdyn.optimize(base, "J1", "average-damping")
check = jointdyn.verify(base, "J1", eps * b0 / np.geomspace(1.3, 20.0, 15)[::-1], t_end, "average-damping")
fig, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
check.plot(ax=ax)
ax.axvline(optimum.modes_after[0].b0_star["J1"], color="tab:red", lw=0.8, ls="--")
plt.show()
measured_b0_star = eps * b0 / check.best_measured
print(f"AA optimum: mu N = {optimum.slip_forces[0]:.4f} (B0* = {optimum.modes_after[0].b0_star['J1']:.4f})")
print(f"measured on 15 exact responses: best mu N = {check.best_measured:.4f} (B0* = {measured_b0_star:.3f})")

# %%
# The measured ``cbar_e*`` lies above the prediction at every slip force:
# the exact response decays faster than AA predicts, as in the previous
# example. It scatters by several per cent because the time to reach
# ``x_crit`` is read off discrete half swings. Its maximum, at ``B0*``
# about 2.8, is near the predicted 3.16.
assert np.all(check.measured > check.predicted)

# %%
# Which quantity to maximise
# --------------------------
# ``cbar_e*`` is a damping *coefficient* made nondimensional with the joint
# stiffness. A damping *ratio* also divides by the averaged stiffness,
# which itself falls as the joint slips more (``kbar_e*`` above), so its
# optimum is a looser joint. For ``k = k_d`` the friction share of the
# ratio, ``cbar_e* / (k/k_d + kbar_e*)``, peaks at ``B0* = 4.57``
# (NOTES.md); the total ratio, with the viscous ``c = 0.02`` in it, a
# little further out. Say which one a design maximises.
for criterion in ("average-damping", "friction-damping-ratio", "average-damping-ratio"):
    result = jointdyn.optimize(base, "J1", criterion)
    print(f"{criterion:<24} best B0* = {result.modes_after[0].b0_star['J1']:.3f}"
          f"  mu N = {result.slip_forces[0]:.4f}  objective {result.objective:.5f}")
