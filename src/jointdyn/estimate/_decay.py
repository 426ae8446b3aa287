"""Extrema and envelope of a linear damped oscillator released at an extremum."""

from __future__ import annotations

import math

import numpy as np


def linear_extrema(t_start: float, value: float, sigma: float, omega_d: float, t_stop: float):
    """Extrema after an extremum of value `value` at `t_start`, up to `t_stop`.

    For ``x'' + 2 sigma x' + omega_n^2 x = 0`` released from rest, extrema are
    ``pi / omega_d`` apart, alternate in sign and shrink by
    ``exp(-sigma pi / omega_d)`` each. ``omega_d = 0`` (critically or
    overdamped) gives no further extremum.

    Returns
    -------
    times, values : ndarray
        Extrema strictly after `t_start`, at most `t_stop`.
    """
    count = extrema_count(t_start, t_stop, omega_d)
    if count == 0:
        return np.empty(0), np.empty(0)
    half_period = math.pi / omega_d
    k = np.arange(1, count + 1)
    times = t_start + k * half_period
    values = value * np.exp(-sigma * k * half_period)
    values[::2] *= -1.0  # the 1st, 3rd, ... extremum has the opposite sign to `value`
    if count and not abs(values[-1]) > 0.0:  # underflow; |values| never grow, so the zeros trail
        keep = np.abs(values) > 0.0
        return times[keep], values[keep]
    return times, values


def extrema_count(t_start: float, t_stop: float, omega_d: float) -> int:
    """Number of extrema of :func:`linear_extrema` in ``(t_start, t_stop]`` (-)."""
    if omega_d <= 0.0 or t_stop <= t_start:
        return 0
    return math.floor((t_stop - t_start) * omega_d / math.pi * (1 + 1e-15))


def damped_frequency(omega_n: float, zeta: float) -> float:
    """``omega_n sqrt(1 - zeta^2)`` (rad/s), 0 when ``zeta >= 1``."""
    return omega_n * math.sqrt(1.0 - zeta**2) if zeta < 1.0 else 0.0
