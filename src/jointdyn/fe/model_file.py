"""The finite-element part of a model file: ``[matrices]`` with a DOF map, joints and ``[initial]`` naming
nodes, and the optional ``[reduction]`` (Craig-Bampton) table.

The file format is described in :mod:`jointdyn.io`, which routes such model
files here; ``jointdyn reduce`` reads them with :func:`read_fe_model`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.sparse as sparse

from jointdyn.fe.archive import read_npz
from jointdyn.fe.calculix import read_calculix
from jointdyn.fe.dof_map import read_dof_map
from jointdyn.fe.matlab import read_matlab
from jointdyn.fe.matrices import FEMatrices
from jointdyn.fe.matrix_market import read_mtx
from jointdyn.fe.nastran_op4 import read_nastran_op4
from jointdyn.io import (GROUND, MATRIX_KEYS, TOP_KEYS, ModelError, joint_model, joint_model_keys,
                         list_of_tables, load_matrix, number_field, table_label, check_keys, read_toml)
from jointdyn.structure import Model, Structure

_FE_MATRIX_KEYS = {"mass", "stiffness", "damping", "dofs", "dof_map", "file", "variables", "calculix",
                   "mass_proportional_damping", "stiffness_proportional_damping"}
_FE_VARIABLE_KEYS = {"mass", "stiffness", "damping", "dof_map"}
_FE_INITIAL_KEYS = {"displacement", "load"}
_REDUCTION_KEYS = {"modes", "cutoff_omega", "keep", "check_modes"}
#: Largest FE model turned into a dense Structure without a [reduction] table.
DENSE_MODEL_LIMIT = 3000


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
    data = read_toml(path)
    check_keys(str(path), data, TOP_KEYS)
    return fe_model_file(data, path.parent, str(path))


def _fe_path(where: str, base: Path, value, key: str) -> Path:
    if not isinstance(value, str) or not value:
        raise ModelError(f"{where}: `{key}` must be a file name, got {value!r}")
    path = (base / value).resolve()
    if not path.is_file():
        raise ModelError(f"{where}: `{key}` file {str(path)!r} does not exist")
    return path


def _fe_matrices(where: str, table: dict, base: Path):
    """The FEMatrices of an FE [matrices] table (see :mod:`jointdyn.io`)."""
    check_keys(where, table, _FE_MATRIX_KEYS)
    sources = [key for key in ("file", "calculix", "stiffness") if key in table]
    if len(sources) != 1:
        raise ModelError(f"{where}: give exactly one of `file` (.mat, .op4 or a jointdyn .npz), `calculix` (a job "
                         f"name) or `mass` and `stiffness` files")
    if "dofs" in table and "dof_map" in table:
        raise ModelError(f"{where}: give `dofs` (names) or `dof_map` (a node, direction file), not both")
    if "dofs" in table:
        raise ModelError(f"{where}: `dofs` names cannot be combined with {sorted(set(table) - MATRIX_KEYS)}; "
                         f"give `dof_map`, a file of node, direction lines")
    variables = table.get("variables", {})
    if not isinstance(variables, dict):
        raise ModelError(f"{where}: `variables` must be a table, e.g. {{ mass = \"M\", stiffness = \"K\" }}")
    check_keys(f"{where}.variables", variables, _FE_VARIABLE_KEYS)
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
            matrices = read_calculix(base / job)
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
                mapping = read_dof_map(dof_map) if dof_map is not None else dof_variable
                matrices = read_matlab(path, mass=variables.get("mass", "M"),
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
                matrices = read_nastran_op4(path, variables["mass"], variables["stiffness"],
                                               variables.get("damping"), dof_map)
            elif path.suffix == ".npz":
                if variables or dof_map is not None:
                    raise ModelError(f"{where}: a jointdyn .npz archive carries its matrices and DOF map; remove "
                                     f"`variables` and `dof_map`")
                matrices, _ = read_npz(path)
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
                        loaded[key] = read_mtx(path, key)
                    elif path.suffix in (".npy", ".npz"):
                        loaded[key] = load_matrix(where, base, table[key], key)
                    else:
                        raise ModelError(f"{where}: `{key}` must be a .mtx, .npy or .npz file, got {path.name}")
            matrices = FEMatrices(loaded["mass"], loaded["stiffness"], loaded.get("damping"),
                                     read_dof_map(dof_map), source=str(base / table["stiffness"]))
        alpha = number_field(where, table, "mass_proportional_damping", positive=False, required=False)
        beta = number_field(where, table, "stiffness_proportional_damping", positive=False, required=False)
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


def fe_model_file(data: dict, base: Path, source: str) -> FEModelFile:
    """The :class:`FEModelFile` of a parsed model file with FE [matrices]."""
    name = data.get("name", "")
    if not isinstance(name, str):
        raise ModelError(f"{source}: `name` must be a string")
    if "matrices" not in data:
        raise ModelError(f"{source}: [reduction] needs a [matrices] table with a DOF map")
    for key in ("dof", "spring", "damper", "truss"):
        if key in data:
            raise ModelError(f"{source}: [matrices] and {table_label(key)} cannot be combined")
    table = data["matrices"]
    if not isinstance(table, dict):
        raise ModelError(f"{source}: [matrices] must be a table")
    matrices = _fe_matrices(f"{source}: [matrices]", table, base)
    dof_map = matrices.dof_map
    n = matrices.n_dof
    joints, rows, cols, values = [], [], [], []
    for i, joint_table in enumerate(list_of_tables(source, data, "joint")):
        where = f"{source}: [[joint]] {i + 1}"
        check_keys(where, joint_table, {"name", "between", "connection"} | joint_model_keys())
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
        joints.append(joint_model(where, joint_table, joint_name, base))
    connections = sparse.csr_matrix((values, (rows, cols)), shape=(len(joints), n))
    initial = data.get("initial")
    where = f"{source}: [initial]"
    if not isinstance(initial, dict):
        raise ModelError(f"{source}: missing table [initial] with `displacement` or `load`")
    check_keys(where, initial, _FE_INITIAL_KEYS)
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
        check_keys(where, options, _REDUCTION_KEYS)
        if ("modes" in options) == ("cutoff_omega" in options):
            raise ModelError(f"{where}: give exactly one of `modes` (a count) and `cutoff_omega` (rad/s)")
        reduction = {"n_modes": None, "cutoff_omega": None}
        if "modes" in options:
            modes = options["modes"]
            if isinstance(modes, bool) or not isinstance(modes, int) or modes < 0:
                raise ModelError(f"{where}: `modes` must be an integer >= 0, got {modes!r}")
            reduction["n_modes"] = modes
        else:
            reduction["cutoff_omega"] = number_field(where, options, "cutoff_omega")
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
