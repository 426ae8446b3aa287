"""Decay measures on closed-form linear responses."""

import numpy as np
import pytest

from jointdyn import decay
from jointdyn.results import Extrema


def linear(sigma, omega_d, x0, n):
    k = np.arange(1, n + 1)
    t = k * np.pi / omega_d
    return Extrema(t, x0 * (-1.0) ** k * np.exp(-sigma * t))


def test_half_swings_of_an_offset_oscillation_ignore_the_offset():
    ext = linear(0.05, 1.3, 2.0, 20)
    shifted = Extrema(ext.times, ext.values + 0.7)
    _, a = decay.half_swings(ext, 2.0)
    _, b = decay.half_swings(shifted, 2.7)
    np.testing.assert_allclose(a, b, rtol=1e-14)


def test_decay_rate_recovers_a_linear_oscillator():
    sigma, omega_d = 0.04, 0.9
    ext = linear(sigma, omega_d, 5.0, 200)
    rate, omega = decay.decay_rate(ext, 5.0, 5.0, 1.0)
    # half-swing amplitudes carry a cosh(sigma pi / (2 omega_d)) factor: second order in sigma/omega
    assert rate == pytest.approx(sigma, rel=2e-3)
    assert omega == pytest.approx(omega_d, rel=1e-12)


def test_decay_rate_refuses_a_response_that_does_not_decay_enough():
    ext = linear(0.001, 1.0, 5.0, 10)
    with pytest.raises(ValueError, match="t_end"):
        decay.decay_rate(ext, 5.0, 5.0, 1.0)
