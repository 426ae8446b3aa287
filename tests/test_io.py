"""Model files: the documented format, matrices from files, and every refusal."""

from pathlib import Path

import numpy as np
import pytest

from jointdyn import io
from jointdyn.joints.jenkins import JenkinsJoint

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

BASE = """
name = "sdf"
[[dof]]
name = "x1"
mass = 1.0
[[spring]]
between = ["x1", "ground"]
stiffness = 0.5
[[damper]]
between = ["x1", "ground"]
damping = 0.02
[[joint]]
name = "J1"
type = "jenkins"
between = ["x1", "ground"]
stiffness = 0.5
slip_force = 0.5
[initial]
displacement = { x1 = 5.0 }
"""


def write(tmp_path, text, name="model.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_documented_example_builds_the_fig_1_system(tmp_path):
    model = io.load_model(write(tmp_path, BASE))
    s = model.structure
    assert s.mass.tolist() == [[1.0]] and s.stiffness.tolist() == [[0.5]] and s.damping.tolist() == [[0.02]]
    assert s.joints == (JenkinsJoint("J1", 0.5, 0.5),)
    assert model.initial_displacement.tolist() == [5.0]
    assert model.name == "sdf"


def test_friction_coefficient_and_normal_load(tmp_path):
    text = BASE.replace("slip_force = 0.5", "friction_coefficient = 0.25\nnormal_load = 2.0")
    joint = io.load_model(write(tmp_path, text)).structure.joints[0]
    assert joint.slip_force == pytest.approx(0.5) and joint.normal_load == pytest.approx(2.0)


def test_two_dof_assembly(tmp_path):
    model = io.load_model(EXAMPLES / "two_dof.toml")
    s = model.structure
    np.testing.assert_array_equal(s.stiffness, [[2.0, -1.0], [-1.0, 3.0]])
    np.testing.assert_array_equal(s.damping, 0.01 * np.eye(2))
    np.testing.assert_array_equal(s.connections, [[1.0, -1.0]])


def test_matrices_from_files(tmp_path):
    np.save(tmp_path / "M.npy", np.eye(2))
    np.savez(tmp_path / "K.npz", K=np.array([[2.0, -1.0], [-1.0, 3.0]]))
    from scipy.io import mmwrite

    mmwrite(tmp_path / "C.mtx", 0.01 * np.eye(2))
    text = """
[matrices]
mass = "M.npy"
stiffness = "K.npz"
damping = "C.mtx"
dofs = ["a", "b"]
[[joint]]
name = "J1"
connection = [1.0, -1.0]
stiffness = 0.25
slip_force = 0.1
[[joint]]
name = "J2"
between = ["b", "ground"]
stiffness = 0.25
slip_force = 0.1
[initial]
displacement = { a = 1.0, b = -1.0 }
"""
    s = io.load_model(write(tmp_path, text)).structure
    np.testing.assert_array_equal(s.stiffness, [[2.0, -1.0], [-1.0, 3.0]])
    np.testing.assert_allclose(s.damping, 0.01 * np.eye(2))
    np.testing.assert_array_equal(s.connections, [[1.0, -1.0], [0.0, 1.0]])


BAD = [
    (BASE.replace('name = "J1"', 'name = "J1"\ncolour = "red"'), "unknown key 'colour'"),
    (BASE.replace("mass = 1.0", ""), "missing field `mass`"),
    (BASE.replace("mass = 1.0", "mass = -1.0"), "`mass` must be positive"),
    (BASE.replace("mass = 1.0", "mass = 0.0"), "`mass` must be positive"),
    (BASE.replace("stiffness = 0.5\n[[damper]]", "stiffness = 0.0\n[[damper]]"), "`stiffness` must be positive"),
    (BASE.replace("slip_force = 0.5", "slip_force = -0.5"), "`slip_force` must be positive"),
    (BASE.replace("slip_force = 0.5", "slip_force = 0.0"), "`slip_force` must be positive"),
    (BASE.replace("slip_force = 0.5", "slip_force = nan"), "`slip_force` must be finite"),
    (BASE.replace("x1 = 5.0", "x1 = nan"), "finite number"),
    (BASE.replace('x1 = 5.0', 'x9 = 5.0'), "unknown DOF 'x9'"),
    (BASE.replace('between = ["x1", "ground"]\nstiffness = 0.5\nslip', 'between = ["x2", "ground"]\nstiffness = 0.5\nslip'),
     "unknown DOF 'x2'"),
    (BASE.replace('type = "jenkins"', 'type = "rivet"'), "`type` must be one of"),
    (BASE.replace('type = "jenkins"', 'type = "iwan"'), "missing field `chi`"),
    (BASE.replace("slip_force = 0.5", ""), "missing field `slip_force`"),
    (BASE.replace("[initial]\ndisplacement = { x1 = 5.0 }", ""), "missing table [initial]"),
    (BASE + "\n[[dof]]\nname = \"x1\"\nmass = 1.0\n", "repeated"),
    ("this is = not toml =", "not valid TOML"),
    (BASE.replace('type = "jenkins"', 'type = "measured"\nloops = "missing.csv"').replace("stiffness = 0.5\nslip_force = 0.5", ""),
     "does not exist"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m for _, m in BAD])
def test_bad_model_files_are_refused_with_the_reason(tmp_path, text, message):
    with pytest.raises(io.ModelError) as info:
        io.load_model(write(tmp_path, text))
    assert message in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_matrices_are_refused(tmp_path):
    np.save(tmp_path / "M.npy", np.array([[1.0, 0.5], [0.0, 1.0]]))
    np.save(tmp_path / "K.npy", np.array([[1.0, 0.0], [0.0, -1.0]]))
    np.save(tmp_path / "I.npy", np.eye(2))
    template = """
[matrices]
mass = "{m}"
stiffness = "{k}"
dofs = ["a", "b"]
[initial]
displacement = {{ a = 1.0 }}
"""
    with pytest.raises(io.ModelError, match="`mass` must be symmetric"):
        io.load_model(write(tmp_path, template.format(m="M.npy", k="I.npy")))
    with pytest.raises(io.ModelError, match="`stiffness` must be positive semi-definite"):
        io.load_model(write(tmp_path, template.format(m="I.npy", k="K.npy")))
    np.save(tmp_path / "Z.npy", np.diag([1.0, 0.0]))
    with pytest.raises(io.ModelError, match="`mass` must be positive definite"):
        io.load_model(write(tmp_path, template.format(m="Z.npy", k="I.npy")))


def test_json_is_written_atomically_and_refuses_nan(tmp_path):
    path = tmp_path / "out.json"
    with pytest.raises(ValueError):
        io.write_json(path, {"x": float("nan")})
    assert not path.exists() and not list(tmp_path.iterdir())
    io.write_json(path, {"x": 1.0})
    assert path.read_text().strip().startswith("{")
