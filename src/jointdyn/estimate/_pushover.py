"""Quasi-static half-swings of one mode of a multi-DOF structure: the swing map's pushover.

A half-swing of mode ``u`` (a stuck mode, mass-normalised, ``K_s u = omega^2 M u``)
is taken as the quasi-static path of the structure under the inertial load
pattern of that mode, ``lambda M u``, with every Jenkins element following its
elastic-plastic law (return mapping at every joint)::

    K x + sum_j b_j f_j(x) = lambda M u + r_perp,      q = u^T M x

``r_perp`` (``u^T r_perp = 0``) is the part of the internal force that the
pattern does not carry: it is fixed at the release and held, so the other
modes' static content stays as released. With the stick/slip pattern fixed
the path is linear, so it is piecewise linear in ``q`` with tangent
``dx/dq = g_P`` and slope ``d lambda / d q = kappa_P``::

    K_P g_P = kappa_P M u,    u^T M g_P = 1,    K_P = K_s - sum_(slipping j) k_j b_j b_j^T

The segments end where a stuck joint's force reaches its slip force (it
slips from there) or a slipping joint's stretch rate turns against its force
(it sticks); the pattern at a switch is iterated until no slipping joint
unloads, as in the truss builder's push. The mode's coordinate then obeys
the single-DOF law of the path, ``q'' + c_u q' + lambda(q) = 0`` with
``c_u = u^T C u`` and unit modal mass: in each segment a linear phase
(:class:`~jointdyn.estimate._oscillator.Phase`) that ends at the next
switch or where ``q'`` vanishes (the turning point). For ``c = 0`` the turning
point is the work-energy balance ``integral lambda dq = 0`` along the path
(strain energy plus friction work), for ``c > 0`` the phases carry the
viscous loss; for a single DOF the path is the exact one and the map is the
single-DOF map (:mod:`jointdyn.estimate._sdf_map`).

Everything is computed in joint space: with ``G = K_s^-1 B^T``,
``W = B G`` and ``w = u / omega^2`` (``= K_s^-1 M u``), the slipping set ``S``
gives ``g = kappa w + G_S z`` with the bordered system::

    [ Kd_S^-1 - W_SS   -B_S w ] [ z     ]   [ 0 ]
    [ (B_S w)^T         1/omega^2 ] [ kappa ] = [ 1 ]

(``Kd_S^-1 - W_SS`` is positive semi-definite, singular for a mechanism, then
``kappa = 0``), so a segment costs a solve of the size of the slipping set
and the stretch rates ``B g = kappa B w + W_(:,S) z``. The displacement is
accumulated as ``x = x_start + w alpha + G beta`` and formed only when asked.
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn.estimate._oscillator import Phase

#: Relative tolerance within which joints reaching their slip force at once slip together.
_TIE = 1e-9


class HalfSwing(tuple):
    """``(duration, slipped_joints, friction, viscous)`` of one pushover half-swing."""

    __slots__ = ()


class ModePushover:
    """The half-swing map of one mode (see the module docstring).

    Parameters
    ----------
    structure : Structure
    elements : JointElements
        The structure's Jenkins elements.
    shape : ndarray, shape (n_dof,)
        Mass-normalised stuck mode shape ``u``.
    omega_squared : float
        Its eigenvalue ``omega^2`` (1/time^2), > 0.
    flexibility : ndarray, shape (n_dof, n_elements)
        ``G = K_s^-1 B^T``.
    participation, eigenvalues : ndarray or None
        ``phi_jk = b_j @ u_k`` (n_elements, n_modes) and ``omega_k^2`` of the
        stuck modes in which the residual vibration is tracked; None: none.
    index : int or None
        This mode's column in `participation` (it gets no kick).
    energy_correction : bool
        Take the kinetic energy of each kick from this mode's coordinate.

    Notes
    -----
    **Residual vibration.** The structure's velocity is continuous, but the
    path's tangent jumps from ``g_P`` to ``g_P'`` at a switch; ``q' = u^T M x'``
    is continuous (both tangents have ``u^T M g = 1``) and the remainder
    ``(g_P - g_P') q'`` rings in the other modes: in those faster than this
    one, which follow the quasi-static path between switches (a slower mode
    cannot follow it within a half-swing and is given no kick). Their
    stuck-modal velocities are, with ``U^T M K_s^-1 = Lambda^-1 U^T``::

        delta a_k' = q' sum_(j) phi_jk (z_P,j - z_P',j) / omega_k^2

    :meth:`half_swing` returns these kicks; with `energy_correction` their
    kinetic energy ``sum_k delta a_k'^2 / 2`` is taken from the mapped mode
    (``q'^2`` reduced by it), so the map does not count it twice.
    """

    def __init__(self, structure, elements, shape, omega_squared, flexibility, participation=None, eigenvalues=None,
                 index=None, energy_correction=True):
        self.structure = structure
        self.b = elements.connections
        self.kd = elements.stiffness
        self.slip = elements.slip_force
        self.owner = elements.joint
        self.n = elements.n_elements
        self.u = np.asarray(shape, dtype=float)
        self.omega_squared = float(omega_squared)
        self.g = flexibility
        self.w_matrix = self.b @ flexibility
        self.bw = (self.b @ self.u) / self.omega_squared
        self.damping = max(float(self.u @ structure.damping @ self.u), 0.0)
        self.mass_u = structure.mass @ self.u
        self.zero = 1e-13 * self.omega_squared
        self._segments = {}
        # residual vibration of the other stuck modes launched at the switches (see `half_swing`)
        self.kick_matrix = None
        if participation is not None:
            self.kick_matrix = participation / np.asarray(eigenvalues, dtype=float)[None, :]  # Phi Lambda^-1
            self.kick_matrix = np.array(self.kick_matrix)
            # only modes faster than this one ring after a switch; slower ones cannot follow the quasi-static
            # redistribution within a half-swing and get no kick
            self.kick_matrix[:, np.asarray(eigenvalues, dtype=float) <= self.omega_squared] = 0.0
            if index is not None:
                self.kick_matrix[:, index] = 0.0
        self.energy_correction = energy_correction

    # -- state ------------------------------------------------------------------
    def start(self, displacement, sliders):
        """Turning-point state at rest at `displacement` with `sliders`: a dict (joint space)."""
        x = np.asarray(displacement, dtype=float)
        e = self.b @ x
        f = self.kd * (e - sliders)
        r = self.structure.stiffness @ x + self.b.T @ f
        return {"x0": x, "alpha": 0.0, "beta": np.zeros(self.n), "e": e, "f": f, "y": np.array(sliders, dtype=float),
                "q": float(self.mass_u @ x), "lam": float(self.u @ r)}

    def displacement(self, state):
        """``x`` of a state (length)."""
        return state["x0"] + self.u * (state["alpha"] / self.omega_squared) + self.g @ state["beta"]

    # -- one segment of the path ---------------------------------------------------
    def _segment(self, slipping):
        """``(S, z, kappa, stretch rates dB x / dq)`` of the slipping set `slipping` (bool array)."""
        key = slipping.tobytes()
        hit = self._segments.get(key)
        if hit is not None:
            return hit
        s = np.flatnonzero(slipping)
        if s.size == 0:
            out = (s, np.zeros(0), self.omega_squared, self.bw * self.omega_squared)
        else:
            b_s = self.bw[s]
            m = s.size
            bordered = np.empty((m + 1, m + 1))
            bordered[:m, :m] = np.diag(1.0 / self.kd[s]) - self.w_matrix[np.ix_(s, s)]
            bordered[:m, m] = -b_s
            bordered[m, :m] = b_s
            bordered[m, m] = 1.0 / self.omega_squared
            rhs = np.zeros(m + 1)
            rhs[m] = 1.0
            try:
                solution = np.linalg.solve(bordered, rhs)
            except np.linalg.LinAlgError:
                solution = np.linalg.lstsq(bordered, rhs, rcond=None)[0]
            z, kappa = solution[:m], max(float(solution[m]), 0.0)
            out = (s, z, kappa, kappa * self.bw + self.w_matrix[:, s] @ z)
        if len(self._segments) < 4096:
            self._segments[key] = out
        return out

    # -- a half-swing ----------------------------------------------------------------
    def half_swing(self, state):
        """Advance `state` (a turning point) to the next turning point, in place.

        Returns a :class:`HalfSwing`, or None if the state is an equilibrium of
        the pattern (``lambda = 0``: no motion). ``duration`` is inf if the
        motion creeps to an equilibrium without turning (over-damped mode).
        The residual-vibration kicks of the half-swing are left in
        ``self.kicks``: a list of ``(local time, modal velocity kicks)``.
        """
        lam = state["lam"]
        if lam == 0.0:
            return None
        d = -1.0 if lam > 0.0 else 1.0
        n = self.n
        kd, slip = self.kd, self.slip
        e, f, y = state["e"], state["f"], state["y"]
        q = state["q"]
        slipping = np.zeros(n, dtype=bool)
        direction = np.zeros(n)
        slipped = np.zeros(n, dtype=bool)
        velocity = 0.0
        duration = 0.0
        friction = 0.0
        viscous = 0.0
        kicks = []
        previous = None
        for _ in range(4 * n + 4):
            for _ in range(n + 1):  # stick the slipping joints whose stretch turns back
                s, z, kappa, rate = self._segment(slipping)
                unloading = slipping & (direction * rate * d <= 0.0)
                if not unloading.any():
                    break
                idx = np.flatnonzero(unloading)
                y[idx] = e[idx] - f[idx] / kd[idx]
                slipping[idx] = False
            else:
                raise RuntimeError("swing map: no consistent set of slipping joints on a pushover path")
            if previous is not None and self.kick_matrix is not None and velocity != 0.0:
                change = np.zeros(n)
                change[previous[0]] += previous[1]
                change[s] -= z
                kick = velocity * (change @ self.kick_matrix)
                kicks.append((duration, kick))
                if self.energy_correction:
                    left = velocity * velocity - float(kick @ kick)
                    velocity = math.copysign(math.sqrt(left), velocity) if left > 0.0 else 0.0
            previous = (s, z)
            phase = Phase(1.0, self.damping, kappa, kappa * q - lam, q, velocity, self.zero)
            t_turn = phase.turning_time()
            if math.isfinite(t_turn):
                q_turn = phase.state(t_turn)[0]
            elif phase.free:
                q_turn = math.inf * d
            else:
                q_turn = phase.xp
            force_rate = np.where(slipping, 0.0, kd * rate) * d  # per unit |dq|
            with np.errstate(divide="ignore", invalid="ignore"):
                sign = np.where(force_rate > 0.0, 1.0, -1.0)
                distance = np.where(~slipping & (force_rate != 0.0), (sign * slip - f) / force_rate, np.inf)
            distance = np.maximum(distance, 0.0)
            to_slip = float(np.min(distance, initial=math.inf))
            to_turn = d * (q_turn - q)
            if to_slip < to_turn:
                if to_slip > 0.0:
                    tau = phase.crossing_time(q + d * to_slip, t_turn)
                    velocity = phase.state(tau)[1]
                    viscous += phase.viscous_loss(tau)
                    duration += tau
                dq = d * to_slip
                ending = False
            else:
                if not math.isfinite(q_turn):
                    raise RuntimeError("swing map: the pushover path is a mechanism that no joint stops")
                if math.isfinite(t_turn):
                    viscous += phase.viscous_loss(t_turn)
                duration += t_turn
                dq = q_turn - q
                ending = True
            # advance the joint-space state along the segment
            de = rate * dq
            friction += float(np.sum(slip[s] * np.abs(de[s])))
            e += de
            f += np.where(slipping, 0.0, kd * de)
            state["alpha"] += kappa * dq
            if s.size:
                state["beta"][s] += z * dq
            lam = lam + kappa * dq
            q = q + dq
            if ending:
                break
            starting = ~slipping & (distance <= to_slip + _TIE * max(to_slip, 1e-300) + 1e-300) & np.isfinite(distance)
            idx = np.flatnonzero(starting)
            direction[idx] = sign[idx]
            f[idx] = sign[idx] * slip[idx]
            slipping[idx] = True
            slipped[idx] = True
        else:
            raise RuntimeError("swing map: too many stick/slip switches in one half-swing")
        idx = np.flatnonzero(slipping)
        y[idx] = e[idx] - f[idx] / kd[idx]
        state["q"] = q
        state["lam"] = lam
        joints = np.unique(self.owner[slipped]).size
        self.kicks = kicks
        return HalfSwing((duration, joints, friction, viscous))
