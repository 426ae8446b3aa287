"""What the optimiser returns: :class:`Optimum`, :class:`Verification`, :class:`JointRanking`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn.results.response import mode_label


@dataclass(frozen=True)
class Optimum:
    """Slip forces that maximise a damping criterion, and what they do to every mode.

    Attributes
    ----------
    criterion : str
        The criterion maximised (:data:`jointdyn.optimize.CRITERIA`).
    variant : str
        Modal variant of the linearisation (immaterial for one DOF).
    joints : tuple of str
        The joints whose slip forces were chosen.
    groups : tuple of tuple of str
        The variables of the search: joints in one group share one factor
        on their slip forces (their ratios kept).
    slip_forces : ndarray, shape (n_joints,)
        Optimal slip forces, in the order of `joints` (force).
    slip_forces_before : ndarray, shape (n_joints,)
        The model's slip forces (force).
    normal_loads : tuple of float or None
        Normal load per joint at the optimum, None where the joint does not
        know it (force).
    mode : int or None
        Target mode, 1 = lowest; None when `weights` define the objective.
    weights : ndarray or None, shape (n_modes,)
        Weights of the weighted sum over modes, if given.
    objective : float
        The (weighted) criterion at the optimum (-).
    bounds : tuple of (float, float)
        Slip force search range per joint (force).
    amplitude_range : tuple of float
        ``(lower, upper)`` amplitudes the criterion averages over in the
        target mode at the optimum (its coordinate's unit).
    modes_before, modes_after : tuple of LinearizedMode
        The linearised modes of the model as given and at the optimum,
        lowest first (one for a single DOF).
    model : Model
        The model with the optimal slip forces.
    n_evaluations : int
        Linearisations made.
    wall_time_s : float
    """

    criterion: str
    variant: str
    joints: tuple
    groups: tuple
    slip_forces: np.ndarray
    slip_forces_before: np.ndarray
    normal_loads: tuple
    mode: int | None
    weights: np.ndarray | None
    objective: float
    bounds: tuple
    amplitude_range: tuple
    modes_before: tuple
    modes_after: tuple
    model: object
    n_evaluations: int = 0
    wall_time_s: float = 0.0

    @property
    def b0_star(self) -> dict:
        """Joint name -> its ``B0*`` in the target mode (the first positive weight) at the optimum (-)."""
        target = (self.mode if self.mode is not None else int(np.flatnonzero(self.weights)[0]) + 1) - 1
        return {name: float(self.modes_after[target].b0_star[name]) for name in self.joints}

    def to_dict(self) -> dict:
        """JSON-ready (what ``jointdyn optimize --json`` writes).

        Keys: ``criterion``, ``variant``, ``joints``, ``mode`` (1 = lowest;
        None with weights), ``weights``, ``objective``, ``amplitude_range``,
        and per joint ``slip_force``, ``slip_force_before``, ``normal_load``
        (name -> force, None without a normal load), ``bounds`` (name ->
        [low, high]), ``B0_star`` (name -> B0* in the target mode); ``modes``:
        one dict per mode, lowest first, with ``omega_before/after``,
        ``zeta_before/after``, ``friction_zeta_before/after`` and ``B0_star``
        (joint -> B0* after). For one joint of a single-DOF model
        ``slip_force``, ``B0_star`` and ``normal_load`` are plain numbers and
        ``joint`` names it (``normal_load`` only when the joint knows it).
        """
        out = {
            "criterion": self.criterion,
            "variant": self.variant,
            "joints": list(self.joints),
            "mode": self.mode,
            "weights": None if self.weights is None else [float(w) for w in self.weights],
            "objective": float(self.objective),
            "amplitude_range": [float(a) for a in self.amplitude_range],
            "slip_force": {name: float(f) for name, f in zip(self.joints, self.slip_forces)},
            "slip_force_before": {name: float(f) for name, f in zip(self.joints, self.slip_forces_before)},
            "normal_load": {name: (None if n is None else float(n)) for name, n in zip(self.joints, self.normal_loads)},
            "bounds": {name: [float(lo), float(hi)] for name, (lo, hi) in zip(self.joints, self.bounds)},
            "B0_star": self.b0_star,
            "modes": [
                {
                    "omega_before": float(before.omega),
                    "omega_after": float(after.omega),
                    "zeta_before": float(before.zeta),
                    "zeta_after": float(after.zeta),
                    "friction_zeta_before": float(before.zeta - before.viscous_zeta),
                    "friction_zeta_after": float(after.zeta - after.viscous_zeta),
                    "B0_star": {name: float(after.b0_star[name]) for name in self.joints},
                }
                for before, after in zip(self.modes_before, self.modes_after)
            ],
        }
        if len(self.joints) == 1 and len(self.modes_after[0].shape) == 1:
            name = self.joints[0]
            out.update({"joint": name, "slip_force": float(self.slip_forces[0]), "B0_star": self.b0_star[name]})
            if self.normal_loads[0] is None:
                del out["normal_load"]
            else:
                out["normal_load"] = float(self.normal_loads[0])
        return out

    def summary(self) -> str:
        """A few lines: the optimum and its effect on every mode."""
        if self.mode is None:
            target = "weighted sum over modes, weights " + ", ".join(f"{w:g}" for w in self.weights)
        else:
            target = mode_label(self.mode)
        lines = [f"{self.criterion} of {target} ({self.variant} linearisation): objective {self.objective:.5g}"]
        for name, old, force, load in zip(self.joints, self.slip_forces_before, self.slip_forces, self.normal_loads):
            text = f"  {name}: slip force {old:.5g} -> {force:.5g}"
            if load is not None:
                text += f" (normal load {load:.5g})"
            lines.append(text)
        for before, after in zip(self.modes_before, self.modes_after):
            z0, z1 = before.zeta, after.zeta
            change = f" ({100.0 * (z1 - z0) / z0:+.0f}%)" if z0 > 0 else ""
            b0 = ", ".join(f"{name} {after.b0_star[name]:.3g}" for name in self.joints)
            lines.append(
                f"  {after.label}: zeta {z0:.4g} -> {z1:.4g}{change}, friction zeta "
                f"{before.zeta - before.viscous_zeta:.4g} -> {after.zeta - after.viscous_zeta:.4g}, "
                f"omega {before.omega:.4g} -> {after.omega:.4g} rad/s, B0* {b0}"
            )
        return "\n".join(lines)


@dataclass(frozen=True)
class Verification:
    """A slip-force sweep: a criterion from the describing functions against the same quantity measured on time integration.

    Attributes
    ----------
    criterion : str
    joint : str
        The swept joint.
    mode : int
        The mode measured, 1 = lowest (the DOF itself for one DOF).
    variant : str
        Modal variant of the linearisation.
    slip_force : ndarray, shape (n,)
        Swept slip forces (force).
    b0_star : ndarray, shape (n,)
        The joint's ``B0*`` in the mode for each (-).
    predicted : ndarray, shape (n,)
        The criterion from the describing functions
        (:func:`jointdyn.optimize.criteria.predicted`).
    measured : ndarray, shape (n,)
        The same quantity measured on the response
        (:func:`jointdyn.optimize.criteria.measured`).
    amplitude_range : ndarray, shape (n, 2)
        ``(upper, lower)`` amplitudes each measurement spans.
    best_predicted, best_measured : float
        Slip forces of the sweep maxima (force), refined by a parabola in
        ``log(slip_force)`` through the three best points.
    integrator : str
        The time integration measured on.
    wall_time_s : float
    """

    criterion: str
    joint: str
    mode: int
    variant: str
    slip_force: np.ndarray
    b0_star: np.ndarray
    predicted: np.ndarray
    measured: np.ndarray
    amplitude_range: np.ndarray
    best_predicted: float
    best_measured: float
    integrator: str = "exact"
    wall_time_s: float = 0.0

    def plot(self, ax=None):
        """Predicted and measured criterion against ``B0*``. Returns the axes."""
        from jointdyn.plot import figures

        return figures.plot_verification(self, ax=ax)

    def to_dict(self) -> dict:
        """JSON-ready: ``slip_force``, ``B0_star``, ``predicted``, ``measured`` (lists),
        ``best_slip_force_predicted``, ``best_slip_force_measured``, ``mode``, ``criterion``, ``integrator``."""
        return {
            "criterion": self.criterion,
            "joint": self.joint,
            "mode": int(self.mode),
            "integrator": self.integrator,
            "slip_force": [float(f) for f in self.slip_force],
            "B0_star": [float(b) for b in self.b0_star],
            "predicted": [float(v) for v in self.predicted],
            "measured": [float(v) for v in self.measured],
            "best_slip_force_predicted": float(self.best_predicted),
            "best_slip_force_measured": float(self.best_measured),
        }


@dataclass(frozen=True)
class JointRanking:
    """Candidate joints ordered by averaged damping over an amplitude range.

    Attributes
    ----------
    names : tuple of str
        Candidate names, best first.
    average_damping : ndarray
        ``cbar_e*`` of each over the range (-), same order.
    zeta : ndarray
        Averaged total damping ratio of the AA system with that joint (-).
    amplitude_range : tuple of float
        ``(A_low, A_high)`` in the mode's coordinate.
    mode : int
        The mode ranked for, 1 = lowest.
    """

    names: tuple
    average_damping: np.ndarray
    zeta: np.ndarray
    amplitude_range: tuple
    mode: int = 1

    def to_dict(self) -> dict:
        """JSON-ready: ``names``, ``average_damping``, ``zeta`` (lists, best first), ``amplitude_range``, ``mode``."""
        return {"names": list(self.names), "average_damping": [float(v) for v in self.average_damping],
                "zeta": [float(v) for v in self.zeta], "amplitude_range": [float(a) for a in self.amplitude_range],
                "mode": int(self.mode)}
