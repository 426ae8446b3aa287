"""Hostile but realistic use: output paths, signals and killed workers, bad input, and the modal iteration.

Each case is bounded in time (subprocesses have timeouts). The command-line
model is the single DOF of the issue: m = 1, k = 0.5, c = 0.02, joint J1 to
ground with k_d = 0.5 and slip force 0.5, x0 = 5 (examples/sdf_eps05.toml).
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from jointdyn import cli, examples, io, optimize, sweep
from jointdyn.estimate import AmplitudeAveraging, HalfCycle
from jointdyn.joints import measured
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Structure

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SDF = EXAMPLES / "sdf_eps05.toml"
TWO_DOF = EXAMPLES / "two_dof.toml"
TRUSS = EXAMPLES / "truss.toml"


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str) -> bool:
    return len(err.strip().splitlines()) == 1 and "Traceback" not in err


def jointdyn_command(*args) -> list[str]:
    return [sys.executable, "-c", "import sys; from jointdyn.cli import main; sys.exit(main())", *map(str, args)]


# -- outputs ----------------------------------------------------------------------------------
def test_json_onto_a_full_device_is_an_error_and_keeps_the_device(tmp_path, capsys):
    full = tmp_path / "full"
    try:
        os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))  # the device of /dev/full
    except (PermissionError, OSError):
        pytest.skip("creating a device node needs root")
    code, _, err = run(capsys, "simulate", SDF, "--t-end", "10", "--json", full)
    assert code == 2 and one_line(err) and "No space left on device" in err
    assert stat.S_ISCHR(os.stat(full).st_mode)  # still the device, not a regular file


def test_json_through_a_pipe_and_a_symbolic_link(tmp_path, capsys):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = {}

    def reader():
        with open(fifo, "rb") as stream:
            received["data"] = stream.read()

    thread = threading.Thread(target=reader, daemon=True)
    thread.start()
    code, _, err = run(capsys, "simulate", SDF, "--t-end", "10", "--json", fifo)
    thread.join(timeout=20)
    assert code == 0, err
    assert json.loads(received["data"])["method"] == "exact"
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    target, link = tmp_path / "target.json", tmp_path / "link.json"
    target.write_text("old")
    link.symlink_to(target)
    code, _, err = run(capsys, "simulate", SDF, "--t-end", "10", "--json", link)
    assert code == 0, err
    assert link.is_symlink() and json.loads(target.read_text())["method"] == "exact"


def test_no_figure_without_its_json(tmp_path, capsys):
    folder = tmp_path / "adir"
    folder.mkdir()
    plot = tmp_path / "p.png"
    code, _, err = run(capsys, "simulate", SDF, "--t-end", "10", "--plot", plot, "--json", folder)
    assert code == 2 and one_line(err) and "is a directory" in err and "--json" in err
    assert not plot.exists()
    assert list(folder.iterdir()) == [] and not any(p.name.startswith(".") for p in tmp_path.iterdir())


def test_json_under_a_file_is_refused_before_the_run(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(SDF.read_text())
    code, _, err = run(capsys, "simulate", model, "--t-end", "10", "--json", model / "out.json")
    assert code == 2 and one_line(err) and "is not a directory" in err and "Errno" not in err


def test_a_resumed_sweep_never_copies_a_nan_cell(tmp_path):
    spec = sweep.SweepSpec(examples.single_dof(0.5), t_end=60.0, slip_factors=[0.5, 1.0, 2.0])
    path = tmp_path / "t.csv"
    first = sweep.run_sweep(spec, path, executor="serial", max_points=2)
    assert len(first.rows) == 2
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    cells = lines[1].split(",")
    cells[header.index("zeta_measured.x1")] = "nan"
    path.write_text("\n".join([lines[0], ",".join(cells), lines[2]]) + "\n")
    table = sweep.run_sweep(spec, path, executor="serial")
    assert table.complete and table.n_resumed == 1 and table.n_computed == 2
    assert "nan" not in path.read_text().lower()


def test_bad_output_paths_of_the_library_name_the_path(tmp_path):
    from jointdyn import output

    with pytest.raises(output.OutputError, match="is a directory"):
        output.write(tmp_path, b"x")
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(output.OutputError, match="is not a directory"):
        output.write(blocker / "x.json", b"x")


# -- bounded work ------------------------------------------------------------------------------
def test_verification_points_are_bounded(capsys):
    code, _, err = run(capsys, "optimize", SDF, "--joint", "J1", "--criterion", "average-damping", "--verify",
                       "--verify-points", "100000")
    assert code == 2 and one_line(err) and "--verify-points" in err and "1000" in err


def test_an_oversized_truss_is_refused_in_one_line(tmp_path, capsys):
    model = tmp_path / "big.toml"
    model.write_text("[truss]\nn_bays = 2000\n")
    code, _, err = run(capsys, "simulate", model)
    assert code == 2 and one_line(err) and "`n_bays` must be at most 200" in err


# -- signals and workers -----------------------------------------------------------------------
def processes_in_session(session: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[3]) == session and fields[0] != "Z":
                found.append(int(entry.name))
    return found


def wait_for(condition, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_workers_die_with_a_killed_sweep(tmp_path):
    out = tmp_path / "t.csv"
    process = subprocess.Popen(jointdyn_command("sweep", TWO_DOF, "--slip-factors", "0.3", "3", "40", "--t-end", "3000",
                                                "--workers", "2", "--out", out),
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        assert wait_for(lambda: len(processes_in_session(process.pid)) >= 3, 60), "the pool did not start"
        os.kill(process.pid, signal.SIGKILL)
        process.wait(timeout=10)
        assert wait_for(lambda: not processes_in_session(process.pid), 20), processes_in_session(process.pid)
    finally:
        for pid in processes_in_session(process.pid):
            os.kill(pid, signal.SIGKILL)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")
def test_ctrl_c_of_a_sweep_is_one_line_130_and_resumable(tmp_path):
    out = tmp_path / "t.csv"
    process = subprocess.Popen(jointdyn_command("sweep", TWO_DOF, "--slip-factors", "0.3", "3", "40", "--t-end", "3000",
                                                "--workers", "2", "--out", out),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        assert wait_for(lambda: len(processes_in_session(process.pid)) >= 3 and out.exists(), 60)
        os.killpg(process.pid, signal.SIGINT)  # what a terminal sends: the whole group
        _, err = process.communicate(timeout=30)
        err = err.decode()
        assert process.returncode == 130 and one_line(err) and "interrupted" in err, err
        assert wait_for(lambda: not processes_in_session(process.pid), 20)
        table = sweep.run_sweep(sweep.SweepSpec(io.load_model(TWO_DOF), t_end=3000.0,
                                                slip_factors=np.geomspace(0.3, 3.0, 40)), out, max_points=1,
                                executor="serial")  # the log is a valid, resumable sweep
        assert table.n_resumed + table.n_computed == len(table.rows)
    finally:
        for pid in processes_in_session(process.pid):
            os.kill(pid, signal.SIGKILL)


def test_ctrl_c_of_a_simulation_writes_nothing(tmp_path):
    out = tmp_path / "sim.json"
    process = subprocess.Popen(jointdyn_command("simulate", TRUSS, "--method", "stuck-modal", "--json", out),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    time.sleep(4.0)
    os.killpg(process.pid, signal.SIGINT)
    _, err = process.communicate(timeout=30)
    err = err.decode()
    assert process.returncode == 130 and one_line(err) and "interrupted" in err, err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_an_unreachable_scheduler_fails_fast_and_leaves_nothing(tmp_path, capsys):
    pytest.importorskip("dask.distributed")
    out = tmp_path / "t.csv"
    start = time.monotonic()
    code, _, err = run(capsys, "sweep", SDF, "--slip-factors", "1", "2", "2", "--scheduler", "tcp://127.0.0.1:9",
                       "--out", out)
    assert code == 2 and one_line(err) and "cannot reach the Dask scheduler" in err
    assert time.monotonic() - start < 20
    assert list(tmp_path.iterdir()) == []


# -- one line for every error ------------------------------------------------------------------
def test_huge_model_values_are_refused_in_one_line(tmp_path, capsys):
    for old, new in (("mass = 1.0", "mass = 1e308"), ("stiffness = 0.5\nfriction", "stiffness = 1e308\nfriction"),
                     ("normal_load = 2.0", "normal_load = 1e308")):
        model = tmp_path / "m.toml"
        model.write_text(SDF.read_text().replace(old, new))
        code, _, err = run(capsys, "simulate", model, "--t-end", "10")
        assert code == 2 and one_line(err) and "magnitude below 1e+100" in err, err


def test_a_free_body_gets_a_clear_message(tmp_path, capsys):
    model = tmp_path / "free.toml"
    model.write_text("[[dof]]\nname='x1'\nmass=1.0\n[[dof]]\nname='x2'\nmass=1.0\n[[joint]]\nname='J1'\n"
                     "between=['x1','x2']\nstiffness=1.0\nslip_force=0.1\n[initial]\ndisplacement={x1=1.0}\n")
    # the free-free structure is integrated over 30 periods of its one elastic mode; the estimates, which
    # need a structure without rigid-body motion when its joints are stuck, say so
    code, _, err = run(capsys, "simulate", model)
    assert code == 0 and err == "", err
    for command in ("compare", "estimate"):
        extra = ["--method", "amplitude-averaging"] if command == "estimate" else []
        code, _, err = run(capsys, command, model, *extra)
        assert code == 2 and one_line(err) and "rigid-body" in err, err


def test_an_internal_failure_is_one_line_exit_1(capsys, monkeypatch):
    def broken(path):
        raise KeyError("surprise")

    monkeypatch.setattr(io, "load_model", broken)
    code = cli.main(["simulate", str(SDF)])
    _, err = capsys.readouterr()
    assert code == 1 and one_line(err) and "internal error (KeyError)" in err


# -- nothing silently wrong -------------------------------------------------------------------
def test_complex_input_is_refused(tmp_path, capsys):
    np.save(tmp_path / "m.npy", np.array([[1.0 + 1e-3j]]))
    np.save(tmp_path / "k.npy", np.array([[1.0]]))
    model = tmp_path / "m.toml"
    model.write_text("[matrices]\nmass='m.npy'\nstiffness='k.npy'\ndofs=['x1']\n[initial]\ndisplacement={x1=1.0}\n")
    code, _, err = run(capsys, "simulate", model, "--t-end", "10")
    assert code == 2 and one_line(err) and "complex" in err and "m.npy" in err
    with pytest.raises(TypeError, match="`mass` must hold real numbers"):
        Structure(mass=[[1 + 1j]], stiffness=[[1.0]], damping=[[0.0]])


def test_library_refusals_name_the_argument():
    model = examples.single_dof(0.5)
    with pytest.raises(ValueError, match="`amplitude_range` must be a pair"):
        optimize.optimize(model, "J1", "range", amplitude_range=(1.0, 2.0, 3.0))
    with pytest.raises(TypeError, match="`model` must be a Model"):
        optimize.optimize(None, "J1")
    with pytest.raises(TypeError, match="`data` must be a parsed TOML document"):
        io.parse_model([])
    with pytest.raises(TypeError, match="`max_iterations` must be an integer"):
        AmplitudeAveraging(max_iterations=2.5)


def test_multi_dof_optimize_verify_runs(tmp_path, capsys):
    path = tmp_path / "o.json"
    code, _, err = run(capsys, "optimize", TWO_DOF, "--joint", "J1", "--mode", "2", "--criterion",
                       "friction-damping-ratio", "--verify", "--verify-points", "3", "--t-end", "200", "--json", path)
    assert code == 0, err
    verification = json.loads(path.read_text())["verification"]
    assert verification["mode"] == 2 and len(verification["measured"]) == 3


# -- files as spreadsheets save them, and messages ----------------------------------------------
def test_loops_csv_with_byte_order_mark_and_crlf_is_read(tmp_path):
    joint = JenkinsJoint("J", 0.5, 0.5)
    plain = tmp_path / "plain.csv"
    measured.write_loops_csv(plain, measured.jenkins_loops(joint, [0.5, 1.0, 2.0, 4.0], 41))
    excel = tmp_path / "excel.csv"
    excel.write_bytes(b"\xef\xbb\xbf" + plain.read_bytes().replace(b"\n", b"\r\n"))
    a, b = measured.read_loops_csv(plain), measured.read_loops_csv(excel)
    assert list(a) == list(b)
    for key in a:
        np.testing.assert_array_equal(a[key][1], b[key][1])


def test_file_messages_name_the_file(tmp_path, capsys):
    (tmp_path / "loops").mkdir()
    model = tmp_path / "m.toml"
    model.write_text("[[dof]]\nname='x1'\nmass=1.0\n[[spring]]\nbetween=['x1','ground']\nstiffness=0.5\n"
                     "[[joint]]\nname='J1'\ntype='measured'\nloops='loops'\nbetween=['x1','ground']\n"
                     "[initial]\ndisplacement={x1=1.0}\n")
    code, _, err = run(capsys, "estimate", model, "--method", "half-cycle")
    assert code == 2 and one_line(err) and "is a directory" in err
    np.save(tmp_path / "s.npy", np.array([["a"]]))
    model.write_text("[matrices]\nmass='s.npy'\nstiffness='s.npy'\ndofs=['x1']\n[initial]\ndisplacement={x1=1.0}\n")
    code, _, err = run(capsys, "simulate", model)
    assert code == 2 and one_line(err) and "s.npy" in err
    binary = tmp_path / "b.toml"
    binary.write_bytes(b"\xff\xfe\x00name")
    code, _, err = run(capsys, "simulate", binary)
    assert code == 2 and one_line(err) and "b.toml" in err and "UTF-8" in err


# -- the modal iteration ------------------------------------------------------------------------
def truss_model(n_bays, bays, load):
    from jointdyn.truss import MemberSelection, TrussSpec, build_truss

    return build_truss(TrussSpec(n_bays=n_bays, jointed=MemberSelection(("longeron",), bays),
                                 tip_load=(load, 0.0))).model


@pytest.mark.parametrize("n_bays, bays, requested", [(8, (0, 3), 10), (4, (0, 1), 8), (4, (0, 1), 11)])
def test_a_truncation_never_cuts_a_repeated_pair(n_bays, bays, requested):
    # no joint slips at 60 N: the converged modes are the stuck structure's own, checked with scipy
    from scipy import linalg

    model = truss_model(n_bays, bays, 60.0)
    structure = model.structure
    assert not np.any(structure.release_sliders(model.initial_displacement))
    for method in (AmplitudeAveraging(variant="physical", n_modes=requested),
                   HalfCycle(variant="physical", n_modes=requested)):
        with pytest.warns(UserWarning, match="would cut a cluster"):
            modes = method.modes(structure, model.initial_displacement)
        assert len(modes) == requested + 1
        reference = np.sqrt(linalg.eigvalsh(structure.stuck_stiffness(), structure.mass,
                                            subset_by_index=[0, requested]))
        np.testing.assert_allclose([mode.omega for mode in modes], reference, rtol=1e-9)


@pytest.mark.parametrize("n_bays, bays, load", [(4, (0, 1), 300.0), (8, (0, 3), 60.0), (8, (0, 3), 300.0)])
def test_the_appendix_variant_converges_with_all_modes(n_bays, bays, load):
    # the appendix keeps the shapes of K_o (NOTES.md §3): two passes, shapes K_o's own, frequencies shifted
    model = truss_model(n_bays, bays, load)
    structure = model.structure
    modes = AmplitudeAveraging(variant="appendix", n_modes=None).modes(structure, model.initial_displacement)
    assert modes[0].iterations == 2
    k_o, mass = structure.stiffness, structure.mass
    scale = np.linalg.norm(k_o, 2)
    for mode in modes:  # each shape is an eigenvector of the structure without its joints
        u = mode.shape
        residual = k_o @ u - (u @ k_o @ u) * (mass @ u)
        assert np.linalg.norm(residual) <= 1e-9 * scale * np.linalg.norm(u)
