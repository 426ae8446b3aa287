"""Approximate methods: Half-Cycle, Amplitude Averaging, the slow flow of a backbone and the swing map, for any number of DOF.

``estimate(model, t_end, method)`` returns a :class:`~jointdyn.results.DecayEstimate`
whose extrema compare one to one with those of
:func:`jointdyn.simulate.simulate`. A single-DOF model is the one-mode
case: its rows are its DOF; a multi-DOF model's rows are its modes, found
by the modal linearisation (:class:`~jointdyn.estimate.modal.ModalLinearization`)
whose options the averaging methods take. The swing map
(:class:`~jointdyn.estimate.swing_map.SwingMap`) follows the half-swings with
the sliders' state carried over; its rows are the stuck modes.
"""

from __future__ import annotations

from jointdyn import _face, _validate
from jointdyn.modes import default_t_end
from jointdyn.estimate.amplitude_averaging import AmplitudeAveraging, modal_response, reconstruct
from jointdyn.estimate.backbone import BackboneEstimate
from jointdyn.estimate.averaging import linearize
from jointdyn.estimate.half_cycle import HalfCycle, instantaneous_properties
from jointdyn.estimate.modal import ModalIterationError, ModalLinearization
from jointdyn.estimate.swing_map import SwingMap
from jointdyn.results import DecayEstimate
from jointdyn.structure import Model

#: Method names and their classes (default options).
METHODS = {
    "half-cycle": HalfCycle,
    "amplitude-averaging": AmplitudeAveraging,
    "backbone": BackboneEstimate,
    "swing-map": SwingMap,
}

__all__ = [
    "estimate",
    "METHODS",
    "HalfCycle",
    "AmplitudeAveraging",
    "BackboneEstimate",
    "SwingMap",
    "ModalLinearization",
    "ModalIterationError",
    "linearize",
    "instantaneous_properties",
    "modal_response",
    "reconstruct",
]


def estimate(model: Model, t_end: float | None = None, method="amplitude-averaging") -> DecayEstimate:
    """Predict the free decay of `model` up to `t_end` with an approximate method.

    Parameters
    ----------
    model : Model
    t_end : float or None
        End time (time), > 0; None: the default span
        (:func:`jointdyn.modes.default_t_end`).
    method : str or method object
        ``"half-cycle"``, ``"amplitude-averaging"`` (default), ``"backbone"``
        (the slow flow of each mode's backbone), ``"swing-map"`` (half-swings
        with the sliders' state carried over), or a configured
        :class:`HalfCycle` / :class:`AmplitudeAveraging` /
        :class:`BackboneEstimate` / :class:`SwingMap`, e.g.
        ``AmplitudeAveraging(variant="appendix", n_modes=10)``,
        ``BackboneEstimate(route="epmc")``. The same method runs on any
        number of DOF (see the module docstring).

    Returns
    -------
    DecayEstimate
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    t_end = default_t_end(model.structure) if t_end is None else _validate.positive("t_end", t_end)
    solver = _validate.method("method", method, METHODS, "estimate")
    return solver.estimate(model, t_end)


_face.make_callable(__name__, estimate)
