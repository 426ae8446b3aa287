"""Craig-Bampton reduction of large sparse models: wall time per phase and the stuck-mode error.

Run from the repository root: ``python benchmarks/craig_bampton_large.py [plane|solid ...]``.

- ``plane``: 2500 x 21 plane-stress strip, 110,000 DOFs (the model of ``tests/test_reduce.py``);
- ``solid``: 200 x 12 x 12 block of 8-node solids, 101,400 DOFs (3-D fill-in: minutes and several GB).

Each: four Jenkins joints to ground at the free edge (z), 20 fixed-interface modes, the six lowest stuck modes
checked against the full model's. The models are built by ``tests/fe_models.py``.
"""

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sparse

from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.reduce import craig_bampton

_spec = importlib.util.spec_from_file_location(
    "fe_models", Path(__file__).resolve().parent.parent / "tests" / "fe_models.py")
fe_models = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fe_models)


def plane():
    nx, ny = 2500, 21
    model = fe_models.plane_strip(nx, ny)
    rows = [model.dof_map.index(fe_models.strip_node(i, ny, ny), "z") for i in (nx // 4, nx // 2, 3 * nx // 4, nx)]
    return model, rows


def solid():
    nx, ny, nz = 200, 12, 12
    model = fe_models.solid_block(nx, ny, nz)
    rows = [model.dof_map.index(fe_models.block_node(nx, j, nz, ny, nz), "z") for j in (0, 4, 8, 12)]
    return model, rows


if __name__ == "__main__":
    for case in sys.argv[1:] or ["plane"]:
        start = time.perf_counter()
        model, rows = {"plane": plane, "solid": solid}[case]()
        built = time.perf_counter() - start
        joints = [JenkinsJoint(f"J{k}", 1e-2, 1e-4) for k in range(len(rows))]
        b = sparse.csr_matrix((np.ones(len(rows)), (np.arange(len(rows)), rows)), shape=(len(rows), model.n_dof))
        reduction = craig_bampton(model, joints, b, n_modes=20, n_check=6)
        phases = ", ".join(f"{key} {value:.3g} s" for key, value in reduction.timings.items())
        print(f"{case}: {model.n_dof} DOFs built and checked in {built:.3g} s; {reduction.summary()}\n  {phases}")
