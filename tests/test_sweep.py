"""Design sweeps (jointdyn.sweep): executors agree row for row, resume skips finished points, refusals.

References are computed here by other code paths: the single-DOF Amplitude
Averaging (``estimate(..., "amplitude-averaging").linearized``) and the
single-DOF measure ``optimize.measured`` for one point, and
``optimize.verify`` for a two-DOF slip-force sweep.
"""

import csv
import json
import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from jointdyn import cli, decay, examples, io, optimize, sweep
from jointdyn.estimate import estimate
from jointdyn.simulate import simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SDF = EXAMPLES / "sdf_eps05.toml"

# B0* = 5 at factor 1 (x_crit = 1, B0 = 5): factors 0.25 ... 9 run from B0* = 20 to a joint
# that never slips (B0* = 0.56), amplitudes 0.5 and 2 from B0* = 2.5 ... 40.
SLIP_FACTORS = (0.25, 0.8, 2.5, 9.0)
AMPLITUDES = (0.5, 2.0)
T_END = 300.0
EVALUATE_POINT = sweep.evaluate_point


@pytest.fixture(scope="module")
def sdf_model():
    return io.load_model(SDF)


@pytest.fixture(scope="module")
def sdf_spec(sdf_model):
    return sweep.SweepSpec(sdf_model, t_end=T_END, slip_factors=SLIP_FACTORS, amplitude_factors=AMPLITUDES)


@pytest.fixture(scope="module")
def serial_table(sdf_spec, tmp_path_factory):
    return sweep.run_sweep(sdf_spec, tmp_path_factory.mktemp("serial") / "table.csv", executor="serial")


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp",
                                       dashboard_address=None)
    yield cluster
    cluster.close()


def without_wall_times(table):
    return [{k: v for k, v in row.items() if k not in sweep.WALL_TIME_COLUMNS} for row in table.records()]


def read_csv(path):
    with open(path, newline="") as stream:
        return list(csv.DictReader(stream))


# -- the table ---------------------------------------------------------------


def test_serial_table_is_whole_and_ordered(serial_table, sdf_spec):
    assert serial_table.complete and serial_table.n_points == 8 and serial_table.n_computed == 8
    assert serial_table.n_errors == 0
    rows = serial_table.records()
    assert [row["point"] for row in rows] == list(range(8))
    # point = load_index * n_amplitudes + amplitude_index
    assert [row["slip_factor"] for row in rows] == [f for f in SLIP_FACTORS for _ in AMPLITUDES]
    assert [row["amplitude_factor"] for row in rows] == list(AMPLITUDES) * len(SLIP_FACTORS)
    assert [row["initial_displacement.x1"] for row in rows] == [5.0 * a for a in AMPLITUDES] * len(SLIP_FACTORS)
    assert [row["normal_load.J1"] for row in rows] == pytest.approx([2.0 * f for f in SLIP_FACTORS for _ in AMPLITUDES])
    for row in rows:
        assert row["error"] == ""
        assert all(row[name] is not None for name in sdf_spec.columns if name != "error")
        assert row["wall_time_response_s"] > 0 and row["wall_time_estimate_s"] > 0
        assert abs(row["energy_relative_residual"]) < 1e-10
    # the file holds the same, sorted by point, no NaN anywhere
    on_disk = read_csv(serial_table.path)
    assert [int(row["point"]) for row in on_disk] == list(range(8))
    assert float(on_disk[3]["zeta_measured.x1"]) == rows[3]["zeta_measured.x1"]
    assert "nan" not in serial_table.path.read_text().lower()
    sidecar = json.loads(Path(str(serial_table.path) + ".sweep.json").read_text())
    assert sidecar["fingerprint"] == sdf_spec.fingerprint() and sidecar["n_points"] == 8


def test_never_slipping_joint_has_zero_predicted_friction(serial_table):
    # factor 9, amplitude 0.5: B0* = 2.5 / 9 < 1, the joint stays stuck; viscous damping only
    row = serial_table.records()[6]
    assert row["b0_star.x1.J1"] == pytest.approx(2.5 / 9.0)
    assert row["n_events"] == 0
    assert row["zeta_friction_predicted.x1"] == 0.0
    assert abs(row["zeta_friction_measured.x1"]) < 1e-5  # the measure's own error, against zeta = 0.01
    assert row["zeta_measured.x1"] == pytest.approx(row["zeta_predicted.x1"], rel=1e-3)


def test_predicted_and_measured_columns_match_independent_calls(serial_table, sdf_model):
    row = serial_table.records()[3]  # factor 0.8, amplitude 2: B0* = 12.5
    joint = sdf_model.structure.joints[0]
    model = replace(sdf_model, structure=sdf_model.structure.with_joint("J1", joint.with_slip_force(0.5 * 0.8)),
                    initial_displacement=[10.0])
    linear = estimate(model, T_END, method="amplitude-averaging").linearized
    assert row["zeta_predicted.x1"] == pytest.approx(linear.zeta, rel=1e-12)
    friction = linear.friction_damping / (2.0 * np.sqrt(linear.mass * linear.stiffness))
    assert row["zeta_friction_predicted.x1"] == pytest.approx(friction, rel=1e-12)
    assert row["b0_star.x1.J1"] == pytest.approx(linear.b0_star["J1"], rel=1e-12)
    # the table's measure is the optimiser's, sigma / omega_n over the same range [B0, B_lin]
    response = simulate(model, T_END)
    ratio = optimize.measured("average-damping-ratio", model.structure, 10.0, response.extrema[0])
    assert row["zeta_measured.x1"] == pytest.approx(ratio, rel=1e-12)
    sigma, omega_d = decay.decay_rate(response.extrema[0], 10.0, 10.0, linear.amplitude_range[0])
    assert row["zeta_measured.x1"] == pytest.approx(sigma / np.hypot(sigma, omega_d), rel=1e-12)
    assert row["n_events"] == response.n_events


def test_process_pool_equals_serial(sdf_spec, serial_table, tmp_path):
    table = sweep.run_sweep(sdf_spec, tmp_path / "pool.csv", workers=2)
    assert table.n_computed == 8
    assert without_wall_times(table) == without_wall_times(serial_table)


def test_given_process_pool_executor_equals_serial(sdf_spec, serial_table, tmp_path):
    context = multiprocessing.get_context("forkserver" if "forkserver" in multiprocessing.get_all_start_methods()
                                          else None)  # no fork of a process with threads running
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        table = sweep.run_sweep(sdf_spec, tmp_path / "given.csv", executor=pool)
    assert without_wall_times(table) == without_wall_times(serial_table)


def test_dask_local_cluster_equals_serial(sdf_spec, serial_table, dask_cluster, tmp_path):
    address = dask_cluster.scheduler_address
    assert address.startswith("tcp://")
    table = sweep.run_sweep(sdf_spec, tmp_path / "dask.csv", executor=address)
    assert table.n_computed == 8
    assert without_wall_times(table) == without_wall_times(serial_table)


def test_dask_client_and_resume_on_cluster(sdf_spec, serial_table, dask_cluster, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    path = tmp_path / "client.csv"
    with distributed.Client(dask_cluster.scheduler_address, set_as_default=False) as client:
        first = sweep.run_sweep(sdf_spec, path, executor=client, max_points=5)
        assert (first.n_computed, first.complete) == (5, False)
        rest = sweep.run_sweep(sdf_spec, path, executor=client)
    assert (rest.n_resumed, rest.n_computed) == (5, 3)
    assert without_wall_times(rest) == without_wall_times(serial_table)


# -- interrupt and resume ----------------------------------------------------


class Counting:
    """Wraps evaluate_point, records which points ran, and optionally fails after `fail_after` calls."""

    def __init__(self, fail_after=None):
        self.points = []
        self.fail_after = fail_after
        self.lock = threading.Lock()

    def __call__(self, spec, point):
        with self.lock:
            if self.fail_after is not None and len(self.points) >= self.fail_after:
                raise KeyboardInterrupt("interrupted by the test")
            self.points.append(point)
        return EVALUATE_POINT(spec, point)


def test_max_points_then_resume_computes_only_missing_points(sdf_spec, serial_table, tmp_path, monkeypatch):
    path = tmp_path / "resume.csv"
    counter = Counting()
    monkeypatch.setattr(sweep.executors, "evaluate_point", counter)
    with ThreadPoolExecutor(max_workers=2) as pool:
        partial = sweep.run_sweep(sdf_spec, path, executor=pool, max_points=3)
        assert (partial.complete, partial.n_computed, len(partial.rows)) == (False, 3, 3)
        assert sorted(counter.points) == [0, 1, 2]
        assert len(read_csv(path)) == 3
        counter.points.clear()
        final = sweep.run_sweep(sdf_spec, path, executor=pool)
    assert sorted(counter.points) == [3, 4, 5, 6, 7]
    assert (final.n_resumed, final.n_computed, final.complete) == (3, 5, True)
    assert without_wall_times(final) == without_wall_times(serial_table)
    counter.points.clear()
    again = sweep.run_sweep(sdf_spec, path, executor="serial")
    assert counter.points == [] and again.n_resumed == 8
    assert without_wall_times(again) == without_wall_times(serial_table)


def test_interrupted_sweep_keeps_finished_rows_and_drops_a_cut_row(sdf_spec, serial_table, tmp_path, monkeypatch):
    path = tmp_path / "killed.csv"
    monkeypatch.setattr(sweep.executors, "evaluate_point", Counting(fail_after=4))
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(sdf_spec, path, executor="serial")
    assert [int(row["point"]) for row in read_csv(path)] == [0, 1, 2, 3]
    with open(path, "a") as stream:  # a row cut short by a kill mid-write
        stream.write("4,0.8,0.4")
    counter = Counting()
    monkeypatch.setattr(sweep.executors, "evaluate_point", counter)
    final = sweep.run_sweep(sdf_spec, path, executor="serial")
    assert counter.points == [4, 5, 6, 7]
    assert without_wall_times(final) == without_wall_times(serial_table)
    assert [int(row["point"]) for row in read_csv(path)] == list(range(8))


def test_resume_with_a_changed_spec_is_refused(sdf_spec, tmp_path):
    path = tmp_path / "table.csv"
    sweep.run_sweep(sdf_spec, path, executor="serial", max_points=1)
    changed = replace(sdf_spec, t_end=2 * T_END)
    assert changed.fingerprint() != sdf_spec.fingerprint()
    with pytest.raises(ValueError, match="different spec"):
        sweep.run_sweep(changed, path, executor="serial")
    moved = replace(sdf_spec, model=replace(sdf_spec.model, initial_displacement=[4.0]))
    with pytest.raises(ValueError, match="different spec"):
        sweep.run_sweep(moved, path, executor="serial")
    assert len(read_csv(path)) == 1  # nothing appended
    stray = tmp_path / "stray.csv"
    stray.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="without its sidecar"):
        sweep.run_sweep(sdf_spec, stray, executor="serial")


def test_fingerprint_is_stable_and_picklable(sdf_spec, sdf_model):
    import pickle

    again = sweep.SweepSpec(sdf_model, t_end=T_END, slip_factors=list(SLIP_FACTORS), amplitude_factors=AMPLITUDES,
                            joints="J1", variant="physical")
    assert again.fingerprint() == sdf_spec.fingerprint()
    assert pickle.loads(pickle.dumps(sdf_spec)).fingerprint() == sdf_spec.fingerprint()


# -- failures recorded, not fatal ---------------------------------------------


def test_a_failed_measurement_is_an_empty_cell_with_its_reason(sdf_spec, tmp_path):
    short = replace(sdf_spec, t_end=2.0)  # less than half a period: no extremum, nothing to measure
    path = tmp_path / "short.csv"
    with pytest.warns(UserWarning, match="empty cells"):
        table = sweep.run_sweep(short, path, executor="serial")
    assert table.complete and table.n_errors == 8
    for row in table.records():
        assert row["zeta_measured.x1"] is None and row["zeta_friction_measured.x1"] is None
        assert row["zeta_predicted.x1"] is not None  # the prediction is still there
        assert "does not decay" in row["error"] and "`t_end`" in row["error"]
    assert np.all(np.isnan(table.column("zeta_measured.x1")))
    on_disk = read_csv(path)
    assert all(row["zeta_measured.x1"] == "" and row["error"] for row in on_disk)
    assert "nan" not in path.read_text().lower()


# -- multi-DOF ----------------------------------------------------------------


def test_two_dof_sweep_matches_verify_modal(tmp_path):
    model = examples.two_dof(0.1, (0.0, 4.0))  # both modes slip
    factors = (0.5, 1.0, 3.5)
    spec = sweep.SweepSpec(model, t_end=400.0, slip_factors=factors, modes=(1, 2))
    table = sweep.run_sweep(spec, tmp_path / "two.csv", executor="serial")
    assert table.complete and table.n_errors == 0 and table.mode_labels == ("mode1", "mode2")
    assert {"zeta_friction_measured.mode1", "zeta_measured.mode2", "b0_star.mode2.J1"} <= set(table.columns)
    reference = optimize.verify(model, "J1", [0.1 * f for f in factors], 400.0, "friction-damping-ratio", mode=2,
                                method="physical")
    np.testing.assert_allclose(table.column("zeta_friction_predicted.mode2"), reference.predicted, rtol=1e-12)
    np.testing.assert_allclose(table.column("zeta_friction_measured.mode2"), reference.measured, rtol=1e-12)
    np.testing.assert_allclose(table.column("b0_star.mode2.J1"), reference.b0_star, rtol=1e-12)
    assert np.all(table.column("zeta_measured.mode1") > table.column("zeta_friction_measured.mode1"))
    ax = table.plot(mode=2, quantity="zeta")
    assert len(ax.get_lines()) == 2 and "mode 2" in ax.get_ylabel()


def test_normal_loads_and_slip_forces_are_the_same_points_as_factors(sdf_spec, serial_table):
    loads = sweep.SweepSpec(sdf_spec.model, T_END, normal_loads=[2.0 * f for f in SLIP_FACTORS],
                            amplitude_factors=AMPLITUDES)
    forces = sweep.SweepSpec(sdf_spec.model, T_END, slip_forces=[0.5 * f for f in SLIP_FACTORS],
                             amplitude_factors=AMPLITUDES)
    expected = serial_table.records()[5]
    for spec in (loads, forces):
        row = sweep.evaluate_point(spec, 5)
        assert row["slip_factor"] == pytest.approx(expected["slip_factor"], rel=1e-14)
        for name in ("slip_force.J1", "zeta_predicted.x1", "zeta_measured.x1"):
            assert row[name] == pytest.approx(expected[name], rel=1e-12)


def test_explicit_initial_displacements(tmp_path):
    model = examples.two_dof(0.1)
    releases = np.array([[1.0, 0.0], [-1.0, 4.0]])  # columns: (1, -1) and (0, 4)
    spec = sweep.SweepSpec(model, 400.0, slip_factors=[1.0], initial_displacements=releases, modes=2)
    rows = [sweep.evaluate_point(spec, point) for point in range(spec.n_points)]
    assert [(row["initial_displacement.x1"], row["initial_displacement.x2"]) for row in rows] == [(1.0, -1.0), (0.0, 4.0)]
    assert all(row["amplitude_factor"] is None for row in rows)
    assert spec.columns.count("zeta_measured.mode2") == 1 and "zeta_measured.mode1" not in spec.columns


# -- validation ------------------------------------------------------------------


@pytest.mark.parametrize("change, field", [
    ({"t_end": -1.0}, "t_end"),
    ({"slip_factors": []}, "slip_factors"),
    ({"slip_factors": [0.0, 1.0]}, "slip_factors"),
    ({"slip_factors": [1.0, 1.0]}, "slip_factors"),
    ({"slip_factors": [[1.0, 2.0]]}, "slip_factors"),
    ({"slip_factors": [1.0], "slip_forces": [1.0]}, "slip_forces"),
    ({"slip_factors": None}, "slip_factors"),
    ({"amplitude_factors": [-1.0]}, "amplitude_factors"),
    ({"initial_displacements": [[1.0, 2.0], [3.0, 4.0]]}, "initial_displacements"),
    ({"joints": ["J9"]}, "joints"),
    ({"joints": []}, "joints"),
    ({"modes": (2,)}, "modes"),
    ({"modes": (0,)}, "modes"),
    ({"variant": "modal"}, "variant"),
    ({"method": "euler"}, "method"),
])
def test_bad_spec_fields_are_named(sdf_model, change, field):
    fields = {"model": sdf_model, "t_end": 10.0, "slip_factors": [1.0, 2.0]} | change
    with pytest.raises(ValueError, match=f"`{field}`"):
        sweep.SweepSpec(**fields)


def test_bad_spec_types_and_model_dependent_fields():
    two = examples.two_dof(0.1)
    with pytest.raises(TypeError, match="`model`"):
        sweep.SweepSpec("model.toml", 10.0, slip_factors=[1.0])
    with pytest.raises(ValueError, match="`normal_loads`"):  # J1 of the two-DOF model has no friction coefficient
        sweep.SweepSpec(two, 10.0, normal_loads=[1.0])
    with pytest.raises(ValueError, match="`initial_displacements`"):
        sweep.SweepSpec(two, 10.0, slip_factors=[1.0], initial_displacements=[[0.0], [0.0]])
    with pytest.raises(ValueError, match="`modes`"):
        sweep.SweepSpec(two, 10.0, slip_factors=[1.0], modes=(1, 3))
    with pytest.raises(ValueError, match="`max_points`"):
        sweep.run_sweep(sweep.SweepSpec(two, 10.0, slip_factors=[1.0]), "x.csv", max_points=0)
    with pytest.raises(ValueError, match="`executor`"):
        sweep.run_sweep(sweep.SweepSpec(two, 10.0, slip_factors=[1.0]), "x.csv", executor="parallel")
    with pytest.raises(ValueError, match="`output`"):
        sweep.run_sweep(sweep.SweepSpec(two, 10.0, slip_factors=[1.0]), "x.txt")


def test_slip_forces_need_a_common_base():
    chain = examples.chain(3, joints_at=(0, 2))
    joints = chain.structure.joints
    uneven = chain.structure.with_joint(joints[1].name, joints[1].with_slip_force(2 * joints[1].slip_force))
    model = replace(chain, structure=uneven)
    with pytest.raises(ValueError, match="`slip_forces`.*differ"):
        sweep.SweepSpec(model, 10.0, slip_forces=[0.1, 0.2])
    one = sweep.SweepSpec(model, 10.0, slip_forces=[0.1, 0.2], joints=[joints[1].name])
    assert one.point_values(1)[f"slip_force.{joints[1].name}"] == 0.2


def test_parquet_output(sdf_spec, serial_table, tmp_path):
    path = tmp_path / "table.parquet"
    try:
        import pyarrow.parquet as parquet
    except ImportError:
        with pytest.raises(ImportError, match="pyarrow"):
            sweep.run_sweep(sdf_spec, path, executor="serial")
        return
    sweep.run_sweep(sdf_spec, path, executor="serial")
    data = parquet.read_table(path).to_pydict()
    assert data["point"] == list(range(8))
    assert data["zeta_measured.x1"] == [row["zeta_measured.x1"] for row in serial_table.records()]


# -- command line -------------------------------------------------------------------


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_sweep_writes_table_and_plot(tmp_path, capsys):
    out, plot = tmp_path / "table.csv", tmp_path / "sweep.png"
    code, stdout, err = run(capsys, "sweep", SDF, "--slip-factors", "0.25", "4", "3", "--amplitudes", "0.5", "1",
                            "--joints", "J1", "--mode", "1", "--t-end", "200", "--out", out, "--plot", plot,
                            "--workers", "1")
    assert code == 0, err
    rows = read_csv(out)
    assert len(rows) == 6 and [row["slip_factor"] for row in rows[::2]] == ["0.25", "1.0", "4.0"]
    assert all(row["zeta_measured.x1"] and not row["error"] for row in rows)
    assert plot.stat().st_size > 1000
    assert "complete; 6 computed, 0 resumed" in stdout
    code, stdout, err = run(capsys, "sweep", SDF, "--slip-factors", "0.25", "4", "3", "--amplitudes", "0.5", "1",
                            "--joints", "J1", "--t-end", "200", "--out", out, "--workers", "1")
    assert code == 0, err
    assert "0 computed, 6 resumed" in stdout


@pytest.mark.parametrize("args", [
    ["--slip-factors", "0", "4", "3"],
    ["--slip-factors", "1", "4", "2.5"],
    ["--slip-factors", "1", "4"],
    ["--slip-factors", "1", "4", "3", "--joints", "J9"],
    ["--slip-factors", "1", "4", "3", "--mode", "2"],
    ["--slip-factors", "1", "4", "3", "--mode", "0"],
    ["--slip-factors", "1", "4", "3", "--workers", "0"],
    ["--slip-factors", "1", "4", "3", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
    ["--slip-factors", "1", "4", "3", "--amplitudes", "-1"],
    ["--normal-loads", "1", "4", "3", "--slip-forces", "1", "2", "3"],
])
def test_cli_sweep_bad_input_is_one_line_exit_2(tmp_path, capsys, args):
    code, _, err = run(capsys, "sweep", SDF, *args, "--out", tmp_path / "t.csv")
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("jointdyn")
    assert not (tmp_path / "t.csv").exists()


def test_cli_sweep_changed_spec_is_refused(tmp_path, capsys):
    out = tmp_path / "t.csv"
    common = ["sweep", SDF, "--slip-factors", "1", "4", "3", "--out", out, "--workers", "1", "--max-points", "1"]
    assert run(capsys, *common, "--t-end", "100")[0] == 0
    code, _, err = run(capsys, *common, "--t-end", "50")
    assert code == 2 and "different spec" in err and len(err.strip().splitlines()) == 1
