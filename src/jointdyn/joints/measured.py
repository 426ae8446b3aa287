"""A joint known from hysteresis loops measured at several amplitudes.

The paper's route for joints without a closed form (NOTES.md §4): the
Fourier coefficients ``F_c(B)``, ``F_s(B)`` of each measured loop are found by
quadrature (:func:`jointdyn.joints.describing.loop_fourier_coefficients`) and
interpolated in amplitude, which is all the Half-Cycle and Amplitude
Averaging estimators need. A measured joint has no force law, so it cannot be
integrated in time.

The loop files (:mod:`jointdyn.joints.loops_csv`) are re-exported here:
``read_loops_csv`` gives what :meth:`MeasuredJoint.from_loops` takes.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import PchipInterpolator

from jointdyn import _validate
from jointdyn.joints import describing
from jointdyn.joints.base import Joint
from jointdyn.joints.loops_csv import read_loops_csv, write_loops_csv

__all__ = ["DISSIPATION_TOLERANCE", "MeasuredJoint", "jenkins_loops", "read_loops_csv", "write_loops_csv"]

#: A loop whose dissipated energy is below this fraction of its bounding-box
#: area ``(max x - min x) (max f - min f)`` counts as dissipating nothing.
DISSIPATION_TOLERANCE = 1e-6

# Loops whose amplitudes differ by less than this (relative) are duplicates.
_DUPLICATE_TOLERANCE = 1e-9

# Round-off slack on the upper end of the measured range (relative).
_RANGE_SLACK = 1e-12


@dataclass(frozen=True, eq=False)
class MeasuredJoint(Joint):
    """Joint described by a table of Fourier coefficients against amplitude.

    Usually built with :meth:`from_loops`. The table is of the joint as
    measured (``load_scale = 1``); :meth:`with_slip_force` scales it.

    Parameters
    ----------
    name : str
        Identifier used in model files, results and messages.
    amplitudes : array_like, shape (n,)
        Measured stretch amplitudes ``B_i`` (length), > 0, strictly
        increasing, ``n >= 2``.
    in_phase : array_like, shape (n,)
        ``F_c(B_i)`` (force), >= 0, and > 0 at ``B_1`` (it gives the stuck
        stiffness).
    quadrature : array_like, shape (n,)
        ``F_s(B_i)`` (force), <= 0 (a passive joint); exactly 0 for a loop
        that dissipates nothing.
    peak_force : float
        Largest ``|force|`` on the largest loop (force), > 0: the joint's
        force scale, reported as :attr:`slip_force`.
    load_scale : float
        Factor ``lambda`` (-) on all friction forces relative to the
        measurement, > 0 (see :meth:`with_slip_force`).

    Notes
    -----
    **Interpolation.** With ``k_i = F_c,i / B_i`` and ``E_i = -pi B_i F_s,i``
    (energy per cycle), the joint interpolates ``k(B)`` and ``E(B)`` with
    shape-preserving monotone cubics (``scipy.interpolate.PchipInterpolator``),
    and returns ``F_c = k B``, ``F_s = -E / (pi B)``. Why these quantities and
    this interpolant:

    - ``k`` and ``E`` are the two monotone, physically constrained quantities:
      for a joint whose smaller loops nest in the larger ones (Masing joints:
      Jenkins, Iwan) ``k`` falls from the stuck stiffness and ``E >= 0``
      grows with ``B``. ``F_c`` itself is not monotone (for Jenkins it rises
      as ``k_d B`` and then decays as ``B^-1/2``).
    - PCHIP keeps the data's monotonicity on every interval and never
      overshoots: ``E`` stays ``>= 0`` and ``k`` between neighbouring
      measurements, where a cubic spline would ring at the slip onset (a
      kink). It is C1 and local (a bad loop spoils only its neighbours), and
      third order between nodes where the data are smooth and monotone.
    - Gross slip of a Coulomb joint dissipates ``E ~ 4 F_slip B - const``
      (Jenkins: ``4 mu N (B - x_crit)`` exactly): PCHIP reproduces linear data
      exactly, so ``E`` is interpolated without error there.

    **Slip onset and** :attr:`linear_limit`. Let the ``m`` lowest loops
    dissipate nothing (``F_s = 0``) and the next ones dissipate.

    - ``0 < m < n``: the onset ``a`` lies in ``[B_m, B_m+1)``. It is the zero
      of the secant through the first two dissipating loops, clipped to
      ``B_m`` (just ``B_m`` if fewer than two loops dissipate, or if their
      energies do not increase). A joint whose slip starts suddenly (a
      corner in its backbone curve: Jenkins, bilinear) dissipates
      ``E ∝ (B - a)`` just above the onset, and Coulomb joints stay close to
      linear in gross slip, so the secant finds the onset exactly for a
      Jenkins joint. ``E = 0`` up to ``a``, then PCHIP through
      ``(a, 0)`` and the dissipating loops (no flat nodes there, so ``E``
      starts with the slope of the data, as a sudden onset does); ``k`` is
      PCHIP through all loops and a node ``(a, k_m)``, so it stays at the
      stuck value up to ``a`` and leaves it with zero slope (for Jenkins
      ``k_d - k ∝ (B - x_crit)^(3/2)``). ``linear_limit = a``.
    - ``m = n``: the joint is linear over the whole measured range;
      ``linear_limit = B_n``.
    - ``m = 0``: every loop dissipates, so there is no evidence of a linear
      range: ``linear_limit = 0``.

    **Below the smallest amplitude** ``B_1``: ``k = k_1`` (so
    :attr:`stuck_stiffness` is ``k_1``) and ``E = E_1 (B / B_1)^3``. That is
    zero when the lowest loop dissipates nothing (then the joint is a linear
    spring there: a loop nested inside a loop of zero area lies on its line), and
    otherwise the micro-slip law of small amplitudes: ``E ∝ B^3`` both for
    Mindlin's elastic contact with partial slip and for an Iwan joint whose
    density of slip forces is finite at zero force.

    **Above the largest amplitude** ``B_n``: no extrapolation, a ValueError
    names the measured range.

    **Accuracy** (loops sampled from a Jenkins joint, tests/test_measured.py):
    the quadrature error at the measured amplitudes is ``O(n^-2)`` in the
    points per loop ``n`` (about ``3e-7 mu N`` at ``n = 3200``); between
    amplitudes spaced ``h`` apart, ``F_c`` is ``O(h^3)`` where ``k(B)`` is
    smooth and ``O(h^1.5)`` in the first interval above the onset, where
    ``k_d - k ∝ (B - x_crit)^(3/2)``; ``F_s`` has no interpolation error
    (``E`` is linear above ``x_crit`` and the secant finds ``x_crit``).

    **Load scaling** (:meth:`with_slip_force`). Coulomb similarity: if the
    joint's stiffnesses do not depend on the normal load and all its friction
    forces are proportional to it (Jenkins, Iwan, any assembly of springs and
    Coulomb sliders with fixed friction coefficients), the loop at amplitude
    ``B`` under ``lambda`` times the load is ``lambda`` times the measured loop
    at ``B / lambda``. Hence ``F_c(B; lambda) = lambda F_c(B / lambda)``, the
    same for ``F_s``, ``E(B; lambda) = lambda^2 E(B / lambda)``; the measured
    range and :attr:`linear_limit` scale by ``lambda`` and
    :attr:`stuck_stiffness` does not change. Real contacts whose stiffness
    grows with the load (Hertz: ``k ∝ N^(1/3)``) are not covered.
    """

    name: str
    amplitudes: np.ndarray
    in_phase: np.ndarray
    quadrature: np.ndarray
    peak_force: float
    load_scale: float = 1.0
    _onset: float = field(init=False, repr=False)
    _stiffness_curve: PchipInterpolator = field(init=False, repr=False)
    _energy_curve: PchipInterpolator = field(init=False, repr=False)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"joint `name` must be a non-empty string, got {self.name!r}")
        amplitudes = _validate.finite_array(f"{self.name}.amplitudes", self.amplitudes, ndim=1)
        in_phase = _validate.finite_array(f"{self.name}.in_phase", self.in_phase, ndim=1)
        quadrature = _validate.finite_array(f"{self.name}.quadrature", self.quadrature, ndim=1)
        n = amplitudes.size
        if n < 2:
            raise ValueError(f"`{self.name}.amplitudes` must hold at least 2 amplitudes, got {n}")
        if in_phase.shape != (n,) or quadrature.shape != (n,):
            raise ValueError(
                f"`{self.name}.in_phase` and `{self.name}.quadrature` must have one value per amplitude ({n}), "
                f"got {in_phase.size} and {quadrature.size}"
            )
        if amplitudes[0] <= 0.0 or np.any(np.diff(amplitudes) <= 0.0):
            raise ValueError(f"`{self.name}.amplitudes` must be positive and strictly increasing")
        if in_phase[0] <= 0.0 or np.any(in_phase < 0.0):
            raise ValueError(
                f"`{self.name}.in_phase` must be >= 0, and > 0 at the lowest amplitude (the stuck stiffness)"
            )
        if np.any(quadrature > 0.0):
            raise ValueError(f"`{self.name}.quadrature` must be <= 0 (a passive joint dissipates energy)")
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "in_phase", in_phase)
        object.__setattr__(self, "quadrature", quadrature)
        object.__setattr__(self, "peak_force", _validate.positive(f"{self.name}.peak_force", self.peak_force))
        object.__setattr__(self, "load_scale", _validate.positive(f"{self.name}.load_scale", self.load_scale))
        self._build_curves()

    def _build_curves(self) -> None:
        b = self.amplitudes
        k = self.in_phase / b
        energy = -np.pi * b * self.quadrature
        m = int(np.argmax(energy > 0.0)) if np.any(energy > 0.0) else b.size
        if m == 0:
            onset = 0.0
            energy_nodes = (b, energy)
            stiffness_nodes = (b, k)
        elif m == b.size:
            onset = float(b[-1])
            energy_nodes = (b, energy)
            stiffness_nodes = (b, k)
        else:
            onset = float(b[m - 1])
            if b.size - m >= 2 and energy[m + 1] > energy[m]:
                secant = (energy[m + 1] - energy[m]) / (b[m + 1] - b[m])
                onset = max(onset, float(b[m] - energy[m] / secant))
            energy_nodes = (np.r_[onset, b[m:]], np.r_[0.0, energy[m:]])
            if onset > b[m - 1]:
                stiffness_nodes = (np.r_[b[:m], onset, b[m:]], np.r_[k[:m], k[m - 1], k[m:]])
            else:
                stiffness_nodes = (b, k)
        object.__setattr__(self, "_onset", onset)
        object.__setattr__(self, "_stiffness_curve", PchipInterpolator(*stiffness_nodes, extrapolate=False))
        object.__setattr__(self, "_energy_curve", PchipInterpolator(*energy_nodes, extrapolate=False))

    # -- construction from loops -------------------------------------------
    @classmethod
    def from_loops(cls, name: str, loops, dissipation_tolerance: float = DISSIPATION_TOLERANCE) -> "MeasuredJoint":
        """Measured joint from hysteresis loops at several amplitudes.

        Parameters
        ----------
        name : str
            Identifier of the joint.
        loops : sequence of (displacement, force), or mapping amplitude -> (displacement, force)
            One closed loop per amplitude, each sampled once around in the
            order of measurement (see
            :func:`jointdyn.joints.describing.check_loop`): stretch (length)
            and joint force (force) arrays. With a mapping, each key must be
            the loop's half peak-to-peak displacement within
            :data:`~jointdyn.joints.describing.AMPLITUDE_TOLERANCE`. At least 2 loops,
            at distinct amplitudes.
        dissipation_tolerance : float
            A loop whose energy per cycle is below this fraction of its
            bounding-box area counts as dissipating nothing (-), >= 0.

        Returns
        -------
        MeasuredJoint
            Table amplitudes are the loops' half peak-to-peak displacements,
            the amplitudes their coefficients belong to.

        Raises
        ------
        ValueError
            For an invalid loop (the message names the loop), too few or
            duplicate amplitudes, or a loop that generates energy by more
            than the tolerance (its samples are in reverse order).
        """
        tolerance = _validate.non_negative("dissipation_tolerance", dissipation_tolerance)
        if isinstance(loops, Mapping):
            items = [(label, loop) for label, loop in loops.items()]
        else:
            items = [(None, loop) for loop in loops]
        if len(items) < 2:
            raise ValueError(
                f"`loops` of joint {name!r} must hold loops at 2 or more amplitudes, got {len(items)}"
            )
        rows = []
        for index, (label, loop) in enumerate(items):
            where = f"loop {index}" if label is None else f"loop at amplitude {label!r}"
            try:
                displacement, force = loop
                displacement, force = describing.check_loop(displacement, force, label)
            except (TypeError, ValueError) as error:
                raise type(error)(f"`loops` of joint {name!r}, {where}: {error}") from None
            in_phase, quadrature = describing.loop_fourier_coefficients(displacement, force)
            amplitude = describing.loop_amplitude(displacement)
            energy = -np.pi * amplitude * quadrature
            box = np.ptp(displacement) * np.ptp(force)
            if abs(energy) <= tolerance * box:
                quadrature = 0.0
            elif energy < 0.0:
                raise ValueError(
                    f"`loops` of joint {name!r}, {where}: the loop generates energy ({-energy:.6g} per cycle); "
                    "a passive joint's loop runs the other way round: give the samples in the order measured"
                )
            rows.append((amplitude, in_phase, quadrature, float(np.max(np.abs(force)))))
        rows.sort(key=lambda row: row[0])
        table = np.array(rows)
        close = np.diff(table[:, 0]) <= _DUPLICATE_TOLERANCE * table[1:, 0]
        if np.any(close):
            i = int(np.argmax(close))
            raise ValueError(
                f"`loops` of joint {name!r}: two loops have the same amplitude {table[i, 0]:.6g} "
                f"(within a relative {_DUPLICATE_TOLERANCE:g}); keep one loop per amplitude"
            )
        return cls(
            name=name,
            amplitudes=table[:, 0],
            in_phase=table[:, 1],
            quadrature=table[:, 2],
            peak_force=float(table[-1, 3]),
        )

    # -- the Joint protocol -------------------------------------------------
    @property
    def stuck_stiffness(self) -> float:
        """``F_c / B`` of the lowest measured loop (force/length)."""
        return float(self.in_phase[0] / self.amplitudes[0])

    @property
    def linear_limit(self) -> float:
        """Amplitude below which the joint dissipates nothing (length); see Notes."""
        return self.load_scale * self._onset

    @property
    def slip_force(self) -> float:
        """``load_scale * peak_force`` (force)."""
        return self.load_scale * self.peak_force

    @property
    def amplitude_range(self) -> tuple[float, float]:
        """``(lowest, highest)`` measured amplitude, scaled by `load_scale` (length)."""
        return self.load_scale * float(self.amplitudes[0]), self.load_scale * float(self.amplitudes[-1])

    def quadrature_breakpoints(self) -> tuple:
        """The slip onset and every measured amplitude (scaled by `load_scale`): the interpolant's nodes (length)."""
        return (self.linear_limit, *(self.load_scale * self.amplitudes).tolist())

    def with_slip_force(self, slip_force: float) -> "MeasuredJoint":
        """The joint under the normal load that makes its force scale `slip_force`.

        Coulomb similarity (class Notes): a copy with
        ``load_scale = slip_force / peak_force``.

        Parameters
        ----------
        slip_force : float
            New force scale (force), > 0.
        """
        force = _validate.positive(f"{self.name}.slip_force", slip_force)
        return replace(self, load_scale=force / self.peak_force)

    def fourier_coefficients(self, amplitude):
        """``(F_c(B), F_s(B))`` interpolated from the measured table.

        Parameters
        ----------
        amplitude : float or array_like
            Stretch amplitude ``B`` (length), ``0 <= B <=`` the top of
            :attr:`amplitude_range`.

        Returns
        -------
        in_phase, quadrature : float or ndarray
            ``F_c`` and ``F_s`` (force), shaped like `amplitude`.

        Raises
        ------
        ValueError
            If an amplitude is negative, not finite, or above the measured range.
        """
        b = np.asarray(amplitude, dtype=float)
        if np.any(~np.isfinite(b)) or np.any(b < 0):
            raise ValueError("`amplitude` must be finite and non-negative")
        scale = self.load_scale
        reduced = b / scale
        top = float(self.amplitudes[-1])
        if np.any(reduced > top * (1.0 + _RANGE_SLACK)):
            low, high = self.amplitude_range
            raise ValueError(
                f"`amplitude` {float(np.max(b)):.6g} is outside the measured range [{low:.6g}, {high:.6g}] "
                f"of joint {self.name!r}; loops at larger amplitudes are needed (no extrapolation)"
            )
        reduced = np.minimum(reduced, top)
        stiffness = self._stiffness(reduced)
        energy = self._energy(reduced)
        moving = reduced > 0.0
        in_phase = stiffness * b
        quadrature = np.where(moving, -scale * energy / (np.pi * np.where(moving, reduced, 1.0)), 0.0)
        if in_phase.ndim == 0:
            return float(in_phase), float(quadrature)
        return in_phase, quadrature

    def fourier_derivatives(self, amplitude):
        """``(dF_c/dB, dF_s/dB)`` of the interpolated table (force/length), same range as :meth:`fourier_coefficients`.

        With ``r = B / load_scale``, ``k(r)`` and ``E(r)`` the interpolants
        of the class Notes: ``dF_c/dB = k(r) + r k'(r)`` and
        ``dF_s/dB = -(E'(r) / r - E(r) / r^2) / pi``, with the derivatives of
        the PCHIP pieces (and ``k' = 0``, ``E' = 3 E / r`` below the lowest loop).
        """
        b = np.asarray(amplitude, dtype=float)
        self.fourier_coefficients(b)  # the same checks and range
        reduced = np.minimum(b / self.load_scale, float(self.amplitudes[-1]))
        low = float(self.amplitudes[0])
        slope_k = np.where(reduced < low, 0.0,
                           self._stiffness_curve.derivative()(np.clip(reduced, low, float(self.amplitudes[-1]))))
        nodes = self._energy_curve.x
        start = float(nodes[0])
        energy = self._energy(reduced)
        moving = reduced > 0.0
        safe = np.where(moving, reduced, 1.0)
        slope_e = np.where(reduced < start, 3.0 * energy / safe,
                           self._energy_curve.derivative()(np.clip(reduced, start, float(nodes[-1]))))
        in_phase = self._stiffness(reduced) + reduced * slope_k
        quadrature = np.where(moving, -(slope_e / safe - energy / safe**2) / np.pi, 0.0)
        if in_phase.ndim == 0:
            return float(in_phase), float(quadrature)
        return in_phase, quadrature

    def _stiffness(self, reduced: np.ndarray) -> np.ndarray:
        """``k(B)`` of the measured joint at unscaled amplitudes (force/length)."""
        low = float(self.amplitudes[0])
        inside = self._stiffness_curve(np.clip(reduced, low, float(self.amplitudes[-1])))
        return np.where(reduced < low, self.in_phase[0] / low, inside)

    def _energy(self, reduced: np.ndarray) -> np.ndarray:
        """``E(B)`` per cycle of the measured joint at unscaled amplitudes (energy)."""
        nodes = self._energy_curve.x
        start = float(nodes[0])
        start_energy = float(self._energy_curve(start))
        inside = self._energy_curve(np.clip(reduced, start, float(nodes[-1])))
        below = start_energy * (reduced / start) ** 3
        return np.where(reduced < start, below, inside)


def jenkins_loops(joint, amplitudes, n_points: int) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Steady loops of a Jenkins joint, as if measured, for tests and examples.

    Parameters
    ----------
    joint : JenkinsJoint
        Or any joint with a force law (see :func:`jointdyn.joints.describing.steady_loop`).
    amplitudes : array_like
        Stretch amplitudes (length), > 0.
    n_points : int
        Samples per loop, closing point included.

    Returns
    -------
    dict
        ``{amplitude: (displacement, force)}`` in increasing amplitude, the
        form :meth:`MeasuredJoint.from_loops` and
        :func:`jointdyn.joints.loops_csv.write_loops_csv` take.
    """
    values = _validate.finite_array("amplitudes", amplitudes, ndim=1)
    return {float(b): describing.steady_loop(joint, float(b), n_points) for b in np.sort(values)}
