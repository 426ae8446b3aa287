"""The Half-Cycle method (paper, Eqs. 14-15; Sinha and Griffin).

From extremum ``B_i`` to the next, the system is taken as linear with the
instantaneous stiffness and damping at amplitude ``|B_i|`` (Eqs. 8-13)::

    k_eff = k + F_c / B,   c_eff = c - F_s / (omega_n B),   omega_n = sqrt(k_eff / m)
    zeta = c_eff / (2 sqrt(m k_eff)),   omega_d = omega_n sqrt(1 - zeta^2)
    t_{i+1} = t_i + pi / omega_d(B_i)                                    (14)
    B_{i+1} = -B_i exp(-zeta pi / sqrt(1 - zeta^2))                      (15)
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.estimate import _decay, _single_dof
from jointdyn.estimate.modal import ModalLinearization
from jointdyn.modes import modal_structure
from jointdyn.results import DecayEstimate, Extrema
from jointdyn.structure import Model


def instantaneous_properties(structure, amplitude: float) -> dict:
    """Instantaneous ``k_eff, c_eff, omega_n, zeta, omega_d`` at `amplitude`.

    Parameters
    ----------
    structure : Structure
        Single-DOF structure.
    amplitude : float
        Displacement amplitude ``B`` (length), >= 0.

    Returns
    -------
    dict
        ``stiffness`` (force/length), ``damping`` (force*time/length),
        ``omega_n``, ``omega_d`` (rad/s), ``zeta`` (-), paper Eqs. (8)-(13).
    """
    return _single_dof.SingleDof.of(structure).instantaneous_properties(amplitude)


def _half_cycle_extrema(structure, x0: float, t_end: float, max_extrema: int):
    """Extrema of Eqs. (14)-(15) for a single-DOF structure released from `x0`.

    Once the amplitude is down to where every joint is exactly stuck
    (:meth:`~jointdyn.estimate._single_dof.SingleDof.exactly_stuck_limit`),
    every further step is that of the stuck linear system, so the remaining
    extrema are its closed-form ones (:func:`~jointdyn.estimate._decay.linear_extrema`).
    """
    sdf = _single_dof.SingleDof.of(structure)
    stuck_limit = sdf.exactly_stuck_limit()
    value = float(x0)
    t = 0.0
    times, values = [], []
    while abs(value) > stuck_limit:
        omega_d, zeta = sdf.half_cycle(abs(value))
        half_period = math.pi / omega_d if omega_d > 0.0 else math.inf  # inf: overdamped
        if t + half_period > t_end:
            return np.array(times), np.array(values)
        if len(times) >= max_extrema:
            raise RuntimeError(f"half-cycle: more than {max_extrema} extrema before t_end = {t_end}")
        t = t + half_period
        value = -value * math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta**2))
        times.append(t)
        values.append(value)
    if value == 0.0:  # released at rest at the equilibrium (or decayed below the smallest float)
        return np.array(times), np.array(values)
    stuck = sdf.instantaneous_properties(0.0)
    if len(times) + _decay.extrema_count(t, t_end, stuck["omega_d"]) > max_extrema:
        raise RuntimeError(f"half-cycle: more than {max_extrema} extrema before t_end = {t_end}")
    sigma = stuck["zeta"] * stuck["omega_n"]
    more_times, more_values = _decay.linear_extrema(t, value, sigma, stuck["omega_d"], t_end)
    return np.concatenate((times, more_times)), np.concatenate((values, more_values))


@dataclass(frozen=True, kw_only=True)
class HalfCycle(ModalLinearization):
    """Half-Cycle method options (method ``"half-cycle"``).

    Parameters
    ----------
    max_extrema : int
        Safety limit on the number of predicted extrema, >= 1.
    variant, tolerance, cluster_tolerance, max_iterations, frequency, n_modes
        For a multi-DOF structure, how the modal linearisation that supplies
        the mode shapes is found
        (:class:`~jointdyn.estimate.modal.ModalLinearization`, default
        ``variant="physical"``); the Half-Cycle steps then run on each modal
        single-DOF system (unit modal mass, ``k_i = u_i^T K u_i``,
        ``c_i = u_i^T C u_i``, joints with factors ``phi_ij``) from
        ``y_i0``. All keyword-only.
    """

    max_extrema: int = 1_000_000
    name = "half-cycle"

    def __post_init__(self):
        super().__post_init__()
        _validate.integer("max_extrema", self.max_extrema, 1)

    def estimate(self, model: Model, t_end: float) -> DecayEstimate:
        """Predicted extrema and envelope up to `t_end` (time); rows as :class:`~jointdyn.estimate.AmplitudeAveraging`."""
        if not isinstance(model, Model):
            raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
        t_end = _validate.positive("t_end", t_end)
        structure = model.structure
        if structure.n_dof > 1:
            return self._modal(model, t_end)
        start = time.perf_counter()
        x0 = float(model.initial_displacement[0])
        times, values = _half_cycle_extrema(structure, x0, t_end, self.max_extrema)
        envelope_time = np.concatenate([[0.0], times])
        envelope = np.abs(np.concatenate([[x0], values]))[np.newaxis, :]
        return DecayEstimate(
            method=self.name,
            labels=structure.dof_names,
            t_end=float(t_end),
            extrema=(Extrema(times, values),),
            envelope_time=envelope_time,
            envelope=envelope,
            dof_names=structure.dof_names,
            wall_time_s=time.perf_counter() - start,
        )

    def _modal(self, model: Model, t_end: float) -> DecayEstimate:
        start = time.perf_counter()
        modes = self.modes(model.structure, model.initial_displacement)
        extrema, polylines = [], []
        for mode in modes:
            y0 = float(mode.modal_initial_displacement)
            times, values = _half_cycle_extrema(modal_structure(model.structure, mode.shape), y0, t_end,
                                                self.max_extrema)
            extrema.append(Extrema(times, values))
            polylines.append((np.concatenate([[0.0], times]), np.abs(np.concatenate([[y0], values]))))
        envelope_time = np.unique(np.concatenate([line[0] for line in polylines] + [[t_end]]))
        envelope = np.array([np.interp(envelope_time, t, a) for t, a in polylines])
        return self.modal_result(model, modes, t_end, extrema, envelope_time, envelope, time.perf_counter() - start)
