"""Model files (TOML), matrices from files, and JSON results.

A model file describes DOFs, springs, dampers and joints between DOFs (or a
DOF and ``ground``), or linear matrices from files, and the initial
displacement::

    name = "Fig. 2, eps = 0.5"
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
    type = "jenkins"            # or "measured", with loops = "file.csv"
    between = ["x1", "ground"]
    stiffness = 0.5
    slip_force = 0.5            # or friction_coefficient and normal_load
    [initial]
    displacement = { x1 = 5.0 }

Instead of ``[[dof]]``, ``[[spring]]`` and ``[[damper]]`` a ``[matrices]``
table may give ``mass``, ``stiffness`` and optionally ``damping`` as NumPy
``.npy``/``.npz`` or Matrix Market ``.mtx`` files and ``dofs`` (the DOF
names); joints then connect DOF names (``between``) or give a connection
vector ``connection = [...]`` (``b @ x`` is the stretch). Paths are relative
to the model file.

Finite-element matrices come with a DOF map (node id and direction of each
row, :mod:`jointdyn.fe`), so that joints and the initial state name nodes::

    [matrices]
    calculix = "lap_free"            # ccx's lap_free.sti, .mas, .dof; or
    # file = "rom.mat"               #   MATLAB, with variables = { mass = "M", stiffness = "K",
    #                                #   damping = "C", dof_map = "dofs" } (defaults M, K), or
    # file = "model.op4"             #   Nastran OP4 (pyNastran), variables naming its matrices and
    #                                #   dof_map = "dofs.csv", or
    # file = "reduced.npz"           #   a jointdyn archive (jointdyn reduce writes one), or
    # mass = "M.mtx"                 #   .mtx/.npy/.npz files with dof_map = "dofs.csv"
    # stiffness = "K.mtx"            #   (lines "node, direction")
    stiffness_proportional_damping = 2e-6   # optional: C += alpha M + beta K (alpha: mass_proportional_damping)
    [[joint]]
    name = "bolt1"
    between = ["node 1170 x", "node 2020 x"]  # or a DOF name "n1170.x", or "ground"
    stiffness = 5e4
    slip_force = 12.0
    [initial]
    load = { "node 2221 z" = 20.0 }  # released from the stuck static response; or displacement = {...}
    [reduction]                      # optional: Craig-Bampton (jointdyn.reduce)
    modes = 12                       # or cutoff_omega (rad/s)
    keep = ["node 2221 z"]           # further boundary DOFs (joint and [initial] DOFs always are)

Directions are ``x, y, z, rx, ry, rz``; the DOF names of the structure are
``n<node>.<direction>`` and ``q1, q2, ...`` for the fixed-interface modal
coordinates of a reduced model. Without ``[reduction]`` a model of more than
``DENSE_MODEL_LIMIT`` DOFs is refused (it would be made dense).

Instead of all that, a ``[truss]`` table builds the parametric truss beam of
:mod:`jointdyn.truss`; its keys are the fields of
:class:`~jointdyn.truss.TrussSpec` (units and meaning there), every one
optional (the default is the built-in truss, ``examples/truss.toml``)::

    [truss]
    n_bays = 20
    side = 0.5
    crossed_face_diagonals = true
    axial_rigidity = 5e6         # EA (force)
    mass_per_length = 0.3        # or density and area
    node_mass = 0.2
    fitting_mass = 0.05
    zeta = 0.002                 # or mass_proportional_damping, stiffness_proportional_damping
    jointed = { kinds = ["longeron"], bays = [0, 9] }   # and positions = [...], or member indices
    [truss.joint]                # the joint in series with each jointed member
    type = "jenkins"
    stiffness = 1e7
    slip_force = 300.0           # or friction_coefficient and normal_load
    [truss.joint.batten]         # optional: a complete joint table for one member kind
    [truss.initial]
    tip_load = [60.0, 0.0]       # (F_y, F_z), or tip_displacement = [u_y, u_z]

A model file has exactly one of ``[[dof]]`` (with ``[[spring]]`` and
``[[damper]]``), ``[matrices]`` or ``[truss]``. Every problem is reported as
a :class:`ModelError` naming the file, the table and the requirement.
"""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

from jointdyn import output, truss
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

GROUND = "ground"


class ModelError(ValueError):
    """A model file that cannot be used; the message says where and why."""


_TOP_KEYS = {"name", "dof", "spring", "damper", "joint", "initial", "matrices", "truss", "reduction"}
_DOF_KEYS = {"name", "mass"}
_SPRING_KEYS = {"between", "stiffness"}
_DAMPER_KEYS = {"between", "damping"}
_INITIAL_KEYS = {"displacement"}
_MATRIX_KEYS = {"mass", "stiffness", "damping", "dofs"}
_TRUSS_SCALARS = {  # key -> must be positive (else non-negative)
    "side": True, "axial_rigidity": True, "fitting_mass": True, "zeta": True, "mass_per_length": False,
    "node_mass": False, "mass_proportional_damping": False, "stiffness_proportional_damping": False,
}
_TRUSS_KEYS = set(_TRUSS_SCALARS) | {"n_bays", "crossed_face_diagonals", "density", "area", "jointed", "joint",
                                     "initial"}
_TRUSS_JOINTED_KEYS = {"kinds", "bays", "positions"}
_TRUSS_INITIAL_KEYS = {"tip_load", "tip_displacement"}


def _unknown(where: str, table: dict, allowed: set) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise ModelError(f"{where}: unknown key {extra[0]!r}; allowed keys are {sorted(allowed)}")


def _number(where: str, table: dict, key: str, positive: bool = True, required: bool = True):
    if key not in table:
        if required:
            raise ModelError(f"{where}: missing field `{key}`")
        return None
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ModelError(f"{where}: `{key}` must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ModelError(f"{where}: `{key}` must be finite, got {value}")
    if positive and value <= 0.0:
        raise ModelError(f"{where}: `{key}` must be positive, got {value}")
    if not positive and value < 0.0:
        raise ModelError(f"{where}: `{key}` must be non-negative, got {value}")
    return value


def _list_of_tables(where: str, data: dict, key: str) -> list:
    items = data.get(key, [])
    if not isinstance(items, list) or not all(isinstance(item, dict) for item in items):
        raise ModelError(f"{where}: `{key}` must be an array of tables ([[{key}]])")
    return items


def _between(where: str, table: dict, dof_names: list) -> np.ndarray:
    pair = table.get("between")
    if pair is None:
        raise ModelError(f"{where}: missing field `between`")
    if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair)):
        raise ModelError(f"{where}: `between` must be two names, a DOF and a DOF or 'ground', got {pair!r}")
    if pair[0] == pair[1]:
        raise ModelError(f"{where}: `between` must name two different ends, got {pair!r}")
    vector = np.zeros(len(dof_names))
    for sign, end in zip((1.0, -1.0), pair):
        if end == GROUND:
            continue
        if end not in dof_names:
            raise ModelError(f"{where}: unknown DOF {end!r} in `between`; DOFs are {dof_names}")
        vector[dof_names.index(end)] = sign
    return vector


def _load_matrix(where: str, base: Path, value, key: str) -> np.ndarray:
    if not isinstance(value, str):
        raise ModelError(f"{where}: `{key}` must be a file name (.npy, .npz or .mtx), got {value!r}")
    path = (base / value).resolve()
    if path.is_dir():
        raise ModelError(f"{where}: `{key}` file {str(path)!r} is a directory")
    if not path.is_file():
        raise ModelError(f"{where}: `{key}` file {str(path)!r} does not exist")
    try:
        if path.suffix == ".npy":
            matrix = np.load(path, allow_pickle=False)
        elif path.suffix == ".npz":
            with np.load(path, allow_pickle=False) as archive:
                names = list(archive.keys())
                if len(names) != 1:
                    raise ModelError(f"{where}: `{key}` archive {path.name} must hold exactly one array, has {names}")
                matrix = archive[names[0]]
        elif path.suffix == ".mtx":
            from scipy.io import mmread

            matrix = mmread(path)
            matrix = matrix.toarray() if hasattr(matrix, "toarray") else np.asarray(matrix)
        else:
            raise ModelError(f"{where}: `{key}` must be a .npy, .npz or .mtx file, got {path.name}")
    except ModelError:
        raise
    except Exception as error:  # a corrupt file: report it as a model problem
        raise ModelError(f"{where}: cannot read `{key}` file {path.name}: {' '.join(str(error).split())}") from None
    matrix = np.asarray(matrix)
    if np.iscomplexobj(matrix):
        raise ModelError(f"{where}: `{key}` file {path.name} holds complex numbers; a {key} matrix must be real")
    if matrix.dtype.kind not in "biuf":
        raise ModelError(f"{where}: `{key}` file {path.name} holds {matrix.dtype} values, not numbers")
    matrix = matrix.astype(float)
    if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
        raise ModelError(f"{where}: `{key}` in {path.name} must be a square matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise ModelError(f"{where}: `{key}` in {path.name} must contain only finite numbers (it has NaN or inf)")
    return matrix


def _joint(where: str, table: dict, dof_names: list, base: Path):
    _unknown(where, table, {"name", "between", "connection"} | _joint_model_keys())
    name = table.get("name")
    if not isinstance(name, str) or not name:
        raise ModelError(f"{where}: missing field `name` (a non-empty string)")
    if ("between" in table) == ("connection" in table):
        raise ModelError(f"{where}: give exactly one of `between` or `connection`")
    if "between" in table:
        vector = _between(where, table, dof_names)
    else:
        vector = np.asarray(table["connection"], dtype=float) if isinstance(table["connection"], list) else None
        if vector is None or vector.shape != (len(dof_names),) or not np.all(np.isfinite(vector)):
            raise ModelError(f"{where}: `connection` must be a list of {len(dof_names)} finite numbers")
        if not np.any(vector):
            raise ModelError(f"{where}: `connection` must not be all zeros")
    return _joint_model(where, table, name, base), vector


def _jenkins_joint(where: str, table: dict, name: str, base: Path):
    """``type = "jenkins"``: ``stiffness`` and ``slip_force`` (or ``friction_coefficient`` and ``normal_load``)."""
    stiffness = _number(where, table, "stiffness")
    has_slip = "slip_force" in table
    has_load = "friction_coefficient" in table or "normal_load" in table
    if has_slip and "normal_load" in table:
        raise ModelError(f"{where}: give `slip_force` or `friction_coefficient` and `normal_load`, not both")
    if has_slip:
        mu = _number(where, table, "friction_coefficient", required=False)
        return JenkinsJoint(name, stiffness, _number(where, table, "slip_force"), mu)
    if has_load:
        return JenkinsJoint.from_normal_load(name, stiffness, _number(where, table, "friction_coefficient"),
                                             _number(where, table, "normal_load"))
    raise ModelError(f"{where}: missing field `slip_force` (or `friction_coefficient` and `normal_load`)")


def _measured_joint(where: str, table: dict, name: str, base: Path):
    """``type = "measured"``: ``loops``, a CSV file of measured hysteresis loops (relative to the model file)."""
    from jointdyn.joints import measured

    loops = table.get("loops")
    if not isinstance(loops, str):
        raise ModelError(f"{where}: missing field `loops` (the CSV file of measured loops)")
    path = (base / loops).resolve()
    if path.is_dir():
        raise ModelError(f"{where}: loops file {str(path)!r} is a directory")
    if not path.is_file():
        raise ModelError(f"{where}: loops file {str(path)!r} does not exist")
    try:
        return measured.MeasuredJoint.from_loops(name, measured.read_loops_csv(path))
    except (ValueError, TypeError) as error:
        raise ModelError(f"{where}: {error}") from None


#: Joint types of model files: ``type`` -> (reader, the keys it takes besides ``type``).
#: A reader ``(where, table, name, base) -> Joint`` raises :class:`ModelError`; a new joint
#: type is its module plus one entry here.
JOINT_TYPES = {
    "jenkins": (_jenkins_joint, {"stiffness", "slip_force", "friction_coefficient", "normal_load"}),
    "measured": (_measured_joint, {"loops"}),
}


def _joint_model_keys() -> set:
    """Every key a joint table may hold: ``type`` and the keys of every joint type."""
    return {"type"}.union(*(keys for _, keys in JOINT_TYPES.values()))


def _joint_model(where: str, table: dict, name: str, base: Path):
    """The joint described by `table` (``type`` and its parameters), called `name`."""
    kind = table.get("type", "jenkins")
    if kind not in JOINT_TYPES:
        raise ModelError(f"{where}: `type` must be one of {list(JOINT_TYPES)}, got {kind!r}")
    reader, keys = JOINT_TYPES[kind]
    for key in _joint_model_keys() - keys - {"type"}:
        if key in table:
            raise ModelError(f"{where}: `{key}` does not apply to a joint of type {kind!r} (its keys: "
                             f"{', '.join(sorted(keys))})")
    return reader(where, table, name, base)


def parse_model(data: dict, base: Path = Path("."), source: str = "model") -> Model:
    """Build a :class:`Model` from a parsed TOML document.

    Parameters
    ----------
    data : dict
        The document (``tomllib.loads`` output).
    base : Path
        Folder that relative file names refer to.
    source : str
        Name used in error messages.
    """
    if not isinstance(data, dict):
        raise TypeError(f"`data` must be a parsed TOML document (a dict), got {type(data).__name__}")
    _unknown(source, data, _TOP_KEYS)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{source}: `name` must be a string")
    if "truss" in data:
        for key in ("dof", "spring", "damper", "matrices", "joint", "initial"):
            if key in data:
                raise ModelError(f"{source}: [truss] cannot be combined with {_table_label(key)} (the truss table "
                                 f"describes the whole model, its joints and its initial state)")
        return _truss_model(data["truss"], name, base, source)
    if "reduction" in data or _is_fe_table(data.get("matrices")):
        return _fe_model_file(data, base, source).model()
    if "matrices" in data:
        for key in ("dof", "spring", "damper"):
            if key in data:
                raise ModelError(f"{source}: [matrices] and [[{key}]] cannot be combined")
        table = data["matrices"]
        where = f"{source}: [matrices]"
        _unknown(where, table, _MATRIX_KEYS)
        dof_names = table.get("dofs")
        if not (isinstance(dof_names, list) and dof_names and all(isinstance(d, str) for d in dof_names)):
            raise ModelError(f"{where}: `dofs` must be a non-empty list of DOF names")
        if len(set(dof_names)) != len(dof_names) or GROUND in dof_names:
            raise ModelError(f"{where}: `dofs` must be unique and must not use the name 'ground'")
        for key in ("mass", "stiffness"):
            if key not in table:
                raise ModelError(f"{where}: missing field `{key}`")
        mass = _load_matrix(where, base, table["mass"], "mass")
        stiffness = _load_matrix(where, base, table["stiffness"], "stiffness")
        damping = (_load_matrix(where, base, table["damping"], "damping") if "damping" in table
                   else np.zeros_like(mass))
        for key, matrix in (("mass", mass), ("stiffness", stiffness), ("damping", damping)):
            if matrix.shape != (len(dof_names),) * 2:
                raise ModelError(f"{where}: `{key}` is {matrix.shape[0]} x {matrix.shape[1]} but there are "
                                 f"{len(dof_names)} DOFs")
    else:
        dofs = _list_of_tables(source, data, "dof")
        if not dofs:
            raise ModelError(f"{source}: no [[dof]] given (or a [matrices] table)")
        dof_names, masses = [], []
        for i, table in enumerate(dofs):
            where = f"{source}: [[dof]] {i + 1}"
            _unknown(where, table, _DOF_KEYS)
            dof = table.get("name")
            if not isinstance(dof, str) or not dof:
                raise ModelError(f"{where}: missing field `name` (a non-empty string)")
            if dof in dof_names or dof == GROUND:
                raise ModelError(f"{where}: DOF name {dof!r} is repeated or reserved")
            dof_names.append(dof)
            masses.append(_number(f"{where} ({dof})", table, "mass"))
        n = len(dof_names)
        mass = np.diag(masses)
        stiffness = np.zeros((n, n))
        damping = np.zeros((n, n))
        for key, field, matrix, positive in (("spring", "stiffness", stiffness, True),
                                             ("damper", "damping", damping, False)):
            for i, table in enumerate(_list_of_tables(source, data, key)):
                where = f"{source}: [[{key}]] {i + 1}"
                _unknown(where, table, _SPRING_KEYS if key == "spring" else _DAMPER_KEYS)
                vector = _between(where, table, dof_names)
                matrix += _number(where, table, field, positive=positive) * np.outer(vector, vector)
    joints, connections = [], []
    for i, table in enumerate(_list_of_tables(source, data, "joint")):
        joint, vector = _joint(f"{source}: [[joint]] {i + 1}", table, list(dof_names), base)
        if joint.name in [j.name for j in joints]:
            raise ModelError(f"{source}: [[joint]] {i + 1}: joint name {joint.name!r} is repeated")
        joints.append(joint)
        connections.append(vector)
    initial = data.get("initial")
    if not isinstance(initial, dict):
        raise ModelError(f"{source}: missing table [initial] with `displacement`")
    _unknown(f"{source}: [initial]", initial, _INITIAL_KEYS)
    displacement = initial.get("displacement")
    if not isinstance(displacement, dict) or not displacement:
        raise ModelError(f"{source}: [initial]: `displacement` must be a table of DOF name -> value")
    x0 = np.zeros(len(dof_names))
    for dof, value in displacement.items():
        if dof not in dof_names:
            raise ModelError(f"{source}: [initial]: unknown DOF {dof!r} in `displacement`; DOFs are {list(dof_names)}")
        x0[list(dof_names).index(dof)] = _signed(source, dof, value)
    try:
        structure = Structure(mass=mass, stiffness=stiffness, damping=damping, joints=tuple(joints),
                              connections=np.array(connections).reshape(len(joints), len(dof_names)),
                              dof_names=tuple(dof_names), name=name)
        return Model(structure, x0, name=name)
    except (ValueError, TypeError) as error:
        raise ModelError(f"{source}: {error}") from None


def _table_label(key: str) -> str:
    return f"[{key}]" if key in ("matrices", "initial") else f"[[{key}]]"


def _truss_model(table, name: str, base: Path, source: str) -> Model:
    """The :class:`Model` of a ``[truss]`` table (see the module docstring)."""
    where = f"{source}: [truss]"
    if not isinstance(table, dict):
        raise ModelError(f"{where}: must be a table")
    _unknown(where, table, _TRUSS_KEYS)
    fields = {}
    for key, positive in _TRUSS_SCALARS.items():
        if key in table:
            fields[key] = _number(where, table, key, positive=positive)
    if "n_bays" in table:
        value = table["n_bays"]
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ModelError(f"{where}: `n_bays` must be an integer >= 1, got {value!r}")
        fields["n_bays"] = value
    if "crossed_face_diagonals" in table:
        if not isinstance(table["crossed_face_diagonals"], bool):
            raise ModelError(f"{where}: `crossed_face_diagonals` must be true or false, got "
                             f"{table['crossed_face_diagonals']!r}")
        fields["crossed_face_diagonals"] = table["crossed_face_diagonals"]
    if "density" in table or "area" in table:
        if "mass_per_length" in table:
            raise ModelError(f"{where}: give `mass_per_length` or `density` and `area`, not both")
        fields["mass_per_length"] = _number(where, table, "density") * _number(where, table, "area")
    if "zeta" not in table and ("mass_proportional_damping" in table or "stiffness_proportional_damping" in table):
        fields["zeta"] = None
    if "jointed" in table:
        fields["jointed"] = _truss_jointed(where, table["jointed"])
    if "joint" in table:
        fields["joint"], fields["joint_by_kind"] = _truss_joints(f"{where}.joint", table["joint"], base)
    if "initial" in table:
        initial = table["initial"]
        if not isinstance(initial, dict):
            raise ModelError(f"{where}.initial: must be a table with `tip_load` or `tip_displacement`")
        _unknown(f"{where}.initial", initial, _TRUSS_INITIAL_KEYS)
        if ("tip_load" in initial) == ("tip_displacement" in initial):
            raise ModelError(f"{where}.initial: give exactly one of `tip_load` and `tip_displacement`")
        for key in _TRUSS_INITIAL_KEYS:
            if key in initial:
                value = initial[key]
                if not (isinstance(value, list) and len(value) == 2 and all(
                        isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
                    raise ModelError(f"{where}.initial: `{key}` must be two numbers [y, z], got {value!r}")
                fields[key] = tuple(float(v) for v in value)
        fields.setdefault("tip_load", None)
        fields.setdefault("tip_displacement", None)
    try:
        spec = truss.TrussSpec(name=name, **fields)
        return truss.build_truss(spec).model
    except (ValueError, TypeError) as error:
        raise ModelError(f"{where}: {error}") from None


def _truss_jointed(where: str, value):
    if isinstance(value, list):
        if not all(isinstance(i, int) and not isinstance(i, bool) for i in value):
            raise ModelError(f"{where}: `jointed` must be member indices (integers) or a table "
                             f"{{kinds, bays, positions}}, got {value!r}")
        return tuple(value)
    if not isinstance(value, dict):
        raise ModelError(f"{where}: `jointed` must be a table {{kinds, bays, positions}} or a list of member "
                         f"indices, got {value!r}")
    _unknown(f"{where}.jointed", value, _TRUSS_JOINTED_KEYS)
    for key in value:
        item = value[key]
        expected = str if key == "kinds" else int
        if not (isinstance(item, list) and all(isinstance(v, expected) and not isinstance(v, bool) for v in item)):
            raise ModelError(f"{where}.jointed: `{key}` must be a list of {'names' if key == 'kinds' else 'integers'}"
                             f", got {item!r}")
    try:
        return truss.MemberSelection(kinds=tuple(value.get("kinds", ("longeron",))),
                                     bays=None if "bays" not in value else tuple(value["bays"]),
                                     positions=None if "positions" not in value else tuple(value["positions"]))
    except (ValueError, TypeError) as error:
        raise ModelError(f"{where}: {error}") from None


def _truss_joints(where: str, table, base: Path):
    if not isinstance(table, dict):
        raise ModelError(f"{where}: must be a table with `type` and the joint's parameters")
    _unknown(where, table, _joint_model_keys() | set(truss.MEMBER_KINDS))
    own = {key: value for key, value in table.items() if key in _joint_model_keys()}
    joint = _joint_model(where, own, "J", base)
    by_kind = {}
    for kind in truss.MEMBER_KINDS:
        if kind in table:
            sub_where = f"{where}.{kind}"
            if not isinstance(table[kind], dict):
                raise ModelError(f"{sub_where}: must be a table with `type` and the joint's parameters")
            _unknown(sub_where, table[kind], _joint_model_keys())
            by_kind[kind] = _joint_model(sub_where, table[kind], "J", base)
    return joint, by_kind


def _signed(source: str, dof: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ModelError(f"{source}: [initial]: displacement of {dof!r} must be a finite number, got {value!r}")
    return float(value)


# -- finite-element matrices with a DOF map (and Craig-Bampton reduction) ------------------------------------------

_FE_MATRIX_KEYS = {"mass", "stiffness", "damping", "dofs", "dof_map", "file", "variables", "calculix",
                   "mass_proportional_damping", "stiffness_proportional_damping"}
_FE_VARIABLE_KEYS = {"mass", "stiffness", "damping", "dof_map"}
_FE_INITIAL_KEYS = {"displacement", "load"}
_REDUCTION_KEYS = {"modes", "cutoff_omega", "keep", "check_modes"}
#: Largest FE model turned into a dense Structure without a [reduction] table.
DENSE_MODEL_LIMIT = 3000


def _is_fe_table(table) -> bool:
    """A [matrices] table using more than the plain ``mass/stiffness/damping/dofs`` keys."""
    return isinstance(table, dict) and bool(set(table) - _MATRIX_KEYS)


@dataclass(frozen=True)
class FEModelFile:
    """A model file's FE matrices, joints and initial state, before any reduction.

    Attributes
    ----------
    name : str
    matrices : FEMatrices
        The full model (sparse) with its DOF map.
    joints : tuple of Joint
    connections : scipy.sparse.csr_matrix, shape (n_joints, n_dof)
        Row ``j`` is ``b_j`` over the full model's DOFs.
    displacement, load : dict
        Full-model row -> initial displacement (length) or static load
        (force) from ``[initial]``; one of them is empty.
    reduction : dict or None
        The ``[reduction]`` table (``n_modes`` or ``cutoff_omega``, ``keep``
        rows, ``n_check``), None without one.
    source : str
        The file, for messages.
    """

    name: str
    matrices: object
    joints: tuple
    connections: object
    displacement: dict
    load: dict
    reduction: dict | None
    source: str

    def reduce(self, n_modes: int | None = None, cutoff_omega: float | None = None, n_check: int | None = None):
        """Craig-Bampton reduction (:func:`jointdyn.reduce.craig_bampton`) keeping the joint DOFs, the
        ``[reduction]`` ``keep`` DOFs and the DOFs of ``[initial]``.

        `n_modes` / `cutoff_omega` / `n_check` override the ``[reduction]`` table's.
        """
        from jointdyn.reduce import craig_bampton

        options = dict(self.reduction or {})
        if n_modes is not None or cutoff_omega is not None:
            options["n_modes"], options["cutoff_omega"] = n_modes, cutoff_omega
        if options.get("n_modes") is None and options.get("cutoff_omega") is None:
            raise ModelError(f"{self.source}: give the number of fixed-interface modes ([reduction] `modes` or "
                             f"`cutoff_omega`)")
        keep = sorted(set(options.get("keep", ())) | set(self.displacement) | set(self.load))
        try:
            return craig_bampton(self.matrices, self.joints, self.connections, keep=keep,
                                 n_modes=options.get("n_modes"), cutoff_omega=options.get("cutoff_omega"),
                                 n_check=n_check if n_check is not None else options.get("n_check"),
                                 name=self.name)
        except (ValueError, TypeError) as error:
            raise ModelError(f"{self.source}: [reduction]: {error}") from None

    def model(self, reduction=None) -> Model:
        """The :class:`Model`: reduced (by `reduction`, or by the ``[reduction]`` table) or, for a small
        model, the full matrices made dense."""
        if reduction is None and self.reduction is not None:
            reduction = self.reduce()
        try:
            if reduction is not None:
                structure = reduction.structure
                rows = {int(row): i for i, row in enumerate(reduction.boundary)}
                x0 = np.zeros(structure.n_dof)
                for row, value in self.displacement.items():
                    x0[rows[row]] = value
                if self.load:
                    force = np.zeros(self.matrices.n_dof)
                    for row, value in self.load.items():
                        force[row] = value
                    x0 = self._static(structure, reduction.basis.T @ force)
            else:
                n = self.matrices.n_dof
                if n > DENSE_MODEL_LIMIT:
                    raise ModelError(f"{self.source}: [matrices] has {n} DOFs, more than {DENSE_MODEL_LIMIT} to "
                                     f"integrate unreduced: add a [reduction] table (Craig-Bampton, e.g. "
                                     f"`modes = 20`) or reduce it once with `jointdyn reduce`")
                damping = self.matrices.damping_or_zero()
                structure = Structure(mass=self.matrices.mass.toarray(), stiffness=self.matrices.stiffness.toarray(),
                                      damping=damping.toarray(), joints=self.joints,
                                      connections=self.connections.toarray(), dof_names=self.matrices.dof_map.names(),
                                      name=self.name)
                x0 = np.zeros(n)
                for row, value in self.displacement.items():
                    x0[row] = value
                if self.load:
                    force = np.zeros(n)
                    for row, value in self.load.items():
                        force[row] = value
                    x0 = self._static(structure, force)
            return Model(structure, x0, name=self.name)
        except ModelError:
            raise
        except (ValueError, TypeError) as error:
            raise ModelError(f"{self.source}: {error}") from None

    def _static(self, structure: Structure, force: np.ndarray) -> np.ndarray:
        """Displacement of the stuck structure under `force` (the release state of ``[initial] load``)."""
        try:
            factor = scipy.linalg.cho_factor(structure.stuck_stiffness())
        except np.linalg.LinAlgError:
            raise ModelError(f"{self.source}: [initial]: a `load` needs a restrained structure, but the stiffness "
                             f"with the joints stuck is singular") from None
        return scipy.linalg.cho_solve(factor, force)


def read_fe_model(path) -> FEModelFile:
    """The FE part of a model file (``[matrices]`` with a DOF map), unreduced.

    For ``jointdyn reduce``; :func:`load_model` reads the same file into a
    :class:`Model`. Raises :class:`ModelError` with the reason.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such model file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ModelError(f"{path}: not valid TOML: {error}") from None
    _unknown(str(path), data, _TOP_KEYS)
    return _fe_model_file(data, path.parent, str(path))


def _fe_path(where: str, base: Path, value, key: str) -> Path:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{where}: `{key}` must be a file name, got {value!r}")
    path = (base / value).resolve()
    if not path.is_file():
        raise ModelError(f"{where}: `{key}` file {str(path)!r} does not exist")
    return path


def _fe_matrices(where: str, table: dict, base: Path):
    """The FEMatrices of an FE [matrices] table (see the module docstring)."""
    from jointdyn import fe

    _unknown(where, table, _FE_MATRIX_KEYS)
    sources = [key for key in ("file", "calculix", "stiffness") if key in table]
    if len(sources) != 1:
        raise ModelError(f"{where}: give exactly one of `file` (.mat, .op4 or a jointdyn .npz), `calculix` (a job "
                         f"name) or `mass` and `stiffness` files")
    if "dofs" in table and "dof_map" in table:
        raise ModelError(f"{where}: give `dofs` (names) or `dof_map` (a node, direction file), not both")
    if "dofs" in table:
        raise ModelError(f"{where}: `dofs` names cannot be combined with {sorted(set(table) - _MATRIX_KEYS)}; "
                         f"give `dof_map`, a file of node, direction lines")
    variables = table.get("variables", {})
    if not isinstance(variables, dict):
        raise ModelError(f"{where}: `variables` must be a table, e.g. {{ mass = \"M\", stiffness = \"K\" }}")
    _unknown(f"{where}.variables", variables, _FE_VARIABLE_KEYS)
    for key, value in variables.items():
        if not isinstance(value, str) or not value:
            raise ModelError(f"{where}.variables: `{key}` must be a variable name, got {value!r}")
    dof_map = _fe_path(where, base, table["dof_map"], "dof_map") if "dof_map" in table else None
    try:
        if "calculix" in table:
            for key in ("mass", "damping", "variables"):
                if key in table:
                    raise ModelError(f"{where}: `{key}` does not apply to a CalculiX job (it stores mass and "
                                     f"stiffness and its own DOF map)")
            job = table["calculix"]
            if not isinstance(job, str) or not job:
                raise ModelError(f"{where}: `calculix` must be a job name (path without extension)")
            matrices = fe.read_calculix(base / job)
            if dof_map is not None:
                raise ModelError(f"{where}: a CalculiX job has its own DOF map; remove `dof_map`")
        elif "file" in table:
            for key in ("mass", "damping"):
                if key in table:
                    raise ModelError(f"{where}: with `file`, name its matrices in `variables` (not `{key}`)")
            path = _fe_path(where, base, table["file"], "file")
            if path.suffix == ".mat":
                dof_variable = variables.get("dof_map")
                if dof_variable is not None and dof_map is not None:
                    raise ModelError(f"{where}: give the DOF map as `variables.dof_map` or `dof_map`, not both")
                mapping = fe.read_dof_map(dof_map) if dof_map is not None else dof_variable
                matrices = fe.read_matlab(path, mass=variables.get("mass", "M"),
                                          stiffness=variables.get("stiffness", "K"),
                                          damping=variables.get("damping"), dof_map=mapping)
            elif path.suffix == ".op4":
                missing = [key for key in ("mass", "stiffness") if key not in variables]
                if missing:
                    raise ModelError(f"{where}: an OP4 file needs `variables` naming its `{missing[0]}` matrix, "
                                     f"e.g. {{ mass = \"MAA\", stiffness = \"KAA\" }}")
                if "dof_map" in variables:
                    raise ModelError(f"{where}: an OP4 file holds no DOF map; give `dof_map` (a node, direction "
                                     f"file)")
                matrices = fe.read_nastran_op4(path, variables["mass"], variables["stiffness"],
                                               variables.get("damping"), dof_map)
            elif path.suffix == ".npz":
                if variables or dof_map is not None:
                    raise ModelError(f"{where}: a jointdyn .npz archive carries its matrices and DOF map; remove "
                                     f"`variables` and `dof_map`")
                matrices, _ = fe.read_npz(path)
            else:
                raise ModelError(f"{where}: `file` must be a .mat, .op4 or jointdyn .npz file, got {path.name}")
        else:
            if variables:
                raise ModelError(f"{where}: `variables` applies to `file` only")
            if "mass" not in table:
                raise ModelError(f"{where}: missing field `mass`")
            if dof_map is None:
                raise ModelError(f"{where}: missing field `dof_map` (a file of node, direction lines) or `dofs`")
            loaded = {}
            for key in ("mass", "stiffness", "damping"):
                if key in table:
                    path = _fe_path(where, base, table[key], key)
                    if path.suffix == ".mtx":
                        loaded[key] = fe.matrix_market.read_mtx(path, key)
                    elif path.suffix in (".npy", ".npz"):
                        loaded[key] = _load_matrix(where, base, table[key], key)
                    else:
                        raise ModelError(f"{where}: `{key}` must be a .mtx, .npy or .npz file, got {path.name}")
            matrices = fe.FEMatrices(loaded["mass"], loaded["stiffness"], loaded.get("damping"),
                                     fe.read_dof_map(dof_map), source=str(base / table["stiffness"]))
        alpha = _number(where, table, "mass_proportional_damping", positive=False, required=False)
        beta = _number(where, table, "stiffness_proportional_damping", positive=False, required=False)
        if alpha or beta:
            matrices = matrices.with_rayleigh_damping(alpha or 0.0, beta or 0.0)
        return matrices
    except ModelError:
        raise
    except ImportError as error:
        raise ModelError(f"{where}: {error}") from None
    except (ValueError, TypeError) as error:
        raise ModelError(f"{where}: {error}") from None


def _fe_row(where: str, dof_map, text, what: str) -> int:
    """Row of the DOF `text` (``"node 12 x"`` or a DOF name such as ``"n12.x"``)."""
    if not isinstance(text, str):
        raise ModelError(f"{where}: {what} must be a DOF such as 'node 12 x', got {text!r}")
    try:
        return dof_map.find(text)
    except ValueError as error:
        raise ModelError(f"{where}: {what} {text!r}: {error}") from None


def _fe_model_file(data: dict, base: Path, source: str) -> FEModelFile:
    """The :class:`FEModelFile` of a parsed model file with FE [matrices]."""
    import scipy.sparse as sparse

    name = data.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{source}: `name` must be a string")
    if "matrices" not in data:
        raise ModelError(f"{source}: [reduction] needs a [matrices] table with a DOF map")
    for key in ("dof", "spring", "damper", "truss"):
        if key in data:
            raise ModelError(f"{source}: [matrices] and {_table_label(key)} cannot be combined")
    table = data["matrices"]
    if not isinstance(table, dict):
        raise ModelError(f"{source}: [matrices] must be a table")
    matrices = _fe_matrices(f"{source}: [matrices]", table, base)
    dof_map = matrices.dof_map
    n = matrices.n_dof
    joints, rows, cols, values = [], [], [], []
    for i, joint_table in enumerate(_list_of_tables(source, data, "joint")):
        where = f"{source}: [[joint]] {i + 1}"
        _unknown(where, joint_table, {"name", "between", "connection"} | _joint_model_keys())
        joint_name = joint_table.get("name")
        if not isinstance(joint_name, str) or not joint_name:
            raise ModelError(f"{where}: missing field `name` (a non-empty string)")
        if joint_name in [j.name for j in joints]:
            raise ModelError(f"{where}: joint name {joint_name!r} is repeated")
        if ("between" in joint_table) == ("connection" in joint_table):
            raise ModelError(f"{where}: give exactly one of `between` or `connection`")
        if "between" in joint_table:
            pair = joint_table["between"]
            if not (isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair)):
                raise ModelError(f"{where}: `between` must be two DOFs ('node 12 x') or a DOF and 'ground', got "
                                 f"{pair!r}")
            ends = [None if end == GROUND else _fe_row(where, dof_map, end, "`between` end") for end in pair]
            if ends[0] == ends[1]:
                raise ModelError(f"{where}: `between` must name two different ends, got {pair!r}")
            for sign, row in zip((1.0, -1.0), ends):
                if row is not None:
                    rows.append(len(joints))
                    cols.append(row)
                    values.append(sign)
        else:
            vector = np.asarray(joint_table["connection"], dtype=float) \
                if isinstance(joint_table["connection"], list) else None
            if vector is None or vector.shape != (n,) or not np.all(np.isfinite(vector)) or not np.any(vector):
                raise ModelError(f"{where}: `connection` must be a list of {n} finite numbers, not all zero")
            for row in np.flatnonzero(vector):
                rows.append(len(joints))
                cols.append(int(row))
                values.append(float(vector[row]))
        joints.append(_joint_model(where, joint_table, joint_name, base))
    connections = sparse.csr_matrix((values, (rows, cols)), shape=(len(joints), n))
    initial = data.get("initial")
    where = f"{source}: [initial]"
    if not isinstance(initial, dict):
        raise ModelError(f"{source}: missing table [initial] with `displacement` or `load`")
    _unknown(where, initial, _FE_INITIAL_KEYS)
    if ("displacement" in initial) == ("load" in initial):
        raise ModelError(f"{where}: give exactly one of `displacement` and `load` (tables of DOF -> value)")
    key = "displacement" if "displacement" in initial else "load"
    entries = initial[key]
    if not isinstance(entries, dict) or not entries:
        raise ModelError(f"{where}: `{key}` must be a table of DOF -> value, e.g. {{ \"node 12 z\" = 1e-3 }}")
    state = {}
    for label, value in entries.items():
        row = _fe_row(where, dof_map, label, f"`{key}` DOF")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
            raise ModelError(f"{where}: {key} of {label!r} must be a finite number, got {value!r}")
        if row in state:
            raise ModelError(f"{where}: `{key}` names DOF {label!r} twice")
        state[row] = float(value)
    reduction = None
    if "reduction" in data:
        options = data["reduction"]
        where = f"{source}: [reduction]"
        if not isinstance(options, dict):
            raise ModelError(f"{where}: must be a table with `modes` or `cutoff_omega`")
        _unknown(where, options, _REDUCTION_KEYS)
        if ("modes" in options) == ("cutoff_omega" in options):
            raise ModelError(f"{where}: give exactly one of `modes` (a count) and `cutoff_omega` (rad/s)")
        reduction = {"n_modes": None, "cutoff_omega": None}
        if "modes" in options:
            modes = options["modes"]
            if isinstance(modes, bool) or not isinstance(modes, int) or modes < 0:
                raise ModelError(f"{where}: `modes` must be an integer >= 0, got {modes!r}")
            reduction["n_modes"] = modes
        else:
            reduction["cutoff_omega"] = _number(where, options, "cutoff_omega")
        keep = options.get("keep", [])
        if not isinstance(keep, list):
            raise ModelError(f"{where}: `keep` must be a list of DOFs such as 'node 12 z'")
        reduction["keep"] = [_fe_row(where, dof_map, label, "`keep` DOF") for label in keep]
        if "check_modes" in options:
            check = options["check_modes"]
            if isinstance(check, bool) or not isinstance(check, int) or check < 0:
                raise ModelError(f"{where}: `check_modes` must be an integer >= 0, got {check!r}")
            reduction["n_check"] = check
    return FEModelFile(name=name, matrices=matrices, joints=tuple(joints), connections=connections,
                       displacement=state if key == "displacement" else {}, load=state if key == "load" else {},
                       reduction=reduction, source=source)


def load_model(path) -> Model:
    """Read a model file (TOML). Raises :class:`ModelError` with the reason."""
    path = Path(path)
    if path.is_dir():
        raise ModelError(f"{path}: is a directory, not a model file")
    if not path.is_file():
        raise ModelError(f"{path}: no such model file")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as error:
        raise ModelError(f"{path}: not a UTF-8 text file ({error.reason} at byte {error.start})") from None
    except tomllib.TOMLDecodeError as error:
        raise ModelError(f"{path}: not valid TOML: {error}") from None
    return parse_model(data, base=path.parent, source=str(path))


def write_json(path, payload: dict) -> None:
    """Write `payload` as JSON (:func:`jointdyn.output.write`: atomic, or through to a device); NaN refused."""
    output.write(path, output.json_bytes(payload))


def read_modes(path, model: Model) -> np.ndarray:
    """Mode shapes from a JSON file with a ``modes`` list (as ``jointdyn estimate --json`` writes it,
    :meth:`jointdyn.results.LinearizedMode.to_dict`).

    Returns
    -------
    ndarray, shape (n_dof, n_modes)
        Columns are the shapes, in the model's DOF order.
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such modes file")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ModelError(f"{path}: not valid JSON: {error}") from None
    modes = data.get("modes") if isinstance(data, dict) else data
    if not isinstance(modes, list) or not modes:
        raise ModelError(f"{path}: must hold a non-empty `modes` list")
    names = list(model.structure.dof_names)
    columns = []
    for i, mode in enumerate(modes):
        shape = mode.get("shape") if isinstance(mode, dict) else None
        if not isinstance(shape, dict) or set(shape) != set(names):
            raise ModelError(f"{path}: modes[{i}].shape must give a value for each DOF {names}")
        column = [shape[name] for name in names]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in column):
            raise ModelError(f"{path}: modes[{i}].shape must hold finite numbers")
        columns.append(column)
    return np.array(columns, dtype=float).T
