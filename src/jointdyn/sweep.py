"""Design sweeps: a grid of joint normal loads and releases, each point integrated and estimated.

A :class:`SweepSpec` is a base :class:`~jointdyn.structure.Model`, the joints
whose slip force is swept, a grid of slip forces (factors on the base slip
forces, i.e. on the normal loads, or absolute slip forces or normal loads),
and a grid of releases (factors on the model's initial displacement, or
explicit initial displacements). :func:`run_sweep` evaluates the Cartesian
product; every point is an independent task (:func:`evaluate_point`):

1. the modal Amplitude Averaging estimate (one DOF is the one-mode case) gives
   the predicted friction and total damping ratio of each tabulated mode and
   the joints' ``B0*`` in it;
2. the response (``"exact"`` by default) is integrated and projected on the
   converged mode shapes;
3. the same damping ratios are measured on the response's modal extrema with
   :func:`jointdyn.optimize.measured_modal_damping` (the measure of
   :func:`jointdyn.optimize.verify_modal`).

The points run in local processes by default, on a
``concurrent.futures.Executor`` or on a Dask cluster (a
``dask.distributed.Client`` or a scheduler address); the rows go to one
table (CSV, or Parquet with pyarrow) as they complete, so an interrupted
sweep resumes without redoing finished points.

Table (one row per point, sorted by ``point`` once the sweep is complete;
``L`` is a tabulated mode, ``"mode1"`` for mode 0, or the DOF name of a
single-DOF model; ``J`` a joint; ``X`` a DOF)::

    point                           grid index, load_index * n_amplitudes + amplitude_index
    slip_factor                     swept joints' slip forces / their base values (-)
    slip_force.J                    slip force of swept joint J (force)
    normal_load.J                   its normal load (force); empty without a friction coefficient
    amplitude_factor                release / model's initial displacement (-); empty for explicit releases
    initial_displacement.X          release (length)
    zeta_friction_predicted.L       AA friction damping ratio cbar_e,i / (2 omegabar_i) (-)
    zeta_friction_measured.L        the same measured on the response (-)
    zeta_predicted.L                AA total damping ratio (c_i + cbar_e,i) / (2 omegabar_i) (-)
    zeta_measured.L                 the same measured, sigma / omega_n (-)
    b0_star.L.J                     B0* of joint J in mode L (-)
    n_events                        stick/slip events of the response
    energy_relative_residual        energy balance residual / initial energy (-)
    wall_time_response_s            wall time of the integration (s)
    wall_time_estimate_s            wall time of the estimate (s)
    error                           why a cell is empty; empty when the row is whole

A cell is empty only where ``error`` says why (e.g. "mode1: the response
does not decay from amplitude 5 to 1 within its extrema; integrate longer
(`t_end`)"); nothing is written as NaN.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import sys
import time
import warnings
from concurrent import futures as _futures
from dataclasses import dataclass, fields, is_dataclass, replace
from io import StringIO
from pathlib import Path

import numpy as np

from jointdyn import _validate, decay, io
from jointdyn.estimate import estimate
from jointdyn.estimate.modal import VARIANTS, ModalAmplitudeAveraging
from jointdyn.optimize import measured_modal_damping, modal_objective
from jointdyn.simulate import METHODS as INTEGRATORS
from jointdyn.simulate import simulate
from jointdyn.structure import Model

__all__ = ["SweepSpec", "SweepTable", "run_sweep", "evaluate_point", "WALL_TIME_COLUMNS"]

#: Columns that differ between two runs of the same sweep.
WALL_TIME_COLUMNS = ("wall_time_response_s", "wall_time_estimate_s")

_INT_COLUMNS = ("point", "n_events")
_TEXT_COLUMNS = ("error",)
_LOAD_KINDS = ("slip_factors", "slip_forces", "normal_loads")
# Base values of the swept joints that count as equal for absolute slip forces / normal loads (relative).
_EQUAL_BASE = 1e-12
_SIDECAR_FORMAT = 1


def _grid(name: str, values) -> np.ndarray:
    """A 1-D, non-empty grid of positive, distinct finite numbers, read-only."""
    if values is None:
        raise ValueError(f"`{name}` must be given")
    grid = _validate.finite_array(name, values)
    grid = grid.reshape(1) if grid.ndim == 0 else grid
    if grid.ndim != 1:
        raise ValueError(f"`{name}` must be a number or a 1-D sequence, got shape {grid.shape}")
    if grid.size == 0:
        raise ValueError(f"`{name}` must hold at least one value")
    if np.any(grid <= 0.0):
        raise ValueError(f"`{name}` must be positive, got {grid.tolist()}")
    if len(np.unique(grid)) != grid.size:
        raise ValueError(f"`{name}` must not repeat a value, got {grid.tolist()}")
    return grid


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """What a sweep evaluates: the base model and the grids of slip forces and releases.

    Give exactly one of `slip_factors`, `slip_forces`, `normal_loads`, and at
    most one of `amplitude_factors`, `initial_displacements` (default: the
    model's own initial displacement, ``amplitude_factors = (1,)``).

    Parameters
    ----------
    model : Model
        The base model; Jenkins joints for the exact integration (length,
        mass, force, time in the user's consistent units).
    t_end : float
        Integration time per point (time), > 0: long enough for each
        tabulated mode to decay over its measured range (see
        :func:`jointdyn.optimize.measured_modal_damping`); a point that does
        not is recorded with the reason in the `error` column.
    slip_factors : array_like or None, shape (n_loads,)
        Factors on the base slip forces of all swept `joints` together (-),
        > 0. At a fixed friction coefficient this is the normal-load factor.
    slip_forces : array_like or None, shape (n_loads,)
        Absolute slip force given to every swept joint (force), > 0. The
        swept joints must share one base slip force (so that each point is
        one `slip_factor`).
    normal_loads : array_like or None, shape (n_loads,)
        Absolute normal load of every swept joint (force), > 0; each swept
        joint needs a friction coefficient and all must share one base
        normal load.
    amplitude_factors : array_like or None, shape (n_amplitudes,)
        Factors on ``model.initial_displacement`` (-), > 0.
    initial_displacements : array_like or None, shape (n_dof, n_amplitudes)
        Explicit releases, one column per case (length); ``(n_amplitudes,)``
        for a single-DOF model. No column may be zero.
    joints : str, sequence of str, or None
        Names of the swept joints; None sweeps all joints together.
    modes : int or sequence of int
        Modes to tabulate, 0 = lowest frequency (a single-DOF model has only
        mode 0, its DOF). Modes are ordered by their linearised frequency at
        each point.
    variant : {"physical", "appendix"} or ModalAmplitudeAveraging
        How the modal AA finds the modes (:mod:`jointdyn.estimate.modal`),
        or a configured method object. Stored as the object.
    method : str or method object
        Integrator: a name of :data:`jointdyn.simulate.METHODS` (``"exact"``,
        ``"rk4"``) or a configured ``Exact(...)`` / ``RK4(dt=...)``. Stored
        as the object.

    Raises
    ------
    TypeError, ValueError
        Naming the field and the requirement.

    Notes
    -----
    Point ``p`` is load ``p // n_amplitudes`` and release ``p %
    n_amplitudes``; with :meth:`fingerprint` this index identifies a row of
    a stored table.
    """

    model: Model
    t_end: float
    slip_factors: np.ndarray | None = None
    slip_forces: np.ndarray | None = None
    normal_loads: np.ndarray | None = None
    amplitude_factors: np.ndarray | None = None
    initial_displacements: np.ndarray | None = None
    joints: tuple | None = None
    modes: tuple = (0,)
    variant: object = "physical"
    method: object = "exact"

    def __post_init__(self):
        if not isinstance(self.model, Model):
            raise TypeError(f"`model` must be a Model, got {type(self.model).__name__}")
        structure = self.model.structure
        set_ = object.__setattr__
        set_(self, "t_end", _validate.positive("t_end", self.t_end))
        # joints
        if structure.n_joints == 0:
            raise ValueError("`model` has no joints whose slip force could be swept")
        names = [joint.name for joint in structure.joints] if self.joints is None else self.joints
        names = [names] if isinstance(names, str) else names
        try:
            names = tuple(names)
        except TypeError:
            raise TypeError(f"`joints` must be joint names, got {type(self.joints).__name__}") from None
        if not names:
            raise ValueError("`joints` must name at least one joint (None sweeps all)")
        known = [joint.name for joint in structure.joints]
        for name in names:
            if not isinstance(name, str):
                raise TypeError(f"`joints` must hold joint names (str), got {type(name).__name__} {name!r}")
            if name not in known:
                raise ValueError(f"`joints`: unknown joint {name!r}; joints are {known}")
        if len(set(names)) != len(names):
            raise ValueError(f"`joints` must not repeat a joint, got {list(names)}")
        set_(self, "joints", names)
        # slip-force grid
        given = [kind for kind in _LOAD_KINDS if getattr(self, kind) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of `slip_factors`, `slip_forces`, `normal_loads`, got {given or 'none'}")
        kind = given[0]
        set_(self, kind, _grid(kind, getattr(self, kind)))
        swept = [structure.joints[structure.joint_index(name)] for name in names]
        if kind == "normal_loads":
            missing = [joint.name for joint in swept if getattr(joint, "normal_load", None) is None]
            if missing:
                raise ValueError(f"`normal_loads` needs swept joints with a friction coefficient; {missing} have none "
                                 "(use `slip_forces` or `slip_factors`)")
        if kind != "slip_factors":
            attribute = "slip_force" if kind == "slip_forces" else "normal_load"
            base = np.array([getattr(joint, attribute) for joint in swept], dtype=float)
            if np.ptp(base) > _EQUAL_BASE * np.max(base):
                raise ValueError(f"`{kind}` sets every swept joint to one value, but their base {attribute}s differ "
                                 f"({dict(zip(names, base.tolist()))}); use `slip_factors`, or sweep one joint")
        # releases
        if self.amplitude_factors is not None and self.initial_displacements is not None:
            raise ValueError("give at most one of `amplitude_factors` and `initial_displacements`")
        if self.initial_displacements is None:
            factors = (1.0,) if self.amplitude_factors is None else self.amplitude_factors
            set_(self, "amplitude_factors", _grid("amplitude_factors", factors))
            if not np.any(self.model.initial_displacement != 0.0):
                raise ValueError("`amplitude_factors` scale `model.initial_displacement`, which is zero; "
                                 "give `initial_displacements`")
        else:
            releases = _validate.finite_array("initial_displacements", self.initial_displacements)
            n = structure.n_dof
            if releases.ndim == 1 and n == 1:
                releases = releases.reshape(1, -1)
            if releases.ndim != 2 or releases.shape[0] != n or releases.shape[1] == 0:
                raise ValueError(f"`initial_displacements` must have shape (n_dof, n_amplitudes) = ({n}, n), one "
                                 f"column per release, got {releases.shape}")
            if np.any(np.all(releases == 0.0, axis=0)):
                raise ValueError("`initial_displacements` must not hold a zero release (no motion)")
            releases.setflags(write=False)
            set_(self, "initial_displacements", releases)
        # estimator and integrator
        variant = self.variant
        if isinstance(variant, str):
            if variant not in VARIANTS:
                raise ValueError(f"`variant` must be one of {VARIANTS} or a ModalAmplitudeAveraging, got {variant!r}")
            variant = ModalAmplitudeAveraging(variant=variant)
        elif not isinstance(variant, ModalAmplitudeAveraging):
            raise TypeError(f"`variant` must be one of {VARIANTS} or a ModalAmplitudeAveraging, "
                            f"got {type(variant).__name__}")
        set_(self, "variant", variant)
        method = self.method
        if isinstance(method, str):
            if method not in INTEGRATORS:
                raise ValueError(f"`method` must be one of {sorted(INTEGRATORS)} or a configured method object, "
                                 f"got {method!r}")
            method = INTEGRATORS[method]()
        elif not isinstance(method, tuple(INTEGRATORS.values())):
            raise TypeError(f"`method` must be one of {sorted(INTEGRATORS)} or a configured method object, "
                            f"got {type(method).__name__}")
        set_(self, "method", method)
        # modes
        n_modes = structure.n_dof if variant.n_modes is None else int(variant.n_modes)
        if variant.n_modes is not None and n_modes > structure.n_dof:
            raise ValueError(f"`variant.n_modes` must be at most n_dof = {structure.n_dof}, got {n_modes}")
        modes = (self.modes,) if isinstance(self.modes, (int, np.integer)) else self.modes
        try:
            modes = tuple(modes)
        except TypeError:
            raise TypeError(f"`modes` must be mode numbers (int), got {type(self.modes).__name__}") from None
        if not modes:
            raise ValueError("`modes` must name at least one mode")
        for mode in modes:
            if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) or not 0 <= mode < n_modes:
                raise ValueError(f"`modes` must hold mode numbers 0 <= mode < {n_modes} (0 = lowest), got {mode!r}")
        if len(set(modes)) != len(modes):
            raise ValueError(f"`modes` must not repeat a mode, got {list(modes)}")
        set_(self, "modes", tuple(int(mode) for mode in modes))

    # -- the grid ------------------------------------------------------------
    @property
    def load_kind(self) -> str:
        """Which of ``"slip_factors"``, ``"slip_forces"``, ``"normal_loads"`` is given."""
        return next(kind for kind in _LOAD_KINDS if getattr(self, kind) is not None)

    @property
    def n_loads(self) -> int:
        return getattr(self, self.load_kind).size

    @property
    def n_amplitudes(self) -> int:
        if self.initial_displacements is not None:
            return self.initial_displacements.shape[1]
        return self.amplitude_factors.size

    @property
    def n_points(self) -> int:
        return self.n_loads * self.n_amplitudes

    @property
    def mode_labels(self) -> tuple:
        """Column labels of the tabulated modes: the DOF name for one DOF, else ``"mode1"`` for mode 0, ..."""
        if self.model.structure.n_dof == 1:
            return (self.model.structure.dof_names[0],)
        return tuple(f"mode{mode + 1}" for mode in self.modes)

    @property
    def columns(self) -> tuple:
        """Column names of the table (see the module docstring)."""
        structure = self.model.structure
        columns = ["point", "slip_factor"]
        columns += [f"slip_force.{name}" for name in self.joints]
        columns += [f"normal_load.{name}" for name in self.joints]
        columns += ["amplitude_factor"] + [f"initial_displacement.{dof}" for dof in structure.dof_names]
        for label in self.mode_labels:
            columns += [f"{quantity}.{label}" for quantity in
                        ("zeta_friction_predicted", "zeta_friction_measured", "zeta_predicted", "zeta_measured")]
            columns += [f"b0_star.{label}.{joint.name}" for joint in structure.joints]
        columns += ["n_events", "energy_relative_residual", *WALL_TIME_COLUMNS, "error"]
        return tuple(columns)

    def _check_point(self, point) -> int:
        if isinstance(point, bool) or not isinstance(point, (int, np.integer)) or not 0 <= point < self.n_points:
            raise ValueError(f"`point` must be an integer in [0, {self.n_points}), got {point!r}")
        return int(point)

    def point_values(self, point: int) -> dict:
        """The grid coordinates of `point`: the first columns of its row.

        Returns
        -------
        dict
            ``point``, ``slip_factor``, ``slip_force.J``, ``normal_load.J``,
            ``amplitude_factor``, ``initial_displacement.X``.
        """
        point = self._check_point(point)
        load, release = divmod(point, self.n_amplitudes)
        structure = self.model.structure
        swept = [structure.joints[structure.joint_index(name)] for name in self.joints]
        kind = self.load_kind
        value = float(getattr(self, kind)[load])
        if kind == "slip_factors":
            factor = value
            forces = [joint.slip_force * value for joint in swept]
        elif kind == "slip_forces":
            factor = value / swept[0].slip_force
            forces = [value] * len(swept)
        else:
            factor = value / swept[0].normal_load
            forces = [joint.friction_coefficient * value for joint in swept]
        tuned = [joint.with_slip_force(force) for joint, force in zip(swept, forces)]
        values = {"point": point, "slip_factor": factor}
        values.update({f"slip_force.{joint.name}": float(joint.slip_force) for joint in tuned})
        values.update({f"normal_load.{joint.name}": getattr(joint, "normal_load", None) for joint in tuned})
        if self.initial_displacements is not None:
            values["amplitude_factor"] = None
            x0 = self.initial_displacements[:, release]
        else:
            values["amplitude_factor"] = float(self.amplitude_factors[release])
            x0 = self.amplitude_factors[release] * self.model.initial_displacement
        values.update({f"initial_displacement.{dof}": float(x) for dof, x in zip(structure.dof_names, x0)})
        return values

    def point_model(self, point: int) -> Model:
        """The model evaluated at `point`: swept slip forces set, released from its initial displacement."""
        values = self.point_values(point)
        structure = self.model.structure
        joints = list(structure.joints)
        for name in self.joints:
            index = structure.joint_index(name)
            joints[index] = joints[index].with_slip_force(values[f"slip_force.{name}"])
        x0 = [values[f"initial_displacement.{dof}"] for dof in structure.dof_names]
        return Model(replace(structure, joints=tuple(joints)), x0, name=self.model.name)

    def fingerprint(self) -> str:
        """SHA-256 (hex) of everything that defines the table: model, grids, t_end, modes, variant, method."""
        text = json.dumps(self.description(), sort_keys=True, allow_nan=False, separators=(",", ":"))
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def description(self) -> dict:
        """The spec as plain JSON data (what :meth:`fingerprint` hashes; arrays of more than 64 entries by digest)."""
        return _plain({field.name: getattr(self, field.name) for field in fields(self)})


#: Arrays with more entries are described by a SHA-256 of their bytes instead of their values.
_LISTED_ENTRIES = 64


def _plain(value):
    """`value` as JSON data: dataclasses by type and init fields, arrays as shape + values (or digest)."""
    if is_dataclass(value) and not isinstance(value, type):
        data = {"type": f"{type(value).__module__}.{type(value).__qualname__}"}
        data.update({field.name: _plain(getattr(value, field.name)) for field in fields(value) if field.init})
        return data
    if isinstance(value, np.ndarray):
        if value.size > _LISTED_ENTRIES:
            data = np.ascontiguousarray(value, dtype="<f8").tobytes()
            return {"shape": list(value.shape), "sha256": hashlib.sha256(data).hexdigest()}
        return {"shape": list(value.shape), "values": [_plain(x) for x in value.ravel().tolist()]}
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, str) or value is None:
        return value
    if isinstance(value, (tuple, list)):
        return [_plain(x) for x in value]
    if isinstance(value, dict):
        return {str(key): _plain(x) for key, x in value.items()}
    raise TypeError(f"cannot fingerprint a {type(value).__name__} in the sweep spec")


def _one_line(error: BaseException) -> str:
    return " ".join(str(error).split())


def evaluate_point(spec: SweepSpec, point: int) -> dict:
    """Estimate, integrate and measure one grid point: its table row.

    Parameters
    ----------
    spec : SweepSpec
    point : int
        Grid index, ``0 <= point < spec.n_points``.

    Returns
    -------
    dict
        Column name -> value (float, int, str, or None for an empty cell
        whose reason is in ``"error"``).

    Notes
    -----
    The prediction is :func:`jointdyn.estimate.estimate` with
    ``spec.variant``; its converged shapes project the response of
    :func:`jointdyn.simulate.simulate`. For each tabulated mode (unit modal
    mass, modal viscous damping ``c_i``), the predicted ratios are
    :func:`jointdyn.optimize.modal_objective` (``"average-damping"``:
    ``cbar_e,i / (2 omegabar_i)``; ``"average-damping-ratio"``:
    ``(c_i + cbar_e,i) / (2 omegabar_i)``). The measured friction ratio is
    :func:`jointdyn.optimize.measured_modal_damping`,
    ``(sigma - c_i / 2) / omega_n``, and the measured total ratio
    ``sigma / omega_n`` over the same amplitude range, with ``sigma`` and
    ``omega_n = sqrt(sigma^2 + omega_d^2)`` from
    :func:`jointdyn.decay.decay_rate`.

    A failed estimate (no convergence, non-finite value), integration or
    measurement leaves its cells empty and says why in ``"error"``; a
    ``TypeError`` (e.g. a joint the integrator cannot handle) propagates.
    """
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"`spec` must be a SweepSpec, got {type(spec).__name__}")
    row = dict.fromkeys(spec.columns)
    row.update(spec.point_values(point))
    model = spec.point_model(point)
    errors = []
    modes = None
    try:
        prediction = estimate(model, spec.t_end, method=spec.variant)
        modes = prediction.modes
        row["wall_time_estimate_s"] = prediction.wall_time_s
    except (ValueError, ArithmeticError, RuntimeError) as error:
        errors.append(f"estimate: {_one_line(error)}")
    shapes = None if modes is None else np.column_stack([mode.shape for mode in modes])
    response = None
    try:
        response = simulate(model, spec.t_end, method=spec.method, modes=shapes)
        row["n_events"] = response.n_events
        row["energy_relative_residual"] = response.energy.relative_residual
        row["wall_time_response_s"] = response.wall_time_s
    except (ValueError, ArithmeticError, RuntimeError) as error:
        errors.append(f"response: {_one_line(error)}")
    if modes is not None:
        friction = modal_objective(model.structure, modes, "average-damping")
        total = modal_objective(model.structure, modes, "average-damping-ratio")
        for mode_number, label in zip(spec.modes, spec.mode_labels):
            mode = modes[mode_number]
            row[f"zeta_friction_predicted.{label}"] = friction[mode_number]
            row[f"zeta_predicted.{label}"] = total[mode_number]
            for joint in model.structure.joints:
                row[f"b0_star.{label}.{joint.name}"] = mode.b0_star[joint.name]
            if response is None:
                continue
            extrema = response.modal_extrema[mode_number]
            try:
                friction_measured, (upper, lower) = measured_modal_damping(mode, extrema)
                sigma, omega_d = decay.decay_rate(extrema, mode.modal_initial_displacement, upper, lower)
            except ValueError as error:
                errors.append(f"{label}: {_one_line(error)}")
                continue
            row[f"zeta_friction_measured.{label}"] = friction_measured
            row[f"zeta_measured.{label}"] = sigma / float(np.hypot(sigma, omega_d))
    for name, value in row.items():
        if isinstance(value, (float, np.floating)) and not math.isfinite(value):
            row[name] = None
            errors.append(f"{name} is {float(value)!r}")
    row["error"] = "; ".join(errors)
    return _normalized(row, spec.columns)


def _normalized(row: dict, columns: tuple) -> dict:
    """Python ints, floats, str or None per column (exactly what the CSV round trip gives back)."""
    out = {}
    for name in columns:
        value = row[name]
        if name in _TEXT_COLUMNS:
            out[name] = "" if value is None else str(value)
        elif value is None:
            out[name] = None
        elif name in _INT_COLUMNS:
            out[name] = int(value)
        else:
            out[name] = float(value)
    return out


# ---------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SweepTable:
    """The rows of a sweep, sorted by point.

    Attributes
    ----------
    columns : tuple of str
        Column names (see :mod:`jointdyn.sweep`).
    rows : tuple of tuple
        One per finished point, sorted by ``point``; values are int, float,
        str, or None for an empty cell (its reason in ``error``).
    n_points : int
        Points of the full grid (``len(rows) < n_points`` for an interrupted sweep).
    n_amplitudes : int
        Releases per load (``point % n_amplitudes`` is the release index).
    joints : tuple of str
        Swept joints.
    modes : tuple of int
        Tabulated modes (0 = lowest).
    mode_labels : tuple of str
        Their column labels.
    method : str
        Integrator name.
    path : Path or None
        Where the table is stored.
    n_computed : int
        Points computed by the call that returned this table.
    n_resumed : int
        Points read back from an earlier, interrupted run.
    wall_time_s : float
        Wall time of that call (s).
    """

    columns: tuple
    rows: tuple
    n_points: int
    n_amplitudes: int
    joints: tuple
    modes: tuple
    mode_labels: tuple
    method: str
    path: Path | None = None
    n_computed: int = 0
    n_resumed: int = 0
    wall_time_s: float = 0.0

    @property
    def complete(self) -> bool:
        """Whether every grid point has its row."""
        return len(self.rows) == self.n_points

    @property
    def n_errors(self) -> int:
        """Rows with a non-empty ``error``."""
        index = self.columns.index("error")
        return sum(1 for row in self.rows if row[index])

    def column(self, name: str) -> np.ndarray:
        """Column `name`: float array (NaN marks an empty cell; ``error`` says why), or str array for ``error``."""
        if name not in self.columns:
            raise ValueError(f"unknown column {name!r}; columns are {list(self.columns)}")
        index = self.columns.index(name)
        if name in _TEXT_COLUMNS:
            return np.array([row[index] for row in self.rows], dtype=str)
        return np.array([np.nan if row[index] is None else row[index] for row in self.rows], dtype=float)

    def records(self) -> list[dict]:
        """The rows as dicts, column name -> value."""
        return [dict(zip(self.columns, row)) for row in self.rows]

    def plot(self, ax=None, mode: int | None = None, quantity: str = "zeta_friction"):
        """Measured and AA-predicted damping ratio of `mode` against slip force, one curve per release.

        Parameters
        ----------
        mode : int or None
            One of :attr:`modes`; None for the first.
        quantity : {"zeta_friction", "zeta"}
            Friction or total damping ratio.
        """
        from jointdyn.plot import sweep

        return sweep.plot_sweep(self, ax=ax, mode=mode, quantity=quantity)


def _write_rows(stream, columns: tuple, rows, header: bool = False) -> None:
    writer = csv.writer(stream, lineterminator="\n")
    if header:
        writer.writerow(columns)
    for row in rows:
        writer.writerow(_cell(name, value) for name, value in zip(columns, row))


def _cell(name: str, value) -> str:
    if value is None:
        return ""
    if name in _TEXT_COLUMNS or name in _INT_COLUMNS:
        return str(value)
    return repr(float(value))


def _parse(name: str, text: str, where: str):
    if name in _TEXT_COLUMNS:
        return text
    if text == "":
        return None
    try:
        return int(text) if name in _INT_COLUMNS else float(text)
    except ValueError:
        raise ValueError(f"{where}: column {name!r} holds {text!r}, not a number") from None


def _read_log(path: Path, columns: tuple, n_points: int) -> dict:
    """Finished rows of a row log, by point; a last line cut short by an interruption is removed."""
    if not path.exists():
        return {}
    with open(path, "rb+") as stream:
        data = stream.read()
        if data and not data.endswith(b"\n"):
            stream.truncate(data.rfind(b"\n") + 1)
    rows = {}
    with open(path, newline="", encoding="utf-8") as stream:
        reader = csv.reader(stream)
        header = next(reader, None)
        if header is None:
            return {}
        if tuple(header) != columns:
            raise ValueError(f"{path}: its columns are not those of this sweep; use another `output`")
        for number, record in enumerate(reader, start=2):
            where = f"{path}: line {number}"
            if len(record) != len(columns):
                raise ValueError(f"{where}: {len(record)} fields, expected {len(columns)}")
            values = tuple(_parse(name, text, where) for name, text in zip(columns, record))
            if values[0] is None or not 0 <= values[0] < n_points:
                raise ValueError(f"{where}: point {values[0]!r} is not in this sweep's grid [0, {n_points})")
            rows.setdefault(values[0], values)
    return rows


def _sidecar_payload(spec: SweepSpec, fingerprint: str) -> dict:
    from importlib import metadata

    try:
        version = metadata.version("jointdyn")
    except metadata.PackageNotFoundError:
        version = None
    return {"format": _SIDECAR_FORMAT, "fingerprint": fingerprint, "jointdyn_version": version,
            "n_points": spec.n_points, "columns": list(spec.columns), "spec": spec.description()}


def _prepare_output(spec: SweepSpec, log: Path, sidecar: Path) -> dict:
    """Check (or create) the sidecar and read back finished rows."""
    fingerprint = spec.fingerprint()
    if sidecar.exists():
        try:
            stored = json.loads(sidecar.read_text(encoding="utf-8")).get("fingerprint")
        except (json.JSONDecodeError, UnicodeDecodeError, AttributeError):
            raise ValueError(f"{sidecar}: not a sweep sidecar (unreadable); remove it or use another `output`") from None
        if stored != fingerprint:
            raise ValueError(f"{log} holds a sweep of a different spec (fingerprint {str(stored)[:12]} in {sidecar.name}, "
                             f"this spec {fingerprint[:12]}); refusing to resume: use another `output`, or delete "
                             f"{log.name} and {sidecar.name} to start again")
    elif log.exists() and log.stat().st_size > 0:
        raise ValueError(f"{log} exists without its sidecar {sidecar.name}: it is not a resumable sweep of this spec; "
                         "use another `output` or delete the file")
    else:
        io.write_json(sidecar, _sidecar_payload(spec, fingerprint))
    return _read_log(log, spec.columns, spec.n_points)


# ---------------------------------------------------------------------------
# Execution
# ---------------------------------------------------------------------------


def _is_dask_client(executor) -> bool:
    return type(executor).__module__.split(".")[0] == "distributed" and hasattr(executor, "submit")


def _dask():
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise ImportError("a Dask scheduler needs dask.distributed: pip install 'jointdyn[dask]'") from None
    return Client, as_completed


def _process_context():
    """Worker start method: forkserver where available (fork is unsafe with threads running, e.g. a Dask client).

    The fork server also imports this module (besides its default
    ``__main__``) before it forks workers, so they start with numpy and scipy
    loaded; that only takes effect if the server has not started yet.
    """
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return None  # spawn (Windows, and macOS by default)
    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(["__main__", __name__])
    return context


def _serial(spec, pending):
    for point in pending:
        yield evaluate_point(spec, point)


def _on_executor(executor, spec, pending):
    submitted = [executor.submit(evaluate_point, spec, point) for point in pending]
    try:
        for future in _futures.as_completed(submitted):
            yield future.result()
    finally:
        for future in submitted:
            future.cancel()


def _on_pool(workers, spec, pending):
    pool = _futures.ProcessPoolExecutor(max_workers=min(workers, len(pending)), mp_context=_process_context())
    try:
        yield from _on_executor(pool, spec, pending)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _on_dask(client, spec, pending):
    _, as_completed = _dask()
    shipped = client.scatter(spec, hash=False)  # a key of its own: another sweep's release cannot drop it
    submitted = [client.submit(evaluate_point, shipped, point, pure=False) for point in pending]
    try:
        for future in as_completed(submitted, loop=client.loop):
            yield future.result()
    finally:
        client.cancel([future for future in submitted if not future.done()])


def _on_scheduler(address, spec, pending):
    Client, _ = _dask()
    client = Client(address, set_as_default=False)
    try:
        yield from _on_dask(client, spec, pending)
    finally:
        client.close()


def _results(executor, workers, spec, pending):
    """Rows of `pending` points in completion order, from the chosen executor."""
    if executor is None:
        workers = (os.cpu_count() or 1) if workers is None else workers
        if workers == 1 or len(pending) <= 1:
            return _serial(spec, pending)
        return _on_pool(workers, spec, pending)
    if isinstance(executor, str):
        if executor == "serial":
            return _serial(spec, pending)
        return _on_scheduler(executor, spec, pending)
    if isinstance(executor, _futures.Executor):
        return _on_executor(executor, spec, pending)
    return _on_dask(executor, spec, pending)


def _check_executor(executor, workers):
    if workers is not None:
        if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
            raise ValueError(f"`workers` must be an integer >= 1, got {workers!r}")
        if executor is not None:
            raise ValueError("`workers` sizes the default process pool; it cannot be combined with `executor`")
    if executor is None or isinstance(executor, _futures.Executor) or _is_dask_client(executor):
        return
    if isinstance(executor, str):
        if executor == "serial" or ":" in executor:
            if executor != "serial":
                _dask()
            return
        raise ValueError(f"`executor` must be 'serial' or a Dask scheduler address like 'tcp://HOST:PORT', "
                         f"got {executor!r}")
    raise TypeError("`executor` must be None, 'serial', a scheduler address, a concurrent.futures.Executor or a "
                    f"dask.distributed.Client, got {type(executor).__name__}")


def _write_parquet(path: Path, table: SweepTable) -> None:
    import pyarrow
    import pyarrow.parquet

    arrays = {}
    for index, name in enumerate(table.columns):
        values = [row[index] for row in table.rows]
        kind = pyarrow.string() if name in _TEXT_COLUMNS else pyarrow.int64() if name in _INT_COLUMNS \
            else pyarrow.float64()
        arrays[name] = pyarrow.array(values, type=kind)
    sink = pyarrow.BufferOutputStream()
    pyarrow.parquet.write_table(pyarrow.table(arrays), sink)
    io.atomic_write(path, sink.getvalue().to_pybytes())


def run_sweep(spec: SweepSpec, output, executor=None, workers: int | None = None, progress: bool = True,
              max_points: int | None = None) -> SweepTable:
    """Evaluate every point of `spec`, appending rows to `output` as they finish; resume an interrupted run.

    Parameters
    ----------
    spec : SweepSpec
    output : str or Path
        The table: ``.csv``, or ``.parquet`` (needs pyarrow; the rows are
        then logged to ``<output>.rows.csv`` while running and the Parquet
        file written once the sweep is complete). The spec's fingerprint is
        kept in ``<output>.sweep.json``.
    executor : None, str, concurrent.futures.Executor or dask.distributed.Client
        Where points run. None: a process pool on this machine (`workers`
        processes); ``"serial"``: one after the other in this process; a
        scheduler address (``"tcp://HOST:PORT"``): a Dask cluster, through a
        client opened and closed here; an Executor or a Dask Client: used as
        given (not shut down). Workers must have this package installed.
    workers : int or None
        Processes of the default pool, >= 1; None: ``os.cpu_count()``. 1
        runs in this process.
    progress : bool
        Show a progress bar (tqdm, on stderr, when it is a terminal).
    max_points : int or None
        Compute at most this many of the missing points (the lowest point
        numbers first) and return; the next call resumes.

    Returns
    -------
    SweepTable
        All finished rows (resumed and new), sorted by point.

    Raises
    ------
    ValueError
        If `output` holds a sweep of a different spec (or a file without
        the sidecar), or for bad `workers`, `executor`, `max_points`.
    ImportError
        For Parquet without pyarrow or a scheduler address without
        dask.distributed.

    Warns
    -----
    UserWarning
        If some rows have empty cells (their ``error`` gives the reason).

    Notes
    -----
    Resume: each finished row is appended to the CSV row log and flushed,
    keyed by its ``point``; a new call reads the finished points back and
    submits only the others. A row cut short by a crash is dropped and
    recomputed. The sidecar's fingerprint (a hash of the full spec) must
    match, so that rows of different specs never mix. When the last point
    is in, the CSV is rewritten (atomically) sorted by point. Two
    concurrent runs on the same `output` are not guarded against.

    An exception raised by a point (only ``TypeError`` and unexpected
    errors: numerical and measurement failures go into ``error``) stops the
    sweep after cancelling the points not started; the rows already written
    stay for the resume.
    """
    from tqdm import tqdm

    start = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"`spec` must be a SweepSpec, got {type(spec).__name__}")
    if max_points is not None and (isinstance(max_points, bool) or not isinstance(max_points, (int, np.integer))
                                   or max_points < 1):
        raise ValueError(f"`max_points` must be None or an integer >= 1, got {max_points!r}")
    _check_executor(executor, workers)
    output = Path(output)
    parquet = output.suffix.lower() == ".parquet"
    if parquet:
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise ImportError(f"writing {output.name} needs pyarrow (pip install 'jointdyn[parquet]'); or use a .csv `output`") from None
    elif output.suffix.lower() != ".csv":
        raise ValueError(f"`output` must end in .csv or .parquet, got {output.name!r}")
    log = output.with_name(output.name + ".rows.csv") if parquet else output
    sidecar = output.with_name(output.name + ".sweep.json")
    columns = spec.columns
    finished = _prepare_output(spec, log, sidecar)
    n_resumed = len(finished)
    pending = [point for point in range(spec.n_points) if point not in finished]
    if max_points is not None:
        pending = pending[:max_points]
    n_computed = 0
    if pending:
        new_file = not log.exists() or log.stat().st_size == 0
        with open(log, "a", newline="", encoding="utf-8") as stream, \
                tqdm(total=spec.n_points, initial=n_resumed, desc="sweep", unit="point", file=sys.stderr,
                     disable=None if progress else True, leave=False) as bar:
            if new_file:
                _write_rows(stream, columns, [], header=True)
                stream.flush()
            results = _results(executor, workers, spec, pending)
            n_errors = 0
            try:
                for row in results:
                    values = tuple(row[name] for name in columns)
                    _write_rows(stream, columns, [values])
                    stream.flush()
                    finished[values[0]] = values
                    n_computed += 1
                    n_errors += bool(row["error"])
                    bar.update(1)
                    if n_errors:
                        bar.set_postfix(errors=n_errors, refresh=False)
            finally:
                results.close()
    table = SweepTable(
        columns=columns,
        rows=tuple(finished[point] for point in sorted(finished)),
        n_points=spec.n_points,
        n_amplitudes=spec.n_amplitudes,
        joints=spec.joints,
        modes=spec.modes,
        mode_labels=spec.mode_labels,
        method=spec.method.name,
        path=output,
        n_computed=n_computed,
        n_resumed=n_resumed,
        wall_time_s=time.perf_counter() - start,
    )
    if table.complete:
        text = StringIO()
        _write_rows(text, columns, table.rows, header=True)
        io.atomic_write(log, text.getvalue().encode("utf-8"))
        if parquet:
            _write_parquet(output, table)
    if table.n_errors:
        warnings.warn(f"{table.n_errors} of {len(table.rows)} sweep points have empty cells; the `error` column of "
                      f"{log} says why", UserWarning, stacklevel=2)
    return table
