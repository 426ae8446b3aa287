"""What the time integrators share: what to record, free-motion removal, extrema, history, the result.

- :class:`Recording`: what a run records besides extrema and energy (the
  time history, the modes whose coordinates are tracked, the DOFs whose
  extrema are located), validated once by :func:`jointdyn.simulate.simulate`;
- :class:`HarmonicLoad`: the external load ``F cos(omega t)`` of a forced run;
- :func:`decouple` / :func:`project`: internal coordinates ``x = offset +
  basis @ eta`` without the motions nothing acts on (and, for a reduced
  basis, a Galerkin projection), as :class:`Coordinates`;
- :class:`ExtremaLog`: extrema of every tracked signal as they are found;
- :class:`History`: the sampled time history, filled phase by phase;
- :class:`Run`: what every run holds, and :func:`time_response`, the
  :class:`~jointdyn.results.TimeResponse`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from jointdyn import _lazy, _validate
from jointdyn.results import Extrema, TimeResponse, per_dof
from jointdyn.structure import Structure


@dataclass(frozen=True)
class Recording:
    """What a time integration records besides the extrema of the DOFs and the energy account.

    Build it with :meth:`of`, which validates it for a structure.

    Attributes
    ----------
    times : ndarray or None, shape (n_times,)
        Increasing output times in ``[0, t_end]`` (time) for the time
        history; None: no history.
    modes : ndarray or None, shape (n_dof, n_modes)
        Mode shapes whose coordinates ``y_i = modes[:, i] @ M @ x`` have their
        extrema located; None: none.
    dofs : ndarray of int, shape (n_tracked,)
        DOFs whose extrema are located, increasing.
    """

    times: np.ndarray | None
    modes: np.ndarray | None
    dofs: np.ndarray

    @classmethod
    def of(cls, structure: Structure, t_end: float, output_times=None, modes=None, extrema_dofs="all") -> "Recording":
        """Validated recording for `structure` up to `t_end` (see :func:`jointdyn.simulate.simulate`)."""
        n = structure.n_dof
        if output_times is not None:
            output_times = _validate.finite_array("output_times", output_times, ndim=1)
            if output_times.size and (output_times[0] < 0.0 or output_times[-1] > t_end):
                raise ValueError(f"`output_times` must lie in [0, t_end] = [0, {t_end}]")
            if np.any(np.diff(output_times) <= 0.0):
                raise ValueError("`output_times` must be strictly increasing")
        if modes is not None:
            modes = _validate.finite_array("modes", modes)
            if modes.ndim == 1:
                modes = modes.reshape(n, 1) if modes.size == n else modes
            if modes.ndim != 2 or modes.shape[0] != n:
                raise ValueError(f"`modes` must have shape (n_dof, n_modes) = ({n}, n_modes), got {modes.shape}")
        return cls(times=output_times, modes=modes, dofs=_extrema_dofs(structure, extrema_dofs))

    @classmethod
    def everything(cls, structure: Structure) -> "Recording":
        """Extrema of every DOF, no modes, no history."""
        return cls(times=None, modes=None, dofs=np.arange(structure.n_dof))

    @property
    def n_tracked(self) -> int:
        return self.dofs.size

    @property
    def n_modes(self) -> int:
        return 0 if self.modes is None else self.modes.shape[1]

    @property
    def n_signals(self) -> int:
        """Tracked DOFs plus modal coordinates: the signals whose extrema are located."""
        return self.n_tracked + self.n_modes

    def signal_rows(self, mass: np.ndarray) -> np.ndarray:
        """Rows ``L``, shape (n_signals, n_dof): the tracked DOFs, then ``modes^T M``; a signal is ``L @ x``."""
        rows = [np.eye(mass.shape[0])[self.dofs]]
        if self.modes is not None:
            rows.append(self.modes.T @ mass)
        return np.vstack(rows)


def _extrema_dofs(structure: Structure, extrema_dofs) -> np.ndarray:
    """Validated DOF indices whose extrema are tracked (int array, increasing)."""
    n = structure.n_dof
    if isinstance(extrema_dofs, str):
        if extrema_dofs != "all":
            raise ValueError(f"`extrema_dofs` must be 'all' or a sequence of DOF indices or names, got {extrema_dofs!r}")
        return np.arange(n)
    try:
        items = list(extrema_dofs)
    except TypeError:
        raise TypeError(
            f"`extrema_dofs` must be 'all' or a sequence of DOF indices or names, got {type(extrema_dofs).__name__}"
        ) from None
    names = {name: i for i, name in enumerate(structure.dof_names)}
    out = []
    for item in items:
        if isinstance(item, str):
            if item not in names:
                raise ValueError(f"`extrema_dofs`: no DOF named {item!r}")
            out.append(names[item])
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= item < n:
                raise ValueError(f"`extrema_dofs`: DOF index {item} is outside [0, {n - 1}]")
            out.append(int(item))
        else:
            raise TypeError(f"`extrema_dofs` entries must be DOF indices (int) or names (str), got {item!r}")
    if len(set(out)) != len(out):
        raise ValueError("`extrema_dofs` must not repeat a DOF")
    return np.array(sorted(out), dtype=int)


# --------------------------------------------------------------------------
# external load
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class HarmonicLoad:
    """The external load ``f(t) = F cos(omega t)`` of a forced run, in the coordinates of one structure.

    Attributes
    ----------
    omega : float
        Angular frequency (rad/time), > 0.
    vector : ndarray, shape (n,)
        Amplitude ``F`` (force), one entry per coordinate.

    Notes
    -----
    The time origin is absolute: a phase starting at ``t0`` sees
    ``F cos(omega (t0 + tau))``.
    """

    omega: float
    vector: np.ndarray

    @classmethod
    def of(cls, force, structure: Structure) -> "HarmonicLoad":
        """The load of a :class:`~jointdyn.forcing.HarmonicForce` (with `omega` set) on `structure`."""
        return cls(float(force.omega), np.array(force.vector(structure.dof_names), dtype=float))

    def projected(self, basis) -> "HarmonicLoad":
        """The generalised load ``basis^T F`` on coordinates ``x = basis @ eta``."""
        return HarmonicLoad(self.omega, np.asarray(basis).T @ self.vector)

    def at(self, time) -> np.ndarray:
        """``F cos(omega t)`` (force) at scalar `time`."""
        return self.vector * math.cos(self.omega * time)


# --------------------------------------------------------------------------
# coordinates
# --------------------------------------------------------------------------
@dataclass(frozen=True)
class Coordinates:
    """Internal coordinates ``x = offset + basis @ eta (+ rigid motion)`` of a run.

    Attributes
    ----------
    basis : ndarray, shape (n_dof, n)
    offset : ndarray, shape (n_dof,)
        The part of the release that the internal coordinates do not move (length).
    structure : Structure
        The structure in the internal coordinates (Galerkin projection).
    x0 : ndarray, shape (n,)
        The release in internal coordinates.
    load : HarmonicLoad or None
        The external load in internal coordinates (``basis^T F``); None for free motion.
    rigid : ndarray or None, shape (n_dof,)
        Amplitude ``a`` (length) of the forced motion of the decoupled
        directions, ``a (1 - cos(omega t))`` (see :func:`decouple`); None if
        the load does not act on them.
    """

    basis: np.ndarray
    offset: np.ndarray
    structure: Structure
    x0: np.ndarray
    load: HarmonicLoad | None = None
    rigid: np.ndarray | None = None

    def physical(self, eta) -> np.ndarray:
        """``offset + basis @ eta`` (length); `eta` shape (n,) or (n, n_times)."""
        eta = np.asarray(eta)
        return (self.offset[:, None] if eta.ndim == 2 else self.offset) + self.basis @ eta

    def rigid_motion(self, time):
        """``(x_r, v_r)``: the forced motion of the decoupled directions at `time` (scalar or (n_times,)).

        ``x_r = a (1 - cos(omega t))``, ``v_r = a omega sin(omega t)``; shapes
        (n_dof,) or (n_dof, n_times); zeros without it.
        """
        t = np.asarray(time, dtype=float)
        shape = (self.offset.size,) + t.shape
        if self.rigid is None:
            return np.zeros(shape), np.zeros(shape)
        omega = self.load.omega
        return (np.multiply.outer(self.rigid, 1.0 - np.cos(omega * t)),
                np.multiply.outer(self.rigid * omega, np.sin(omega * t)))

    def rigid_energy(self, mass, force, time) -> tuple[float, float]:
        """``(kinetic energy, work of the load)`` of the decoupled directions at scalar `time` (energy).

        `mass` and `force` (the amplitude ``F``) are the physical ones. Both
        equal ``0.5 (F @ a) sin^2(omega t)``; they are evaluated separately,
        as ``0.5 v_r^T M v_r`` and ``integral_0^t F^T v_r cos(omega s) ds``.
        """
        if self.rigid is None:
            return 0.0, 0.0
        _, velocity = self.rigid_motion(time)
        kinetic = 0.5 * float(velocity @ mass @ velocity)
        work = 0.5 * float(force @ self.rigid) * math.sin(self.load.omega * time) ** 2
        return kinetic, work


def _symmetric(matrix):
    return 0.5 * (matrix + matrix.T)


def decouple(structure: Structure, x0, load: HarmonicLoad | None = None) -> Coordinates:
    """Internal coordinates without the motions that nothing acts on.

    Directions ``u`` with ``K u = C u = 0`` and ``b_j @ u = 0`` for every
    joint (undamped rigid-body modes that the joints cannot load) are
    decoupled: ``u^T M x'' = u^T f(t)``, so with zero initial velocity and
    no load their mass-weighted coordinate keeps its initial value. Writing
    ``x = offset + Q eta`` with ``Q`` spanning the mass-orthogonal
    complement leaves a structure without such modes, whose phases are not
    defective (otherwise every phase of a free-free structure would need
    the matrix-exponential path).

    Parameters
    ----------
    structure : Structure
    x0 : array_like, shape (n_dof,)
        Release (length), at rest.
    load : HarmonicLoad or None
        External load ``F cos(omega t)`` (physical coordinates); the
        internal structure gets ``Q^T F``.

    Notes
    -----
    ``K``, ``C`` and ``B^T B`` are positive semi-definite, so the free
    directions are the null space of their (scaled) sum; a Cholesky
    factorisation proves the common case of none at once.

    Under a load, with ``U`` spanning the free directions, their motion
    from rest is ``x_r(t) = a (1 - cos(omega t))`` with
    ``a = U (U^T M U)^-1 U^T F / omega^2``: it solves
    ``U^T M x_r'' = U^T F cos(omega t)`` and is mass-orthogonal to ``Q``, so
    it neither loads nor is loaded by the internal coordinates (its mean is
    shifted by ``a``; it does not drift, since a cosine load from rest has
    zero mean impulse).
    """
    n = structure.n_dof
    x0 = np.array(x0, dtype=float)
    total = np.zeros((n, n))
    b = structure.connections.reshape(-1, n)
    for block in (structure.stiffness, structure.damping, b.T @ b):
        if block.size and np.any(block):
            total += block / np.max(np.abs(block))
    identity = Coordinates(np.eye(n), np.zeros(n), structure, x0, load=load)
    try:
        pivots = np.diag(np.linalg.cholesky(total)) ** 2
        if np.min(pivots) > 1e-10 * np.max(np.diag(total)):
            return identity
    except np.linalg.LinAlgError:
        pass
    values, vectors = np.linalg.eigh(total)
    free = vectors[:, values <= 1e-10 * max(float(values[-1]), 0.0)]
    if free.shape[1] == 0 or free.shape[1] == n:
        return identity
    coordinates = project(structure, _lazy.linalg().null_space(free.T @ structure.mass), x0)
    if load is None:
        return coordinates
    rigid = free @ np.linalg.solve(free.T @ structure.mass @ free, free.T @ load.vector) / load.omega**2
    return dataclasses.replace(coordinates, load=load.projected(coordinates.basis),
                               rigid=rigid if np.any(rigid) else None)


def project(structure: Structure, basis, x0) -> Coordinates:
    """Galerkin projection of `structure` on `basis` (columns): ``x = offset + basis @ eta``."""
    mass = structure.mass
    reduced_mass = _symmetric(basis.T @ mass @ basis)
    eta0 = np.linalg.solve(reduced_mass, basis.T @ mass @ x0)
    offset = np.asarray(x0, dtype=float) - basis @ eta0
    internal = Structure(
        mass=reduced_mass,
        stiffness=_symmetric(basis.T @ structure.stiffness @ basis),
        damping=_symmetric(basis.T @ structure.damping @ basis),
        joints=structure.joints,
        connections=structure.connections.reshape(-1, structure.n_dof) @ basis,
        name=structure.name,
    )
    return Coordinates(basis, offset, internal, eta0)


def fastest_rate(structure: Structure) -> float:
    """The highest stuck frequency ``omega_max`` (rad/time); without stiffness the fastest damping rate (1/time); else 1."""
    squares = _lazy.linalg().eigvalsh(structure.stuck_stiffness(), structure.mass)
    top = float(np.max(squares))
    if top > 0.0:
        return math.sqrt(top)
    rates = np.abs(_lazy.linalg().eigvals(structure.damping, structure.mass))
    rate = float(np.max(rates))
    return rate if rate > 0.0 else 1.0


# --------------------------------------------------------------------------
# output
# --------------------------------------------------------------------------
class ExtremaLog:
    """Extrema of ``n_signals`` signals, in the order they are found.

    With a `limit` (the method's ``max_extrema``), recording more extrema
    than that in all raises ``RuntimeError``: the bound on a run's memory.
    """

    def __init__(self, n_signals: int, limit: int | None = None):
        self.times = [[] for _ in range(n_signals)]
        self.values = [[] for _ in range(n_signals)]
        self.limit = limit
        self.count = 0

    def add(self, signal: int, time: float, value: float) -> None:
        self.count += 1
        if self.limit is not None and self.count > self.limit:
            raise RuntimeError(
                f"more than max_extrema = {self.limit} extrema recorded by t = {float(time):.6g}; raise "
                f"`max_extrema` on the method (CLI --max-extrema), shorten `t_end` or track fewer DOFs"
            )
        self.times[signal].append(float(time))
        self.values[signal].append(float(value))

    def extrema(self, signal: int) -> Extrema:
        """The extrema of `signal`, sorted by time, read-only."""
        times = np.array(self.times[signal], dtype=float)
        values = np.array(self.values[signal], dtype=float)
        order = np.argsort(times, kind="stable")
        times, values = times[order], values[order]
        times.setflags(write=False)
        values.setflags(write=False)
        return Extrema(times=times, values=values)

    def split(self, recording: Recording, n_dof: int):
        """``(per DOF, modal)``: extrema spread to one entry per DOF (None where not tracked), and per mode or None."""
        extrema = per_dof(n_dof, recording.dofs, [self.extrema(i) for i in range(recording.n_tracked)])
        modal = None
        if recording.modes is not None:
            modal = tuple(self.extrema(i) for i in range(recording.n_tracked, recording.n_signals))
        return extrema, modal


class Progress:
    """Calls ``progress(done, total)`` at most every :attr:`INTERVAL` seconds (and not at all if `progress` is None).

    What a library run reports; the command line draws the bar.
    """

    #: Wall time between two reports (s).
    INTERVAL = 0.25

    def __init__(self, progress, total: float):
        if progress is not None and not callable(progress):
            raise TypeError(f"`progress` must be a callable progress(done, total) or None, got "
                            f"{type(progress).__name__}")
        self.callback = progress
        self.total = total
        self.next_report = time.perf_counter() + self.INTERVAL if progress is not None else math.inf

    def update(self, done) -> None:
        if self.callback is not None and time.perf_counter() >= self.next_report:
            self.callback(done, self.total)
            self.next_report = time.perf_counter() + self.INTERVAL

    def finish(self) -> None:
        if self.callback is not None:
            self.callback(self.total, self.total)


class History:
    """The time history at the output times, filled phase by phase (NaN where not reached)."""

    def __init__(self, times: np.ndarray, n_dof: int):
        self.times = np.asarray(times, dtype=float)
        self.displacement = np.full((n_dof, self.times.size), np.nan)
        self.velocity = np.full((n_dof, self.times.size), np.nan)
        self.next = 0

    def pending(self, t0: float, t1: float, final: bool):
        """``(lo, hi)``: the output times in ``[t0, t1)`` not yet filled (``t1`` included if `final`)."""
        hi = int(np.searchsorted(self.times, t1, side="right" if final else "left"))
        return self.next, max(hi, self.next)

    def fill(self, lo: int, hi: int, displacement, velocity) -> None:
        self.displacement[:, lo:hi] = displacement
        self.velocity[:, lo:hi] = velocity
        self.next = max(self.next, hi)

    def arrays(self):
        """``(time, displacement, velocity)``, read-only."""
        for array in (self.times, self.displacement, self.velocity):
            array.setflags(write=False)
        return self.times, self.displacement, self.velocity


class Run:
    """What every integration run holds: the method, the model, the end time, what to record, and the output so far.

    :meth:`response` assembles the :class:`~jointdyn.results.TimeResponse`.
    """

    def __init__(self, method, model, t_end: float, recording: Recording):
        self.method = method
        self.model = model
        self.original = model.structure
        self.t_end = float(t_end)
        self.n_dof = self.original.n_dof
        self.recording = recording
        self.log = ExtremaLog(recording.n_signals)
        self.history = None if recording.times is None else History(recording.times, self.n_dof)

    def response(self, events, rest_position, sliders, energy, n_steps: int, wall_time_s: float,
                 diagnostics: dict | None = None) -> TimeResponse:
        """The result: `rest_position` in physical coordinates (or None), `sliders` at the end."""
        return time_response(self.method.name, self.model, self.t_end, self.recording, self.log, events,
                             rest_position, sliders, energy, self.history, n_steps, wall_time_s, diagnostics)


def readonly(array) -> np.ndarray:
    out = np.array(array, dtype=float)
    out.setflags(write=False)
    return out


def time_response(method: str, model, t_end: float, recording: Recording, log: ExtremaLog, events, rest_position,
                  sliders, energy, history: History | None, n_steps: int, wall_time_s: float,
                  diagnostics: dict | None = None) -> TimeResponse:
    """The :class:`~jointdyn.results.TimeResponse` of a run (arrays made read-only)."""
    structure = model.structure
    extrema, modal = log.split(recording, structure.n_dof)
    time_, displacement, velocity = history.arrays() if history is not None else (None, None, None)
    return TimeResponse(
        method=method,
        dof_names=structure.dof_names,
        t_end=float(t_end),
        extrema=extrema,
        events=tuple(events),
        rest_position=None if rest_position is None else readonly(rest_position),
        final_sliders=readonly(sliders),
        energy=energy,
        time=time_,
        displacement=displacement,
        velocity=velocity,
        modal_extrema=modal,
        n_steps=int(n_steps),
        wall_time_s=float(wall_time_s),
        diagnostics=dict(diagnostics or {}),
    )
