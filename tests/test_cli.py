"""The command line end to end: outputs, JSON keys, and one-line refusals with exit code 2."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jointdyn import cli

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SDF = EXAMPLES / "sdf_eps05.toml"
TWO_DOF = EXAMPLES / "two_dof.toml"


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_exact_json(tmp_path, capsys):
    path = tmp_path / "sim.json"
    plot = tmp_path / "sim.png"
    code, out, err = run(capsys, "simulate", SDF, "--t-end", "60", "--json", path, "--plot", plot)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert set(data) >= {"method", "dofs", "extrema", "rest_position", "n_events", "energy", "wall_time_s"}
    assert data["method"] == "exact" and data["dofs"] == ["x1"]
    extrema = data["extrema"]["x1"]
    assert len(extrema) > 5 and all(t > 0 for t, _ in extrema)
    energy = data["energy"]
    residual = energy["initial"] - energy["remaining"] - energy["viscous"] - energy["friction"]
    assert abs(residual) < 1e-10 * energy["initial"]
    assert plot.stat().st_size > 1000


def test_simulate_rk4_with_dt(tmp_path, capsys):
    path = tmp_path / "rk4.json"
    code, _, err = run(capsys, "simulate", SDF, "--method", "rk4", "--dt", "0.01", "--t-end", "20", "--json", path)
    assert code == 0, err
    assert json.loads(path.read_text())["method"] == "rk4"


@pytest.mark.parametrize("method", ["half-cycle", "amplitude-averaging"])
def test_estimate_json(tmp_path, capsys, method):
    path = tmp_path / "est.json"
    code, _, err = run(capsys, "estimate", SDF, "--method", method, "--t-end", "60", "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert data["method"] == method and len(data["extrema"]["x1"]) > 5
    if method == "amplitude-averaging":
        assert set(data) >= {"stiffness", "damping", "omega", "zeta", "B0_star"}
        assert data["B0_star"]["J1"] == pytest.approx(5.0)


def test_optimize_average_damping(tmp_path, capsys):
    path = tmp_path / "opt.json"
    code, _, err = run(capsys, "optimize", SDF, "--joint", "J1", "--criterion", "average-damping", "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert data["B0_star"] == pytest.approx(3.1626, abs=1e-3)
    assert data["normal_load"] == pytest.approx(data["slip_force"] / 0.25)
    assert set(data) >= {"criterion", "joint", "slip_force", "normal_load", "B0_star", "objective"}


def test_optimize_range_needs_range(capsys):
    code, _, err = run(capsys, "optimize", SDF, "--joint", "J1", "--criterion", "range")
    assert code == 2 and "--range" in err and len(err.strip().splitlines()) == 1


def test_compare_prints_a_table(tmp_path, capsys):
    path = tmp_path / "cmp.json"
    code, out, err = run(capsys, "compare", SDF, "--t-end", "40", "--json", path)
    assert code == 0, err
    for method in ("exact", "rk4", "half-cycle", "amplitude-averaging"):
        assert method in out
    rows = json.loads(path.read_text())["rows"]
    assert {row["method"] for row in rows} >= {"exact", "rk4", "half-cycle", "amplitude-averaging"}


BAD_MODELS = {
    "unknown key": ("[[dof]]\nname='x1'\nmass=1.0\ncolour='red'\n[initial]\ndisplacement={x1=1.0}\n", "unknown key"),
    "missing field": ("[[dof]]\nname='x1'\n[initial]\ndisplacement={x1=1.0}\n", "missing field `mass`"),
    "negative mass": ("[[dof]]\nname='x1'\nmass=-1.0\n[initial]\ndisplacement={x1=1.0}\n", "must be positive"),
    "zero stiffness": ("[[dof]]\nname='x1'\nmass=1.0\n[[spring]]\nbetween=['x1','ground']\nstiffness=0.0\n"
                       "[initial]\ndisplacement={x1=1.0}\n", "must be positive"),
    "bad slip force": ("[[dof]]\nname='x1'\nmass=1.0\n[[joint]]\nname='J1'\nbetween=['x1','ground']\nstiffness=1.0\n"
                       "slip_force=-2.0\n[initial]\ndisplacement={x1=1.0}\n", "`slip_force` must be positive"),
    "nan": ("[[dof]]\nname='x1'\nmass=nan\n[initial]\ndisplacement={x1=1.0}\n", "must be finite"),
    "unknown dof": ("[[dof]]\nname='x1'\nmass=1.0\n[initial]\ndisplacement={x7=1.0}\n", "unknown DOF 'x7'"),
}


@pytest.mark.parametrize("case", sorted(BAD_MODELS))
def test_bad_models_give_one_line_and_exit_2(tmp_path, capsys, case):
    text, message = BAD_MODELS[case]
    model = tmp_path / "bad.toml"
    model.write_text(text)
    out_json = tmp_path / "out.json"
    code, _, err = run(capsys, "simulate", model, "--json", out_json)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and message in err
    assert "Traceback" not in err
    assert not out_json.exists()


def test_measured_loop_not_closed(tmp_path, capsys):
    loops = tmp_path / "loops.csv"
    loops.write_text("amplitude,displacement,force\n1.0,1.0,0.5\n1.0,0.0,0.1\n1.0,-1.0,-0.5\n1.0,0.0,-0.1\n1.0,0.7,0.2\n"
                     "2.0,2.0,1.0\n2.0,0.0,0.2\n2.0,-2.0,-1.0\n2.0,0.0,-0.2\n2.0,1.0,0.5\n")
    model = tmp_path / "m.toml"
    model.write_text("[[dof]]\nname='x1'\nmass=1.0\n[[joint]]\nname='J1'\ntype='measured'\nloops='loops.csv'\n"
                     "between=['x1','ground']\n[initial]\ndisplacement={x1=1.0}\n")
    code, _, err = run(capsys, "estimate", model, "--method", "amplitude-averaging")
    assert code == 2 and "closed" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("args", [
    ["simulate"],
    ["simulate", str(SDF), "--method", "euler"],
    ["simulate", str(SDF), "--t-end", "-3"],
    ["simulate", str(SDF), "--t-end", "nan"],
    ["estimate", str(SDF)],
    ["optimize", str(SDF), "--joint", "J1", "--criterion", "fast"],
    ["frobnicate"],
])
def test_bad_options_give_one_line_and_exit_2(capsys, args):
    code, _, err = run(capsys, *args)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_missing_model_file(capsys):
    code, _, err = run(capsys, "simulate", "no/such/model.toml")
    assert code == 2 and "no such model file" in err


def test_measured_joint_refused_by_time_integration(tmp_path, capsys):
    from jointdyn.joints import jenkins, measured

    joint = jenkins.JenkinsJoint("J", 0.5, 0.5)
    measured.write_loops_csv(tmp_path / "loops.csv", measured.jenkins_loops(joint, [0.5, 1.0, 2.0, 4.0, 6.0], 400))
    model = tmp_path / "m.toml"
    model.write_text("[[dof]]\nname='x1'\nmass=1.0\n[[spring]]\nbetween=['x1','ground']\nstiffness=0.5\n"
                     "[[joint]]\nname='J1'\ntype='measured'\nloops='loops.csv'\nbetween=['x1','ground']\n"
                     "[initial]\ndisplacement={x1=5.0}\n")
    code, _, err = run(capsys, "simulate", model)
    assert code == 2 and "force law" in err and "J1" in err
    code, _, err = run(capsys, "estimate", model, "--method", "amplitude-averaging", "--t-end", "30")
    assert code == 0, err


def test_console_script_is_installed():
    script = Path(sys.executable).parent / "jointdyn"
    assert script.exists(), "the `jointdyn` console script is not installed next to the interpreter"
    result = subprocess.run([str(script), "--help"], capture_output=True, text=True)
    assert result.returncode == 0 and "reproduce" in result.stdout


@pytest.mark.parametrize("variant", ["appendix", "physical"])
def test_estimate_multi_dof_modes_json(tmp_path, capsys, variant):
    path = tmp_path / "modes.json"
    code, _, err = run(capsys, "estimate", TWO_DOF, "--method", "amplitude-averaging", "--modal-variant", variant,
                       "--t-end", "50", "--json", path)
    assert code == 0, err
    modes = json.loads(path.read_text())["modes"]
    assert len(modes) == 2 and modes[0]["omega"] < modes[1]["omega"]
    for mode in modes:
        assert set(mode) >= {"omega", "zeta", "shape", "modal_initial_displacement", "B0_star", "iterations"}
        shape = mode["shape"]
        assert set(shape) == {"x1", "x2"}
        # mass-normalised with the unit masses of the example
        assert shape["x1"] ** 2 + shape["x2"] ** 2 == pytest.approx(1.0, rel=1e-12)
    # x0 = (1, -1): y_i0 = u_i . x0
    for mode in modes:
        assert mode["modal_initial_displacement"] == pytest.approx(mode["shape"]["x1"] - mode["shape"]["x2"], rel=1e-9)


def test_simulate_with_modes_reports_modal_extrema(tmp_path, capsys):
    modes = tmp_path / "modes.json"
    run(capsys, "estimate", TWO_DOF, "--method", "amplitude-averaging", "--t-end", "50", "--json", modes)
    path = tmp_path / "sim.json"
    code, _, err = run(capsys, "simulate", TWO_DOF, "--modes", modes, "--t-end", "50", "--json", path)
    assert code == 0, err
    modal = json.loads(path.read_text())["modal_extrema"]
    assert set(modal) == {"mode 1", "mode 2"} and len(modal["mode 2"]) > len(modal["mode 1"]) > 5
    # the same labels as the estimate's extrema
    assert set(modal) == set(json.loads(modes.read_text())["extrema"])


def test_optimize_multi_dof_mode(tmp_path, capsys):
    path = tmp_path / "opt.json"
    code, out, err = run(capsys, "optimize", TWO_DOF, "--mode", "2", "--joints", "J1", "--criterion",
                         "friction-damping-ratio", "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert data["mode"] == 2 and data["joints"] == ["J1"]
    assert data["modes"][1]["friction_zeta_after"] >= data["modes"][1]["friction_zeta_before"]
    assert "mode 1" in out and "mode 2" in out


def test_compare_multi_dof(capsys):
    code, out, err = run(capsys, "compare", TWO_DOF, "--t-end", "40")
    assert code == 0, err
    assert "amplitude-averaging (appendix)" in out and "amplitude-averaging (physical)" in out
    assert "half-cycle (physical)" in out


def test_bad_modes_file(tmp_path, capsys):
    bad = tmp_path / "modes.json"
    bad.write_text(json.dumps({"modes": [{"shape": {"x1": 1.0}}]}))
    code, _, err = run(capsys, "simulate", TWO_DOF, "--modes", bad)
    assert code == 2 and "shape" in err and len(err.strip().splitlines()) == 1


def test_half_cycle_multi_dof_is_modal(tmp_path, capsys):
    path = tmp_path / "hc.json"
    code, _, err = run(capsys, "estimate", TWO_DOF, "--method", "half-cycle", "--t-end", "50", "--json", path)
    assert code == 0, err
    assert set(json.loads(path.read_text())["extrema"]) == {"mode 1", "mode 2"}


def test_simulate_tracks_only_the_listed_dofs(tmp_path, capsys):
    path = tmp_path / "sim.json"
    code, out, err = run(capsys, "simulate", TWO_DOF, "--t-end", "20", "--dofs", "x2", "--json", path,
                         "--plot", tmp_path / "p.png")
    assert code == 0, err
    data = json.loads(path.read_text())
    assert list(data["extrema"]) == ["x2"] and len(data["extrema"]["x2"]) > 3
    code, _, err = run(capsys, "simulate", TWO_DOF, "--dofs", "x9")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--dofs" in err


def test_simulate_stuck_modal_reduced_basis(tmp_path, capsys):
    path = tmp_path / "sim.json"
    code, _, err = run(capsys, "simulate", EXAMPLES / "truss.toml", "--method", "stuck-modal", "--n-modes", "12",
                       "--t-end", "0.3", "--dofs", "n80.y", "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert list(data["extrema"]) == ["n80.y"] and len(data["extrema"]["n80.y"]) >= 1
    for args in (["--n-modes", "4"], ["--method", "stuck-modal", "--n-modes", "0"]):
        code, _, err = run(capsys, "simulate", TWO_DOF, *args)
        assert code == 2 and len(err.strip().splitlines()) == 1 and "--n-modes" in err


IWAN = EXAMPLES / "iwan_sdf.toml"


def test_backbone_json_of_one_route_on_a_model_without_initial(tmp_path, capsys):
    path, plot = tmp_path / "bb.json", tmp_path / "bb.png"
    code, out, err = run(capsys, "backbone", IWAN, "--amplitudes", "0.01", "1", "9", "--json", path, "--plot", plot)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert data["method"] == "describing-function" and data["mode"] == 1 and data["harmonics"] == 1
    assert len(data["points"]) == 9
    assert set(data["points"][0]) == {"amplitude", "omega", "zeta", "dissipated_energy", "A1"}
    assert set(data["points"][0]["A1"]) == {"x1"}
    assert plot.stat().st_size > 1000 and "describing-function" in out


def test_backbone_several_routes_on_one_plot_and_json(tmp_path, capsys):
    path, plot = tmp_path / "bb.json", tmp_path / "bb.png"
    code, out, err = run(capsys, "backbone", SDF, "--method", "describing-function", "epmc", "qsma",
                         "--harmonics", "3", "--damping", "masing", "--amplitudes", "0.5", "20", "7",
                         "--json", path, "--plot", plot)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert [b["method"] for b in data["backbones"]] == ["describing-function", "epmc", "qsma"]
    epmc = data["backbones"][1]
    assert epmc["harmonics"] == 3 and epmc["points"][0]["convergence"]["harmonics"] == 5
    assert data["backbones"][2]["damping_model"] == "masing"
    code, _, err = run(capsys, "backbone", SDF, "--method", "epmc", "--harmonics", "auto", "--tolerance", "1e-3",
                       "--amplitudes", "2", "20", "3", "--json", path)
    assert code == 0, err
    assert json.loads(path.read_text())["points"][0]["harmonics"] >= 1


@pytest.mark.parametrize("args, text", [
    (["--harmonics", "3"], "--harmonics"),
    (["--method", "epmc", "--harmonics", "two"], "--harmonics"),
    (["--damping", "loop"], "--damping"),
    (["--mode", "2"], "mode"),
    (["--amplitudes", "1", "0.1", "x"], "--amplitudes"),
])
def test_backbone_refuses_bad_options_in_one_line(capsys, args, text):
    code, _, err = run(capsys, "backbone", SDF, *args)
    assert code == 2 and text in err and len(err.strip().splitlines()) == 1


def test_estimate_backbone_with_a_route(tmp_path, capsys):
    path = tmp_path / "est.json"
    code, out, err = run(capsys, "estimate", SDF, "--method", "backbone", "--route", "qsma", "--t-end", "40",
                         "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert data["method"] == "backbone" and data["variant"] == "qsma" and len(data["extrema"]["x1"]) > 5
    code, _, err = run(capsys, "estimate", SDF, "--method", "half-cycle", "--route", "epmc")
    assert code == 2 and "--route" in err


def test_fit_iwan_prints_a_joint_table_and_the_residual(tmp_path, capsys):
    from jointdyn.joints.iwan import IwanJoint
    from jointdyn.joints.loops_csv import write_loops_csv

    truth = IwanJoint("t", 3.0, 2.0, -0.4, 0.6)
    csv = tmp_path / "loops.csv"
    write_loops_csv(csv, {float(a): truth.loop(float(a), 121) for a in truth.phi_max * np.array([0.1, 0.4, 1.2])})
    path = tmp_path / "fit.json"
    code, out, err = run(capsys, "fit-iwan", csv, "--name", "bolt", "--json", path)
    assert code == 0, err
    assert 'type = "iwan"' in out and "fit residual" in out
    data = json.loads(path.read_text())
    assert data["chi"] == pytest.approx(-0.4, abs=1e-4) and data["residual"] < 1e-6


def test_bench_and_demo_know_the_backbone_sections():
    parser = cli.build_parser()
    assert parser.parse_args(["bench", "--sections", "backbone"]).sections == ["backbone"]
    assert parser.parse_args(["demo", "backbones"]).example == "backbones"


def test_estimate_swing_map_json_and_plot(tmp_path, capsys):
    path, plot = tmp_path / "map.json", tmp_path / "map.png"
    code, out, err = run(capsys, "estimate", SDF, "--method", "swing-map", "--t-end", "60", "--json", path,
                         "--plot", plot)
    assert code == 0, err
    assert "swing-map (single-dof)" in out
    data = json.loads(path.read_text())
    assert {"method", "extrema", "rest_position", "lock_in_time", "swings", "wall_time_s"} <= set(data)
    assert data["method"] == "swing-map" and set(data["extrema"]) == {"x1"}
    assert all(set(swing) == {"t", "amplitude", "slipping"} for swing in data["swings"])
    assert plot.stat().st_size > 1000
    path = tmp_path / "two.json"
    code, out, err = run(capsys, "estimate", TWO_DOF, "--method", "swing-map", "--dofs", "x1", "--t-end", "30",
                         "--json", path)
    assert code == 0, err
    data = json.loads(path.read_text())
    assert set(data["extrema"]) == {"x1"} and "mode 1" in data["modal_extrema"]


def test_estimate_swing_map_route_is_forced_from_the_command_line(tmp_path, capsys):
    path = tmp_path / "map.json"
    code, out, err = run(capsys, "estimate", TWO_DOF, "--method", "swing-map", "--route", "map", "--t-end", "30",
                         "--json", path)
    assert code == 0, err
    assert "swing-map (map)" in out and json.loads(path.read_text())["route"] == "map"
    code, _, err = run(capsys, "estimate", SDF, "--method", "swing-map", "--route", "epmc")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "`route`" in err
    code, _, err = run(capsys, "estimate", SDF, "--method", "backbone", "--route", "map")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "route" in err


def test_estimate_dofs_is_refused_for_the_averaging_methods(capsys):
    code, out, err = run(capsys, "estimate", SDF, "--method", "half-cycle", "--dofs", "x1")
    assert code == 2 and "`--dofs` does not apply" in err


def test_the_names_the_parser_lists_are_the_librarys():
    # the parser names these without importing the library modules (start-up); they must not drift apart
    from jointdyn import backbone, benchmark, optimize
    from jointdyn.estimate import swing_map

    assert cli.BENCH_SECTIONS == benchmark.SECTIONS
    assert cli.CRITERIA == tuple(optimize.CRITERIA)
    assert cli.BACKBONE_ROUTES == tuple(backbone.METHODS)
    assert cli.SWING_MAP_ROUTES == tuple(swing_map.ROUTES)
