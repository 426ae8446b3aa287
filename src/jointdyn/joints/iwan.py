"""The four-parameter Iwan joint (Segalman, J. Appl. Mech. 72, 2005).

A parallel-series Iwan model: a continuum of Jenkins elements, each a unit
spring in series with a Coulomb slider that slips when its stretch reaches
``phi`` (so its slip force is ``phi``), all sharing the joint's stretch and
adding their forces. The density of slip displacements is a truncated power
law plus a point mass at the largest one::

    rho(phi) = R phi^chi [H(phi) - H(phi - phi_max)] + S delta(phi - phi_max)

The four parameters are the macroslip force ``F_S`` (:attr:`IwanJoint.slip_force`),
the tangent stiffness at zero load ``K_T`` (:attr:`IwanJoint.stiffness`),
the microslip exponent ``-1 < chi <= 0`` and the ratio ``beta >= 0`` of the
point mass to the power-law part; from them (Segalman 2005, Eqs. 23-26,
re-derived here from ``K_T = integral rho`` and ``F_S = integral phi rho``)::

    phi_max = F_S (1 + beta) / (K_T (beta + (chi + 1)/(chi + 2)))
    R = F_S (chi + 1) / (phi_max^(chi + 2) (beta + (chi + 1)/(chi + 2)))
    S = beta R phi_max^(chi + 1) / (chi + 1)

Closed forms (``u >= 0``, ``A`` a stretch amplitude, all derived from the
density; the test suite checks each against an independent computation):

- monotonic backbone from the unloaded state::

      F_bb(u) = K_T u - R u^(chi + 2) / ((chi + 1)(chi + 2))   for u < phi_max,
      F_bb(u) = F_S                                             for u >= phi_max;

- reversal (Masing): from a turning point ``(u_r, f_r)`` the force is
  ``f_r + 2 F_bb((u - u_r)/2)`` going up and ``f_r - 2 F_bb((u_r - u)/2)``
  going down (every element is a Jenkins element, for which this holds);
- energy dissipated per cycle of amplitude ``A`` (the microslip power law
  ``D ∝ A^(chi + 3)``)::

      D(A) = 4 R A^(chi + 3) / ((chi + 2)(chi + 3))                             A <= phi_max,
      D(A) = 4 R (A phi_max^(chi+2)/(chi+2) - phi_max^(chi+3)/(chi+3)) + 4 S phi_max (A - phi_max)   A > phi_max;

- describing function (``F_s = -D / (pi A)``) with ``Bt = B(chi + 5/2, 3/2)``
  the Beta function and ``I_c`` the regularised incomplete Beta function
  ``I_c(chi + 5/2, 3/2)``::

      F_c(A) = K_T A - 8 R Bt A^(chi + 2) / (pi (chi + 1))                      A <= phi_max,
      F_c(A) = (A / pi) [R A^(chi+1) (c^(chi+1) g(c) - 8 Bt I_c) / (chi + 1) + S g(c)]   A > phi_max,

  where ``c = phi_max / A`` and ``g(r) = theta - sin(2 theta)/2`` with
  ``cos(theta) = 1 - 2 r`` is a unit Jenkins element's ``pi F_c / A``
  at ``r = phi / A`` (paper, Eq. 4). It follows from
  ``integral_0^c r^chi g(r) dr = (c^(chi+1) g(c) - 8 integral_0^c r^(chi+3/2) (1-r)^(1/2) dr) / (chi + 1)``
  (integration by parts with ``g'(r) = 8 sqrt(r (1 - r))``).

For time integration the density is discretised into parallel Jenkins
elements (:meth:`IwanJoint.elements`, see :func:`discretise`).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

import numpy as np
from scipy import optimize, special

from jointdyn import _validate
from jointdyn.joints.base import JenkinsElements, Joint

#: Default number of sliders of the discretised density (:meth:`IwanJoint.elements`), from the convergence
#: study of :func:`discretisation_error` (``tests/test_iwan.py`` and ``jointdyn bench --sections backbone``):
#: over ``1e-2 <= A / phi_max <= 1`` and ``-0.95 <= chi <= 0``, ``0 <= beta <= 3`` the dissipation per cycle
#: of the discretised joint is within 1.7 % of the closed form at 48 sliders, 0.95 % at 64, 0.60 % at 80
#: and 0.39 % at 100 (error ~ N^-2); 80 keeps the 1 % target with a margin of 1.6.
DEFAULT_SLIDERS = 80

#: Decades of slip displacement below ``phi_max`` that the geometric grid of :func:`discretise` covers;
#: everything below ``phi_max 10^-DECADES`` is lumped into the first slider. With 3 decades that lumped
#: slider costs 0.9 % of the dissipation at ``A = 1e-2 phi_max`` when ``chi = -0.95`` (most of the
#: density sits at the smallest slip displacements); 3.5 decades bring it below the interior error.
DECADES = 3.5


def _jenkins_g(r):
    """``g(r) = theta - sin(2 theta)/2`` with ``cos(theta) = 1 - 2 r``, ``0 <= r <= 1``, without cancellation.

    ``theta = 2 asin(sqrt r)``; for small ``t = 2 theta`` the series of
    ``(t - sin t) / 2`` avoids the loss of digits.
    """
    r = np.clip(np.asarray(r, dtype=float), 0.0, 1.0)
    t = 4.0 * np.arcsin(np.sqrt(r))
    t2 = t * t
    series = t * t2 / 12.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
    return np.where(t < 0.1, series, 0.5 * (t - np.sin(t)))


@dataclass(frozen=True)
class IwanJoint(Joint):
    """Segalman's four-parameter Iwan joint.

    Parameters
    ----------
    name : str
        Identifier used in model files and results.
    stiffness : float
        ``K_T``, the tangent stiffness at zero load (force/length), > 0.
    slip_force : float
        ``F_S``, the macroslip force (force), > 0.
    chi : float
        Microslip exponent, ``-1 < chi <= 0`` (-): the dissipation per cycle
        grows as ``A^(chi + 3)`` in microslip.
    beta : float
        Ratio of the point mass of the density at ``phi_max`` to its power-law
        part, >= 0 (-): 0 makes the stiffness fall smoothly to 0 at macroslip,
        a large value approaches a Jenkins joint with ``stiffness`` and
        ``slip_force``.
    sliders : int
        Number of Jenkins sliders that discretise the power-law part of the
        density for time integration (:meth:`elements`), >= 2; the point mass
        is one more slider. Default :data:`DEFAULT_SLIDERS`.
    friction_coefficient : float or None
        ``mu``, if the slip force comes from a normal load; then
        :attr:`normal_load` is ``slip_force / friction_coefficient``.

    Notes
    -----
    See the module docstring for the density, the closed forms and their
    derivation. :meth:`fourier_coefficients` and :meth:`dissipated_energy`
    are those of the continuous model; :meth:`elements` is its
    discretisation, whose own describing function is the sum of its
    elements' Jenkins closed forms
    (:func:`jointdyn.joints.jenkins.elements_fourier_coefficients`) and
    approaches the continuous one as `sliders` grows.

    Load scaling (:meth:`with_slip_force`): under Coulomb similarity every
    slip force scales with the normal load at fixed stiffness, so the slip
    displacements scale too: ``F_S`` and ``phi_max`` scale, ``K_T``, ``chi``
    and ``beta`` do not.
    """

    name: str
    stiffness: float
    slip_force: float
    chi: float
    beta: float
    sliders: int = DEFAULT_SLIDERS
    friction_coefficient: float | None = None

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"joint `name` must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "stiffness", _validate.positive(f"{self.name}.stiffness", self.stiffness))
        object.__setattr__(self, "slip_force", _validate.positive(f"{self.name}.slip_force", self.slip_force))
        chi = _validate.real_scalar(f"{self.name}.chi", self.chi)
        if not -1.0 < chi <= 0.0:
            raise ValueError(f"`{self.name}.chi` must satisfy -1 < chi <= 0, got {chi}")
        object.__setattr__(self, "chi", chi)
        object.__setattr__(self, "beta", _validate.non_negative(f"{self.name}.beta", self.beta))
        sliders = self.sliders
        if isinstance(sliders, bool) or not isinstance(sliders, numbers.Integral):
            raise TypeError(f"`{self.name}.sliders` must be an integer, got {type(sliders).__name__} {sliders!r}")
        if sliders < 2:
            raise ValueError(f"`{self.name}.sliders` must be at least 2, got {sliders}")
        object.__setattr__(self, "sliders", int(sliders))
        if self.friction_coefficient is not None:
            object.__setattr__(self, "friction_coefficient",
                               _validate.positive(f"{self.name}.friction_coefficient", self.friction_coefficient))

    @classmethod
    def from_normal_load(cls, name: str, stiffness: float, friction_coefficient: float, normal_load: float,
                         chi: float, beta: float, sliders: int = DEFAULT_SLIDERS) -> "IwanJoint":
        """Iwan joint with ``slip_force = friction_coefficient * normal_load`` (force)."""
        mu = _validate.positive(f"{name}.friction_coefficient", friction_coefficient)
        load = _validate.positive(f"{name}.normal_load", normal_load)
        return cls(name, stiffness, mu * load, chi, beta, sliders, mu)

    # -- density parameters --------------------------------------------------
    @property
    def phi_max(self) -> float:
        """Largest slip displacement of the density (length): the stretch at which macroslip starts."""
        chi, beta = self.chi, self.beta
        return self.slip_force * (1.0 + beta) / (self.stiffness * (beta + (chi + 1.0) / (chi + 2.0)))

    @property
    def power_coefficient(self) -> float:
        """``R`` of the density ``R phi^chi`` (force / length^(chi + 2))."""
        chi, beta = self.chi, self.beta
        return self.slip_force * (chi + 1.0) / (self.phi_max ** (chi + 2.0) * (beta + (chi + 1.0) / (chi + 2.0)))

    @property
    def point_stiffness(self) -> float:
        """``S``, the stiffness of the point mass at ``phi_max`` (force/length)."""
        return self.beta * self.power_coefficient * self.phi_max ** (self.chi + 1.0) / (self.chi + 1.0)

    # -- the Joint protocol ------------------------------------------------
    @property
    def normal_load(self) -> float | None:
        """Normal load (force), or None without a friction coefficient."""
        if self.friction_coefficient is None:
            return None
        return self.slip_force / self.friction_coefficient

    @property
    def stuck_stiffness(self) -> float:
        """``K_T`` (force/length)."""
        return self.stiffness

    @property
    def linear_limit(self) -> float:
        """0: an Iwan joint with a power-law density dissipates at every amplitude."""
        return 0.0

    def quadrature_breakpoints(self) -> tuple:
        """``(phi_max,)``: the describing function changes form at macroslip (length)."""
        return (self.phi_max,)

    def with_slip_force(self, slip_force: float) -> "IwanJoint":
        return replace(self, slip_force=slip_force)

    def elements(self) -> JenkinsElements:
        """The discretised density as parallel Jenkins elements (:func:`discretise`)."""
        stiffness, slip_force = discretise(self, self.sliders)
        return JenkinsElements(stiffness, slip_force)

    # -- closed forms -------------------------------------------------------
    def backbone_force(self, stretch):
        """Force on monotonic loading from the unloaded state, ``F_bb(u)`` (force); odd in `stretch` (length)."""
        u = np.asarray(stretch, dtype=float)
        a = np.abs(u)
        chi, r, phi_max = self.chi, self.power_coefficient, self.phi_max
        micro = self.stiffness * a - r * a ** (chi + 2.0) / ((chi + 1.0) * (chi + 2.0))
        value = np.sign(u) * np.where(a < phi_max, micro, self.slip_force)
        return float(value) if value.ndim == 0 else value

    def dissipated_energy(self, amplitude):
        """Energy dissipated per cycle at stretch amplitude `amplitude` (energy; module docstring)."""
        a = _amplitudes(amplitude)
        chi, r, s, phi_max = self.chi, self.power_coefficient, self.point_stiffness, self.phi_max
        micro = 4.0 * r * a ** (chi + 3.0) / ((chi + 2.0) * (chi + 3.0))
        macro = (4.0 * r * (a * phi_max ** (chi + 2.0) / (chi + 2.0) - phi_max ** (chi + 3.0) / (chi + 3.0))
                 + 4.0 * s * phi_max * (a - phi_max))
        value = np.where(a <= phi_max, micro, macro)
        return float(value) if value.ndim == 0 else value

    def fourier_coefficients(self, amplitude):
        """``(F_c(A), F_s(A))`` of the continuous model in closed form (module docstring).

        Parameters
        ----------
        amplitude : float or array_like
            Stretch amplitude ``A`` (length), >= 0.

        Returns
        -------
        in_phase, quadrature : float or ndarray
            ``F_c`` and ``F_s`` (force), shaped like `amplitude`.
        """
        a = _amplitudes(amplitude)
        chi, r, s, phi_max = self.chi, self.power_coefficient, self.point_stiffness, self.phi_max
        bt = special.beta(chi + 2.5, 1.5)
        micro = self.stiffness * a - 8.0 * r * bt * a ** (chi + 2.0) / (np.pi * (chi + 1.0))
        safe = np.maximum(a, phi_max)
        c = phi_max / safe
        g = _jenkins_g(c)
        incomplete = special.betainc(chi + 2.5, 1.5, c)
        macro = safe / np.pi * (r * safe ** (chi + 1.0) * (c ** (chi + 1.0) * g - 8.0 * bt * incomplete)
                                / (chi + 1.0) + s * g)
        in_phase = np.where(a <= phi_max, micro, macro)
        quadrature = -_as_array(self.dissipated_energy(a)) / (np.pi * np.where(a > 0.0, a, 1.0))
        quadrature = np.where(a > 0.0, quadrature, 0.0)
        if in_phase.ndim == 0:
            return float(in_phase), float(quadrature)
        return in_phase, quadrature

    def fourier_derivatives(self, amplitude):
        """``(dF_c/dA, dF_s/dA)`` of the continuous model in closed form (force/length).

        Notes
        -----
        A unit Jenkins element of slip displacement ``phi`` has
        ``pi dF_c/dA = h(phi/A)`` with ``h(r) = g(r) - 8 r^(3/2) (1 - r)^(1/2)``
        while it slips and ``1`` while it is stuck; integrating over the
        density gives ``dF_c/dA = K_T - 8 R Bt (chi + 2) A^(chi + 1) / (pi (chi + 1))``
        in microslip, and in macroslip
        ``(R A^(chi+1) / pi) [(c^(chi+1) g(c) - 8 Bt I_c) / (chi + 1) - 8 Bt I_c] + S h(c) / pi``.
        ``dF_s/dA = -(D'(A) / A - D(A) / A^2) / pi`` with ``D'`` from the
        dissipation closed form.
        """
        a = _amplitudes(amplitude)
        chi, r, s, phi_max = self.chi, self.power_coefficient, self.point_stiffness, self.phi_max
        bt = special.beta(chi + 2.5, 1.5)
        micro = self.stiffness - 8.0 * r * bt * (chi + 2.0) * a ** (chi + 1.0) / (np.pi * (chi + 1.0))
        safe = np.maximum(a, phi_max)
        c = phi_max / safe
        g = _jenkins_g(c)
        h = g - 8.0 * c**1.5 * np.sqrt(np.maximum(1.0 - c, 0.0))
        incomplete = special.betainc(chi + 2.5, 1.5, c)
        macro = (r * safe ** (chi + 1.0) / np.pi * ((c ** (chi + 1.0) * g - 8.0 * bt * incomplete) / (chi + 1.0)
                                                   - 8.0 * bt * incomplete) + s * h / np.pi)
        in_phase = np.where(a <= phi_max, micro, macro)
        energy = _as_array(self.dissipated_energy(a))
        slope = np.where(a <= phi_max, 4.0 * r * a ** (chi + 2.0) / (chi + 2.0),
                         4.0 * r * phi_max ** (chi + 2.0) / (chi + 2.0) + 4.0 * s * phi_max)
        positive = a > 0.0
        safe_a = np.where(positive, a, 1.0)
        quadrature = np.where(positive, -(slope / safe_a - energy / safe_a**2) / np.pi, 0.0)
        if in_phase.ndim == 0:
            return float(in_phase), float(quadrature)
        return in_phase, quadrature

    def loop(self, amplitude: float, n_points: int) -> tuple[np.ndarray, np.ndarray]:
        """The steady loop of the continuous model at `amplitude`, sampled as if measured.

        ``x = A cos(theta_k)``, ``theta_k = 2 pi k / (n_points - 1)``, with the
        Masing branches of the closed-form backbone: going down from
        ``(A, F_bb(A))`` and back up from ``(-A, -F_bb(A))``.

        Parameters
        ----------
        amplitude : float
            Stretch amplitude (length), > 0.
        n_points : int
            Samples, closing point included, >= 5.

        Returns
        -------
        displacement, force : ndarray, shape (n_points,)
        """
        a = _validate.positive("amplitude", amplitude)
        if isinstance(n_points, bool) or not isinstance(n_points, numbers.Integral) or n_points < 5:
            raise ValueError(f"`n_points` must be an integer >= 5, got {n_points!r}")
        theta = np.linspace(0.0, 2.0 * np.pi, int(n_points))
        x = a * np.cos(theta)
        x[0] = x[-1] = a
        top = self.backbone_force(a)
        down = top - 2.0 * _as_array(self.backbone_force(0.5 * (a - x)))
        up = -top + 2.0 * _as_array(self.backbone_force(0.5 * (a + x)))
        return x, np.where(theta <= np.pi, down, up)


def _amplitudes(amplitude) -> np.ndarray:
    a = np.asarray(amplitude, dtype=float)
    if np.any(~np.isfinite(a)) or np.any(a < 0):
        raise ValueError("`amplitude` must be finite and non-negative")
    return a


def _as_array(value) -> np.ndarray:
    return np.asarray(value, dtype=float)


def discretise(joint: IwanJoint, sliders: int) -> tuple[np.ndarray, np.ndarray]:
    """Parallel Jenkins elements of the discretised density (the standard construction).

    The power-law part on ``(0, phi_max)`` is cut at the geometric grid
    ``phi_i = phi_max q^(i - n)``, ``i = 1 .. n`` (``n`` = `sliders`,
    ``q = 10^(DECADES / (n - 1))``), with ``phi_0 = 0``: interval ``i`` becomes
    one element with the interval's stiffness and slip force::

        k_i = integral rho dphi = R (phi_i^(chi+1) - phi_(i-1)^(chi+1)) / (chi + 1)
        F_i = integral phi rho dphi = R (phi_i^(chi+2) - phi_(i-1)^(chi+2)) / (chi + 2)

    and the point mass is one more element (stiffness ``S``, slip force
    ``S phi_max``) when ``beta > 0``. Matching the zeroth and first moments
    per interval makes the total stiffness ``K_T``, the macroslip force
    ``F_S`` and the monotonic backbone at every grid node exact; the
    dissipation per cycle of amplitude ``A`` above an interval is short by
    four times that interval's second central moment, so its relative error
    is of order ``(q - 1)^2`` (:func:`discretisation_error` measures it).
    The geometric grid gives every decade of amplitude the same resolution,
    as the power law needs.

    Returns
    -------
    stiffness, slip_force : ndarray
        Element stiffnesses (force/length) and slip forces (force), lowest
        slip displacement first.
    """
    n = int(sliders)
    chi, r, phi_max = joint.chi, joint.power_coefficient, joint.phi_max
    ratio = 10.0 ** (DECADES / (n - 1))
    nodes = np.concatenate([[0.0], phi_max * ratio ** (np.arange(1, n + 1) - n)])
    nodes[-1] = phi_max
    stiffness = r * np.diff(nodes ** (chi + 1.0)) / (chi + 1.0)
    slip_force = r * np.diff(nodes ** (chi + 2.0)) / (chi + 2.0)
    if joint.beta > 0.0:
        s = joint.point_stiffness
        stiffness = np.append(stiffness, s)
        slip_force = np.append(slip_force, s * phi_max)
    return stiffness, slip_force


def discretisation_error(joint: IwanJoint, sliders: int, lower: float = 1e-2, upper: float = 1.0,
                         n_amplitudes: int = 400) -> tuple[float, float]:
    """Largest relative errors of the discretised joint against the continuous model.

    Over ``n_amplitudes`` log-spaced stretch amplitudes
    ``A in [lower, upper] * phi_max``.

    Returns
    -------
    dissipation, backbone : float
        ``max |D_N(A) / D(A) - 1|`` (energy per cycle, the sum of the
        elements' ``4 F_e (A - x_crit,e)``) and ``max |F_bb,N(A) / F_bb(A) - 1|``
        (monotonic backbone) (-).
    """
    from jointdyn.joints import jenkins

    stiffness, slip_force = discretise(joint, sliders)
    elements = JenkinsElements(stiffness, slip_force)
    amplitudes = joint.phi_max * np.geomspace(lower, upper, n_amplitudes)
    _, quadrature = jenkins.elements_fourier_coefficients(elements, amplitudes)
    discrete_energy = -np.pi * amplitudes * quadrature
    energy = joint.dissipated_energy(amplitudes)
    force, _ = elements.force(amplitudes, np.zeros((amplitudes.size, elements.n_elements)))
    return (float(np.max(np.abs(discrete_energy / energy - 1.0))),
            float(np.max(np.abs(force / joint.backbone_force(amplitudes) - 1.0))))


# -- fitting to measured loops --------------------------------------------------
@dataclass(frozen=True)
class IwanFit:
    """An Iwan joint fitted to measured hysteresis loops (:func:`fit_loops`).

    Attributes
    ----------
    joint : IwanJoint
        The fitted joint.
    residual : float
        Root mean square of :attr:`loop_residuals`: every loop counts alike (-).
    loop_residuals : ndarray, shape (n_loops,)
        Per loop (increasing amplitude): RMS force residual over that
        loop's peak-to-peak force (-).
    amplitudes : ndarray, shape (n_loops,)
        The loops' amplitudes, half their peak-to-peak displacement (length).
    energy_errors : ndarray, shape (n_loops,)
        ``D_fit(A) / D_loop - 1`` per loop, the dissipation per cycle of the
        fit against the loop's enclosed area (-); NaN for a loop that
        encloses no area.
    """

    joint: IwanJoint
    residual: float
    loop_residuals: np.ndarray
    amplitudes: np.ndarray
    energy_errors: np.ndarray

    def to_dict(self) -> dict:
        """JSON-ready: the parameters, the residuals and the energy errors per loop."""
        joint = self.joint
        return {"name": joint.name, "type": "iwan", "slip_force": joint.slip_force, "stiffness": joint.stiffness,
                "chi": joint.chi, "beta": joint.beta, "residual": float(self.residual),
                "loops": [{"amplitude": float(a), "residual": float(r),
                           "energy_error": float(e) if math.isfinite(e) else None}
                          for a, r, e in zip(self.amplitudes, self.loop_residuals, self.energy_errors)]}


def _branches(displacement: np.ndarray, force: np.ndarray):
    """A loop reordered to start at its maximum: centred stretch, force, and True on the descending branch."""
    top = int(np.argmax(displacement))
    order = np.r_[np.arange(top, displacement.size), np.arange(0, top + 1)]
    x, f = displacement[order], force[order]
    centre = 0.5 * (x.max() + x.min())
    bottom = int(np.argmin(x))
    descending = np.arange(x.size) <= bottom
    return x - centre, f, descending


def _masing_force(joint: IwanJoint, amplitude: float, x: np.ndarray, descending: np.ndarray) -> np.ndarray:
    top = joint.backbone_force(amplitude)
    down = top - 2.0 * _as_array(joint.backbone_force(0.5 * (amplitude - x)))
    up = -top + 2.0 * _as_array(joint.backbone_force(0.5 * (amplitude + x)))
    return np.where(descending, down, up)


def fit_loops(name: str, loops, sliders: int = DEFAULT_SLIDERS) -> IwanFit:
    """Fit the four Iwan parameters to measured hysteresis loops.

    Parameters
    ----------
    name : str
        Name of the fitted joint.
    loops : sequence of (displacement, force), or mapping amplitude -> (displacement, force)
        Closed loops sampled once around in the order measured, as
        :meth:`jointdyn.joints.measured.MeasuredJoint.from_loops` takes them
        (e.g. :func:`jointdyn.joints.loops_csv.read_loops_csv`); at least 2.
    sliders : int
        `sliders` of the fitted joint (its discretisation for time integration).

    Returns
    -------
    IwanFit
        The joint and the residuals. Check :attr:`IwanFit.residual`: a few
        percent means the Iwan form describes the loops; much more means it
        does not (a loop that is not of Masing type, say).

    Notes
    -----
    Each loop's stretch is centred on its mid-range; its samples are put on
    the descending branch (from the maximum to the minimum) or the ascending
    one by their order, and the model force there is the Masing branch of
    the closed-form backbone at the loop's amplitude. Nonlinear least squares
    (:func:`scipy.optimize.least_squares`, trust region with bounds) over
    ``ln F_S``, ``ln K_T``, ``chi`` in ``[-0.999, 0]`` and ``beta`` in
    ``[0, 1e3]``, each loop's residuals divided by its peak-to-peak force
    and the square root of its sample count so that every loop counts
    alike, started from the four corners of a small grid of ``chi`` and
    ``beta`` with ``F_S`` and ``K_T`` from the largest loop's peak force and
    the smallest loop's secant stiffness; the best fit is returned.
    """
    from jointdyn.joints import describing
    from jointdyn.joints.loops_csv import _labelled

    labelled = _labelled(loops)
    if len(labelled) < 2:
        raise ValueError(f"`loops` must hold loops at 2 or more amplitudes, got {len(labelled)}")
    data = []
    for _, displacement, force in labelled:
        x, f, descending = _branches(np.asarray(displacement, float), np.asarray(force, float))
        amplitude = describing.loop_amplitude(displacement)
        weight = 1.0 / (max(float(np.ptp(f)), np.finfo(float).tiny) * math.sqrt(x.size))
        data.append((amplitude, x, f, descending, weight))
    peak = max(float(np.max(np.abs(f))) for _, _, f, _, _ in data)
    smallest = data[0]
    secant = float(np.ptp(smallest[2]) / (2.0 * smallest[0]))

    def model(params):
        return IwanJoint(name, math.exp(params[1]), math.exp(params[0]), float(params[2]), float(params[3]),
                         sliders)

    def residuals(params):
        joint = model(params)
        return np.concatenate([w * (_masing_force(joint, a, x, d) - f) for a, x, f, d, w in data])

    lower = [-np.inf, -np.inf, -0.999, 0.0]
    upper = [np.inf, np.inf, 0.0, 1e3]
    best = None
    for chi in (-0.7, -0.2):
        for beta in (0.1, 3.0):
            start = [math.log(1.05 * peak), math.log(secant), chi, beta]
            result = optimize.least_squares(residuals, start, bounds=(lower, upper), x_scale=[1.0, 1.0, 0.3, 1.0],
                                            xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=2000)
            if best is None or result.cost < best.cost:
                best = result
    joint = model(best.x)
    loop_residuals, energy_errors = [], []
    for a, x, f, d, _ in data:
        r = _masing_force(joint, a, x, d) - f
        loop_residuals.append(float(np.sqrt(np.mean(r**2)) / np.ptp(f)))
        _, quadrature = describing.loop_fourier_coefficients(x, f)
        measured_energy = -np.pi * a * quadrature
        energy_errors.append(float(joint.dissipated_energy(a) / measured_energy - 1.0) if measured_energy > 0
                             else float("nan"))
    loop_residuals = np.array(loop_residuals)
    return IwanFit(joint=joint, residual=float(np.sqrt(np.mean(loop_residuals**2))),
                   loop_residuals=loop_residuals, amplitudes=np.array([a for a, *_ in data]),
                   energy_errors=np.array(energy_errors))
