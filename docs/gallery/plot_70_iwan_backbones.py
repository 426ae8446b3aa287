"""
Backbones of an Iwan joint
==========================

A bolted joint does not stick and then slip all at once: as the load
grows, the contact slips from its edges inwards (microslip) until the
whole interface slides (macroslip). The four-parameter Iwan model
(Segalman) captures this with a continuous distribution of Jenkins sliders:
tangent stiffness ``K_T`` at zero load, macroslip force ``F_S``, the
microslip exponent ``chi`` (the dissipation per cycle grows like
``amplitude^(chi + 3)`` in microslip) and ``beta``, the share of sliders
that only let go at macroslip (:class:`~jointdyn.joints.iwan.IwanJoint`).

A *backbone* is what a test on such a joint measures: the frequency and
damping ratio of a mode against its vibration amplitude.
:func:`jointdyn.backbone.backbone` computes it by three routes
(describing function, EPMC, QSMA; see :doc:`/theory`), which should agree
on a single DOF. The structure is ``examples/iwan_sdf.toml``: ``m = 1``,
``k = 0.5``, ``c = 0.01`` and the joint below.
"""

# %%
# Hysteresis loops
# ----------------
import matplotlib.pyplot as plt
import numpy as np

from jointdyn.backbone import EPMC, backbone
from jointdyn.joints.iwan import IwanJoint, discretisation_error
from jointdyn.structure import Structure

joint = IwanJoint("bolt", stiffness=0.5, slip_force=0.5, chi=-0.5, beta=0.3)
print(f"slip displacement at macroslip phi_max = {joint.phi_max:.4f}")
fig, ax = plt.subplots(figsize=(6.5, 4.5), layout="constrained")
for fraction in (0.25, 0.5, 1.0, 1.5):
    displacement, force = joint.loop(fraction * joint.phi_max, 400)
    ax.plot(displacement / joint.phi_max, force / joint.slip_force, lw=1, label=f"a = {fraction:g} phi_max")
ax.set_xlabel("joint displacement / phi_max")
ax.set_ylabel("joint force / F_S")
ax.legend(fontsize=8)
plt.show()

# %%
# Below ``phi_max`` the loops are thin and the force never reaches ``F_S``
# (microslip); above it the joint slides at ``F_S`` (macroslip).
#
# Three routes to the backbone
# ----------------------------
# The describing function uses the joint's closed form; the EPMC (seven
# harmonics here) and QSMA routes use its force law, the joint discretised
# into 80 Jenkins sliders.
structure = Structure.single_dof(mass=1.0, stiffness=0.5, damping=0.01, joint=joint, name="Iwan single DOF")
amplitudes = joint.phi_max * np.geomspace(1e-2, 3.0, 41)
curves = {
    "describing function": backbone(structure, amplitudes=amplitudes),
    "EPMC, H = 7": backbone(structure, method=EPMC(harmonics=7), amplitudes=amplitudes),
    "QSMA": backbone(structure, method="qsma", amplitudes=amplitudes),
}
fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, layout="constrained")
for (label, curve), style in zip(curves.items(), ("-", "--", ":")):
    top.semilogx(curve.amplitude / joint.phi_max, curve.omega, style, lw=1.5, label=label)
    bottom.loglog(curve.amplitude / joint.phi_max, curve.zeta, style, lw=1.5, label=label)
    print(f"{label:<20} {curve.wall_time_s:6.2f} s")
top.set_ylabel("omega [rad/s]")
bottom.set_ylabel("zeta")
bottom.set_xlabel("modal amplitude / phi_max")
top.legend(fontsize=8)
plt.show()

# %%
# The frequency falls from the stuck ``sqrt((k + K_T) / m) = 1`` towards
# ``sqrt(k / m) = 0.71`` as the joint lets go (0.75 at three times
# ``phi_max``). The damping ratio climbs through microslip, peaks at about
# twice ``phi_max`` and falls slowly beyond, where the joint slides at
# constant force. The three routes agree on this single-DOF system; QSMA,
# a quasi-static route with a secant frequency, is the farthest off:
reference = curves["describing function"]
for label, curve in list(curves.items())[1:]:
    d_omega = np.max(np.abs(curve.omega / reference.omega - 1.0))
    d_zeta = np.max(np.abs(curve.zeta / reference.zeta - 1.0))
    print(f"{label:<12} against the describing function: frequency within {d_omega:.1e}, "
          f"damping ratio within {d_zeta:.1e} (relative)")

# %%
# Dissipation in microslip
# ------------------------
# The energy the joint dissipates per cycle (the viscous share removed)
# against amplitude, below half of ``phi_max``, has the slope ``chi + 3``
# on a log-log plot:
micro = amplitudes < 0.5 * joint.phi_max
friction = reference.dissipated_energy - np.pi * reference.omega * amplitudes**2 * 0.01
slope = np.polyfit(np.log(amplitudes[micro]), np.log(friction[micro]), 1)[0]
print(f"fitted exponent {slope:.4f}; chi + 3 = {joint.chi + 3:g}")

# %%
# The fitted exponent is ``chi + 3`` to four digits: the closed form of the
# continuous joint has the power law built in. The discretised joint of the
# time integrators and of the EPMC and QSMA routes reproduces it over two
# decades of amplitude with its default 80 sliders
# (:func:`jointdyn.joints.iwan.discretisation_error`):
assert abs(slope - (joint.chi + 3)) < 1e-3
dissipation_error, _ = discretisation_error(joint, 80)
print(f"largest dissipation error of the 80-slider joint, 0.01 to 1 phi_max: {dissipation_error:.2%}")
