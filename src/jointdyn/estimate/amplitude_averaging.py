"""The Amplitude Averaging (AA) method: constant equivalent stiffness and damping (paper, Eqs. 16-27 and Appendix).

One method for any structure. A single DOF is linearised directly
(:func:`~jointdyn.estimate.averaging.linearize`); a structure with several
DOF is split into its converged linearised modes
(:class:`~jointdyn.estimate.modal.ModalLinearization`), each a modal SDF
linearised the same way. Each (modal) coordinate then decays like the
averaged linear system from its release until its amplitude reaches the
handover amplitude, below which every joint is stuck, and from there like
the stuck linear system (paper, Appendix, last paragraph).

An overdamped averaged system has no slipping extremum;
:func:`~jointdyn.estimate.averaging.decay_with_handover` then restarts the
stuck decay at the handover time from the handover amplitude.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.estimate import _decay, _single_dof
from jointdyn.estimate.averaging import _linearize, decay_with_handover
from jointdyn.estimate.modal import ModalLinearization
from jointdyn.results import DecayEstimate, Extrema, LinearizedMode, LinearizedSystem
from jointdyn.structure import Model


@dataclass(frozen=True, kw_only=True)
class AmplitudeAveraging(ModalLinearization):
    """Amplitude Averaging options (method ``"amplitude-averaging"``).

    Parameters
    ----------
    n_envelope : int
        Points of the returned envelope grid, >= 2.
    variant, tolerance, cluster_tolerance, max_iterations, frequency, n_modes
        How the modes of a multi-DOF structure are found and linearised:
        :class:`~jointdyn.estimate.modal.ModalLinearization` (default
        ``variant="physical"``). `frequency` applies to a single DOF too.
        All keyword-only.
    """

    n_envelope: int = 400
    name = "amplitude-averaging"

    def __post_init__(self):
        super().__post_init__()
        _validate.integer("n_envelope", self.n_envelope, 2)

    def estimate(self, model: Model, t_end: float) -> DecayEstimate:
        """Predicted extrema and envelope up to `t_end` (time).

        A single-DOF model gives one row, its DOF, with
        :attr:`~jointdyn.results.DecayEstimate.linearized`; a multi-DOF model
        one row per mode (modal coordinate ``y_i = u_i^T M x``), with
        :attr:`~jointdyn.results.DecayEstimate.modes`.
        """
        if not isinstance(model, Model):
            raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
        t_end = _validate.positive("t_end", t_end)
        if model.structure.n_dof == 1:
            return self._single_dof(model, t_end)
        return self._modal(model, t_end)

    def _single_dof(self, model: Model, t_end: float) -> DecayEstimate:
        structure = model.structure
        start = time.perf_counter()
        x0 = float(model.initial_displacement[0])
        sdf = _single_dof.SingleDof.of(structure)
        linear = _linearize(sdf, abs(x0), None, self.frequency)
        b_lin = linear.amplitude_range[0]  # min(B_lin, |x0|): where the averaged decay hands over
        stuck = sdf.instantaneous_properties(0.0)
        times, values, envelope_time, envelope = decay_with_handover(
            x0, b_lin, linear.zeta * linear.omega, _decay.damped_frequency(linear.omega, linear.zeta),
            stuck["zeta"] * stuck["omega_n"], stuck["omega_d"], t_end, self.n_envelope,
        )
        return DecayEstimate(
            method=self.name,
            labels=structure.dof_names,
            t_end=float(t_end),
            extrema=(Extrema(times, values),),
            envelope_time=envelope_time,
            envelope=envelope[np.newaxis, :],
            linearized=linear,
            dof_names=structure.dof_names,
            wall_time_s=time.perf_counter() - start,
        )

    def _modal(self, model: Model, t_end: float) -> DecayEstimate:
        """Predicted modal extrema and envelopes up to `t_end` (time).

        Row ``i`` of the result describes modal coordinate ``y_i`` of
        ``modes[i]``: its extrema, from the linearised decay handed over to
        the stuck state at ``handover_amplitude`` (paper, Appendix, last
        paragraph), and its envelope on a grid shared by all modes.
        """
        start = time.perf_counter()
        modes = self.modes(model.structure, model.initial_displacement)
        extrema = []
        handovers = []
        for mode in modes:
            y0 = mode.modal_initial_displacement
            b_lin = min(mode.handover_amplitude, abs(y0))
            sigma, omega_d = _rates(mode.linearized)
            sigma_stuck, omega_d_stuck = _rates(mode.stuck)
            times, values, _, _ = decay_with_handover(
                y0, b_lin, sigma, omega_d, sigma_stuck, omega_d_stuck, t_end, self.n_envelope
            )
            extrema.append(Extrema(times, values))
            handovers.append(min(_handover_time(abs(y0), b_lin, sigma), t_end))
        envelope_time = np.unique(np.concatenate([np.linspace(0.0, t_end, self.n_envelope), handovers]))
        envelope = np.array([_mode_envelope(mode, envelope_time) for mode in modes]).reshape(len(modes), -1)
        return self.modal_result(model, modes, t_end, extrema, envelope_time, envelope, time.perf_counter() - start)



def _history(a, v, omega_n, zeta, t):
    """Displacement and velocity of ``y'' + 2 zeta omega_n y' + omega_n^2 y = 0``, ``y(0)=a, y'(0)=v``."""
    sigma = zeta * omega_n
    if zeta < 1.0:
        wd = omega_n * np.sqrt(1.0 - zeta**2)
        b = (v + sigma * a) / wd
        decay = np.exp(-sigma * t)
        cos, sin = np.cos(wd * t), np.sin(wd * t)
        y = decay * (a * cos + b * sin)
        dy = decay * ((b * wd - sigma * a) * cos - (a * wd + sigma * b) * sin)
    elif zeta == 1.0:
        decay = np.exp(-omega_n * t)
        b = v + omega_n * a
        y = decay * (a + b * t)
        dy = decay * (b - omega_n * (a + b * t))
    else:
        root = omega_n * np.sqrt(zeta**2 - 1.0)
        r1, r2 = -sigma + root, -sigma - root
        c1 = (v - r2 * a) / (r1 - r2)
        c2 = a - c1
        y = c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t)
        dy = c1 * r1 * np.exp(r1 * t) + c2 * r2 * np.exp(r2 * t)
    return y, dy


def _rates(system: LinearizedSystem) -> tuple[float, float]:
    """``(sigma, omega_d)`` of a linearised unit-mass system."""
    return system.zeta * system.omega, _decay.damped_frequency(system.omega, system.zeta)


def _handover_time(amplitude: float, b_lin: float, sigma: float) -> float:
    # same rule as decay_with_handover
    if amplitude > b_lin and sigma > 0.0:
        return float(np.log(amplitude / b_lin) / sigma)
    return 0.0 if amplitude <= b_lin else np.inf


def _mode_envelope(mode: LinearizedMode, times: np.ndarray) -> np.ndarray:
    amplitude = abs(mode.modal_initial_displacement)
    b_lin = min(mode.handover_amplitude, amplitude)
    sigma, _ = _rates(mode.linearized)
    sigma_stuck, _ = _rates(mode.stuck)
    t_handover = _handover_time(amplitude, b_lin, sigma)
    envelope = np.empty_like(times)
    slipping = times <= t_handover
    envelope[slipping] = amplitude * np.exp(-sigma * times[slipping])
    envelope[~slipping] = b_lin * np.exp(-sigma_stuck * (times[~slipping] - t_handover))
    return envelope


def _mode_history(mode: LinearizedMode, times: np.ndarray) -> np.ndarray:
    """Modal coordinate ``y_i(t)`` that passes through the predicted extrema.

    Same convention as :func:`~jointdyn.estimate.averaging.decay_with_handover`:
    the averaged system runs from ``y_i0`` (at rest) up to its last extremum
    ``t_last`` before the handover time ``t_h`` (envelope = handover
    amplitude ``b_lin``); from ``t_last`` the stuck system runs, released at
    rest from ``sign * b_lin * exp(-sigma_stuck (t_last - t_h))``, the value
    the stuck envelope extrapolates to there. The curve therefore jumps
    slightly at ``t_last``. Without any slipping extremum (overdamped
    averaged system) the stuck system takes over at ``t_h`` with continuous
    displacement and velocity (:func:`decay_with_handover` restarts at
    ``t = 0`` in that case; see the module docstring).
    """
    y0 = mode.modal_initial_displacement
    lin, stuck = mode.linearized, mode.stuck
    amplitude = abs(y0)
    b_lin = min(mode.handover_amplitude, amplitude)
    sigma, omega_d = _rates(lin)
    sigma_stuck, _ = _rates(stuck)
    t_handover = _handover_time(amplitude, b_lin, sigma)
    if not np.isfinite(t_handover):
        return _history(y0, 0.0, lin.omega, lin.zeta, times)[0]
    extremum_times, extremum_values = _decay.linear_extrema(0.0, y0, sigma, omega_d, t_handover)
    if len(extremum_times):
        t_last = float(extremum_times[-1])
        start = np.sign(extremum_values[-1]) * b_lin * np.exp(-sigma_stuck * (t_last - t_handover))
        velocity = 0.0
    else:
        t_last = t_handover
        start, velocity = (float(value) for value in _history(y0, 0.0, lin.omega, lin.zeta, np.array(t_handover)))
    history = np.empty_like(times)
    slipping = times <= t_last
    history[slipping] = _history(y0, 0.0, lin.omega, lin.zeta, times[slipping])[0]
    history[~slipping] = _history(start, velocity, stuck.omega, stuck.zeta, times[~slipping] - t_last)[0]
    return history


def _check_times(times) -> np.ndarray:
    times = np.asarray(times, dtype=float)
    if times.ndim != 1 or not np.all(np.isfinite(times)) or np.any(times < 0.0):
        raise ValueError("`times` must be a 1-D array of finite, non-negative times")
    return times


def _check_modal(estimate: DecayEstimate) -> tuple:
    if not isinstance(estimate, DecayEstimate):
        raise TypeError(f"`estimate` must be a DecayEstimate, got {type(estimate).__name__}")
    if not estimate.modes or not all(isinstance(mode, LinearizedMode) for mode in estimate.modes):
        raise ValueError("`estimate` must come from the modal method (its `modes` hold LinearizedMode)")
    return estimate.modes


def modal_response(estimate: DecayEstimate, times) -> np.ndarray:
    """Predicted modal coordinates ``y_i(t)``.

    Each mode is a linear damped oscillator released from ``y_i0`` at rest
    with its averaged parameters (``omega``, ``zeta``) until the joints stick,
    then with its stuck parameters (``stuck.omega``, ``stuck.zeta``). The
    switch follows the convention of the predicted extrema, so the history
    passes through every one of them (it restarts at the last slipping
    extremum, with a small jump there).

    Parameters
    ----------
    estimate : DecayEstimate
        From :class:`AmplitudeAveraging` on a multi-DOF model.
    times : array_like, shape (n_times,)
        Times (time), >= 0.

    Returns
    -------
    ndarray, shape (n_modes, n_times)
        Modal coordinates (length * sqrt(mass)).
    """
    modes = _check_modal(estimate)
    times = _check_times(times)
    return np.array([_mode_history(mode, times) for mode in modes]).reshape(len(modes), times.size)


def reconstruct(estimate: DecayEstimate, times) -> np.ndarray:
    """Predicted physical displacements ``x(t) = sum_i u_i y_i(t)`` (paper, Eq. A3).

    Parameters
    ----------
    estimate : DecayEstimate
        From :class:`AmplitudeAveraging` on a multi-DOF model.
    times : array_like, shape (n_times,)
        Times (time), >= 0.

    Returns
    -------
    ndarray, shape (n_dof, n_times)
        Displacements (length). With all modes kept, ``x(0) = x0``.
    """
    modes = _check_modal(estimate)
    shapes = np.column_stack([mode.shape for mode in modes])
    return shapes @ modal_response(estimate, times)


