"""Model files with FE [matrices]: joints and initial state by node, [reduction], jointdyn reduce and reload."""

import json

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sparse

import fe_models
from jointdyn import cli, io
from jointdyn.fe import archive, model_file
from jointdyn.simulate import simulate

JOINTS = """
[[joint]]
name = "tip"
between = ["node 41 z", "ground"]
stiffness = 50.0
slip_force = 0.5
[[joint]]
name = "mid"
between = ["node 11 z", "node 31 z"]
stiffness = 20.0
slip_force = 0.2
"""


@pytest.fixture
def beam_files(tmp_path):
    """A 40-element cantilever (DOFs z, ry of nodes 2..41) as .mtx + DOF map and as .mat."""
    beam = fe_models.cantilever(40)
    scipy.io.mmwrite(tmp_path / "M.mtx", beam.mass, symmetry="symmetric")
    scipy.io.mmwrite(tmp_path / "K.mtx", beam.stiffness)
    scipy.io.mmwrite(tmp_path / "bad.mtx", beam.stiffness + sparse.csr_matrix(([1.0], ([0], [5])), shape=(80, 80)))
    (tmp_path / "dofs.csv").write_text("node,direction\n" + "".join(
        f"{n},{'z' if d == 3 else 'ry'}\n" for n, d in zip(beam.dof_map.nodes, beam.dof_map.directions)))
    scipy.io.savemat(tmp_path / "beam.mat", {"M": sparse.csc_matrix(beam.mass), "K": sparse.csc_matrix(beam.stiffness),
                                             "dofs": np.column_stack([beam.dof_map.nodes, beam.dof_map.directions])})
    return tmp_path, beam


def write(folder, text, name="model.toml"):
    path = folder / name
    path.write_text(text)
    return path


MTX = """
name = "beam"
[matrices]
mass = "M.mtx"
stiffness = "K.mtx"
dof_map = "dofs.csv"
""" + JOINTS


def test_joints_and_initial_displacement_by_node(beam_files):
    folder, beam = beam_files
    model = io.load_model(write(folder, MTX + '[initial]\ndisplacement = { "node 41 z" = 0.01, "n21.ry" = 0.002 }\n'))
    s = model.structure
    assert s.n_dof == 80 and s.dof_names[:2] == ("n2.z", "n2.ry")
    np.testing.assert_array_equal(s.mass, beam.mass.toarray())
    tip, mid_a, mid_b = (s.dof_index(name) for name in ("n41.z", "n11.z", "n31.z"))
    assert s.connections[0, tip] == 1 and np.count_nonzero(s.connections[0]) == 1
    assert s.connections[1, mid_a] == 1 and s.connections[1, mid_b] == -1
    assert model.initial_displacement[tip] == 0.01 and model.initial_displacement[s.dof_index("n21.ry")] == 0.002


def test_mat_file_with_reduction_and_a_load(beam_files):
    folder, beam = beam_files
    text = f"""
name = "beam"
[matrices]
file = "beam.mat"
variables = {{ mass = "M", stiffness = "K", dof_map = "dofs" }}
mass_proportional_damping = 0.1
{JOINTS}
[initial]
load = {{ "node 21 z" = 0.3 }}
[reduction]
modes = 8
keep = ["node 41 ry"]
"""
    model = io.load_model(write(folder, text))
    s = model.structure
    assert s.dof_names == ("n11.z", "n21.z", "n31.z", "n41.z", "n41.ry") + tuple(f"q{k}" for k in range(1, 9))
    # the release state is the stuck static response to the load: exact on the boundary (Craig-Bampton)
    b = np.zeros((2, beam.n_dof))
    b[0, beam.dof_map.find("node 41 z")] = 1
    b[1, beam.dof_map.find("node 11 z")], b[1, beam.dof_map.find("node 31 z")] = 1, -1
    stuck = beam.stiffness.toarray() + b.T @ np.diag([50.0, 20.0]) @ b
    force = np.zeros(beam.n_dof)
    force[beam.dof_map.find("node 21 z")] = 0.3
    x_full = np.linalg.solve(stuck, force)
    for name in s.dof_names[:5]:
        assert model.initial_displacement[s.dof_index(name)] == pytest.approx(x_full[beam.dof_map.find(name)],
                                                                               rel=1e-10)
    np.testing.assert_allclose(model.initial_displacement[5:], 0.0, atol=1e-14)
    np.testing.assert_allclose(np.diag(s.damping)[5:], 0.1, rtol=1e-12)  # alpha M, M_qq = I


def test_reduce_command_writes_a_model_that_loads_back(beam_files, capsys):
    folder, beam = beam_files
    full = write(folder, MTX + '[initial]\ndisplacement = { "node 41 z" = 0.05 }\n[reduction]\nmodes = 6\n')
    out, report = folder / "reduced.npz", folder / "reduction.json"
    code = cli.main(["reduce", str(full), "--modes", "10", "--out", str(out), "--json", str(report)])
    printed, err = capsys.readouterr()
    assert code == 0, err
    assert "Craig-Bampton 80 -> 13 DOFs (3 boundary + 10 fixed-interface modes)" in printed
    assert "lowest stuck modes against the full model: max frequency error" in printed
    data = json.loads(report.read_text())
    assert data["n_full"] == 80 and data["boundary"] == ["n11.z", "n31.z", "n41.z"]
    assert len(data["check"]["mac"]) == 10 and min(data["check"]["mac"]) > 0.99
    matrices, info = archive.read_npz(out)
    assert matrices.dof_map.names()[:3] == ("n11.z", "n31.z", "n41.z") and info["n_full"] == 80
    reduced = write(folder, '[matrices]\nfile = "reduced.npz"\n' + JOINTS +
                    '[initial]\ndisplacement = { "node 41 z" = 0.05 }\n', "reduced.toml")
    model = io.load_model(reduced)
    direct = model_file.read_fe_model(full).model(model_file.read_fe_model(full).reduce(n_modes=10))
    np.testing.assert_allclose(model.structure.stiffness, direct.structure.stiffness, rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(model.structure.connections, direct.structure.connections)
    np.testing.assert_array_equal(model.initial_displacement, direct.initial_displacement)
    response = simulate(model, 2.0, extrema_dofs=["n41.z"])
    assert response.n_events > 2 and abs(response.energy.relative_residual) < 1e-9


def test_a_large_model_needs_a_reduction(tmp_path):
    bar = fe_models.bar(model_file.DENSE_MODEL_LIMIT + 1)
    scipy.io.mmwrite(tmp_path / "M.mtx", bar.mass)
    scipy.io.mmwrite(tmp_path / "K.mtx", bar.stiffness)
    (tmp_path / "dofs.csv").write_text("".join(f"{n},x\n" for n in bar.dof_map.nodes))
    text = '[matrices]\nmass = "M.mtx"\nstiffness = "K.mtx"\ndof_map = "dofs.csv"\n[initial]\nload = { "node 2 x" = 1.0 }\n'
    with pytest.raises(io.ModelError, match="3001 DOFs, more than 3000 to integrate unreduced: add a \\[reduction\\]"):
        io.load_model(write(tmp_path, text))
    model = io.load_model(write(tmp_path, text + "[reduction]\nmodes = 3\n"))
    assert model.structure.n_dof == 4


BAD = [
    (MTX.replace("node 41 z", "node 99 z", 1), "[[joint]] 1: `between` end 'node 99 z': unknown node 99"),
    (MTX.replace("node 41 z", "node 41 x", 1), "node 41 has no DOF in direction 'x'"),
    (MTX.replace("node 41 z", "node 41 w", 1), "direction must be one of x, y, z, rx, ry, rz"),
    (MTX.replace('"node 41 z", "ground"', '"node 41 z", "node 41 z"'), "must name two different ends"),
    (MTX.replace('dof_map = "dofs.csv"', 'dof_map = "none.csv"'), "`dof_map` file"),
    (MTX.replace('dof_map = "dofs.csv"', 'dof_map = "dofs.csv"\ndofs = ["a"]'), "give `dofs` (names) or `dof_map`"),
    ('[matrices]\nfile = "beam.mat"\ndofs = ["a"]\n', "`dofs` names cannot be combined"),
    (MTX.replace('mass = "M.mtx"', 'mass = "M.mtx"\nfile = "beam.mat"'), "give exactly one of `file`"),
    (MTX.replace('stiffness = "K.mtx"', 'stiffness = "bad.mtx"'), "`stiffness` must be symmetric"),
    (MTX + "[initial]\ndisplacement = { \"node 41 z\" = 1.0 }\nload = { \"node 41 z\" = 1.0 }\n",
     "give exactly one of `displacement` and `load`"),
    (MTX + "[initial]\nload = { \"node 77 z\" = 1.0 }\n", "[initial]: `load` DOF 'node 77 z': unknown node 77"),
    (MTX + "[initial]\nload = { \"node 41 z\" = 1.0 }\n[reduction]\nmodes = 4\ncutoff_omega = 100.0\n",
     "give exactly one of `modes` (a count) and `cutoff_omega`"),
    (MTX + "[initial]\nload = { \"node 41 z\" = 1.0 }\n[reduction]\nmodes = -1\n", "`modes` must be an integer >= 0"),
    (MTX + "[initial]\nload = { \"node 41 z\" = 1.0 }\n[reduction]\nmodes = 2\nkeep = [\"node 41 q\"]\n",
     "[reduction]: `keep` DOF 'node 41 q'"),
    (MTX + "[initial]\nload = { \"node 41 z\" = 1.0 }\n[reduction]\nmodes = 99\n", "exceeds the 77 interior DOFs"),
    ('[matrices]\nfile = "beam.mat"\nvariables = { mass = "Mass" }\n[initial]\nload = { "node 2 z" = 1.0 }\n',
     "has no variable 'Mass' for `mass`; its variables are ['K', 'M', 'dofs']"),
    ('[matrices]\nfile = "beam.mat"\nvariables = { dof_map = "dofs", colour = "red" }\n[initial]\nload = { "node 2 z" = 1.0 }\n',
     "unknown key 'colour'"),
    ('[matrices]\ncalculix = "nojob"\n[initial]\nload = { "node 2 z" = 1.0 }\n', "CalculiX DOF file"),
    ('[matrices]\nfile = "beam.mat"\n[initial]\nload = { "node 2 z" = 1.0 }\n', "unknown node 2"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_fe_model_files_are_refused_with_the_reason(beam_files, text, message):
    folder, _ = beam_files
    if "[initial]" not in text:
        text += '[initial]\ndisplacement = { "node 41 z" = 0.01 }\n'
    with pytest.raises(io.ModelError) as info:
        io.load_model(write(folder, text))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_reduce_command_refusals(beam_files, capsys):
    folder, _ = beam_files
    model = write(folder, MTX + '[initial]\ndisplacement = { "node 41 z" = 0.05 }\n')
    for args, message in ((["--out", "r.npz"], "give exactly one of `--modes N` and `--cutoff-omega W`"),
                          (["--modes", "4", "--out", "r.csv"], "`--out` must be a .npz file"),
                          (["--modes", "-2", "--out", "r.npz"], "`--modes` must be at least 0")):
        code = cli.main(["reduce", str(model), *args])
        _, err = capsys.readouterr()
        assert code == 2 and message in err and err.count("\n") == 1
    assert not (folder / "r.npz").exists()
