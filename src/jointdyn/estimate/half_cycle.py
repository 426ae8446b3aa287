"""The Half-Cycle method (paper, Eqs. 14-15; Sinha and Griffin).

From extremum ``B_i`` to the next, the system is taken as linear with the
instantaneous stiffness and damping at amplitude ``|B_i|`` (Eqs. 8-13)::

    k_eff = k + F_c / B,   c_eff = c - F_s / (omega_n B),   omega_n = sqrt(k_eff / m)
    zeta = c_eff / (2 sqrt(m k_eff)),   omega_d = omega_n sqrt(1 - zeta^2)
    t_{i+1} = t_i + pi / omega_d(B_i)                                    (14)
    B_{i+1} = -B_i exp(-zeta pi / sqrt(1 - zeta^2))                      (15)
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from jointdyn.estimate import _single_dof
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
    mass = float(structure.mass[0, 0])
    joint_stiffness, joint_dissipation = _single_dof.joint_terms(structure, amplitude)
    stiffness = float(structure.stiffness[0, 0]) + joint_stiffness
    omega_n = np.sqrt(stiffness / mass)
    damping = float(structure.damping[0, 0]) + joint_dissipation / omega_n
    zeta = damping / (2.0 * np.sqrt(mass * stiffness))
    omega_d = omega_n * np.sqrt(1.0 - zeta**2) if zeta < 1.0 else 0.0
    return {"stiffness": stiffness, "damping": damping, "omega_n": omega_n, "zeta": zeta, "omega_d": omega_d}


@dataclass(frozen=True)
class HalfCycle:
    """Half-Cycle method options.

    Parameters
    ----------
    max_extrema : int
        Safety limit on the number of predicted extrema.
    """

    max_extrema: int = 1_000_000
    name = "half-cycle"

    def estimate(self, model: Model, t_end: float) -> DecayEstimate:
        structure = model.structure
        _single_dof.require_single_dof(structure, self.name)
        start = time.perf_counter()
        value = float(model.initial_displacement[0])
        t = 0.0
        times, values = [], []
        while len(times) < self.max_extrema:
            if value == 0.0:
                break
            props = instantaneous_properties(structure, abs(value))
            if props["omega_d"] <= 0.0:
                break
            t_next = t + np.pi / props["omega_d"]
            if t_next > t_end:
                break
            zeta = props["zeta"]
            value = -value * np.exp(-zeta * np.pi / np.sqrt(1.0 - zeta**2))
            t = t_next
            times.append(t)
            values.append(value)
        else:
            raise RuntimeError(f"half-cycle: more than {self.max_extrema} extrema before t_end = {t_end}")
        times = np.array(times)
        values = np.array(values)
        x0 = float(model.initial_displacement[0])
        envelope_time = np.concatenate([[0.0], times])
        envelope = np.abs(np.concatenate([[x0], values]))[np.newaxis, :]
        return DecayEstimate(
            method=self.name,
            labels=structure.dof_names,
            t_end=float(t_end),
            extrema=(Extrema(times, values),),
            envelope_time=envelope_time,
            envelope=envelope,
            wall_time_s=time.perf_counter() - start,
        )
