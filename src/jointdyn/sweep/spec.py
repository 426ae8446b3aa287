"""What a sweep evaluates: :class:`SweepSpec`, the base model and the grids of slip forces and releases."""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, is_dataclass, replace

import numpy as np

from jointdyn import _validate
from jointdyn.estimate import AmplitudeAveraging
from jointdyn.estimate.modal import VARIANTS
from jointdyn.modes import default_t_end
from jointdyn.simulate import METHODS as INTEGRATORS
from jointdyn.structure import Model

#: Periods of the lowest stuck mode integrated per point by default.
DEFAULT_PERIODS = 120

#: Columns that differ between two runs of the same sweep.
WALL_TIME_COLUMNS = ("wall_time_response_s", "wall_time_estimate_s")

_LOAD_KINDS = ("slip_factors", "slip_forces", "normal_loads")
# Base values of the swept joints that count as equal for absolute slip forces / normal loads (relative).
_EQUAL_BASE = 1e-12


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


@dataclass(frozen=True)
class ForcedPeak:
    """The forced-response columns of a sweep: each point's resonance peak under one load.

    Parameters
    ----------
    force : HarmonicForce or mapping
        The load ``F cos(omega t)`` (:class:`~jointdyn.forcing.HarmonicForce`,
        or its ``{DOF name: amplitude}``; force).
    omega : (float, float)
        Frequency range searched (rad/s), ``0 < lo < hi``.
    harmonics : int
        Highest harmonic of the balance, >= 1.
    dofs : sequence of str or None
        DOFs whose peak is tabulated; None: the forced ones.
    n_points : int
        Points aimed at per curve (:class:`~jointdyn.forced.HarmonicBalance`), >= 10.

    Notes
    -----
    Columns ``frf_peak_amplitude.X`` (the largest first-harmonic amplitude
    of DOF ``X`` over the stable points of the curve, length) and
    ``frf_peak_omega.X`` (its frequency, rad/s), from
    :func:`jointdyn.forced.forced_response` with
    :meth:`~jointdyn.results.forced.ResponseCurve.peak`. They depend on the
    slip forces only, not on the release.
    """

    force: object
    omega: tuple
    harmonics: int = 3
    dofs: tuple | None = None
    n_points: int = 100

    def __post_init__(self):
        from jointdyn.forcing import as_harmonic_force

        force = as_harmonic_force("force", self.force)
        if not force.named:
            raise ValueError("`force` of a sweep's forced-response columns must name its DOFs ({DOF: amplitude})")
        object.__setattr__(self, "force", force.with_omega(None))
        try:
            lo, hi = self.omega
        except (TypeError, ValueError):
            raise TypeError(f"`omega` must be a pair (lo, hi) of angular frequencies, got {self.omega!r}") from None
        lo, hi = _validate.positive("omega[0]", lo), _validate.positive("omega[1]", hi)
        if hi <= lo:
            raise ValueError(f"`omega` must be increasing (lo < hi), got ({lo}, {hi})")
        object.__setattr__(self, "omega", (lo, hi))
        _validate.integer("harmonics", self.harmonics, 1)
        _validate.integer("n_points", self.n_points, 10)
        dofs = tuple(self.force.amplitudes) if self.dofs is None else (
            (self.dofs,) if isinstance(self.dofs, str) else tuple(self.dofs))
        if not dofs or not all(isinstance(name, str) for name in dofs):
            raise TypeError(f"`dofs` must be DOF names, got {self.dofs!r}")
        object.__setattr__(self, "dofs", dofs)

    @property
    def columns(self) -> tuple:
        return tuple(f"frf_peak_{quantity}.{dof}" for dof in self.dofs for quantity in ("amplitude", "omega"))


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
    t_end : float or None
        Integration time per point (time), > 0 (None: :data:`DEFAULT_PERIODS`
        periods of the lowest stuck mode): long enough for each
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
        Modes to tabulate, 1 = lowest frequency (a single-DOF model has only
        mode 1, its DOF). Modes are ordered by their linearised frequency at
        each point.
    variant : {"physical", "appendix"} or AmplitudeAveraging
        How the Amplitude Averaging estimate finds the modes
        (:class:`~jointdyn.estimate.modal.ModalLinearization`), or a
        configured :class:`~jointdyn.estimate.AmplitudeAveraging`. Stored as
        the object.
    method : str or method object
        Integrator: a name of :data:`jointdyn.simulate.METHODS` (``"exact"``,
        ``"rk4"``) or a configured ``Exact(...)`` / ``RK4(dt=...)``. Stored
        as the object.
    forced_response : ForcedPeak or None
        Also tabulate each point's forced-response peak (:class:`ForcedPeak`),
        so that the normal load can be chosen for forced response.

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
    t_end: float | None = None
    slip_factors: np.ndarray | None = None
    slip_forces: np.ndarray | None = None
    normal_loads: np.ndarray | None = None
    amplitude_factors: np.ndarray | None = None
    initial_displacements: np.ndarray | None = None
    joints: tuple | None = None
    modes: tuple = (1,)
    variant: object = "physical"
    method: object = "exact"
    forced_response: ForcedPeak | None = None

    def __post_init__(self):
        if not isinstance(self.model, Model):
            raise TypeError(f"`model` must be a Model, got {type(self.model).__name__}")
        structure = self.model.structure
        set_ = object.__setattr__
        set_(self, "t_end", default_t_end(structure, DEFAULT_PERIODS) if self.t_end is None
             else _validate.positive("t_end", self.t_end))
        # joints
        if structure.n_joints == 0:
            raise ValueError("`model` has no joints whose slip force could be swept")
        names = [joint.name for joint in structure.joints] if self.joints is None else self.joints
        names = tuple(structure.joints[j].name for j in structure.joint_indices(names))
        set_(self, "joints", names)
        # slip-force grid
        given = [kind for kind in _LOAD_KINDS if getattr(self, kind) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of `slip_factors`, `slip_forces`, `normal_loads`, got {given or 'none'}")
        kind = given[0]
        set_(self, kind, _grid(kind, getattr(self, kind)))
        swept = [structure.joints[structure.joint_index(name)] for name in names]
        if kind == "normal_loads":
            missing = [joint.name for joint in swept if joint.normal_load is None]
            if missing:
                raise ValueError(f"`normal_loads` needs swept joints with a normal load; {missing} have none "
                                 "(use `slip_forces` or `slip_factors`)")
        if kind != "slip_factors":
            attribute = "slip_force" if kind == "slip_forces" else "normal_load"
            base = np.array([joint.slip_force if kind == "slip_forces" else joint.normal_load for joint in swept],
                            dtype=float)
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
                raise ValueError(f"`variant` must be one of {VARIANTS} or an AmplitudeAveraging, got {variant!r}")
            variant = AmplitudeAveraging(variant=variant)
        elif not isinstance(variant, AmplitudeAveraging):
            raise TypeError(f"`variant` must be one of {VARIANTS} or an AmplitudeAveraging, "
                            f"got {type(variant).__name__}")
        set_(self, "variant", variant)
        set_(self, "method", _validate.method("method", self.method, INTEGRATORS, "time integration"))
        # modes
        n_modes = variant.mode_count(structure)
        modes = (self.modes,) if isinstance(self.modes, (int, np.integer)) else self.modes
        try:
            modes = tuple(modes)
        except TypeError:
            raise TypeError(f"`modes` must be mode numbers (int), got {type(self.modes).__name__}") from None
        if not modes:
            raise ValueError("`modes` must name at least one mode")
        for mode in modes:
            if isinstance(mode, bool) or not isinstance(mode, (int, np.integer)) or not 1 <= mode <= n_modes:
                raise ValueError(f"`modes` must hold mode numbers 1 <= mode <= {n_modes} (1 = lowest), got {mode!r}")
        if len(set(modes)) != len(modes):
            raise ValueError(f"`modes` must not repeat a mode, got {list(modes)}")
        set_(self, "modes", tuple(int(mode) for mode in modes))
        if self.forced_response is not None:
            if not isinstance(self.forced_response, ForcedPeak):
                raise TypeError(f"`forced_response` must be a ForcedPeak, got {type(self.forced_response).__name__}")
            for name in (*self.forced_response.force.amplitudes, *self.forced_response.dofs):
                if name not in structure.dof_names:
                    raise ValueError(f"`forced_response`: unknown DOF {name!r}; DOFs are {list(structure.dof_names)}")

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
        """Column labels of the tabulated modes: the DOF name for one DOF, else ``"mode1"`` for mode 1, ..."""
        if self.model.structure.n_dof == 1:
            return (self.model.structure.dof_names[0],)
        return tuple(f"mode{mode}" for mode in self.modes)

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
        if self.forced_response is not None:
            columns += self.forced_response.columns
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
            forces = [joint.slip_force * value / joint.normal_load for joint in swept]
        tuned = [joint.with_slip_force(force) for joint, force in zip(swept, forces)]
        values = {"point": point, "slip_factor": factor}
        values.update({f"slip_force.{joint.name}": float(joint.slip_force) for joint in tuned})
        values.update({f"normal_load.{joint.name}": joint.normal_load for joint in tuned})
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
    if isinstance(value, Mapping):
        return {str(key): _plain(x) for key, x in value.items()}
    raise TypeError(f"cannot fingerprint a {type(value).__name__} in the sweep spec")


