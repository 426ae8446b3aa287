"""What a backbone route returns: :class:`Backbone`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Backbone:
    """Amplitude-dependent frequency and damping of one mode (:func:`jointdyn.backbone.backbone`).

    Definitions, common to every route:

    - ``amplitude`` ``a``: the mass-normalised modal amplitude. The
      fundamental harmonic of the motion is ``a (phi_c cos(theta) + phi_s sin(theta))``
      with ``phi_c^T M phi_c + phi_s^T M phi_s = 1`` (for a real mode shape
      ``phi``, ``phi^T M phi = 1``, the motion ``a phi cos(theta)``); for the
      quasi-static route, the static modal coordinate ``phi^T M x`` at the
      tip of the loop (length * sqrt(mass)).
    - ``omega``: the fundamental angular frequency of the periodic motion
      (rad/s); the quasi-static route's secant frequency.
    - ``zeta``: the damping ratio of the Extended Periodic Motion Concept,
      the damping that makes the motion periodic: the EPMC adds
      ``-xi M x'`` to the equation of motion and ``zeta = xi / (2 omega)``;
      at one harmonic (and for the other routes) this is
      ``zeta = E_d / (2 pi omega^2 a^2)``, the energy dissipated per cycle
      over ``4 pi`` times the peak kinetic energy of the mode.
    - ``dissipated_energy`` ``E_d``: energy dissipated per cycle by the
      joints and the viscous damping (energy); ``viscous_energy`` the
      viscous damping's share of it.

    Attributes
    ----------
    method : str
        ``"describing-function"``, ``"epmc"`` or ``"qsma"``.
    mode : int
        Mode number, 1 = lowest stuck mode.
    harmonics : int or None
        Highest harmonic ``H`` of the motion (1 for the describing function,
        the largest one used when the EPMC chose it per point); None for
        the quasi-static route.
    amplitude : ndarray, shape (n_points,)
        Modal amplitude ``a``, increasing.
    omega : ndarray, shape (n_points,)
        Angular frequency (rad/s).
    zeta : ndarray, shape (n_points,)
        Damping ratio (-).
    dissipated_energy : ndarray, shape (n_points,)
        Energy per cycle (energy).
    first_harmonic : ndarray, shape (n_dof, n_points)
        Amplitude of the first harmonic of each DOF (length); for the
        quasi-static route the static displacement at the tip of the loop.
    extremum_shape : ndarray, shape (n_dof, n_points)
        Displacement per unit amplitude at the phase of the positive
        extremum of the fundamental (``theta = 0``, where the velocity of a
        single-harmonic motion vanishes), ``x(0) / a`` (length per unit
        amplitude): what a slow-flow transient reads its extrema from.
    dof_names : tuple of str
    viscous_energy : ndarray, shape (n_points,) or None
        The viscous damping's share of ``dissipated_energy`` (energy), the
        rest is the joints'; None if the route did not separate them.
    harmonics_used : ndarray of int, shape (n_points,) or None
        Highest harmonic at each point (EPMC).
    convergence : dict or None
        EPMC: ``{"harmonics": H', "omega": |omega_H' / omega_H - 1|, "zeta":
        |zeta_H' / zeta_H - 1|}`` per point (arrays), the change from the
        reported ``H`` to the next odd one ``H' = H + 2``.
    damping_model : str or None
        Quasi-static route: ``"masing"`` (dissipation from the virgin
        backbone by Masing's rule) or ``"loop"`` (from the simulated loop
        load to ``+a``, unload to ``-a``, reload, with the slider history).
    details : dict
        Route-specific extras (JSON-ready scalars or lists), e.g. the
        quasi-static route's Masing dissipation beside the loop's.
    iterations : int
        Cost counter: Newton iterations (describing function, EPMC) or
        stick/slip events (quasi-static) in all (-).
    wall_time_s : float
        Wall-clock time (s).
    """

    method: str
    mode: int
    harmonics: int | None
    amplitude: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray
    dissipated_energy: np.ndarray
    first_harmonic: np.ndarray
    extremum_shape: np.ndarray
    dof_names: tuple
    viscous_energy: np.ndarray | None = None
    harmonics_used: np.ndarray | None = None
    convergence: dict | None = None
    damping_model: str | None = None
    details: dict | None = None
    iterations: int = 0
    wall_time_s: float = 0.0

    def __post_init__(self):
        for name in ("amplitude", "omega", "zeta", "dissipated_energy", "first_harmonic", "extremum_shape"):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        if self.viscous_energy is not None:
            array = np.array(self.viscous_energy, dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, "viscous_energy", array)

    @property
    def label(self) -> str:
        """``"<method> (H = ..)"`` for tables and legends."""
        if self.method == "epmc":
            return f"epmc (H = {self.harmonics})"
        if self.method == "qsma":
            return f"qsma ({self.damping_model})"
        variant = (self.details or {}).get("variant")
        return f"{self.method} ({variant} mode)" if variant == "real" else self.method

    def __len__(self) -> int:
        return self.amplitude.size

    def plot(self, axes=None, **style):
        """``omega(a)`` and ``zeta(a)`` on a log amplitude axis; returns the two axes.

        `axes` (a pair) lets several backbones share one figure
        (:func:`jointdyn.plot.backbone.plot_backbones`).
        """
        from jointdyn.plot import backbone

        return backbone.plot_backbone(self, axes=axes, **style)

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn backbone --json`` writes).

        Keys: ``method``, ``mode``, ``harmonics``, ``points`` (a list of
        ``{"amplitude", "omega", "zeta", "dissipated_energy", "A1": {dof:
        first-harmonic amplitude}}``, plus ``"harmonics"`` per point when the
        EPMC chose it and ``"convergence"`` ``{"harmonics", "omega", "zeta"}``
        when checked), ``damping_model`` (quasi-static route, else None),
        ``definitions`` (the text of the definitions above), ``details``,
        ``iterations``, ``wall_time_s``.
        """
        points = []
        for i in range(len(self)):
            point = {
                "amplitude": float(self.amplitude[i]),
                "omega": float(self.omega[i]),
                "zeta": float(self.zeta[i]),
                "dissipated_energy": float(self.dissipated_energy[i]),
                "A1": {name: float(value) for name, value in zip(self.dof_names, self.first_harmonic[:, i])},
            }
            if self.harmonics_used is not None:
                point["harmonics"] = int(self.harmonics_used[i])
            if self.convergence is not None:
                point["convergence"] = {"harmonics": int(self.convergence["harmonics"][i]),
                                        "omega": float(self.convergence["omega"][i]),
                                        "zeta": float(self.convergence["zeta"][i])}
            points.append(point)
        return {
            "method": self.method,
            "mode": int(self.mode),
            "harmonics": None if self.harmonics is None else int(self.harmonics),
            "points": points,
            "damping_model": self.damping_model,
            "definitions": DEFINITIONS,
            "details": self.details or {},
            "iterations": int(self.iterations),
            "wall_time_s": float(self.wall_time_s),
        }

    def summary(self, name: str = "") -> str:
        """One line: route, mode, points, the frequency and damping ranges."""
        return (f"{name or 'model'}: {self.label}, mode {self.mode}, {len(self)} points, amplitude "
                f"{self.amplitude[0]:.4g}..{self.amplitude[-1]:.4g}: omega {self.omega.min():.6g}..{self.omega.max():.6g}"
                f" rad/s, zeta {self.zeta.min():.4g}..{self.zeta.max():.4g}, {self.wall_time_s:.3g} s")


#: The definitions of the fields, as written into the JSON.
DEFINITIONS = {
    "amplitude": "mass-normalised modal amplitude a: the fundamental harmonic is a (phi_c cos + phi_s sin) with "
                 "phi_c' M phi_c + phi_s' M phi_s = 1 (qsma: the static modal coordinate phi' M x)",
    "omega": "fundamental angular frequency, rad/s (qsma: secant frequency)",
    "zeta": "EPMC damping ratio xi / (2 omega), the damping that makes the motion periodic; at one harmonic "
            "E_d / (2 pi omega^2 a^2)",
    "dissipated_energy": "energy dissipated per cycle by the joints and the viscous damping",
    "A1": "amplitude of the first harmonic of each DOF (qsma: static displacement at the loop tip)",
}
