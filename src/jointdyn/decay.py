"""Decay measures read off a sequence of extrema (exact or predicted).

The amplitude of a swing is half its peak-to-peak excursion,
``a_k = |x_k - x_{k-1}| / 2`` (``x_0`` the release displacement), placed at
the swing's mid-time ``(t_{k-1} + t_k) / 2``. It needs no rest position, so it
is fair to responses that end oscillating about a shifted equilibrium
(NOTES.md §2, ``eps > 0.5``).

:func:`designer_measures` gives what a designer asks of a decay: the times to
fall to 50% and 20% of the initial amplitude about the final rest position,
the first half-swing's amplitude and the plateau the stuck structure rings
at after the lock-in (:class:`DesignerMeasures`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jointdyn.results import Extrema


def half_swings(extrema: Extrema, initial: float) -> tuple[np.ndarray, np.ndarray]:
    """Swing mid-times (time) and half peak-to-peak amplitudes (length).

    Parameters
    ----------
    extrema : Extrema
        Local extrema after release.
    initial : float
        Release value at ``t = 0``.
    """
    times = np.concatenate([[0.0], extrema.times])
    values = np.concatenate([[initial], extrema.values])
    return 0.5 * (times[1:] + times[:-1]), 0.5 * np.abs(np.diff(values))


def crossing_time(times: np.ndarray, amplitudes: np.ndarray, level: float) -> float | None:
    """First time the amplitude sequence falls to `level`, log-linearly interpolated.

    The point ``(0, amplitudes[0])`` is not implied; pass it in if wanted.
    Returns None if the sequence never reaches `level`.
    """
    below = np.nonzero(amplitudes <= level)[0]
    if len(below) == 0:
        return None
    k = below[0]
    if k == 0:
        return float(times[0])
    a0, a1 = np.log(amplitudes[k - 1]), np.log(amplitudes[k])
    if a1 == a0:
        return float(times[k])
    s = (np.log(level) - a0) / (a1 - a0)
    return float(times[k - 1] + s * (times[k] - times[k - 1]))


def decay_rate(extrema: Extrema, initial: float, upper: float, lower: float) -> tuple[float, float]:
    """Mean exponential decay rate and frequency while the amplitude falls from `upper` to `lower`.

    ``sigma = ln(upper / lower) / (T_lower - T_upper)`` where ``T_a`` is the
    time the swing amplitude falls to ``a`` (the release counts as amplitude
    ``|initial|`` at ``t = 0``), and ``omega = pi / (mean half-period)`` over
    the half-periods centred in that interval. A linear oscillator ``x'' + 2 sigma x'
    + omega_n^2 x = 0`` gives back its own ``sigma`` and ``omega_d``.

    Returns
    -------
    sigma : float
        (1/time); NaN-free: raises ValueError if the amplitude never falls to `lower`.
    omega : float
        (rad/s)
    """
    mid, amp = half_swings(extrema, initial)
    times = np.concatenate([[0.0], mid])
    amplitudes = np.concatenate([[abs(initial)], amp])
    t_upper = crossing_time(times, amplitudes, upper) if upper < abs(initial) else 0.0
    t_lower = crossing_time(times, amplitudes, lower)
    if t_lower is None or t_upper is None or t_lower <= t_upper:
        raise ValueError(
            f"the response does not decay from amplitude {upper:.6g} to {lower:.6g} within its extrema; "
            "integrate longer (`t_end`)"
        )
    edges = np.concatenate([[0.0], extrema.times])
    half_periods = np.diff(edges)
    centres = 0.5 * (edges[1:] + edges[:-1])
    inside = (centres >= t_upper) & (centres <= t_lower)
    if not np.any(inside):
        inside = np.zeros(len(half_periods), dtype=bool)
        inside[min(np.searchsorted(edges, t_upper), len(half_periods)) - 1] = True
    omega = np.pi / float(np.mean(half_periods[inside]))
    return float(np.log(upper / lower) / (t_lower - t_upper)), omega


@dataclass(frozen=True)
class DesignerMeasures:
    """What a designer reads off a free decay, in the units of the signal (length or modal coordinate).

    Attributes
    ----------
    rest : float
        The final rest position the amplitudes are measured about.
    initial_amplitude : float
        ``A_0 = |x0 - rest|``.
    t50, t20 : float or None
        First time the amplitude about `rest`, ``A_k = |x_k - rest|`` at the
        extrema, falls to 50% and 20% of ``A_0`` (time), log-linearly
        interpolated from ``(0, A_0)`` through the extrema; None if it does
        not within the extrema.
    first_swing : float or None
        Amplitude of the first half-swing, ``|x_1 - x0| / 2`` (half
        peak-to-peak); None without an extremum.
    plateau : float or None
        ``A_k`` of the first extremum after the lock-in time: the amplitude
        the stuck structure rings at once no joint slips; None without a
        lock-in time or an extremum after it.
    """

    rest: float
    initial_amplitude: float
    t50: float | None
    t20: float | None
    first_swing: float | None
    plateau: float | None


def designer_measures(extrema: Extrema, initial: float, rest: float = 0.0,
                      lock_in_time: float | None = None) -> DesignerMeasures:
    """Times to 50% and 20%, first-swing amplitude and lock-in plateau of one signal (see :class:`DesignerMeasures`).

    Parameters
    ----------
    extrema : Extrema
        Local extrema after the release.
    initial : float
        Release value at ``t = 0``.
    rest : float
        Final rest position (same units); 0 for a method that assumes the
        structure decays about its original equilibrium.
    lock_in_time : float or None
        Time from which no joint slips (time), for the plateau.

    Notes
    -----
    For ``x = r + A_0 e^(-sigma t) cos(omega t)`` sampled at its extrema the
    crossing times are those of the envelope to within the log-linear
    interpolation between two extrema (exact for the envelope itself).
    """
    amplitude0 = abs(float(initial) - float(rest))
    amplitudes = np.abs(np.asarray(extrema.values, dtype=float) - rest)
    times = np.concatenate([[0.0], extrema.times])
    sequence = np.concatenate([[amplitude0], amplitudes])
    t50 = t20 = None
    if amplitude0 > 0.0:
        with np.errstate(divide="ignore"):
            t50 = crossing_time(times, sequence, 0.5 * amplitude0)
            t20 = crossing_time(times, sequence, 0.2 * amplitude0)
    first = 0.5 * abs(float(extrema.values[0]) - float(initial)) if len(extrema) else None
    plateau = None
    if lock_in_time is not None:
        after = np.flatnonzero(np.asarray(extrema.times) > lock_in_time)
        if after.size:
            plateau = float(amplitudes[after[0]])
    return DesignerMeasures(float(rest), amplitude0, t50, t20, first, plateau)
