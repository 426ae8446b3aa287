"""Accuracy of the exact integrator: agreement with the test suite's solve_ivp reference and energy balance.

Run from the repository root: ``python benchmarks/exact_accuracy.py``. The
reference (``solve_ivp`` at rtol 1e-12, restarted at every stick/slip switch)
lives in ``tests/test_simulate_exact.py`` and is loaded from there so both use
the same independent implementation.
"""

import importlib.util
from pathlib import Path

import numpy as np

from jointdyn import examples
from jointdyn.simulate import simulate

_spec = importlib.util.spec_from_file_location(
    "reference", Path(__file__).resolve().parent.parent / "tests" / "test_simulate_exact.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)

CASES = [(f"SDF eps={eps}", examples.single_dof(eps)) for eps in examples.FIGURE_2_EPS]
CASES.append(("3-DOF chain, 2 joints", reference.chain_model()))

if __name__ == "__main__":
    t_end = 40.0
    for name, model in CASES:
        result = simulate(model, t_end)
        times, values = reference.solve_ivp_reference(model, t_end)[:2]
        n = model.structure.n_dof
        dt = max(float(np.max(np.abs(result.extrema[i].times - np.asarray(times[i])))) for i in range(n))
        dx = max(float(np.max(np.abs(result.extrema[i].values - np.asarray(values[i])))) for i in range(n))
        energy = result.energy
        print(f"{name:24s} extrema vs solve_ivp: max |dt| {dt:.1e}, max |dx| {dx:.1e}; "
              f"energy residual / initial {energy.relative_residual:.1e}; friction share "
              f"{energy.friction / energy.initial:.2f}")
