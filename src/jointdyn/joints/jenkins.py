"""The Jenkins joint: a spring in series with a Coulomb slider.

Force law (elastic-perfectly-plastic spring with yield force ``slip_force``)::

    f = stiffness * (stretch - slider),   |f| <= slip_force

The slider stays put while ``|f| < slip_force`` (stuck) and moves with the
stretch while ``|f| = slip_force`` and the stretch keeps moving away
(slipping). ``x_crit = slip_force / stiffness`` is the stretch amplitude at
which slip starts (paper, Eq. 2).

The module also gives the nondimensional curves of the paper's Fig. 3 as
functions of ``B* = B / x_crit``: ``k_e*``, ``c_e*`` (instantaneous) and
their averages ``kbar_e*``, ``cbar_e*`` over ``[1, B0*]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate
from jointdyn.joints.base import JenkinsElements, Joint


@dataclass(frozen=True)
class JenkinsJoint(Joint):
    """Spring of `stiffness` in series with a Coulomb slider of `slip_force`.

    Parameters
    ----------
    name : str
        Identifier used in model files and results.
    stiffness : float
        Stiffness ``k_d`` of the series spring (force/length), > 0.
    slip_force : float
        Force ``mu N`` at which the slider slips (force), > 0.
    friction_coefficient : float or None
        ``mu``, if the slip force comes from a normal load; then
        :attr:`normal_load` is ``slip_force / friction_coefficient``.

    Notes
    -----
    Describing function for a stretch ``B cos(theta)`` (paper, Eqs. 4-6)::

        F_c(B) = (k_d B / pi) (theta* - sin(2 theta*) / 2)
        F_s(B) = -(4 mu N / pi) (1 - x_crit / B)
        cos(theta*) = 1 - 2 x_crit / B,      for B >= x_crit,

    and ``F_c = k_d B``, ``F_s = 0`` for ``B < x_crit`` (stuck). The energy
    dissipated per cycle is ``-pi B F_s = 4 mu N (B - x_crit)``.
    """

    name: str
    stiffness: float
    slip_force: float
    friction_coefficient: float | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"joint `name` must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "stiffness", _validate.positive(f"{self.name}.stiffness", self.stiffness))
        object.__setattr__(self, "slip_force", _validate.positive(f"{self.name}.slip_force", self.slip_force))
        if self.friction_coefficient is not None:
            object.__setattr__(
                self,
                "friction_coefficient",
                _validate.positive(f"{self.name}.friction_coefficient", self.friction_coefficient),
            )

    @classmethod
    def from_normal_load(cls, name: str, stiffness: float, friction_coefficient: float, normal_load: float):
        """Jenkins joint with ``slip_force = friction_coefficient * normal_load``.

        Parameters
        ----------
        name : str
        stiffness : float
            Series spring stiffness (force/length).
        friction_coefficient : float
            Coulomb friction coefficient (-), > 0.
        normal_load : float
            Normal load on the contact (force), > 0.
        """
        mu = _validate.positive(f"{name}.friction_coefficient", friction_coefficient)
        load = _validate.positive(f"{name}.normal_load", normal_load)
        return cls(name=name, stiffness=stiffness, slip_force=mu * load, friction_coefficient=mu)

    # -- the Joint protocol -------------------------------------------------
    @property
    def normal_load(self) -> float | None:
        """Normal load (force), or None without a friction coefficient."""
        if self.friction_coefficient is None:
            return None
        return self.slip_force / self.friction_coefficient

    @property
    def x_crit(self) -> float:
        """Stretch at which slip starts, ``slip_force / stiffness`` (length)."""
        return self.slip_force / self.stiffness

    @property
    def stuck_stiffness(self) -> float:
        return self.stiffness

    @property
    def linear_limit(self) -> float:
        return self.x_crit

    @property
    def exact_linear_limit(self) -> float:
        """``x_crit``: below it the closed form is exactly the stuck spring."""
        return self.x_crit

    def with_slip_force(self, slip_force: float) -> "JenkinsJoint":
        return JenkinsJoint(self.name, self.stiffness, slip_force, self.friction_coefficient)

    def elements(self) -> JenkinsElements:
        """One Jenkins element: this joint's spring and slider (built once: both are immutable)."""
        cached = self.__dict__.get("_elements")
        if cached is None:
            cached = JenkinsElements(np.array([self.stiffness]), np.array([self.slip_force]))
            object.__setattr__(self, "_elements", cached)
        return cached

    def mean_coefficients(self, lower: float, upper: float) -> tuple[float, float]:
        """Means of ``F_c(A)/A`` and ``-F_s/A`` over ``[lower, upper]`` in closed form (:func:`mean_coefficients`)."""
        return mean_coefficients(self, lower, upper)

    def fourier_coefficients(self, amplitude):
        """``(F_c(B), F_s(B))`` in closed form, paper Eqs. (4)-(6).

        Parameters
        ----------
        amplitude : float or array_like
            Stretch amplitude ``B`` (length), >= 0.

        Returns
        -------
        in_phase, quadrature : float or ndarray
            ``F_c`` and ``F_s`` (force), shaped like `amplitude`.
        """
        if isinstance(amplitude, float):  # scalar path (the Half-Cycle loop): plain math, same formulas
            return self._scalar_coefficients(amplitude)
        return elements_fourier_coefficients(self.elements(), amplitude)

    def fourier_derivatives(self, amplitude):
        """``(dF_c/dB, dF_s/dB)`` in closed form (:func:`elements_fourier_derivatives`); a float gives floats.

        Parameters
        ----------
        amplitude : float or array_like
            Stretch amplitude ``B`` (length), >= 0.
        """
        if isinstance(amplitude, float):  # scalar path (the backbone's Newton iterations): plain math
            if not (math.isfinite(amplitude) and amplitude >= 0.0):
                raise ValueError("`amplitude` must be finite and non-negative")
            x_crit = self.x_crit
            if amplitude <= x_crit:
                return self.stiffness, 0.0
            ratio = x_crit / amplitude
            theta = math.pi - 2.0 * math.atan(math.sqrt(1.0 / ratio - 1.0))
            slope = (theta - 0.5 * math.sin(2.0 * theta) - 4.0 * ratio * math.sin(theta)) / math.pi
            return self.stiffness * slope, -4.0 * self.slip_force / math.pi * ratio * ratio / x_crit
        return elements_fourier_derivatives(self.elements(), amplitude)

    def _scalar_coefficients(self, amplitude: float) -> tuple[float, float]:
        if not (math.isfinite(amplitude) and amplitude >= 0.0):
            raise ValueError("`amplitude` must be finite and non-negative")
        x_crit = self.x_crit
        if amplitude <= x_crit:
            return self.stiffness * amplitude, 0.0
        theta = math.pi - 2.0 * math.atan(math.sqrt(amplitude / x_crit - 1.0))
        in_phase = self.stiffness * amplitude * (theta - 0.5 * math.sin(2.0 * theta)) / math.pi
        quadrature = -4.0 * self.slip_force / math.pi * (1.0 - x_crit / amplitude)
        return in_phase, quadrature

    # -- force law for time integration ------------------------------------
    def force(self, stretch, slider):
        """Joint force and updated slider for a stretch reached from `slider`.

        Return mapping of the elastic-perfectly-plastic law: exact for any
        stretch increment that does not reverse direction.

        Parameters
        ----------
        stretch : float or ndarray
            Joint stretch ``b @ x`` (length).
        slider : float or ndarray
            Slider position before the increment (length).

        Returns
        -------
        force, slider : float or ndarray
            Joint force (force) and slider position after the increment.
        """
        trial = self.stiffness * (np.asarray(stretch, dtype=float) - slider)
        over = np.abs(trial) > self.slip_force
        force = np.where(over, np.sign(trial) * self.slip_force, trial)
        new_slider = np.where(over, stretch - force / self.stiffness, slider)
        if force.ndim == 0:
            return float(force), float(new_slider)
        return force, new_slider


def _theta_star(b_star):
    """``theta*`` of Eq. (6) for ``B* >= 1`` (radians, in ``[0, pi]``).

    ``cos(theta*) = 1 - 2/B*`` is the same as ``theta* = pi - 2 atan(w)`` with
    ``w = sqrt(B* - 1)``, which stays accurate near ``B* = 1``.
    """
    return np.pi - 2.0 * np.arctan(np.sqrt(b_star - 1.0))


def stiffness_star(b_star):
    """Instantaneous nondimensional stiffness ``k_e*(B*) = F_c / (k_d B)``.

    Parameters
    ----------
    b_star : float or array_like
        ``B* = B / x_crit`` (-), >= 0.

    Returns
    -------
    float or ndarray
        ``(theta - sin(2 theta)/2) / pi`` with ``cos(theta) = 1 - 2/B*`` for
        ``B* >= 1`` (paper, Eq. 24); 1 for ``B* < 1`` (stuck).
    """
    b = np.asarray(b_star, dtype=float)
    theta = _theta_star(np.maximum(b, 1.0))
    value = np.where(b > 1.0, (theta - 0.5 * np.sin(2.0 * theta)) / np.pi, 1.0)
    return float(value) if value.ndim == 0 else value


def damping_star(b_star):
    """Instantaneous nondimensional damping ``c_e*(B*) = 2 (1 - 1/B*) / (pi B*)``.

    The friction damping of the joint at amplitude ``B`` is
    ``c_e = -F_s / (omega B) = (c_o / omega*) c_e*`` with ``c_o = 2 sqrt(m k_d)``
    and ``omega* = omega / sqrt(k_d / m)`` (paper, Eqs. 20-21, 26). Zero for
    ``B* <= 1``. Its maximum is ``1 / (2 pi)`` at ``B* = 2`` (point D of Fig. 3).

    Parameters
    ----------
    b_star : float or array_like
        ``B* = B / x_crit`` (-), >= 0.
    """
    b = np.asarray(b_star, dtype=float)
    safe = np.maximum(b, 1.0)
    value = np.where(b > 1.0, 2.0 * (1.0 - 1.0 / safe) / (np.pi * safe), 0.0)
    return float(value) if value.ndim == 0 else value


def _stiffness_star_antiderivative(b):
    """``pi * integral_1^B k_e*(s) ds + pi``, closed form (derived here).

    With ``w = sqrt(B - 1)`` and ``theta = theta*(B)``, integration by parts
    gives ``B theta - 2 w + 8 atan(w) - 4 w / B``, whose derivative is
    ``theta - (2 w / B)(1 - 2/B) = pi k_e*(B)``. The test suite checks it
    against quadrature.
    """
    w = np.sqrt(b - 1.0)
    return b * _theta_star(b) - 2.0 * w + 8.0 * np.arctan(w) - 4.0 * w / b


def average_stiffness_star(b0_star):
    """Averaged nondimensional stiffness ``kbar_e*(B0*)``, paper Eq. (24).

    ``kbar_e* = integral_1^B0* k_e*(B*) dB* / (B0* - 1)``, in closed form (the
    paper integrates it numerically). 1 for ``B0* <= 1``.

    Notes
    -----
    With ``d = B0* - 1`` the closed form loses ``~eps/d`` to cancellation;
    below ``d = 1e-4`` the series ``1 - (32/(15 pi)) d^1.5 + (96/(35 pi)) d^2.5``
    is used (from ``pi k_e* = pi - (16/3) w^3 + (48/5) w^5 + O(w^7)``,
    ``w = sqrt(B* - 1)``).
    """
    b = np.asarray(b0_star, dtype=float)
    d = np.maximum(b - 1.0, 0.0)
    safe = 1.0 + np.maximum(d, 1e-4)
    closed = (_stiffness_star_antiderivative(safe) - np.pi) / (np.pi * (safe - 1.0))
    series = 1.0 - 32.0 / (15.0 * np.pi) * d**1.5 + 96.0 / (35.0 * np.pi) * d**2.5
    value = np.where(d < 1e-4, series, closed)
    return float(value) if value.ndim == 0 else value


def average_damping_star(b0_star):
    """Averaged nondimensional damping ``cbar_e*(B0*)``, paper Eq. (27) corrected.

    ``cbar_e* = 2 / (pi (B0* - 1)) * (1/B0* + ln(B0*) - 1)``: the integral of
    Eq. (26) (NOTES.md §2: the printed ``2/B0*`` is wrong). Maximum
    ``0.13765`` at ``B0* = 3.1626`` (point B of Fig. 3). 0 for ``B0* <= 1``.

    Notes
    -----
    Below ``d = B0* - 1 = 1e-3`` the series
    ``(2/pi)(d/2 - 2d^2/3 + 3d^3/4 - 4d^4/5 + 5d^5/6)`` avoids cancellation.
    """
    b = np.asarray(b0_star, dtype=float)
    d = np.maximum(b - 1.0, 0.0)
    safe_d = np.maximum(d, 1e-3)
    closed = 2.0 / (np.pi * safe_d) * (np.log1p(safe_d) - safe_d / (1.0 + safe_d))
    series = 2.0 / np.pi * (d / 2 - 2 * d**2 / 3 + 3 * d**3 / 4 - 4 * d**4 / 5 + 5 * d**5 / 6)
    value = np.where(d < 1e-3, series, closed)
    return float(value) if value.ndim == 0 else value


def _integral_stiffness_star(b_star: float) -> float:
    """``G(u) = integral_0^u k_e*(s) ds`` (``k_e* = 1`` below 1), closed form.

    Scalar (``math``) form of :func:`_stiffness_star_antiderivative` for
    :func:`mean_coefficients`, which the estimators call once per estimate.
    """
    if b_star <= 1.0:
        return b_star
    w = math.sqrt(b_star - 1.0)
    theta = math.pi - 2.0 * math.atan(w)
    antiderivative = b_star * theta - 2.0 * w + 8.0 * math.atan(w) - 4.0 * w / b_star
    return 1.0 + (antiderivative - math.pi) / math.pi


def _integral_damping_star(b_star: float) -> float:
    """``H(u) = integral_0^u c_e*(s) ds = (2/pi)(ln u + 1/u - 1)`` for ``u >= 1``, else 0."""
    u = max(b_star, 1.0)
    return 2.0 / math.pi * (math.log(u) + 1.0 / u - 1.0)


def mean_coefficients(joint: JenkinsJoint, lower, upper):
    """Means of ``F_c(A)/A`` and ``-F_s(A)/A`` over ``lower <= A <= upper``, closed form.

    Parameters
    ----------
    joint : JenkinsJoint
    lower, upper : float
        Stretch amplitude range (length), ``0 <= lower <= upper``; an empty
        range gives the instantaneous values at `upper`.

    Returns
    -------
    stiffness, dissipation : float
        Mean equivalent stiffness (force/length) and mean of ``-F_s/A``
        (force/length); the friction damping at frequency ``omega`` is
        ``dissipation / omega``.

    Notes
    -----
    With ``u = A / x_crit``: ``F_c/A = k_d k_e*(u)`` and
    ``-F_s/A = 2 k_d c_e*(u)`` (Eqs. 4-5, 24, 26), so both means are
    differences of the antiderivatives of ``k_e*`` and ``c_e*``.
    """
    x_crit = joint.x_crit
    lo, hi = lower / x_crit, upper / x_crit
    width = hi - lo
    if width <= 1e-12 * max(hi, 1.0):  # an empty range: the value at that amplitude
        b = max(hi, np.finfo(float).tiny)
        return float(joint.stiffness * stiffness_star(b)), float(2.0 * joint.stiffness * damping_star(b))
    stiffness = joint.stiffness * (_integral_stiffness_star(hi) - _integral_stiffness_star(lo)) / width
    dissipation = 2.0 * joint.stiffness * (_integral_damping_star(hi) - _integral_damping_star(lo)) / width
    return float(stiffness), float(dissipation)


def elements_fourier_coefficients(elements: JenkinsElements, amplitude):
    """``(F_c(B), F_s(B))`` of parallel Jenkins elements: the sum of their closed forms (Eqs. 4-6).

    Parallel elements share the stretch ``B cos(theta)`` and add their
    forces, so their Fourier coefficients add.

    Parameters
    ----------
    elements : JenkinsElements
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.

    Returns
    -------
    in_phase, quadrature : float or ndarray
        ``F_c`` and ``F_s`` (force), shaped like `amplitude`.
    """
    b = np.asarray(amplitude, dtype=float)
    if np.any(~np.isfinite(b)) or np.any(b < 0):
        raise ValueError("`amplitude` must be finite and non-negative")
    b_star = b[..., None] / elements.x_crit
    in_phase = np.sum(elements.stiffness * b[..., None] * stiffness_star(b_star), axis=-1)
    quadrature = np.sum(-2.0 * elements.slip_force * b_star * damping_star(b_star), axis=-1)
    if in_phase.ndim == 0:
        return float(in_phase), float(quadrature)
    return in_phase, quadrature


def elements_fourier_derivatives(elements: JenkinsElements, amplitude):
    """``(dF_c/dB, dF_s/dB)`` of parallel Jenkins elements in closed form (force/length).

    Differentiating Eqs. (4)-(6): with ``cos(theta*) = 1 - 2 x_crit / B``,
    ``d theta*/dB = -2 x_crit / (B^2 sin(theta*))``, so above ``x_crit``::

        dF_c/dB = (k_d / pi) (theta* - sin(2 theta*) / 2 - 4 (x_crit / B) sin(theta*))
        dF_s/dB = -(4 mu N / pi) x_crit / B^2

    and ``k_d``, 0 at and below ``x_crit`` (``dF_c/dB`` is continuous there,
    ``dF_s/dB`` jumps: the slip onset is a kink of ``F_s``).

    Parameters
    ----------
    elements : JenkinsElements
    amplitude : float or array_like
        Stretch amplitude ``B`` (length), >= 0.

    Returns
    -------
    in_phase, quadrature : float or ndarray
        ``dF_c/dB`` and ``dF_s/dB`` (force/length), shaped like `amplitude`.
    """
    b = np.asarray(amplitude, dtype=float)
    if np.any(~np.isfinite(b)) or np.any(b < 0):
        raise ValueError("`amplitude` must be finite and non-negative")
    x_crit = elements.x_crit
    ratio = x_crit / np.maximum(b[..., None], np.finfo(float).tiny)
    slipping = ratio < 1.0
    safe = np.where(slipping, ratio, 1.0)
    theta = np.pi - 2.0 * np.arctan(np.sqrt(1.0 / safe - 1.0))
    slope = (theta - 0.5 * np.sin(2.0 * theta) - 4.0 * safe * np.sin(theta)) / np.pi
    in_phase = np.sum(elements.stiffness * np.where(slipping, slope, 1.0), axis=-1)
    quadrature = np.sum(np.where(slipping, -4.0 * elements.slip_force / np.pi * safe**2 / x_crit, 0.0), axis=-1)
    if in_phase.ndim == 0:
        return float(in_phase), float(quadrature)
    return in_phase, quadrature
