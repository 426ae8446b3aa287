"""One linear phase of a single-DOF system in closed form: the building block of the swing map.

Between stick/slip switches a single-DOF structure with Jenkins joints (or a
mode pushed along a fixed load pattern, :mod:`jointdyn.estimate._pushover`)
obeys, with constant coefficients::

    m x'' + c x' + K x = f,      x(0) = x0,  x'(0) = v0

``K >= 0`` is the stiffness of the elements that are stuck (plus the linear
spring) and ``f`` the force of the stuck sliders and of the slipping
elements. With ``sigma = c / (2 m)``, ``omega_0^2 = K / m`` and
``omega^2 = omega_0^2 - sigma^2`` (either sign) the solution about the
equilibrium ``x_p = f / K`` is, for ``K > 0``::

    x - x_p = e^(-sigma t) [u0 C(t) + (v0 + sigma u0) S(t)],    u0 = x0 - x_p
    x'      = e^(-sigma t) [v0 C(t) - (omega_0^2 u0 + sigma v0) S(t)]

with ``C = cos(omega t)``, ``S = sin(omega t) / omega`` (under-damped),
``cosh`` and ``sinh`` of ``sqrt(-omega^2) t`` (over-damped) and ``C = 1``,
``S = t`` at critical damping: one pair of entire functions of
``omega^2 t^2``, evaluated by their series near zero so that no regime
switch loses accuracy. For ``K = 0`` (every element slipping and no linear
spring) ``x' = v0 e^(-2 sigma t) + (f / m) (1 - e^(-2 sigma t)) / (2 sigma)``.

The velocity's first zero (the turning point) is in closed form:
``tan(omega t) / omega = v0 / Q`` with ``Q = omega_0^2 u0 + sigma v0``
(``tanh``, or ``t`` itself, in the other regimes). The time at which ``x``
reaches a given value (a slip onset) is the root of a monotone function on
``[0, t_turn]``, found by a safeguarded Newton iteration started from the
undamped solution. The viscous loss ``c integral v^2 dt`` is in closed form
(sums of exponentials).
"""

from __future__ import annotations

import cmath
import math

_EPS = 2.220446049250313e-16
#: |omega^2 t^2| below which C and S are summed as series
_SERIES_LIMIT = 0.25
_SERIES_TERMS = 12
#: relative |omega^2| / omega_0^2 below which the viscous integral uses quadrature (near-critical damping)
_CRITICAL_BAND = 1e-6
_GAUSS_NODES = None


def _gauss():
    global _GAUSS_NODES
    if _GAUSS_NODES is None:
        import numpy as np

        nodes, weights = np.polynomial.legendre.leggauss(24)
        _GAUSS_NODES = (nodes.tolist(), weights.tolist())
    return _GAUSS_NODES


class Phase:
    """``m x'' + c x' + K x = f`` from ``(x0, v0)`` at local time 0 (see the module docstring).

    Parameters
    ----------
    mass : float
        (mass), > 0.
    damping : float
        (force*time/length), >= 0.
    stiffness : float
        (force/length), >= 0; values at or below ``zero_stiffness`` count as 0.
    force : float
        Constant force (force).
    x0, v0 : float
        Initial displacement (length) and velocity (length/time).
    zero_stiffness : float
        Stiffness below which the phase is treated as ``K = 0`` (force/length).
    """

    __slots__ = ("m", "c", "k", "f", "x0", "v0", "sigma", "w0sq", "wsq", "xp", "u0", "q", "a", "free")

    def __init__(self, mass, damping, stiffness, force, x0, v0, zero_stiffness=0.0):
        self.m = mass
        self.c = damping
        self.f = force
        self.x0 = x0
        self.v0 = v0
        self.sigma = 0.5 * damping / mass
        self.free = stiffness <= zero_stiffness
        if self.free:
            self.k = 0.0
            self.a = force / mass
            self.w0sq = 0.0
            self.wsq = -self.sigma * self.sigma
            self.xp = math.nan
            self.u0 = math.nan
            self.q = 0.0
        else:
            self.k = stiffness
            self.a = 0.0
            self.w0sq = stiffness / mass
            self.wsq = self.w0sq - self.sigma * self.sigma
            self.xp = force / stiffness
            self.u0 = x0 - self.xp
            self.q = self.w0sq * self.u0 + self.sigma * v0

    # -- the closed form --------------------------------------------------------
    def _cs(self, t):
        """``(e^(-sigma t) C(t), e^(-sigma t) S(t))``."""
        wsq = self.wsq
        z = wsq * t * t
        decay = math.exp(-self.sigma * t)
        if abs(z) < _SERIES_LIMIT:
            c_sum, s_sum, term_c, term_s = 1.0, 1.0, 1.0, 1.0
            for n in range(1, _SERIES_TERMS):
                term_c *= -z / ((2 * n - 1) * (2 * n))
                term_s *= -z / ((2 * n) * (2 * n + 1))
                c_sum += term_c
                s_sum += term_s
            return decay * c_sum, decay * s_sum * t
        if wsq > 0.0:
            w = math.sqrt(wsq)
            return decay * math.cos(w * t), decay * math.sin(w * t) / w
        g = math.sqrt(-wsq)
        up = math.exp((g - self.sigma) * t)
        down = math.exp(-(g + self.sigma) * t)
        return 0.5 * (up + down), 0.5 * (up - down) / g

    def state(self, t):
        """``(x, v)`` at local time `t` (length, length/time)."""
        if self.free:
            return self._free_state(t)
        c, s = self._cs(t)
        u = self.u0 * c + (self.v0 + self.sigma * self.u0) * s
        return self.xp + u, self.v0 * c - self.q * s

    def _free_state(self, t):
        two_sigma = 2.0 * self.sigma
        a, v0 = self.a, self.v0
        if two_sigma * t < 1e-3:  # series of (1 - e^-s)/s and (s - 1 + e^-s)/s^2, s = 2 sigma t
            s = two_sigma * t
            s1 = t * (1.0 - s / 2.0 + s * s / 6.0 - s**3 / 24.0 + s**4 / 120.0)
            phi = t * t * (0.5 - s / 6.0 + s * s / 24.0 - s**3 / 120.0 + s**4 / 720.0)
        else:
            s1 = -math.expm1(-two_sigma * t) / two_sigma
            phi = (t - s1) / two_sigma
        return self.x0 + v0 * s1 + a * phi, v0 * math.exp(-two_sigma * t) + a * s1

    # -- events -----------------------------------------------------------------
    def turning_time(self):
        """First ``t > 0`` at which the velocity changes sign (time); inf if it never does.

        At rest at the equilibrium (no motion at all) also inf.
        """
        v0 = self.v0
        if self.free:
            a = self.a
            if a == 0.0 or v0 == 0.0 or (a > 0.0) == (v0 > 0.0):
                return math.inf if v0 != 0.0 or a == 0.0 else 0.0
            if self.sigma == 0.0:
                return -v0 / a
            return math.log1p(-2.0 * self.sigma * v0 / a) / (2.0 * self.sigma)
        q = self.q
        wsq = self.wsq
        if v0 == 0.0:
            if q == 0.0 or wsq <= 0.0:
                return math.inf
            return math.pi / math.sqrt(wsq)
        if q == 0.0:
            return 0.5 * math.pi / math.sqrt(wsq) if wsq > 0.0 else math.inf
        ratio = v0 / q  # = S(t) / C(t) at the turning point
        if wsq > 0.0:
            w = math.sqrt(wsq)
            angle = math.atan(w * ratio)
            if angle <= 0.0:
                angle += math.pi
            return angle / w
        if ratio <= 0.0:
            return math.inf
        if wsq == 0.0:
            return ratio
        g = math.sqrt(-wsq)
        if g * ratio >= 1.0:
            return math.inf
        return math.atanh(g * ratio) / g

    def crossing_time(self, target, t_max):
        """Local time in ``(0, t_max]`` at which ``x`` reaches `target` (time).

        The caller guarantees that ``x`` is monotone on ``[0, t_max]`` and
        passes `target` there (``t_max`` may be inf for a motion creeping
        towards an equilibrium beyond `target`).
        """
        x0 = self.x0
        direction = 1.0 if target > x0 else -1.0
        lo, hi = 0.0, t_max
        if not math.isfinite(hi):
            hi = self._upper_bracket(target, direction)
        guess = self._undamped_guess(target, hi)
        t = min(max(guess, lo), hi)
        tol = 4.0 * _EPS * hi + 1e-300
        for _ in range(100):
            x, v = self.state(t)
            g = direction * (x - target)
            if g == 0.0:
                return t
            if g < 0.0:
                lo = t
            else:
                hi = t
            dv = direction * v
            newton = t - g / dv if dv > 0.0 else math.nan
            if lo < newton < hi:
                step = abs(newton - t)
                t = newton
                if step <= tol:
                    return t
            else:
                t = 0.5 * (lo + hi)
            if hi - lo <= tol:
                return 0.5 * (lo + hi)
        raise RuntimeError(f"swing map: no convergence locating x = {target:.17g} in a linear phase")

    def _upper_bracket(self, target, direction):
        t = 1.0 / math.sqrt(max(self.w0sq, self.sigma * self.sigma, 1e-300)) if not self.free else 1.0
        for _ in range(2000):
            x, _ = self.state(t)
            if direction * (x - target) >= 0.0:
                return t
            t *= 2.0
        raise RuntimeError("swing map: a creeping phase does not reach its slip onset")

    def _undamped_guess(self, target, t_max):
        """Crossing time of the same phase without damping, as Newton's start (time)."""
        if self.free or self.w0sq <= 0.0:
            return 0.5 * t_max
        w = math.sqrt(self.w0sq)
        u0, v0 = self.u0, self.v0
        amplitude = math.hypot(u0, v0 / w)
        if amplitude == 0.0:
            return 0.5 * t_max
        theta0 = math.atan2(-v0 / w, u0)  # u = R cos(w t + theta0)
        # u is monotone on the arc from theta0 to the next multiple of pi
        n = math.floor(theta0 / math.pi) + 1
        ratio = max(-1.0, min(1.0, (target - self.xp) / amplitude))
        if n % 2:  # cos decreasing on [(n - 1) pi, n pi]
            theta = (n - 1) * math.pi + math.acos(ratio)
        else:  # cos increasing on [(n - 1) pi, n pi]
            theta = n * math.pi - math.acos(ratio)
        return max(0.0, (theta - theta0) / w)

    # -- energy -------------------------------------------------------------------
    def viscous_loss(self, tau):
        """``c integral_0^tau x'^2 dt`` (energy), closed form."""
        c = self.c
        if c == 0.0 or tau <= 0.0:
            return 0.0
        if self.free:
            # v = A + B e^(-2 sigma t), A = a / (2 sigma), B = v0 - A
            s2 = 2.0 * self.sigma
            a_inf = self.a / s2
            b = self.v0 - a_inf
            e1 = -math.expm1(-s2 * tau) / s2
            e2 = -math.expm1(-2.0 * s2 * tau) / (2.0 * s2)
            return c * (a_inf * a_inf * tau + 2.0 * a_inf * b * e1 + b * b * e2)
        wsq = self.wsq
        if abs(wsq) <= _CRITICAL_BAND * self.w0sq or abs(wsq) * tau * tau < _SERIES_LIMIT:
            nodes, weights = _gauss()
            half = 0.5 * tau
            total = 0.0
            for node, weight in zip(nodes, weights):
                _, v = self.state(half * (node + 1.0))
                total += weight * v * v
            return c * half * total
        sigma = self.sigma
        if wsq > 0.0:
            w = math.sqrt(wsq)
            alpha = complex(self.v0, self.q / w)  # v = Re(alpha e^(lambda t)), lambda = -sigma + i w
            lam2 = complex(-2.0 * sigma, 2.0 * w)
            mean = 0.5 * abs(alpha) ** 2 * _phi_real(-2.0 * sigma, tau)
            oscillating = 0.5 * (alpha * alpha * (cmath.exp(lam2 * tau) - 1.0) / lam2).real
            return c * (mean + oscillating)
        g = math.sqrt(-wsq)
        up = 0.5 * (self.v0 - self.q / g)  # v = up e^((g - sigma) t) + down e^(-(g + sigma) t)
        down = 0.5 * (self.v0 + self.q / g)
        r1, r2 = g - sigma, -g - sigma
        return c * (up * up * _phi_real(2.0 * r1, tau) + 2.0 * up * down * _phi_real(r1 + r2, tau)
                    + down * down * _phi_real(2.0 * r2, tau))


def _phi_real(rate, tau):
    """``(e^(rate tau) - 1) / rate``, ``tau`` for ``rate = 0``."""
    if rate == 0.0:
        return tau
    return math.expm1(rate * tau) / rate
