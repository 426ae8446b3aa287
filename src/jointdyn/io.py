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
    type = "jenkins"            # or "measured", with loops = "file.csv"; or "iwan", below
    between = ["x1", "ground"]
    stiffness = 0.5
    slip_force = 0.5            # or friction_coefficient and normal_load
    [initial]                   # optional for commands that need no release (backbone)
    displacement = { x1 = 5.0 }

An Iwan joint (:class:`~jointdyn.joints.iwan.IwanJoint`) takes ``stiffness``
(``K_T``), ``slip_force`` (``F_S``, or ``friction_coefficient`` and
``normal_load``), ``chi`` and ``beta``, and optionally ``sliders`` (the
number of Jenkins sliders of its discretisation for time integration)::

    [[joint]]
    name = "bolt"
    type = "iwan"
    between = ["x1", "ground"]
    stiffness = 0.5
    slip_force = 0.5
    chi = -0.5
    beta = 0.3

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
from pathlib import Path

import numpy as np

from jointdyn import output
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

GROUND = "ground"


class ModelError(ValueError):
    """A model file that cannot be used; the message says where and why."""


TOP_KEYS = {"name", "dof", "spring", "damper", "joint", "initial", "matrices", "truss", "reduction"}
_DOF_KEYS = {"name", "mass"}
_SPRING_KEYS = {"between", "stiffness"}
_DAMPER_KEYS = {"between", "damping"}
_INITIAL_KEYS = {"displacement"}
MATRIX_KEYS = {"mass", "stiffness", "damping", "dofs"}
_TRUSS_SCALARS = {  # key -> must be positive (else non-negative)
    "side": True, "axial_rigidity": True, "fitting_mass": True, "zeta": True, "mass_per_length": False,
    "node_mass": False, "mass_proportional_damping": False, "stiffness_proportional_damping": False,
}
_TRUSS_KEYS = set(_TRUSS_SCALARS) | {"n_bays", "crossed_face_diagonals", "density", "area", "jointed", "joint",
                                     "initial"}
_TRUSS_JOINTED_KEYS = {"kinds", "bays", "positions"}
_TRUSS_INITIAL_KEYS = {"tip_load", "tip_displacement"}


def check_keys(where: str, table: dict, allowed: set) -> None:
    extra = sorted(set(table) - allowed)
    if extra:
        raise ModelError(f"{where}: unknown key {extra[0]!r}; allowed keys are {sorted(allowed)}")


def number_field(where: str, table: dict, key: str, positive: bool = True, required: bool = True):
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


def list_of_tables(where: str, data: dict, key: str) -> list:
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


def load_matrix(where: str, base: Path, value, key: str) -> np.ndarray:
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
    check_keys(where, table, {"name", "between", "connection"} | joint_model_keys())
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
    return joint_model(where, table, name, base), vector


def _jenkins_joint(where: str, table: dict, name: str, base: Path):
    """``type = "jenkins"``: ``stiffness`` and ``slip_force`` (or ``friction_coefficient`` and ``normal_load``)."""
    stiffness = number_field(where, table, "stiffness")
    has_slip = "slip_force" in table
    has_load = "friction_coefficient" in table or "normal_load" in table
    if has_slip and "normal_load" in table:
        raise ModelError(f"{where}: give `slip_force` or `friction_coefficient` and `normal_load`, not both")
    if has_slip:
        mu = number_field(where, table, "friction_coefficient", required=False)
        return JenkinsJoint(name, stiffness, number_field(where, table, "slip_force"), mu)
    if has_load:
        return JenkinsJoint.from_normal_load(name, stiffness, number_field(where, table, "friction_coefficient"),
                                             number_field(where, table, "normal_load"))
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


def _iwan_joint(where: str, table: dict, name: str, base: Path):
    """``type = "iwan"``: ``stiffness`` (K_T), ``slip_force`` (F_S; or ``friction_coefficient`` and
    ``normal_load``), ``chi``, ``beta`` and optionally ``sliders`` (the discretisation for time integration)."""
    from jointdyn.joints.iwan import DEFAULT_SLIDERS, IwanJoint

    stiffness = number_field(where, table, "stiffness")
    if "chi" not in table:
        raise ModelError(f"{where}: missing field `chi` (the microslip exponent, -1 < chi <= 0)")
    value = table["chi"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not -1.0 < float(value) <= 0.0:
        raise ModelError(f"{where}: `chi` must be a number with -1 < chi <= 0, got {value!r}")
    chi = float(value)
    beta = number_field(where, table, "beta", positive=False)
    sliders = table.get("sliders", DEFAULT_SLIDERS)
    if isinstance(sliders, bool) or not isinstance(sliders, int) or sliders < 2:
        raise ModelError(f"{where}: `sliders` must be an integer >= 2, got {sliders!r}")
    if "slip_force" in table and "normal_load" in table:
        raise ModelError(f"{where}: give `slip_force` or `friction_coefficient` and `normal_load`, not both")
    try:
        if "slip_force" in table:
            mu = number_field(where, table, "friction_coefficient", required=False)
            return IwanJoint(name, stiffness, number_field(where, table, "slip_force"), chi, beta, sliders, mu)
        if "friction_coefficient" in table or "normal_load" in table:
            return IwanJoint.from_normal_load(name, stiffness, number_field(where, table, "friction_coefficient"),
                                              number_field(where, table, "normal_load"), chi, beta, sliders)
    except (ValueError, TypeError) as error:
        raise ModelError(f"{where}: {error}") from None
    raise ModelError(f"{where}: missing field `slip_force` (or `friction_coefficient` and `normal_load`)")


#: Joint types of model files: ``type`` -> (reader, the keys it takes besides ``type``).
#: A reader ``(where, table, name, base) -> Joint`` raises :class:`ModelError`; a new joint
#: type is its module plus one entry here.
JOINT_TYPES = {
    "jenkins": (_jenkins_joint, {"stiffness", "slip_force", "friction_coefficient", "normal_load"}),
    "measured": (_measured_joint, {"loops"}),
    "iwan": (_iwan_joint, {"stiffness", "slip_force", "friction_coefficient", "normal_load", "chi", "beta",
                           "sliders"}),
}


def joint_model_keys() -> set:
    """Every key a joint table may hold: ``type`` and the keys of every joint type."""
    return {"type"}.union(*(keys for _, keys in JOINT_TYPES.values()))


def joint_model(where: str, table: dict, name: str, base: Path):
    """The joint described by `table` (``type`` and its parameters), called `name`."""
    kind = table.get("type", "jenkins")
    if kind not in JOINT_TYPES:
        raise ModelError(f"{where}: `type` must be one of {list(JOINT_TYPES)}, got {kind!r}")
    reader, keys = JOINT_TYPES[kind]
    for key in joint_model_keys() - keys - {"type"}:
        if key in table:
            raise ModelError(f"{where}: `{key}` does not apply to a joint of type {kind!r} (its keys: "
                             f"{', '.join(sorted(keys))})")
    return reader(where, table, name, base)


def parse_model(data: dict, base: Path = Path("."), source: str = "model", require_initial: bool = True) -> Model:
    """Build a :class:`Model` from a parsed TOML document.

    Parameters
    ----------
    data : dict
        The document (``tomllib.loads`` output).
    base : Path
        Folder that relative file names refer to.
    source : str
        Name used in error messages.
    require_initial : bool
        If False, a document without ``[initial]`` is accepted and released
        from rest (zero initial displacement): for what needs no release
        state (backbones). A ``[truss]`` table always has its release.
    """
    if not isinstance(data, dict):
        raise TypeError(f"`data` must be a parsed TOML document (a dict), got {type(data).__name__}")
    check_keys(source, data, TOP_KEYS)
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{source}: `name` must be a string")
    if "truss" in data:
        for key in ("dof", "spring", "damper", "matrices", "joint", "initial"):
            if key in data:
                raise ModelError(f"{source}: [truss] cannot be combined with {table_label(key)} (the truss table "
                                 f"describes the whole model, its joints and its initial state)")
        return _truss_model(data["truss"], name, base, source)
    if "reduction" in data or is_fe_table(data.get("matrices")):
        from jointdyn.fe.model_file import fe_model_file

        return fe_model_file(data, base, source).model()
    if "matrices" in data:
        for key in ("dof", "spring", "damper"):
            if key in data:
                raise ModelError(f"{source}: [matrices] and [[{key}]] cannot be combined")
        table = data["matrices"]
        where = f"{source}: [matrices]"
        check_keys(where, table, MATRIX_KEYS)
        dof_names = table.get("dofs")
        if not (isinstance(dof_names, list) and dof_names and all(isinstance(d, str) for d in dof_names)):
            raise ModelError(f"{where}: `dofs` must be a non-empty list of DOF names")
        if len(set(dof_names)) != len(dof_names) or GROUND in dof_names:
            raise ModelError(f"{where}: `dofs` must be unique and must not use the name 'ground'")
        for key in ("mass", "stiffness"):
            if key not in table:
                raise ModelError(f"{where}: missing field `{key}`")
        mass = load_matrix(where, base, table["mass"], "mass")
        stiffness = load_matrix(where, base, table["stiffness"], "stiffness")
        damping = (load_matrix(where, base, table["damping"], "damping") if "damping" in table
                   else np.zeros_like(mass))
        for key, matrix in (("mass", mass), ("stiffness", stiffness), ("damping", damping)):
            if matrix.shape != (len(dof_names),) * 2:
                raise ModelError(f"{where}: `{key}` is {matrix.shape[0]} x {matrix.shape[1]} but there are "
                                 f"{len(dof_names)} DOFs")
    else:
        dofs = list_of_tables(source, data, "dof")
        if not dofs:
            raise ModelError(f"{source}: no [[dof]] given (or a [matrices] table)")
        dof_names, masses = [], []
        for i, table in enumerate(dofs):
            where = f"{source}: [[dof]] {i + 1}"
            check_keys(where, table, _DOF_KEYS)
            dof = table.get("name")
            if not isinstance(dof, str) or not dof:
                raise ModelError(f"{where}: missing field `name` (a non-empty string)")
            if dof in dof_names or dof == GROUND:
                raise ModelError(f"{where}: DOF name {dof!r} is repeated or reserved")
            dof_names.append(dof)
            masses.append(number_field(f"{where} ({dof})", table, "mass"))
        n = len(dof_names)
        mass = np.diag(masses)
        stiffness = np.zeros((n, n))
        damping = np.zeros((n, n))
        for key, field, matrix, positive in (("spring", "stiffness", stiffness, True),
                                             ("damper", "damping", damping, False)):
            for i, table in enumerate(list_of_tables(source, data, key)):
                where = f"{source}: [[{key}]] {i + 1}"
                check_keys(where, table, _SPRING_KEYS if key == "spring" else _DAMPER_KEYS)
                vector = _between(where, table, dof_names)
                matrix += number_field(where, table, field, positive=positive) * np.outer(vector, vector)
    joints, connections = [], []
    for i, table in enumerate(list_of_tables(source, data, "joint")):
        joint, vector = _joint(f"{source}: [[joint]] {i + 1}", table, list(dof_names), base)
        if joint.name in [j.name for j in joints]:
            raise ModelError(f"{source}: [[joint]] {i + 1}: joint name {joint.name!r} is repeated")
        joints.append(joint)
        connections.append(vector)
    initial = data.get("initial")
    if initial is None and not require_initial:
        initial = {"displacement": {}}  # no release state: at rest (for commands that need none)
    elif not isinstance(initial, dict):
        raise ModelError(f"{source}: missing table [initial] with `displacement` (the release state; only "
                         f"commands that need none, such as `backbone`, accept a model without it)")
    check_keys(f"{source}: [initial]", initial, _INITIAL_KEYS)
    displacement = initial.get("displacement")
    if not isinstance(displacement, dict) or (not displacement and "initial" in data):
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


def is_fe_table(table) -> bool:
    """A [matrices] table using more than the plain ``mass/stiffness/damping/dofs`` keys (an FE model,
    :mod:`jointdyn.fe.model_file`)."""
    return isinstance(table, dict) and bool(set(table) - MATRIX_KEYS)


def table_label(key: str) -> str:
    return f"[{key}]" if key in ("matrices", "initial") else f"[[{key}]]"


def _truss_model(table, name: str, base: Path, source: str) -> Model:
    """The :class:`Model` of a ``[truss]`` table (see the module docstring)."""
    from jointdyn import truss  # scipy.sparse and scipy.linalg only for a truss model

    where = f"{source}: [truss]"
    if not isinstance(table, dict):
        raise ModelError(f"{where}: must be a table")
    check_keys(where, table, _TRUSS_KEYS)
    fields = {}
    for key, positive in _TRUSS_SCALARS.items():
        if key in table:
            fields[key] = number_field(where, table, key, positive=positive)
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
        fields["mass_per_length"] = number_field(where, table, "density") * number_field(where, table, "area")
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
        check_keys(f"{where}.initial", initial, _TRUSS_INITIAL_KEYS)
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
    from jointdyn import truss  # scipy.sparse and scipy.linalg only for a truss model

    if isinstance(value, list):
        if not all(isinstance(i, int) and not isinstance(i, bool) for i in value):
            raise ModelError(f"{where}: `jointed` must be member indices (integers) or a table "
                             f"{{kinds, bays, positions}}, got {value!r}")
        return tuple(value)
    if not isinstance(value, dict):
        raise ModelError(f"{where}: `jointed` must be a table {{kinds, bays, positions}} or a list of member "
                         f"indices, got {value!r}")
    check_keys(f"{where}.jointed", value, _TRUSS_JOINTED_KEYS)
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
    from jointdyn import truss  # scipy.sparse and scipy.linalg only for a truss model

    if not isinstance(table, dict):
        raise ModelError(f"{where}: must be a table with `type` and the joint's parameters")
    check_keys(where, table, joint_model_keys() | set(truss.MEMBER_KINDS))
    own = {key: value for key, value in table.items() if key in joint_model_keys()}
    joint = joint_model(where, own, "J", base)
    by_kind = {}
    for kind in truss.MEMBER_KINDS:
        if kind in table:
            sub_where = f"{where}.{kind}"
            if not isinstance(table[kind], dict):
                raise ModelError(f"{sub_where}: must be a table with `type` and the joint's parameters")
            check_keys(sub_where, table[kind], joint_model_keys())
            by_kind[kind] = joint_model(sub_where, table[kind], "J", base)
    return joint, by_kind


def _signed(source: str, dof: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(float(value)):
        raise ModelError(f"{source}: [initial]: displacement of {dof!r} must be a finite number, got {value!r}")
    return float(value)


def read_toml(path: Path) -> dict:
    """The parsed TOML of a model file (a UTF-8 byte-order mark is allowed); :class:`ModelError` otherwise."""
    if path.is_dir():
        raise ModelError(f"{path}: is a directory, not a model file")
    if not path.is_file():
        raise ModelError(f"{path}: no such model file")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except UnicodeDecodeError as error:
        raise ModelError(f"{path}: not a UTF-8 text file ({error.reason} at byte {error.start})") from None
    except tomllib.TOMLDecodeError as error:
        raise ModelError(f"{path}: not valid TOML: {error}") from None


def load_model(path, require_initial: bool = True) -> Model:
    """Read a model file (TOML). Raises :class:`ModelError` with the reason.

    With ``require_initial=False`` the ``[initial]`` table may be left out
    (see :func:`parse_model`).
    """
    path = Path(path)
    return parse_model(read_toml(path), base=path.parent, source=str(path), require_initial=require_initial)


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
