"""
A finite-element model with a bolted splice, reduced by Craig-Bampton
=====================================================================

An FE code writes the assembled mass and stiffness matrices and a DOF map
(node and direction of each row); a jointdyn model file names the joints by
node and direction and asks for a Craig-Bampton reduction that keeps the
joint DOFs. Here the "FE code" is a few lines of numpy: a steel cantilever
(1 m, 40 x 10 mm section, 100 Euler-Bernoulli elements, units mm, N,
tonne, s) with a bolted splice 300 mm from the root. At the splice the
two beam halves share the transverse displacement but have their own
rotations (node 31 and its coincident twin 1031): the bolts' elastic path
is a linear rotational spring between them, assembled into ``K``, and the
friction between the plates is a Jenkins joint in rotation (slip moment
3000 N mm).
"""

# %%
# The matrices, as an FE code would write them
# --------------------------------------------
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import scipy.io
import scipy.sparse as sparse

import jointdyn
from jointdyn import decay
from jointdyn.fe.model_file import read_fe_model

length, n_elements, splice_node = 1000.0, 100, 31          # mm; the splice at x = 300 mm
young, width, height, density = 210e3, 40.0, 10.0, 7.85e-9  # N/mm^2, mm, mm, t/mm^3
bending = young * width * height**3 / 12                    # EI, N mm^2
mass_per_length = density * width * height                  # t/mm
h = length / n_elements
k_e = bending / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                 [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
m_e = mass_per_length * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                            [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
twin = 1000 + splice_node
dofs = [(node, d) for node in range(2, n_elements + 2) for d in ("z", "ry")]  # node 1 is clamped
dofs.insert(dofs.index((splice_node, "ry")) + 1, (twin, "ry"))
row = {dof: i for i, dof in enumerate(dofs)}
entries = []
for left in range(1, n_elements + 1):
    right = left + 1
    rotation = (twin, "ry") if left == splice_node else (left, "ry")  # the outer half starts on the twin
    element = [row.get((left, "z")), row.get(rotation), row[right, "z"], row[right, "ry"]]
    entries += [(a, b, k_e[i, j], m_e[i, j]) for i, a in enumerate(element) for j, b in enumerate(element)
                if a is not None and b is not None]
rows, cols, k_values, m_values = map(np.array, zip(*entries))
n = len(dofs)
stiffness = sparse.csr_matrix((k_values, (rows, cols)), shape=(n, n))
mass = sparse.csr_matrix((m_values, (rows, cols)), shape=(n, n))
a, b = row[splice_node, "ry"], row[twin, "ry"]
bolt_spring = 2e6  # N mm/rad, the bolts' elastic path
stiffness = stiffness + sparse.csr_matrix((bolt_spring * np.array([1, -1, -1, 1]), ([a, a, b, b], [a, b, a, b])),
                                          shape=(n, n))

folder = Path(tempfile.mkdtemp())
scipy.io.mmwrite(folder / "K.mtx", stiffness, symmetry="symmetric")
scipy.io.mmwrite(folder / "M.mtx", mass, symmetry="symmetric")
(folder / "dofs.csv").write_text("node, direction\n" + "".join(f"{node}, {d}\n" for node, d in dofs))
print(f"{n} DOFs, {stiffness.nnz} stiffness entries")

# %%
# The model file
# --------------
# Joints and the release name nodes; the release is the static response to
# a 20 N tip load with the joint stuck; ``[reduction]`` keeps the joint
# DOFs, the loaded DOF and six fixed-interface modes. Mass-proportional
# damping gives the first mode a viscous damping ratio of about 0.2 %.
(folder / "beam.toml").write_text(f"""
name = "cantilever with a bolted splice"

[matrices]
mass = "M.mtx"
stiffness = "K.mtx"
dof_map = "dofs.csv"
mass_proportional_damping = 0.2    # 1/s

[[joint]]
name = "splice"
between = ["node {splice_node} ry", "node {twin} ry"]
stiffness = 8e6                    # N mm/rad
slip_force = 3000.0                # slip moment, N mm

[initial]
load = {{ "node {n_elements + 1} z" = 20.0 }}   # N at the tip

[reduction]
modes = 6
""")
fe_model = read_fe_model(folder / "beam.toml")
reduction = fe_model.reduce()
print(reduction.summary())
model = fe_model.model(reduction)
print("reduced DOFs:", ", ".join(model.structure.dof_names))

# %%
# ``jointdyn.load_model(folder / "beam.toml")`` gives the same reduced
# model in one call, and ``jointdyn reduce beam.toml --out reduced.npz``
# writes it for reuse. The reduction check compares the reduced model's
# lowest stuck frequencies with the full model's (a sparse eigen-solve):
check = reduction.check
for k in range(4):
    print(f"stuck mode {k + 1}: full {check.omega_full[k] / (2 * np.pi):8.3f} Hz, reduced "
          f"{check.omega_reduced[k] / (2 * np.pi):8.3f} Hz, error {check.relative_error[k]:.1e}, "
          f"MAC {check.mac[k]:.6f}")

# %%
# How many fixed-interface modes?
# -------------------------------
# The frequency error of the lowest stuck modes, and the exact transient of
# the tip over ten periods, for 2, 4 and 8 fixed-interface modes:
tip = f"n{n_elements + 1}.z"
first = reduction.check.omega_full[0] / (2 * np.pi)
times = np.linspace(0.0, 10 / first, 2001)
fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
histories = {}
for n_modes in (2, 4, 8):
    trial = fe_model.reduce(n_modes=n_modes, n_check=5)
    error = np.abs(trial.check.relative_error)
    left.semilogy(np.arange(1, error.size + 1), error, "o-", ms=3, label=f"{n_modes} modes")
    reduced = fe_model.model(trial)
    response = jointdyn.simulate(reduced, times[-1], output_times=times, extrema_dofs=[])
    histories[n_modes] = response.displacement[reduced.structure.dof_names.index(tip)]
    right.plot(times, histories[n_modes], lw=0.8, label=f"{n_modes} modes ({reduced.structure.n_dof} DOFs)")
left.set_xlabel("stuck mode")
left.set_ylabel("relative frequency error")
left.legend(fontsize=8)
right.set_xlabel("time [s]")
right.set_ylabel("tip displacement [mm]")
right.legend(fontsize=8)
plt.show()
scale = np.max(np.abs(histories[8]))
for n_modes in (2, 4):
    difference = np.max(np.abs(histories[n_modes] - histories[8])) / scale
    print(f"{n_modes} modes: largest tip difference from 8 modes {difference:.2%} of the release")

# %%
# The reduced frequencies are upper bounds that fall as modes are added;
# six modes put the three lowest stuck frequencies within 0.02 %. The tip
# transient is mostly mode 1, so even two modes follow the 8-mode model
# to within about 1.5 % of the release.
#
# Modal Amplitude Averaging on the reduced model
# ----------------------------------------------
# The reduced model is an ordinary jointdyn model, so every method applies.
# Thirty periods of the six-mode model:
t_end = 30 / first
aa = jointdyn.estimate(model, t_end)
for mode in aa.modes[:3]:
    print(f"{mode.label}: {mode.omega / (2 * np.pi):.2f} Hz, zeta {mode.zeta:.4f} (viscous "
          f"{mode.viscous_zeta:.4f}), B0* of the splice {mode.b0_star['splice']:.2f}")
shapes = np.column_stack([mode.shape for mode in aa.modes])
exact = jointdyn.simulate(model, t_end, modes=shapes, extrema_dofs=[])
y0 = aa.modes[0].modal_initial_displacement
mid, amplitude = decay.half_swings(exact.modal_extrema[0], y0)
fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
ax.semilogy(mid, amplitude / abs(y0), "o", ms=3, color="0.2", label="exact, projected on mode 1")
ax.semilogy(aa.envelope_time, aa.envelope[0] / abs(y0), color="tab:red", label="modal AA")
ax.axhline(aa.modes[0].handover_amplitude / abs(y0), color="tab:red", ls=":", lw=0.8, label="AA handover")
ax.set_xlabel("time [s]")
ax.set_ylabel("mode-1 swing amplitude / |y0|")
ax.legend(fontsize=8)
plt.show()

from jointdyn.modes import stuck_modes

_, stuck_shape = stuck_modes(model.structure, 1)
splice = model.structure.joints[0]
for name, shape in (("averaged", aa.modes[0].shape), ("stuck", stuck_shape[:, 0])):
    phi = float(model.structure.connections[0] @ shape)
    print(f"slip limit of the splice in the {name} mode 1: {splice.x_crit / abs(phi) / abs(y0):.3f} of |y0|")
print(f"exact mode-1 swing amplitude when the splice sticks for good: "
      f"{np.interp(exact.events[-1].time, mid, amplitude) / abs(y0):.3f} of |y0|")

# %%
# The tip load stretches the splice to about seven times its slip rotation
# in mode 1, so the splice slips hard over the first swings: the predicted
# damping ratio of mode 1 is 0.036 against 0.002 viscous. Modes 2 and 3
# barely load it. As on the truss, the exact response sticks at a higher
# modal amplitude than AA's handover, near the splice's slip limit in the
# stuck mode: the splice rotates less per unit modal amplitude in the
# stuck mode than in the averaged one.
assert reduction.check.max_relative_error < 1e-2
assert amplitude[-1] > aa.modes[0].handover_amplitude
