"""Sampled time histories: slider positions and joint forces checked against the exact integrator's own account."""

import csv
from pathlib import Path

import numpy as np
import pytest

from jointdyn import cli, examples, io
from jointdyn.history import History, play, sample_history, sample_times
from jointdyn.simulate import simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _models():
    return {"sdf": examples.single_dof(0.5), "two-dof": io.load_model(EXAMPLES / "two_dof.toml")}


@pytest.mark.parametrize("name", ["sdf", "two-dof"])
def test_sliders_account_for_the_friction_work_and_end_where_the_integrator_ends(name):
    """Independent of the reconstruction: the exact method sums friction work and keeps the final sliders."""
    model = _models()[name]
    t_end = 80.0
    response, history = sample_history(model, t_end, 0.25)
    joints = model.structure.joints
    slip = np.array([joint.slip_force for joint in joints])
    # on the full grid (samples and events) the slider travel times the slip force is the friction work
    stretch = model.structure.connections @ response.displacement
    x_crit = np.array([joint.x_crit for joint in joints])
    sliders = play(stretch, x_crit, model.structure.release_sliders(model.initial_displacement))
    work = float(np.sum(slip * np.abs(np.diff(sliders, axis=1)).sum(axis=1)))
    assert response.n_events > 4
    assert work == pytest.approx(response.energy.friction, rel=1e-10)
    np.testing.assert_allclose(sliders[:, -1], response.final_sliders, rtol=1e-10, atol=1e-14)
    # the sampled forces obey the friction law
    assert np.all(np.abs(history.joint_force) <= slip[:, None] * (1 + 1e-10))
    stiffness = np.array([joint.stiffness for joint in joints])
    np.testing.assert_allclose(history.joint_force, stiffness[:, None] * (
        model.structure.connections @ history.displacement - history.slider), atol=1e-12)


def test_samples_are_the_plain_simulation_at_those_times():
    model = _models()["two-dof"]
    response, history = sample_history(model, 30.0, 0.5)
    np.testing.assert_allclose(history.time, 0.5 * np.arange(61))
    plain = simulate(model, 30.0, output_times=history.time)
    np.testing.assert_allclose(history.displacement, plain.displacement, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(history.velocity, plain.velocity, rtol=1e-12, atol=1e-14)
    assert history.displacement.shape == (2, 61) and history.slider.shape == (1, 61)
    assert not history.displacement.flags.writeable


def test_history_files(tmp_path):
    _, history = sample_history(_models()["sdf"], 10.0, 0.5)
    history.write(tmp_path / "h.csv")
    with open(tmp_path / "h.csv", newline="") as stream:
        rows = list(csv.reader(stream))
    assert rows[0] == ["time", "displacement:x1", "velocity:x1", "slider:J1", "joint_force:J1"]
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 1], history.displacement[0])  # full precision
    history.write(tmp_path / "h.npz")
    with np.load(tmp_path / "h.npz") as data:
        np.testing.assert_array_equal(data["slider"], history.slider)
        assert data["dof_names"].tolist() == ["x1"] and data["joint_names"].tolist() == ["J1"]
    with pytest.raises(ValueError, match="history file must end in .csv, .npz, .parquet"):
        history.write(tmp_path / "h.txt")
    with pytest.raises(ValueError, match="`dofs`: no DOF named 'x9'"):
        history.write(tmp_path / "h.csv", dofs=["x9"])


def test_parquet_history(tmp_path):
    parquet = pytest.importorskip("pyarrow.parquet", reason="pyarrow (the `parquet` extra) is not installed")
    _, history = sample_history(_models()["sdf"], 10.0, 0.5)
    history.write(tmp_path / "h.parquet")
    table = parquet.read_table(tmp_path / "h.parquet")
    np.testing.assert_array_equal(table.column("joint_force:J1").to_numpy(), history.joint_force[0])


def test_sampling_refusals():
    assert sample_times(1.0, 0.25).tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert sample_times(1.0, 0.3)[-1] == pytest.approx(0.9)
    with pytest.raises(ValueError, match="`sample_dt` must be positive"):
        sample_times(1.0, 0.0)
    with pytest.raises(TypeError, match="`model` must be a Model"):
        sample_history("model", 1.0, 0.1)


def test_history_without_joints():
    model = _models()["sdf"]
    from dataclasses import replace

    linear = replace(model, structure=replace(model.structure, joints=(), connections=np.zeros((0, 1))))
    _, history = sample_history(linear, 5.0, 1.0)
    assert history.slider.shape == (0, 6) and isinstance(history, History)


def test_cli_simulate_history(tmp_path, capsys):
    out = tmp_path / "h.csv"
    code = cli.main(["simulate", str(EXAMPLES / "two_dof.toml"), "--t-end", "20", "--history", str(out),
                     "--sample-dt", "0.5", "--dofs", "x1"])
    printed, err = capsys.readouterr()
    assert code == 0, err
    assert "history: 41 samples every 0.5 written to" in printed
    header = out.read_text().splitlines()[0]
    assert header == "time,displacement:x1,velocity:x1,slider:J1,joint_force:J1"
    for args, message in ((["--sample-dt", "0.5"], "`--sample-dt` applies to `--history` only"),
                          (["--history", str(tmp_path / "h.txt")], "`--history` must end in .csv, .npz, .parquet")):
        code = cli.main(["simulate", str(EXAMPLES / "two_dof.toml"), "--t-end", "20", *args])
        _, err = capsys.readouterr()
        assert code == 2 and message in err
    assert not (tmp_path / "h.txt").exists()
