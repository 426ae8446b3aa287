"""
A design sweep on a Dask cluster
================================

A sweep evaluates a grid of joint normal loads and release amplitudes; at
every point it linearises the model (the Amplitude Averaging prediction
of each mode's damping ratio) *and* integrates it exactly, and measures the
same damping ratios on the response. The points are independent, so they
run in parallel: on local processes by default
(:func:`jointdyn.sweep.run_sweep` with ``workers=``), or on any Dask
cluster, given a ``dask.distributed.Client`` or a scheduler address
(``jointdyn sweep MODEL ... --scheduler tcp://HOST:PORT`` on the command
line). Rows go to a CSV table as they finish, so an interrupted sweep
resumes where it stopped.

Here: the two-DOF system of the previous tutorials, the joint's normal
load from 0.5 to 8 times its base value, two release amplitudes, mode 2
tabulated, on a local Dask cluster of two workers. On a real cluster only
the client line changes.
"""

# %%
# The sweep
# ---------
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from dask.distributed import Client, LocalCluster

from jointdyn import examples
from jointdyn.sweep import SweepSpec, run_sweep

model = examples.two_dof(slip_force=0.1, initial_displacement=(0.0, 4.0))
spec = SweepSpec(model, t_end=150.0, slip_factors=np.geomspace(0.5, 8.0, 7), amplitude_factors=(0.5, 1.0),
                 modes=(2,))
output = Path(tempfile.mkdtemp()) / "sweep.csv"
with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster, \
        Client(cluster) as client:
    table = run_sweep(spec, output, executor=client)
print(f"{table.n_points} points in {table.wall_time_s:.1f} s; {table.n_errors} with empty cells")
print(output.read_text().splitlines()[0])

# %%
# The table has one row per point and one column per quantity and mode
# (the column list is in :mod:`jointdyn.sweep`). ``processes=False`` runs
# the two workers as threads of this process, which suits a small machine
# and a documentation build; on a cluster each worker is a process with
# ``jointdyn`` installed. A script that uses the default pool of local
# processes instead (``run_sweep(spec, output, workers=2)``) must start
# it under ``if __name__ == "__main__":``, since the workers import the
# main module.
#
# Predicted against measured damping
# ----------------------------------
# :meth:`~jointdyn.results.sweep.SweepTable.plot` draws the predicted
# friction damping ratio of a mode (lines) and the one measured on the
# exact response (points) against the normal load, one curve per release.
fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
table.plot(ax=ax, mode=2)
plt.show()

# %%
# The best normal load for each release, read off the table
# ---------------------------------------------------------
factor = table.column("slip_factor")
release = table.column("amplitude_factor")
best = {}
for amplitude in (0.5, 1.0):
    rows = release == amplitude
    for kind in ("predicted", "measured"):
        zeta = table.column(f"zeta_friction_{kind}.mode2")[rows]
        best[kind, amplitude] = factor[rows][np.nanargmax(zeta)]
        print(f"release x {amplitude:g}: largest {kind} friction damping ratio of mode 2, {np.nanmax(zeta):.4f},"
              f" at {best[kind, amplitude]:.2f} x the base normal load")

# %%
# On this grid (a factor of 1.59 between loads) prediction and measurement
# pick the same normal load for both releases, and the smaller release
# wants the lower load: the optimum of a Jenkins joint sits at a given
# ``B0*``, the release over the slip amplitude, so it moves with the
# release. Mode 1 is not tabulated here: its friction damping is small,
# and at the looser joints it decays too slowly for a measurement within
# ``t_end``; with ``modes=(1, 2)`` the ``error`` column says so for those
# points.
assert best["predicted", 0.5] == best["measured", 0.5] < best["predicted", 1.0] == best["measured", 1.0]
