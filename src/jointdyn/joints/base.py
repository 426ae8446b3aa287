"""The protocol every joint model follows: :class:`Joint`.

A joint is a two-terminal hysteretic element. The structure sees it only
through its stretch ``b @ x`` (``b`` the connection vector, see
:mod:`jointdyn.structure`) and its force ``f``, which acts as ``-b f`` on the
structure.

What a joint type provides, and who uses it:

- **describing function** :meth:`Joint.fourier_coefficients` (and its slopes
  :meth:`Joint.fourier_derivatives`): the first
  Fourier coefficients of the steady periodic force for a stretch
  ``B cos(theta)`` (paper, Eq. 3)::

      f(theta) ~ F_c(B) cos(theta) + F_s(B) sin(theta)

  used by the Half-Cycle method and the instantaneous criteria;
- **averaged coefficients** :meth:`Joint.mean_coefficients`, the means of
  ``F_c/B`` and ``-F_s/B`` over an amplitude range (Amplitude Averaging,
  paper Eqs. 16-27);
- **force law for time integration** :meth:`Joint.elements`: the joint as
  parallel Jenkins elements (springs in series with Coulomb sliders),
  :class:`JenkinsElements`, the form the event-driven integrator solves in
  closed form; None for a joint known only through its describing function
  (a measured joint);
- **metadata** for the estimators, the optimiser and sweeps:
  :attr:`Joint.stuck_stiffness`, :attr:`Joint.linear_limit`,
  :attr:`Joint.slip_force` (the force scale that a normal load sets) and
  :meth:`Joint.with_slip_force`, :attr:`Joint.normal_load`,
  :attr:`Joint.amplitude_range`, :attr:`Joint.exact_linear_limit`,
  :meth:`Joint.quadrature_breakpoints`.

The describing function and the averaged coefficients have defaults: a
joint with a force law gets its describing function by quadrature of a
steady loop of that law, and every joint gets its averaged coefficients by
quadrature of its describing function (:mod:`jointdyn.joints.describing`).
A joint type with closed forms overrides them
(:class:`~jointdyn.joints.jenkins.JenkinsJoint`). Code outside
:mod:`jointdyn.joints` asks a joint only through these members, never which
type it is, so a new joint type is one module (a subclass of :class:`Joint`)
plus its entry in the model-file reader (:data:`jointdyn.io.JOINT_TYPES`).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np

from jointdyn import _validate


@dataclass(frozen=True)
class JenkinsElements:
    """A force law made of parallel Jenkins elements.

    Element ``e`` is a spring of stiffness ``k_e`` in series with a Coulomb
    slider that slips at ``F_e``; all elements share the joint's stretch
    ``u`` and their forces add::

        f = sum_e f_e,   f_e = k_e (u - y_e),   |f_e| <= F_e

    with ``y_e`` the slider positions (the joint's state). A Jenkins joint
    is one element; a discretised Iwan joint is several.

    Parameters
    ----------
    stiffness : array_like, shape (n,)
        Spring stiffnesses ``k_e`` (force/length), > 0.
    slip_force : array_like, shape (n,)
        Slip forces ``F_e`` (force), > 0.
    """

    stiffness: np.ndarray
    slip_force: np.ndarray

    def __post_init__(self):
        stiffness = np.atleast_1d(_validate.finite_array("stiffness", self.stiffness)).astype(float)
        slip_force = np.atleast_1d(_validate.finite_array("slip_force", self.slip_force)).astype(float)
        if stiffness.ndim != 1 or stiffness.shape != slip_force.shape or stiffness.size == 0:
            raise ValueError("`stiffness` and `slip_force` of Jenkins elements must be 1-D arrays of one equal, "
                             f"non-zero length, got shapes {stiffness.shape} and {slip_force.shape}")
        if np.any(stiffness <= 0.0) or np.any(slip_force <= 0.0):
            raise ValueError("`stiffness` and `slip_force` of Jenkins elements must be positive")
        for array in (stiffness, slip_force):
            array.setflags(write=False)
        object.__setattr__(self, "stiffness", stiffness)
        object.__setattr__(self, "slip_force", slip_force)

    @property
    def n_elements(self) -> int:
        return self.stiffness.size

    @property
    def x_crit(self) -> np.ndarray:
        """Stretch at which each element starts to slip, ``F_e / k_e`` (length)."""
        return self.slip_force / self.stiffness

    def force(self, stretch, sliders):
        """Joint force and updated sliders for a stretch reached from `sliders`.

        Return mapping of each element: exact for any stretch increment that
        does not reverse direction.

        Parameters
        ----------
        stretch : float or ndarray, shape (...)
            Joint stretch (length).
        sliders : ndarray, shape (..., n_elements)
            Slider positions before the increment (length).

        Returns
        -------
        force : float or ndarray, shape (...)
            Joint force (force).
        sliders : ndarray, shape (..., n_elements)
            Slider positions after the increment (length).
        """
        u = np.asarray(stretch, dtype=float)[..., None]
        trial = self.stiffness * (u - sliders)
        over = np.abs(trial) > self.slip_force
        element_force = np.where(over, np.sign(trial) * self.slip_force, trial)
        new_sliders = np.where(over, u - element_force / self.stiffness, sliders)
        total = np.sum(element_force, axis=-1)
        return (float(total) if total.ndim == 0 else total), new_sliders

    def release(self, stretch):
        """Slider positions after a monotonic push from rest to `stretch` (length).

        ``y_e = sign(u) max(|u| - x_crit,e, 0)`` (NOTES.md §1).

        Parameters
        ----------
        stretch : float or ndarray, shape (...)

        Returns
        -------
        ndarray, shape (..., n_elements)
        """
        u = np.asarray(stretch, dtype=float)[..., None]
        return np.sign(u) * np.maximum(np.abs(u) - self.x_crit, 0.0)


class Joint(abc.ABC):
    """Base class of every joint model (see the module docstring).

    Subclasses are frozen dataclasses and define the attributes

    name : str
        Identifier used in model files, results and messages.
    slip_force : float
        Force scale of the joint (force), > 0. Scaling it by ``s`` (see
        :meth:`with_slip_force`) is what a change of normal load does.

    and the abstract members below.
    """

    name: str
    slip_force: float

    # -- required ------------------------------------------------------------
    @property
    @abc.abstractmethod
    def stuck_stiffness(self) -> float:
        """Stiffness for vanishing amplitude, ``lim F_c(B)/B`` as ``B -> 0`` (force/length)."""

    @property
    @abc.abstractmethod
    def linear_limit(self) -> float:
        """Stretch amplitude (length) below which the joint dissipates nothing.

        Below it the joint is a linear spring of :attr:`stuck_stiffness`. For
        a Jenkins joint this is ``x_crit = slip_force / stiffness``.
        """

    @abc.abstractmethod
    def with_slip_force(self, slip_force: float) -> "Joint":
        """The same joint with its force scale changed to `slip_force` (force).

        For a Coulomb contact this is a change of normal load at fixed
        friction coefficient and contact stiffness.
        """

    # -- force law -------------------------------------------------------------
    def elements(self) -> JenkinsElements | None:
        """The force law as parallel Jenkins elements, or None if the joint has none.

        A joint with a force law can be integrated in time
        (:mod:`jointdyn.simulate`) and its describing function follows from
        the law by quadrature. None (the default) for a joint known only by
        its describing function, such as a measured one.
        """
        return None

    # -- describing function and averaged coefficients -------------------------
    def fourier_coefficients(self, amplitude):
        """``(F_c(B), F_s(B))`` for stretch amplitudes `amplitude` (length).

        Same shape as `amplitude` (a float gives floats); force units.
        ``F_s <= 0`` for a dissipative joint.

        Default, for a joint with a force law: the sum of its elements'
        Jenkins describing functions
        (:func:`jointdyn.joints.jenkins.elements_fourier_coefficients`),
        exact because parallel elements share the stretch and add their
        forces. A joint without a force law must override this.
        """
        from jointdyn.joints import jenkins

        elements = self.elements()
        if elements is None:
            raise TypeError(f"joint {self.name!r} ({type(self).__name__}) has neither a describing function "
                            "nor a force law")
        return jenkins.elements_fourier_coefficients(elements, amplitude)

    def fourier_derivatives(self, amplitude):
        """``(dF_c/dB, dF_s/dB)`` at stretch amplitudes `amplitude` (length), force/length.

        The slopes of the describing function: the backbone routes and the
        harmonic balance at one harmonic need them for their analytic
        Jacobians (:mod:`jointdyn.backbone`). Same shape as `amplitude`; at a
        kink (a Jenkins element's slip onset) the value from below.

        Default, for a joint with a force law: the sum of its elements'
        Jenkins closed forms
        (:func:`jointdyn.joints.jenkins.elements_fourier_derivatives`). A
        joint without a force law must override this.
        """
        from jointdyn.joints import jenkins

        elements = self.elements()
        if elements is None:
            raise TypeError(f"joint {self.name!r} ({type(self).__name__}) has neither describing-function "
                            "slopes nor a force law")
        return jenkins.elements_fourier_derivatives(elements, amplitude)

    def mean_coefficients(self, lower: float, upper: float) -> tuple[float, float]:
        """Means of ``F_c(A)/A`` and ``-F_s(A)/A`` over stretch amplitudes ``lower <= A <= upper``.

        Parameters
        ----------
        lower, upper : float
            Stretch amplitude range (length), ``0 <= lower <= upper``; an
            empty range gives the instantaneous values at `upper`.

        Returns
        -------
        stiffness, dissipation : float
            Mean equivalent stiffness (force/length) and mean of ``-F_s/A``
            (force/length); the friction damping at frequency ``omega`` is
            ``dissipation / omega``.

        Notes
        -----
        Default: composite Gauss-Legendre quadrature of
        :meth:`fourier_coefficients` with breaks at
        :meth:`quadrature_breakpoints`
        (:func:`jointdyn.joints.describing.mean_coefficients_by_quadrature`).
        """
        from jointdyn.joints import describing

        return describing.mean_coefficients_by_quadrature(self, lower, upper)

    def quadrature_breakpoints(self) -> tuple:
        """Stretch amplitudes (length) where the describing function may have a kink.

        Quadratures of the describing function break their intervals there.
        Default: the :attr:`linear_limit`.
        """
        return (self.linear_limit,)

    # -- metadata ----------------------------------------------------------------
    @property
    def exact_linear_limit(self) -> float:
        """Stretch amplitude (length) up to which :meth:`fourier_coefficients` is exactly linear.

        Up to it ``F_c = stuck_stiffness * B`` and ``F_s = 0`` hold to
        round-off, so an estimator may hand over to the closed-form stuck
        response there. Default 0 (no such guarantee); joints with a closed
        form return their :attr:`linear_limit`.
        """
        return 0.0

    @property
    def normal_load(self) -> float | None:
        """Normal load on the contact (force), None if the joint does not know it.

        The slip force scales with it (Coulomb similarity), so the slip force
        for a normal load ``N`` is ``slip_force * N / normal_load``.
        """
        return None

    @property
    def amplitude_range(self) -> tuple[float, float] | None:
        """``(lowest, highest)`` stretch amplitude (length) the describing function is known for.

        None (the default) for a joint known at every amplitude; a measured
        joint is known between its lowest and highest loop.
        """
        return None


def b0_star(joint: Joint, stretch_amplitude: float) -> float:
    """``B* = stretch_amplitude / linear_limit`` of `joint` (-); inf for a joint that dissipates at any amplitude.

    The paper's nondimensional amplitude (``B0*`` at the release).
    """
    limit = joint.linear_limit
    return float(stretch_amplitude / limit) if limit > 0 else math.inf
