"""The stuck structure ringing about a frozen slider state: closed forms, certificate, slip search.

Once no joint slips, the structure is linear with the all-stuck stiffness
``K_s`` and oscillates about the offset the sliders fix::

    M x'' + C x' + K_s (x - x_off) = 0,      K_s x_off = sum_j k_j b_j y_j

In the stuck modes (``K_s u_k = omega_k^2 M u_k``, ``u_k^T M u_k = 1``) with
the modal damping ``c_k = u_k^T C u_k`` (off-diagonal modal damping
neglected, as in the paper's modal method), mode ``k`` about its offset is
``a_k(t) = e^(-sigma_k t) (A_k cos(omega_d,k t) + B_k sin(omega_d,k t))``
(or its over-damped form), so its extrema are in closed form
(:func:`mode_extrema`).

**Certificate.** Joint ``j``'s force is
``f_j(t) = f_j(x_off) + k_j sum_k phi_jk a_k(t)`` and
``|a_k(t)| <= e^(-sigma_k t) sqrt(A_k^2 + B_k^2)``, so no joint can reach its
slip force again after ``t`` if, for every ``j``::

    |f_j(x_off)| + k_j sum_k |phi_jk| e^(-sigma_k t) sqrt(A_k^2 + B_k^2) + k_j rho_j <= F_j

where ``rho_j`` bounds the stretch of the modes left out of a truncated
basis (Cauchy-Schwarz on their energy ``E_rest``:
``rho_j = sqrt(2 E_rest (b_j^T K_s^-1 b_j - sum_kept phi_jk^2 / omega_k^2))``).
This is the "no joint can reach its slip force again given the remaining
modal amplitudes" test; it is sharper than the energy certificate of
:class:`~jointdyn.simulate._phase.StuckEquilibrium` (which allows all the
energy to stretch one joint) and, through the decay factors, gives the time
from which it holds (:meth:`StuckModes.certified_after`).

**Slip search.** Before that time a joint may still reach its slip force
when modes add up (dynamic slip). :meth:`StuckModes.first_slip` samples the
joint forces of the closed form (16 samples per period of the fastest mode
that contributes) and refines each sampled minimum of the margin by a
parabola through its neighbours; a slip onset is missed only if a force
peak narrower than the sampling interval rises above the parabola's estimate.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from jointdyn.estimate import _decay
from jointdyn.estimate._oscillator import Phase

#: Samples per period of the fastest contributing mode in the slip search and DOF extrema search.
SAMPLES_PER_PERIOD = 16
#: Contributions to a joint's force below this fraction of its slip force go to the bound of the rest.
_NEGLIGIBLE = 1e-6


class Ringing:
    """Free stuck motion from a state: modal amplitudes about ``x_off`` at time ``t0``.

    Attributes
    ----------
    t0 : float
        Start time (time).
    offset : ndarray, shape (n_dof,)
        ``x_off`` (length).
    modal_offset : ndarray, shape (n_modes,)
        ``u_k^T M x_off``.
    a, adot : ndarray, shape (n_modes,)
        Modal displacement about the offset and modal velocity at ``t0``.
    rest_energy : float
        Energy of the motion outside the kept modes (energy).
    sliders : ndarray, shape (n_elements,)
    """

    def __init__(self, t0, offset, modal_offset, a, adot, rest_energy, sliders):
        self.t0 = float(t0)
        self.offset = offset
        self.modal_offset = modal_offset
        self.a = a
        self.adot = adot
        self.rest_energy = max(float(rest_energy), 0.0)
        self.sliders = sliders


class StuckModes:
    """The stuck structure's modes and what the swing map asks of them (see the module docstring).

    Parameters
    ----------
    structure : Structure
    elements : JointElements
    eigenvalues : ndarray, shape (n_modes,)
        ``omega_k^2`` (1/time^2), > 0.
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised stuck mode shapes.
    factor : tuple
        ``scipy.linalg.cho_factor`` of ``K_s``.
    """

    def __init__(self, structure, elements, eigenvalues, shapes, factor):
        self.structure = structure
        self.elements = elements
        self.eigenvalues = np.asarray(eigenvalues, dtype=float)
        self.shapes = np.asarray(shapes, dtype=float)
        self.factor = factor
        self.stiffness = structure.stuck_stiffness()
        self.mass_shapes = structure.mass @ self.shapes  # M U
        self.damping = np.maximum(np.einsum("ik,ij,jk->k", self.shapes, structure.damping, self.shapes), 0.0)
        self.sigma = 0.5 * self.damping
        self.omega_n = np.sqrt(self.eigenvalues)
        wsq = self.eigenvalues - self.sigma**2
        self.omega_d = np.sqrt(np.maximum(wsq, 0.0))
        self.underdamped = wsq > 0.0
        b = elements.connections
        self.participation = b @ self.shapes  # phi_jk
        self.flexibility = scipy.linalg.cho_solve(factor, b.T)  # G = K_s^-1 B^T
        self.joint_flexibility = np.einsum("ji,ij->j", b, self.flexibility)  # b_j^T K_s^-1 b_j
        kept = np.sum(self.participation**2 / self.eigenvalues[None, :], axis=1)
        self.rest_flexibility = np.maximum(self.joint_flexibility - kept, 0.0)

    # -- states --------------------------------------------------------------------
    def offset(self, sliders) -> np.ndarray:
        """``x_off = K_s^-1 sum_j k_j b_j y_j`` (length)."""
        return self.flexibility @ (self.elements.stiffness * sliders)

    def ringing(self, t0, displacement, velocity, sliders) -> Ringing:
        """The stuck motion from ``(x, v)`` at `t0` with `sliders` frozen."""
        x_off = self.offset(sliders)
        u = np.asarray(displacement, dtype=float) - x_off
        v = np.asarray(velocity, dtype=float)
        a = self.shapes.T @ (self.structure.mass @ u)
        adot = self.shapes.T @ (self.structure.mass @ v)
        total = 0.5 * float(u @ self.stiffness @ u) + 0.5 * float(v @ self.structure.mass @ v)
        kept = 0.5 * float(np.sum(self.eigenvalues * a**2 + adot**2))
        rest = total - kept if self.shapes.shape[1] < self.structure.n_dof else 0.0
        return Ringing(t0, x_off, self.mass_shapes.T @ x_off, a, adot, rest, np.array(sliders, dtype=float))

    def envelope(self, ring: Ringing) -> np.ndarray:
        """``sqrt(A_k^2 + B_k^2)``: each mode's amplitude bound at ``t0`` (modal coordinate)."""
        a, adot = ring.a, ring.adot
        out = np.sqrt(a**2 + adot**2 / self.eigenvalues)  # energy bound, any damping
        under = self.underdamped & (self.omega_d > 0.0)
        b = np.zeros_like(a)
        b[under] = (adot[under] + self.sigma[under] * a[under]) / self.omega_d[under]
        out[under] = np.sqrt(a[under] ** 2 + b[under] ** 2)
        return out

    # -- certificate -------------------------------------------------------------------
    def _bounds(self, ring: Ringing):
        """``(margin, per-mode force coefficients, rest bound)`` for the certificate."""
        elements = self.elements
        force_off = elements.stiffness * (elements.connections @ ring.offset - ring.sliders)
        margin = elements.slip_force - np.abs(force_off)
        coefficients = elements.stiffness[:, None] * np.abs(self.participation) * self.envelope(ring)[None, :]
        rest = elements.stiffness * np.sqrt(2.0 * ring.rest_energy * self.rest_flexibility)
        return margin, coefficients, rest

    def certified_after(self, ring: Ringing, t_limit: float) -> float | None:
        """Earliest ``t >= t0`` (time) from which no joint can slip again, or None if not by `t_limit`.

        The bound of the module docstring decreases with time; the first
        ``t`` where it holds is found by bisection (to 1e-6 of the span).
        """
        margin, coefficients, rest = self._bounds(ring)
        if np.any(margin < 0.0):
            return None

        def holds(t):
            decay = np.exp(-self.sigma * (t - ring.t0))
            return bool(np.all(coefficients @ decay + rest <= margin * (1.0 - 1e-12)))

        if holds(ring.t0):
            return ring.t0
        if t_limit <= ring.t0 or not holds(t_limit):
            return None
        lo, hi = ring.t0, t_limit
        while hi - lo > 1e-6 * (t_limit - ring.t0):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if holds(mid) else (mid, hi)
        return hi

    def first_slip(self, ring: Ringing, t_stop: float, allowance: float = 0.0, grace=None):
        """First time in ``(t0, t_stop]`` at which a joint may reach its slip force, or None (time).

        Sampled search of the closed form (see the module docstring); the
        contributions of the neglected and left-out modes are added to the
        force as a bound, so "may": a returned time is where the force plus
        that bound exceeds the slip force by more than `allowance` times
        it (a slip of more than ``allowance x_crit``; 0: any slip).
        ``grace = (elements, duration)`` leaves those elements out of the
        search until ``t0 + duration``.
        """
        if t_stop <= ring.t0:
            return None
        elements = self.elements
        margin, coefficients, rest = self._bounds(ring)
        small = coefficients < _NEGLIGIBLE * elements.slip_force[:, None]
        neglected = np.sum(np.where(small, coefficients, 0.0), axis=1)
        keep = np.flatnonzero(~np.all(small, axis=0))
        slack = rest + neglected
        force_off = elements.slip_force - margin  # |f_j(x_off)|
        signed_off = elements.stiffness * (elements.connections @ ring.offset - ring.sliders)
        if keep.size == 0:
            return None if np.all(force_off + slack <= (1.0 + allowance) * elements.slip_force) else ring.t0
        weights = elements.stiffness[:, None] * self.participation[:, keep]
        fastest = float(np.max(np.where(self.underdamped[keep], self.omega_d[keep], self.omega_n[keep])))
        step = 2.0 * math.pi / (SAMPLES_PER_PERIOD * fastest)
        span = t_stop - ring.t0
        count = int(math.ceil(span / step))
        block = 4096
        previous = None
        start = 1
        while start <= count:
            k = np.arange(start, min(start + block, count + 1))
            tau = np.minimum(k * step, span)
            a, _ = modal_history(self, keep, ring, tau)
            force = signed_off[:, None] + weights @ a
            gap = (1.0 + allowance) * elements.slip_force[:, None] - np.abs(force) - slack[:, None]
            if grace is not None:
                waived, duration = grace
                gap[np.ix_(waived, np.flatnonzero(tau <= duration))] = elements.slip_force[waived][:, None]
            if previous is not None:
                gap_full = np.column_stack([previous, gap])
                tau_full = np.concatenate([[tau[0] - step], tau])
            else:
                gap_full, tau_full = gap, tau
            hit = self._first_below(gap_full, tau_full, step)
            if hit is not None:
                return ring.t0 + hit
            previous = gap[:, -1]
            start += block
        return None

    @staticmethod
    def _first_below(gap, tau, step):
        """Earliest sample, or parabola vertex between samples, where a gap is <= 0 (local time)."""
        below = gap <= 0.0
        first = math.inf
        if np.any(below):
            first = float(np.min(tau[np.argmax(below, axis=1)[np.any(below, axis=1)]]))
        if gap.shape[1] >= 3:
            left, mid, right = gap[:, :-2], gap[:, 1:-1], gap[:, 2:]
            curvature = left - 2.0 * mid + right
            dip = (mid < left) & (mid <= right) & (curvature > 0.0)
            vertex = mid - (right - left) ** 2 / (8.0 * np.where(dip, curvature, 1.0))
            hit = dip & (vertex <= 0.0) & (mid > 0.0)
            if np.any(hit):
                rows, cols = np.nonzero(hit)
                times = tau[1:-1][cols]
                first = min(first, float(np.min(times)))
        return None if first == math.inf else first

    # -- extrema -------------------------------------------------------------------------
    def mode_extrema(self, k: int, ring: Ringing, t_end: float):
        """Extrema of mode `k`'s coordinate ``u_k^T M x`` in ``(t0, t_end]``: ``(times, values)``."""
        a0, v0 = float(ring.a[k]), float(ring.adot[k])
        offset = float(ring.modal_offset[k])
        if a0 == 0.0 and v0 == 0.0:
            return np.empty(0), np.empty(0)
        phase = Phase(1.0, float(self.damping[k]), float(self.eigenvalues[k]), 0.0, a0, v0)
        first = phase.turning_time()
        if not math.isfinite(first) or ring.t0 + first > t_end:
            return np.empty(0), np.empty(0)
        value = phase.state(first)[0]
        t_first = ring.t0 + first
        more_t, more_x = _decay.linear_extrema(t_first, value, float(self.sigma[k]), float(self.omega_d[k]), t_end)
        return np.concatenate([[t_first], more_t]), offset + np.concatenate([[value], more_x])

    def dof_extrema(self, dofs, ring: Ringing, t_end: float):
        """Extrema of the DOFs `dofs` in ``(t0, t_end]`` by sampling and refinement: list of ``(times, values)``.

        Modes whose contribution to a DOF is below 1e-9 of the largest are
        left out of that search.
        """
        out = []
        if t_end <= ring.t0:
            return [(np.empty(0), np.empty(0)) for _ in dofs]
        envelope = self.envelope(ring)
        for i in dofs:
            weight = self.shapes[i] * envelope
            top = float(np.max(np.abs(weight), initial=0.0))
            keep = np.flatnonzero(np.abs(weight) > 1e-9 * top) if top > 0 else np.zeros(0, dtype=int)
            if keep.size == 0:
                out.append((np.empty(0), np.empty(0)))
                continue
            out.append(_signal_extrema(self, keep, self.shapes[i, keep], float(ring.offset[i]), ring, t_end))
        return out


def modal_history(modes: StuckModes, keep, ring: Ringing, tau):
    """Modal displacements and velocities of modes `keep` at local times `tau`: arrays (n_keep, n_times)."""
    tau = np.asarray(tau, dtype=float)[None, :]
    a0 = ring.a[keep][:, None]
    v0 = ring.adot[keep][:, None]
    sigma = modes.sigma[keep][:, None]
    wsq = (modes.eigenvalues[keep] - modes.sigma[keep] ** 2)[:, None]
    q = modes.eigenvalues[keep][:, None] * a0 + sigma * v0
    w = np.sqrt(np.abs(wsq))
    safe = np.where(w > 0.0, w, 1.0)
    decay = np.exp(-sigma * tau)
    c = np.where(wsq > 0.0, decay * np.cos(w * tau), 0.0)
    s = np.where(wsq > 0.0, decay * np.sin(w * tau) / safe, 0.0)
    over = wsq < 0.0
    if np.any(over):
        up = np.exp(np.where(over, (w - sigma) * tau, 0.0))
        down = np.exp(np.where(over, -(w + sigma) * tau, 0.0))
        c = np.where(over, 0.5 * (up + down), c)
        s = np.where(over, 0.5 * (up - down) / safe, s)
    critical = wsq == 0.0
    if np.any(critical):
        c = np.where(critical, decay, c)
        s = np.where(critical, decay * tau, s)
    a = a0 * c + (v0 + sigma * a0) * s
    v = v0 * c - q * s
    return a, v


def _signal_extrema(modes, keep, weights, offset, ring, t_end):
    """Extrema of ``offset + sum_k weights_k a_k(t)`` over ``(t0, t_end]`` (sign changes of its rate, bisected)."""
    fastest = float(np.max(np.where(modes.underdamped[keep], modes.omega_d[keep], modes.omega_n[keep])))
    step = 2.0 * math.pi / (SAMPLES_PER_PERIOD * fastest)
    span = t_end - ring.t0
    count = int(math.ceil(span / step))
    tau = np.minimum(np.arange(0, count + 1) * step, span)
    _, v = modal_history(modes, keep, ring, tau)
    sign = np.sign(weights @ v)
    for k in range(1, sign.size):  # a sample exactly at zero keeps the sign before it
        if sign[k] == 0.0:
            sign[k] = sign[k - 1]
    if sign.size > 1 and sign[0] == 0.0:
        sign[0] = sign[np.flatnonzero(sign)[0]] if np.any(sign) else 0.0
    change = np.flatnonzero(sign[:-1] != sign[1:])
    if change.size == 0:
        return np.empty(0), np.empty(0)
    lo, hi = tau[change].copy(), tau[change + 1].copy()
    sign_lo = sign[change]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        _, v_mid = modal_history(modes, keep, ring, mid)
        same = np.sign(weights @ v_mid) == sign_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
        if np.all(hi - lo <= 4e-16 * (ring.t0 + hi)):
            break
    root = 0.5 * (lo + hi)
    a, _ = modal_history(modes, keep, ring, root)
    return ring.t0 + root, offset + weights @ a
