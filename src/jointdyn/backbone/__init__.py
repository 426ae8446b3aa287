"""Backbones: each mode's frequency and damping ratio against its amplitude, by three routes.

``backbone(model, method=..., mode=..., amplitudes=..., harmonics=...)``
returns a :class:`~jointdyn.results.backbone.Backbone` (its docstring
defines amplitude, frequency and damping ratio; they are common to the
routes, so the routes compare one to one):

- ``"describing-function"`` (:class:`DescribingFunction`, the fast
  default): the single-harmonic nonlinear mode with the joints' describing
  functions, by default the complex mode of the EPMC at one harmonic
  (``variant="complex"``), or the real mode of the physical modal
  linearisation's eigenproblem (``variant="real"``);
- ``"epmc"`` (:class:`EPMC`): the Extended Periodic Motion Concept
  (Krack, Computers & Structures 154, 2015), multi-harmonic balance with
  the joints' steady hysteresis evaluated by the AFT scheme
  (:mod:`jointdyn.backbone.aft`), the mode's damping as the negative
  mass-proportional damping that makes the motion periodic, continued in
  amplitude with analytic Jacobians; ``H`` given or chosen per point for a
  tolerance;
- ``"qsma"`` (:class:`QSMA`): quasi-static modal analysis (Lacayo & Allen,
  MSSP 2019): static loading along the mass-weighted mode shape with the
  sliders' history, event-driven and exact; secant frequency, and
  dissipation from the simulated loop (default) or Masing's rule.

The shared core is reused by the forced response:
:mod:`jointdyn.backbone.harmonic` (Fourier basis, linear part of the
balance), :mod:`jointdyn.backbone.aft` (joint forces and Jacobians) and
:mod:`jointdyn.backbone.continuation` (Newton, sweeps, pseudo-arclength).
"""

from __future__ import annotations

from jointdyn import _validate
from jointdyn.backbone import _common
from jointdyn.backbone.describing_function import DescribingFunction
from jointdyn.backbone.epmc import EPMC
from jointdyn.backbone.qsma import QSMA
from jointdyn.results.backbone import Backbone

#: Route names and their classes (default options).
METHODS = {
    "describing-function": DescribingFunction,
    "epmc": EPMC,
    "qsma": QSMA,
}

__all__ = ["backbone", "METHODS", "DescribingFunction", "EPMC", "QSMA", "Backbone"]


def backbone(model, method="describing-function", mode: int = 1, amplitudes=None, harmonics=None) -> Backbone:
    """The backbone of one mode: frequency and damping ratio against amplitude.

    Parameters
    ----------
    model : Model or Structure
        The structure; a model's release state is used only to choose the
        direction of a mode whose frequency is repeated (it needs none).
    method : str or method object
        ``"describing-function"`` (default), ``"epmc"``, ``"qsma"``, or a
        configured :class:`DescribingFunction`, :class:`EPMC`, :class:`QSMA`.
    mode : int
        Mode number, 1 = lowest frequency of the stuck structure; the route
        starts from that mode at small amplitude and follows it.
    amplitudes : array_like or None
        Mass-normalised modal amplitudes (length * sqrt(mass)), positive and
        increasing; None: 61 log-spaced amplitudes from 0.1 to 100 times the
        amplitude at which the mode first loads a joint to its slip force
        (:func:`jointdyn.backbone._common.default_amplitudes`).
    harmonics : int, "auto" or None
        EPMC: the highest harmonic ``H`` (odd harmonics ``1, 3, .. H``), or
        ``"auto"`` to choose it per point for the method's `tolerance`;
        overrides the method object's. The describing function accepts only
        1 (or None); the quasi-static route none.

    Returns
    -------
    Backbone

    Raises
    ------
    ValueError, TypeError
        For bad arguments, naming them; a joint without a force law (a
        measured one) in a route that needs one (EPMC above one harmonic,
        QSMA) raises TypeError naming the joint.
    RuntimeError
        If the continuation fails (:class:`~jointdyn.backbone.continuation.ContinuationError`).
    """
    structure, release = _common.read_model(model)
    solver = _validate.method("method", method, METHODS, "backbone")
    mode = _common.check_mode(structure, mode)
    if amplitudes is None:
        _, shape = _common.stuck_mode(structure, mode, release)
        amplitudes = _common.default_amplitudes(structure, shape)
    else:
        amplitudes = _common.check_amplitudes(amplitudes)
    return solver.compute(structure, mode, amplitudes, release, harmonics)
