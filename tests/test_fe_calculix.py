"""A real FE solver in the loop: CalculiX builds a bolted lap-joint beam, jointdyn reduces and integrates it.

``ccx`` assembles the beam from the decks in tests/data/calculix (lap_free: K and M stored by
``*FREQUENCY, SOLVER=MATRIXSTORAGE``; lap_stuck: the same with springs of the joints' stuck stiffness at the
bolts, and CalculiX's own frequency step). jointdyn loads lap_free with Jenkins joints at the bolt nodes,
reduces it (Craig-Bampton), and its stuck frequencies must be CalculiX's; the reduced model runs exact
integration and modal Amplitude Averaging.
"""

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from jointdyn import fe
from jointdyn.fe import model_file
from jointdyn.estimate import estimate
from jointdyn.estimate import AmplitudeAveraging
from jointdyn.simulate import simulate

DATA = Path(__file__).resolve().parent / "data" / "calculix"
CCX = shutil.which("ccx")
pytestmark = pytest.mark.skipif(CCX is None, reason="CalculiX (ccx) is not installed; .ci/run installs it with "
                                                    "apt-get install calculix-ccx")


def test_the_decks_are_those_the_script_writes(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("make_lap_beam", DATA / "make_lap_beam.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.mesh_deck() == (DATA / "lap_mesh.inp").read_text()
    assert script.free_deck() == (DATA / "lap_free.inp").read_text()
    assert script.stuck_deck() == (DATA / "lap_stuck.inp").read_text()
    assert script.bolt_pairs() == [(1170, 2020), (1206, 2056)]


@pytest.fixture(scope="module")
def calculix_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("calculix")
    for name in ("lap_mesh.inp", "lap_free.inp", "lap_stuck.inp", "lap.toml"):
        shutil.copy(DATA / name, folder / name)
    for job in ("lap_stuck", "lap_free"):
        result = subprocess.run([CCX, "-i", job], cwd=folder, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0 and "Job finished" in result.stdout, result.stdout[-2000:]
    return folder


def test_calculix_round_trip(calculix_run):
    folder = calculix_run
    omega_calculix = fe.read_frequencies(folder / "lap_stuck.dat")
    assert omega_calculix.size == 8
    spec = model_file.read_fe_model(folder / "lap.toml")
    assert spec.matrices.n_dof == 1323  # 2 x 225 nodes x 3, less the 9 clamped nodes
    reduction = spec.reduce(n_check=8)
    print(f"\n{reduction.summary()}")
    print("omega CalculiX (rad/s):", omega_calculix)
    print("omega reduced  (rad/s):", reduction.check.omega_reduced)
    # jointdyn's full stuck model (CalculiX's K and M plus k_d b b^T) is CalculiX's stuck model: the .dat
    # prints 7 significant digits
    np.testing.assert_allclose(reduction.check.omega_full, omega_calculix, rtol=2e-6)
    # the reduced model's three lowest stuck modes (12 fixed-interface modes kept)
    np.testing.assert_allclose(reduction.check.omega_reduced[:3], omega_calculix[:3], rtol=1e-4)
    assert np.all(reduction.check.mac[:3] > 0.99999)

    model = spec.model(reduction)
    structure = model.structure
    forces = np.array([joint.stiffness for joint in structure.joints]) * (
        structure.connections @ model.initial_displacement)
    assert np.all(np.abs(forces) > 2 * 12.0)  # both bolts slip at the release
    t_end = 10 * 2 * np.pi / omega_calculix[0]
    aa = estimate(model, t_end, method=AmplitudeAveraging(variant="physical", n_modes=3))
    first = aa.modes[0]
    assert first.omega == pytest.approx(omega_calculix[0], rel=0.02)
    exact = simulate(model, t_end, extrema_dofs=[], modes=first.shape[:, None])
    assert exact.n_events > 20 and abs(exact.energy.relative_residual) < 1e-5 and exact.energy.friction > 0
    peaks_exact = np.abs(exact.modal_extrema[0].values[:10])
    peaks_aa = np.abs(aa.extrema[0].values[:10])
    assert np.all(np.diff(peaks_exact) < 0)  # friction decays the first mode
    np.testing.assert_allclose(peaks_aa, peaks_exact, rtol=0.02)
