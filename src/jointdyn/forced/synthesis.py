"""The forced response synthesised from a backbone: single nonlinear mode theory (method ``"backbone"``).

Near the resonance of mode ``i`` the response is taken as that nonlinear
mode alone, at the modal amplitude ``a`` it has on its backbone
(:func:`jointdyn.backbone.backbone`, any route: frequency ``omega(a)``,
damping ratio ``zeta(a)``, shape ``phi(a)``), driven by the modal force
``f(a) = |phi(a)^T F|``. The first harmonic of the modal coordinate
balances as a linear oscillator with the amplitude's frequency and damping
(Szemplinska-Stupnicka; Krack, Computers & Structures 154, 2015, Eq. 26)::

    (omega(a)^2 - Omega^2 + 2 i zeta(a) omega(a) Omega) a e^(i alpha) = f(a)

so for each backbone amplitude the forcing frequencies follow in closed
form: with ``u = Omega^2``, ``(omega^2 - u)^2 + 4 zeta^2 omega^2 u = (f/a)^2``::

    Omega^2 = omega^2 (1 - 2 zeta^2) -+ sqrt((f/a)^2 - 4 zeta^2 omega^4 (1 - zeta^2))

two points (below and above the resonance) where the root is real. The
curve runs up the lower branch to the peak, where the root vanishes
(located on a refined backbone grid), and down the upper one; its points
are kept inside the requested range. The response of DOF ``d`` is
``a |phi_d(a)|`` (one harmonic, so ``max |x_d|`` is the same).

**Shape.** ``phi(a)`` is the backbone's first-harmonic amplitude of each
DOF over ``a`` with the sign of its extremum shape, normalised to
``phi^T M phi = 1`` (``a`` rescaled to keep ``a phi``): exact for the
real modes of the describing-function and quasi-static routes; for the
EPMC's complex modes it drops the phase between DOFs, a second-order effect
in the damping.

**Damping.** The formula treats the mode's damping as viscous at
``omega(a)``: ``2 zeta omega Omega``. For friction, which dissipates per
cycle independently of the rate, the exact single-mode balance would have
``2 zeta omega^2``; the two agree at the peak (``Omega = omega``), where
the synthesis is meant to be used, and differ by ``Omega / omega`` on the
flanks.

**Stability** from the slow flow of the complex amplitude ``A = a e^(-i psi)``
(first-order averaging, ``2 i Omega A' = (omega^2 - Omega^2 + 2 i zeta omega
Omega) A - f``). With ``P = omega^2 - Omega^2``, ``Q = 2 zeta omega Omega``
and primes for ``d/da``, its Jacobian is
``(1 / 2 Omega) [[-(Q + a Q'), -P], [P + a P', -Q]]``: stable if and only if
``2 Q + a Q' > 0`` and ``P (P + a P') + Q (Q + a Q') > 0`` (the second is
``d|f|^2/da > 0`` at fixed ``Omega``: it fails between folds). The growth
rate is the largest real part of its eigenvalues (1/time).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.backbone import _common
from jointdyn.forcing import HarmonicForce
from jointdyn.results.forced import ForcedResponse, ResponseCurve, TurningPoint
from jointdyn.structure import Structure

#: Backbone amplitudes between the two grid points that bracket the peak, for locating it.
PEAK_REFINEMENT = 41

#: Times the amplitude grid may be widened by a decade when the curve does not close inside it.
MAX_WIDENINGS = 4


@dataclass(frozen=True, kw_only=True)
class BackboneSynthesis:
    """Options of the synthesis from a backbone (``"backbone"``; module docstring).

    Parameters
    ----------
    route : str or backbone method object
        How the backbone is computed: ``"describing-function"`` (default),
        ``"epmc"``, ``"qsma"`` or a configured route of
        :data:`jointdyn.backbone.METHODS`.
    mode : int
        The mode whose resonance is synthesised, 1 = lowest stuck mode.
    n_amplitudes : int
        Backbone amplitudes of the grid, >= 10 (log-spaced; the peak is
        then located on a refined grid).
    stability : bool
        Mark each point by the slow flow's eigenvalues.
    """

    route: object = "describing-function"
    mode: int = 1
    n_amplitudes: int = 200
    stability: bool = True
    name = "backbone"

    def __post_init__(self):
        from jointdyn.backbone import METHODS

        object.__setattr__(self, "route", _validate.method("route", self.route, METHODS, "backbone"))
        if isinstance(self.mode, bool) or not isinstance(self.mode, (int, np.integer)) or self.mode < 1:
            raise ValueError(f"`mode` must be an integer >= 1 (1 = lowest), got {self.mode!r}")
        _validate.integer("n_amplitudes", self.n_amplitudes, 10)
        if not isinstance(self.stability, bool):
            raise TypeError(f"`stability` must be True or False, got {self.stability!r}")

    def compute(self, structure: Structure, forces: tuple, omega_range: tuple, harmonics=None) -> ForcedResponse:
        """The synthesised response to every load of `forces` (checked by :func:`jointdyn.forced.forced_response`)."""
        start_time = time.perf_counter()
        mode = _common.check_mode(structure, self.mode)
        route_harmonics = harmonics if self.route.name == "epmc" else None
        if harmonics is not None and self.route.name != "epmc" and not (harmonics == 1
                                                                          and self.route.name == "describing-function"):
            raise ValueError(f"`harmonics` applies to the backbone route 'epmc' only, not {self.route.name!r}")
        omega2, shape = _common.stuck_mode(structure, mode)
        lo, hi = omega_range
        curves, used, evaluated = [], None, 0
        for force in forces:
            load = force.vector(structure.dof_names)
            curve, backbone_result, count = self._curve(structure, mode, load, force, omega2, shape, lo, hi,
                                                        route_harmonics)
            used = backbone_result
            evaluated += count
            curves.append(curve)
        details = {"route": self.route.name, "mode": mode}
        return ForcedResponse(method=self.name, harmonics=used.harmonics, curves=tuple(curves),
                              dof_names=structure.dof_names, stability_method="slow-flow" if self.stability else None,
                              details=details, iterations=evaluated, wall_time_s=time.perf_counter() - start_time)

    def _backbone(self, structure, mode, amplitudes, harmonics):
        from jointdyn.backbone import backbone

        return backbone(structure, method=self.route, mode=mode, amplitudes=amplitudes, harmonics=harmonics)

    def _curve(self, structure, mode, load, force: HarmonicForce, omega2, shape, lo, hi, harmonics):
        start_time = time.perf_counter()
        omega0 = math.sqrt(omega2)
        f0 = abs(float(shape @ load))
        if f0 == 0.0:
            raise ValueError(f"the load does not excite mode {mode} (phi^T F = 0); choose another `mode` or load")
        zeta0 = max(float(shape @ structure.damping @ shape) / (2.0 * omega0), 1e-6)
        linear = [f0 / abs(omega2 - w**2 + 2j * zeta0 * omega0 * w) for w in (lo, hi)]
        low = 0.1 * min(linear)
        high = 4.0 * f0 / (2.0 * zeta0 * omega2)
        ceiling = _common.amplitude_ceiling(structure, shape)
        high = min(high, 0.5 * ceiling) if math.isfinite(ceiling) else high
        count = 0
        for _ in range(MAX_WIDENINGS + 1):
            grid = np.geomspace(low, high, self.n_amplitudes)
            result = self._backbone(structure, mode, grid, harmonics)
            count += len(result)
            table = _Table(result, structure.mass, load)
            if table.discriminant[-1] < 0.0 or high >= 0.5 * ceiling:
                break
            high *= 10.0
        else:
            raise RuntimeError(f"the synthesised response of mode {mode} has not reached its peak at modal amplitude "
                               f"{high:.3g}: the backbone's damping does not balance the load")
        if table.discriminant[-1] >= 0.0:
            raise ValueError(f"the synthesised peak of mode {mode} lies beyond the joints' known amplitude range")
        if table.discriminant[0] < 0.0:
            raise ValueError(f"mode {mode}: the load is too small for a resonance at the smallest backbone amplitude")
        top = int(np.flatnonzero(table.discriminant < 0.0)[0])  # first amplitude beyond the peak
        if np.any(table.discriminant[top:] >= 0.0):
            warnings.warn(f"backbone synthesis of mode {mode}: a second, detached branch (an isola) at larger "
                          f"amplitudes is left out", UserWarning, stacklevel=4)
        fine = np.geomspace(grid[top - 1], grid[top], PEAK_REFINEMENT)
        refined = self._backbone(structure, mode, fine, harmonics)
        count += len(refined)
        fine_table = _Table(refined, structure.mass, load)
        k = int(np.flatnonzero(fine_table.discriminant < 0.0)[0])
        peak = fine_table.interpolate_root(k - 1, k)
        rows = table.take(np.arange(top)).join(fine_table.take(np.arange(1, k))).join(peak)
        lower, upper = rows.frequencies()
        n = len(rows.amplitude)
        order = np.r_[np.arange(n), np.arange(n - 2, -1, -1)]  # up the lower branch, down the upper one
        omega = np.r_[lower, upper[-2::-1]]
        inside = (omega >= lo) & (omega <= hi)
        order, omega = order[inside], omega[inside]
        first = rows.physical[:, order]
        growth = stable = None
        if self.stability:
            growth = np.array([rows.growth_rate(i, w) for i, w in zip(order, omega)])
            stable = growth <= 0.0
        turning = _turning_points(omega, rows.amplitude[order])
        return (ResponseCurve(force=force.with_omega(None), omega=omega, first_harmonic=first, maximum=first,
                              stable=stable, growth_rate=growth, coefficients=None, turning_points=turning,
                              iterations=count, wall_time_s=time.perf_counter() - start_time), result, count)


class _Table:
    """A backbone's points in the synthesis' terms: normalised modal amplitude, frequency, damping, modal force."""

    def __init__(self, result, mass, load, arrays=None):
        if arrays is not None:
            (self.amplitude, self.omega, self.zeta, self.force, self.physical) = arrays
        else:
            a = result.amplitude
            signs = np.where(result.extremum_shape < 0.0, -1.0, 1.0)
            shapes = signs * result.first_harmonic / a  # (n_dof, n)
            norms = np.sqrt(np.einsum("di,de,ei->i", shapes, mass, shapes))
            self.amplitude = a * norms
            self.omega = np.array(result.omega)
            self.zeta = np.array(result.zeta)
            self.force = np.abs(load @ (shapes / norms))
            self.physical = np.abs(shapes) * a
        self.discriminant = (self.force / self.amplitude) ** 2 - 4.0 * self.zeta**2 * self.omega**4 * (
            1.0 - self.zeta**2)

    def _arrays(self):
        return (self.amplitude, self.omega, self.zeta, self.force, self.physical)

    def take(self, index) -> "_Table":
        return _Table(None, None, None, tuple(x[..., index] for x in self._arrays()))

    def join(self, other: "_Table") -> "_Table":
        return _Table(None, None, None, tuple(np.concatenate([x, y], axis=-1)
                                              for x, y in zip(self._arrays(), other._arrays())))

    def interpolate_root(self, i: int, j: int) -> "_Table":
        """The peak between rows `i` (discriminant >= 0) and `j` (< 0).

        Where ``ln(f/a) = ln(2 zeta omega^2 sqrt(1 - zeta^2))``, both sides
        interpolated linearly in ``ln a`` (exact for a linear mode); the
        other quantities linearly at that fraction.
        """
        def gap(k):
            z = self.zeta[k]
            return math.log(self.force[k] / self.amplitude[k]) - math.log(
                2.0 * z * self.omega[k] ** 2 * math.sqrt(1.0 - z * z))

        g0, g1 = gap(i), gap(j)
        t = g0 / (g0 - g1) if g0 != g1 else 0.5
        arrays = [x[..., [i]] + t * (x[..., [j]] - x[..., [i]]) for x in self._arrays()]
        arrays[0] = self.amplitude[[i]] * (self.amplitude[j] / self.amplitude[i]) ** t
        arrays[3] = arrays[0] * 2.0 * arrays[2] * arrays[1] ** 2 * np.sqrt(1.0 - arrays[2] ** 2)  # on the peak
        arrays[4] = self.physical[:, [i]] * (arrays[0] / self.amplitude[i])
        table = _Table(None, None, None, tuple(arrays))
        table.discriminant = np.zeros(1)  # the peak, by construction
        return table

    def frequencies(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Omega_-, Omega_+)`` per row (rad/s); both ``omega sqrt(1 - 2 zeta^2)`` at the peak."""
        root = np.sqrt(np.maximum(self.discriminant, 0.0))
        centre = self.omega**2 * (1.0 - 2.0 * self.zeta**2)
        lower = np.sqrt(np.maximum(centre - root, 0.0))
        upper = np.sqrt(centre + root)
        return lower, upper

    def growth_rate(self, i: int, omega: float) -> float:
        """The slow flow's largest eigenvalue real part at row `i` and forcing frequency `omega` (module docstring)."""
        if not hasattr(self, "_slopes"):
            a = self.amplitude
            self._slopes = (np.gradient(self.omega**2, a), np.gradient(self.zeta * self.omega, a))
        a = self.amplitude[i]
        p = self.omega[i] ** 2 - omega**2
        q = 2.0 * self.zeta[i] * self.omega[i] * omega
        dp, dq = self._slopes[0][i], 2.0 * omega * self._slopes[1][i]
        matrix = np.array([[-(q + a * dq), -p], [p + a * dp, -q]]) / (2.0 * omega)
        return float(np.max(np.linalg.eigvals(matrix).real))


def _turning_points(omega: np.ndarray, amplitude: np.ndarray) -> tuple:
    """Folds of the curve: where ``Omega`` along it changes direction.

    The junction of the two branches at the peak is never one (there
    ``Omega_-`` rises and ``Omega_+`` falls with ``a`` like a square root),
    so an extremum of ``Omega`` at the peak point is a fold of the upper
    branch between it and the next point. The fold's frequency is the
    vertex of the parabola through the extreme point and its neighbours, in
    the modal amplitude, where they are distinct; its index is that of the
    point before it along the curve.
    """
    out = []
    steps = np.diff(omega)
    for i in range(1, steps.size):
        if steps[i - 1] * steps[i] >= 0.0:
            continue
        a, w = amplitude[i - 1:i + 2] - amplitude[i], omega[i - 1:i + 2]
        value, index = float(w[1]), i
        if np.ptp(a) > 0.0 and len(set(a.tolist())) == 3:
            curvature, slope, intercept = np.polyfit(a, w, 2)
            vertex = -slope / (2.0 * curvature) if curvature != 0.0 else 0.0
            if min(a) <= vertex <= max(a):
                value = float(np.polyval([curvature, slope, intercept], vertex))
                index = i - 1 if (vertex - a[0]) * (vertex - a[1]) <= 0.0 else i
        out.append(TurningPoint(omega=value, index=index))
    return tuple(out)
