"""What the forced response returns: :class:`ForcedResponse`, one :class:`ResponseCurve` per force level."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn.forcing import HarmonicForce


@dataclass(frozen=True)
class TurningPoint:
    """A fold of a frequency-response curve: ``omega`` turns back there.

    Attributes
    ----------
    omega : float
        Frequency of the fold (rad/s), from the cubic Hermite interpolant of
        ``omega(s)`` (``s`` the arclength) through the two points around it
        and their tangents (error ``O(h^3)`` in the step).
    index : int
        The fold lies between points ``index`` and ``index + 1`` of the curve.
    """

    omega: float
    index: int

    def to_dict(self) -> dict:
        return {"omega": float(self.omega), "index": int(self.index)}


@dataclass(frozen=True)
class ResponseCurve:
    """The steady response to one load against the forcing frequency.

    Attributes
    ----------
    force : HarmonicForce
        The load ``F cos(omega t)`` (force amplitudes; no `omega`).
    omega : ndarray, shape (n_points,)
        Forcing frequency at each point, in the order of the curve (rad/s);
        it goes back and forth through folds.
    first_harmonic : ndarray, shape (n_dof, n_points)
        Amplitude of the first harmonic of each DOF, ``sqrt(c_1^2 + s_1^2)`` (length).
    maximum : ndarray, shape (n_dof, n_points)
        ``max_t |x_d(t)|`` over the period (length).
    stable : ndarray of bool, shape (n_points,), or None
        Stability of each point (None when not computed).
    growth_rate : ndarray, shape (n_points,), or None
        Largest real part of the Floquet exponents, ``max ln|mu| / T``
        (1/time): perturbations grow as ``exp(growth_rate t)``; of the
        slow-flow eigenvalues for a synthesis from a backbone. Stable
        where it is at most ``1e-9 omega``.
    coefficients : ndarray, shape (n_points, n_basis, n_dof), or None
        Harmonic-balance coefficients of the displacement (length) in the
        basis of :attr:`ForcedResponse.orders` / :attr:`ForcedResponse.is_sine`.
    turning_points : tuple of TurningPoint
    iterations : int
        Jacobian evaluations (harmonic balance) or backbone points (synthesis) (-).
    wall_time_s : float
        Wall-clock time of this curve (s).
    corners : int
        Corners the continuation passed (-): points where the curve turns
        sharply at a kink of the joint forces, e.g. a slip onset that grazes
        a reversal of the stretch (the cusp of a superharmonic resonance).
    """

    force: HarmonicForce
    omega: np.ndarray
    first_harmonic: np.ndarray
    maximum: np.ndarray
    stable: np.ndarray | None
    growth_rate: np.ndarray | None
    coefficients: np.ndarray | None
    turning_points: tuple
    iterations: int
    wall_time_s: float
    corners: int = 0

    def __post_init__(self):
        for name in ("omega", "first_harmonic", "maximum", "growth_rate", "coefficients"):
            value = getattr(self, name)
            if value is not None:
                array = np.array(value, dtype=float)
                array.setflags(write=False)
                object.__setattr__(self, name, array)
        if self.stable is not None:
            stable = np.array(self.stable, dtype=bool)
            stable.setflags(write=False)
            object.__setattr__(self, "stable", stable)

    def __len__(self) -> int:
        return self.omega.size

    def peak(self, dof: int, stable_only: bool = True) -> tuple[float, float, int]:
        """``(omega, amplitude, index)`` of the largest first-harmonic amplitude of DOF index `dof`.

        ``index`` is the largest point; ``omega`` and ``amplitude`` are the
        vertex of the parabola ``A(omega)`` through it and its two
        neighbours when they lie on either side of it in ``omega`` (else the
        point itself): the peak between the points, with an error of order
        the cube of the spacing. With `stable_only` (and stability known)
        only stable points count: the peak a slow sweep can reach.
        """
        amplitude = self.first_harmonic[dof]
        if stable_only and self.stable is not None and np.any(self.stable):
            amplitude = np.where(self.stable, amplitude, -np.inf)
        index = int(np.argmax(amplitude))
        omega, value = float(self.omega[index]), float(self.first_harmonic[dof, index])
        if 0 < index < len(self) - 1:
            w = self.omega[index - 1:index + 2]
            a = self.first_harmonic[dof, index - 1:index + 2]
            if (w[0] - w[1]) * (w[2] - w[1]) < 0.0 and np.all(np.isfinite(amplitude[index - 1:index + 2])):
                curvature, slope, intercept = np.polyfit(w - w[1], a, 2)
                if curvature < 0.0:
                    vertex = -slope / (2.0 * curvature)
                    if min(w - w[1]) <= vertex <= max(w - w[1]):
                        omega = float(w[1] + vertex)
                        value = max(value, float(intercept - slope**2 / (4.0 * curvature)))
        return omega, value, index


@dataclass(frozen=True)
class ForcedResponse:
    """Steady-state forced response against frequency (:func:`jointdyn.forced.forced_response`).

    Attributes
    ----------
    method : str
        ``"hb"`` (harmonic balance) or ``"backbone"`` (single nonlinear mode
        synthesis from a backbone).
    harmonics : int or None
        Highest harmonic ``H`` of the motion (the backbone's for a
        synthesis; None for a quasi-static backbone).
    curves : tuple of ResponseCurve
        One per force level, in the order given.
    dof_names : tuple of str
    orders, is_sine : ndarray, shape (n_basis,), or None
        The harmonic basis of :attr:`ResponseCurve.coefficients`: harmonic
        number of each function and whether it is ``sin(p theta)``.
    stability_method : str or None
        ``"monodromy"`` (Floquet multipliers of the exact piecewise-linear
        variational equation, :mod:`jointdyn.forced.floquet`), ``"hill"``
        (Hill's method on the harmonic balance,
        :mod:`jointdyn.forced.stability`), ``"slow-flow"`` (the eigenvalues
        of the synthesis' averaged equations) or None (not computed).
    details : dict
        Method-specific extras (JSON-ready), e.g. ``odd_harmonics``, ``aft``,
        a reduction's size, the backbone route and mode.
    iterations : int
        Cost counter over all curves (see :attr:`ResponseCurve.iterations`).
    wall_time_s : float
        Wall-clock time in all (s).
    """

    method: str
    harmonics: int | None
    curves: tuple
    dof_names: tuple
    orders: np.ndarray | None = None
    is_sine: np.ndarray | None = None
    stability_method: str | None = None
    details: dict | None = None
    iterations: int = 0
    wall_time_s: float = 0.0

    @property
    def label(self) -> str:
        """``"hb (H = 7)"`` or ``"backbone (describing-function, mode 1)"`` for tables and legends."""
        if self.method == "hb":
            return f"hb (H = {self.harmonics})"
        details = self.details or {}
        return f"backbone ({details.get('route', '?')}, mode {details.get('mode', '?')})"

    def dof_index(self, dof) -> int:
        """Index of DOF `dof` (a name, or an index)."""
        if isinstance(dof, str):
            if dof not in self.dof_names:
                raise ValueError(f"unknown DOF {dof!r}; DOFs are {list(self.dof_names)[:10]}")
            return self.dof_names.index(dof)
        if isinstance(dof, (bool, np.bool_)) or not isinstance(dof, (int, np.integer)) \
                or not 0 <= dof < len(self.dof_names):
            raise ValueError(f"`dof` must be a DOF name or an index below {len(self.dof_names)}, got {dof!r}")
        return int(dof)

    def default_dof(self) -> int:
        """The DOF a plot shows by default: the first forced DOF of the first curve."""
        force = self.curves[0].force
        vector = force.vector(self.dof_names)
        return int(np.flatnonzero(vector)[0])

    def plot(self, dof=None, ax=None):
        """First-harmonic amplitude of `dof` (default: the first forced DOF) against ``omega``; returns the axes.

        Every force level on one axes; stable points solid, unstable dashed,
        turning points marked (:func:`jointdyn.plot.forced.plot_forced`).
        """
        from jointdyn.plot import forced

        return forced.plot_forced(self, dof=dof, ax=ax)

    def curve_dict(self, index: int) -> dict:
        """Curve `index` as JSON-ready data (the keys of :meth:`to_dict` for one force level)."""
        curve = self.curves[index]
        points = []
        for i in range(len(curve)):
            points.append({
                "omega": float(curve.omega[i]),
                "A1": {name: float(value) for name, value in zip(self.dof_names, curve.first_harmonic[:, i])},
                "max": {name: float(value) for name, value in zip(self.dof_names, curve.maximum[:, i])},
                "stable": None if curve.stable is None else bool(curve.stable[i]),
            })
        return {
            "method": self.method,
            "harmonics": None if self.harmonics is None else int(self.harmonics),
            "force": curve.force.to_dict(self.dof_names),
            "points": points,
            "turning_points": [point.to_dict() for point in curve.turning_points],
            "wall_time_s": float(curve.wall_time_s),
        }

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn frf --json`` writes).

        One force level: ``method``, ``harmonics``, ``force`` ``{dof:
        amplitude}``, ``points`` (a list of ``{"omega", "A1": {dof:
        first-harmonic amplitude}, "max": {dof: max |x|}, "stable"}`` in the
        order of the curve; ``stable`` is null when not computed),
        ``turning_points`` (``[{"omega", "index"}]``), ``wall_time_s``, and
        ``stability_method``, ``details``, ``iterations``. Several force
        levels: ``curves``, a list of the one-level dictionaries (their first
        six keys), beside ``method``, ``harmonics``, ``stability_method``,
        ``details``, ``iterations`` and the total ``wall_time_s``.
        """
        extra = {"stability_method": self.stability_method, "details": dict(self.details or {}),
                 "iterations": int(self.iterations)}
        if len(self.curves) == 1:
            return {**self.curve_dict(0), **extra}
        return {"method": self.method, "harmonics": None if self.harmonics is None else int(self.harmonics),
                "curves": [self.curve_dict(i) for i in range(len(self.curves))],
                "wall_time_s": float(self.wall_time_s), **extra}

    def summary(self, name: str = "") -> str:
        """One line per force level: points, peak of the first forced DOF, turning points, time."""
        dof = self.default_dof()
        lines = []
        for curve in self.curves:
            omega, amplitude, _ = curve.peak(dof)
            unstable = "" if curve.stable is None else f", {int(np.sum(~curve.stable))} unstable"
            lines.append(f"{name or 'model'}: {self.label}, force {curve.force.label(self.dof_names)}: "
                         f"{len(curve)} points{unstable}, {len(curve.turning_points)} turning points; peak "
                         f"{self.dof_names[dof]} A1 = {amplitude:.6g} at omega = {omega:.6g} rad/s; "
                         f"{curve.wall_time_s:.3g} s")
        return "\n".join(lines)
