"""What a time integration returns: :class:`TimeResponse` and its parts."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jointdyn.forcing import HarmonicForce


@dataclass(frozen=True)
class Extrema:
    """Local extrema of one signal, release point excluded.

    Attributes
    ----------
    times : ndarray, shape (n,)
        Times of the extrema (time), increasing, all > 0.
    values : ndarray, shape (n,)
        Signal values there (length, or modal coordinate).
    """

    times: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    def as_pairs(self) -> list[list[float]]:
        """``[[t, x], ...]``, the JSON form."""
        return [[float(t), float(x)] for t, x in zip(self.times, self.values)]

    def to_dict(self) -> dict:
        """``{"times": [...], "values": [...]}`` (plain floats)."""
        return {"times": [float(t) for t in self.times], "values": [float(x) for x in self.values]}


def per_dof(n_dof: int, tracked, extrema) -> tuple:
    """Extrema of the `tracked` DOFs (in that order) spread to one entry per DOF, None elsewhere."""
    out = [None] * n_dof
    for i, item in zip(tracked, extrema):
        out[int(i)] = item
    return tuple(out)


@dataclass(frozen=True)
class EnergyAccount:
    """Where the initial energy (and the work of an external load) went (energy units).

    ``initial + work = remaining + viscous + friction`` up to :attr:`residual`.

    Attributes
    ----------
    initial : float
        Strain energy of structure and joint springs plus kinetic energy at release.
    remaining : float
        Same at the end time.
    viscous : float
        ``integral v^T C v dt``, dissipated by the dampers.
    friction : float
        ``sum_j slip_force_j * |slider travel_j|``, dissipated by the joints.
    work : float or None
        ``integral F^T v cos(omega t) dt``, done on the structure by the
        harmonic load of a forced run; None for free motion (no load).
    """

    initial: float
    remaining: float
    viscous: float
    friction: float
    work: float | None = None

    @property
    def supplied(self) -> float:
        """``initial + work``: all the energy put in (``initial`` for free motion)."""
        return self.initial + (self.work or 0.0)

    @property
    def residual(self) -> float:
        """``initial + work - remaining - viscous - friction``."""
        if self.work is None:
            return self.initial - self.remaining - self.viscous - self.friction
        return self.initial + self.work - self.remaining - self.viscous - self.friction

    @property
    def relative_residual(self) -> float:
        """:attr:`residual` divided by :attr:`supplied` (``initial + work``; 0 if nothing was put in)."""
        return self.residual / self.supplied if self.supplied > 0 else 0.0

    def to_dict(self) -> dict:
        """``initial``, ``remaining``, ``viscous``, ``friction`` (energy), ``work`` (forced runs only) and ``residual``."""
        out = {"initial": float(self.initial), "remaining": float(self.remaining), "viscous": float(self.viscous),
               "friction": float(self.friction)}
        if self.work is not None:
            out["work"] = float(self.work)
        out["residual"] = float(self.residual)
        return out


@dataclass(frozen=True)
class JointEvent:
    """A stick/slip switch of one joint.

    Attributes
    ----------
    time : float
        When it happened (time).
    joint : int
        Index of the Jenkins element in
        :meth:`~jointdyn.structure.Structure.joint_elements`; for joints of
        one element each (Jenkins joints) the index in ``structure.joints``.
    kind : str
        ``"slip"`` (starts slipping) or ``"stick"`` (sticks again).
    direction : int
        For ``"slip"``, the sign of the joint force (+1 or -1); 0 for ``"stick"``.
    """

    time: float
    joint: int
    kind: str
    direction: int = 0


@dataclass(frozen=True)
class TimeResponse:
    """Result of a time integration (:mod:`jointdyn.simulate`).

    Attributes
    ----------
    method : str
        ``"exact"``, ``"rk4"`` or ``"stuck-modal"``.
    dof_names : tuple of str
    t_end : float
        End time (time).
    extrema : tuple of Extrema or None
        One per DOF: local extrema of the displacement, ``0 < t <= t_end``;
        None for a DOF whose extrema were not tracked (``extrema_dofs`` of
        :func:`~jointdyn.simulate.simulate`).
    events : tuple of JointEvent
        Every stick/slip switch, in time order.
    rest_position : ndarray or None, shape (n_dof,)
        Equilibrium the structure oscillates about once no joint can slip
        again (length); None if that is not certain by ``t_end``.
    final_sliders : ndarray, shape (n_elements,)
        Slider positions at ``t_end`` (length), one per Jenkins element.
    energy : EnergyAccount
    time : ndarray or None, shape (n_times,)
        Output times, if a time history was asked for (time).
    displacement, velocity : ndarray or None, shape (n_dof, n_times)
        Time history (length, length/time).
    modal_extrema : tuple of Extrema or None
        Extrema of the modal coordinates ``y = Phi^T M x``, one per given
        mode shape (``"mode 1"`` the first column of ``modes``).
    n_steps : int
        Integration steps (RK4) or linear phases (exact).
    wall_time_s : float
        Wall-clock time of the integration (s).
    diagnostics : dict
        Method-specific cost counters (exact: ``n_factorizations``,
        ``n_patterns``, ``n_fallback_phases``).
    force : HarmonicForce or None
        The external load ``F cos(omega t)`` of a forced run; None for free motion.
    """

    method: str
    dof_names: tuple
    t_end: float
    extrema: tuple
    events: tuple
    rest_position: np.ndarray | None
    final_sliders: np.ndarray
    energy: EnergyAccount
    time: np.ndarray | None = None
    displacement: np.ndarray | None = None
    velocity: np.ndarray | None = None
    modal_extrema: tuple | None = None
    n_steps: int = 0
    wall_time_s: float = 0.0
    diagnostics: dict = field(default_factory=dict, compare=False)
    force: HarmonicForce | None = None

    @property
    def n_events(self) -> int:
        return len(self.events)

    def steady_state(self, periods: int = 1) -> dict:
        """First-harmonic and peak amplitudes of a forced run over its last `periods` load periods.

        Parameters
        ----------
        periods : int
            Whole periods ``2 pi / omega`` of the load (time), >= 1, ending at
            the last output time; the history must cover them with at least
            32 samples per period.

        Returns
        -------
        dict
            ``{"A1": {dof: first-harmonic amplitude}, "max": {dof: max |x|}}``
            (length; ``max`` over the samples and the located extrema in
            the window), the keys of a forced-response point
            (:meth:`~jointdyn.results.ForcedResponse.to_dict`).

        Raises
        ------
        ValueError
            For a free run (no `force`), no history, or a history that does
            not cover the window finely enough.

        Notes
        -----
        ``A1 = |(2 / T_w) integral x(t) e^{-i omega t} dt|`` over the window
        ``T_w = periods 2 pi / omega``, by the trapezoidal rule on the output
        times in it (exact for a steady periodic motion up to the rule's
        error); the mean is left out. A transient not yet decayed shows as a
        difference between windows.
        """
        if self.force is None:
            raise ValueError("`steady_state` needs a forced run (simulate(..., force=HarmonicForce(..., omega=W)))")
        if not isinstance(periods, int) or isinstance(periods, bool) or periods < 1:
            raise ValueError(f"`periods` must be an integer >= 1, got {periods!r}")
        if self.time is None or self.displacement is None:
            raise ValueError("`steady_state` needs a time history: pass `output_times` covering the last periods")
        omega = self.force.omega
        times = np.asarray(self.time, dtype=float)
        start = times[-1] - periods * 2.0 * np.pi / omega
        inside = times >= start - 1e-9 * max(abs(start), 1.0)
        if times[0] > start + 1e-9 * max(abs(start), 1.0) or np.count_nonzero(inside) < 32 * periods + 1:
            raise ValueError(f"`output_times` must cover the last {periods} load period(s), from t = {start:.6g}, "
                             f"with at least {32 * periods + 1} samples; got {np.count_nonzero(inside)} from "
                             f"t = {times[0]:.6g}")
        t = times[inside]
        x = self.displacement[:, inside]
        span = t[-1] - t[0]
        phase = np.exp(-1j * omega * t)
        integrand = x * phase[None, :]
        coefficient = 2.0 / span * np.sum(0.5 * (integrand[:, 1:] + integrand[:, :-1]) * np.diff(t)[None, :], axis=1)
        peaks = np.max(np.abs(x), axis=1)
        for i, extrema in enumerate(self.extrema):  # the located extrema in the window, where tracked
            if extrema is not None and len(extrema):
                window = extrema.values[extrema.times >= t[0]]
                if window.size:
                    peaks[i] = max(peaks[i], float(np.max(np.abs(window))))
        return {"A1": {name: float(abs(c)) for name, c in zip(self.dof_names, coefficient)},
                "max": {name: float(peak) for name, peak in zip(self.dof_names, peaks)}}

    def plot(self, ax=None, dof: int = 0):
        """Displacement of DOF `dof` against time, with its extrema. Returns the axes."""
        from jointdyn.plot import response

        return response.plot_time_response(self, ax=ax, dof=dof)

    def to_dict(self) -> dict:
        """JSON-ready summary (what ``jointdyn simulate --json`` writes).

        Keys: ``method``, ``dofs`` (all DOF names), ``extrema`` (tracked DOF
        name -> ``[[t, x], ...]``, ``0 < t <= t_end``), ``rest_position``
        (DOF name -> x, or None), ``n_events``, ``energy``
        (:meth:`EnergyAccount.to_dict`), ``t_end``, ``n_steps``,
        ``wall_time_s``, ``force`` (DOF name -> amplitude) and ``omega``
        (rad/time) of a forced run, and ``modal_extrema`` (``"mode 1"`` ...
        -> pairs) when modes were given.
        """
        out = {
            "method": self.method,
            "dofs": list(self.dof_names),
            "extrema": {name: e.as_pairs() for name, e in zip(self.dof_names, self.extrema) if e is not None},
            "rest_position": None if self.rest_position is None
            else {name: float(x) for name, x in zip(self.dof_names, self.rest_position)},
            "n_events": self.n_events,
            "energy": self.energy.to_dict(),
            "t_end": float(self.t_end),
            "n_steps": int(self.n_steps),
            "wall_time_s": float(self.wall_time_s),
        }
        if self.force is not None:
            out["force"] = self.force.to_dict(self.dof_names)
            out["omega"] = float(self.force.omega)
        if self.modal_extrema is not None:
            out["modal_extrema"] = {mode_label(i + 1): e.as_pairs() for i, e in enumerate(self.modal_extrema)}
        return out

    def summary(self, name: str = "") -> str:
        """One line: method, extrema found (per DOF up to 6 DOFs, else in all) and the energy residual."""
        tracked = [(dof, e) for dof, e in zip(self.dof_names, self.extrema) if e is not None]
        line = f"{name or 'model'}: {self.method}"
        if tracked and len(tracked) <= 6:
            line += "; " + ", ".join(f"{dof}: {len(e)} extrema" for dof, e in tracked)
        elif tracked:
            line += f"; {len(tracked)} DOFs, {sum(len(e) for _, e in tracked)} extrema in all"
        energy = self.energy
        return line + f"; energy residual {energy.residual:.2e} of {energy.supplied:.4g}"


def mode_label(number: int) -> str:
    """``"mode 1"`` for the lowest mode: the one mode numbering of the package (from 1)."""
    return f"mode {number}"


