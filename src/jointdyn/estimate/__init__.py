"""Approximate methods: Half-Cycle, Amplitude Averaging and its modal form.

``estimate(model, t_end, method)`` returns a :class:`~jointdyn.results.DecayEstimate`
whose extrema compare one to one with those of
:func:`jointdyn.simulate.simulate`.
"""

from __future__ import annotations

from jointdyn import _validate
from jointdyn.estimate.averaging import AmplitudeAveraging, linearize
from jointdyn.estimate.half_cycle import HalfCycle, instantaneous_properties
from jointdyn.estimate.modal import ModalAmplitudeAveraging
from jointdyn.results import DecayEstimate
from jointdyn.structure import Model

METHODS = {
    "half-cycle": HalfCycle,
    "amplitude-averaging": AmplitudeAveraging,
    "modal-amplitude-averaging": ModalAmplitudeAveraging,
}

__all__ = [
    "estimate",
    "METHODS",
    "HalfCycle",
    "AmplitudeAveraging",
    "ModalAmplitudeAveraging",
    "linearize",
    "instantaneous_properties",
]


def resolve_method(method, registry: dict, what: str):
    """A method object from a name in `registry` or a configured instance."""
    if isinstance(method, str):
        if method not in registry:
            raise ValueError(f"`method` must be one of {sorted(registry)}, got {method!r}")
        return registry[method]()
    if isinstance(method, tuple(registry.values())):
        return method
    raise TypeError(f"`method` must be a {what} method name or object, got {type(method).__name__}")


def estimate(model: Model, t_end: float, method="amplitude-averaging") -> DecayEstimate:
    """Predict the free decay of `model` up to `t_end` with an approximate method.

    Parameters
    ----------
    model : Model
    t_end : float
        End time (time), > 0.
    method : str or method object
        ``"half-cycle"``, ``"amplitude-averaging"``,
        ``"modal-amplitude-averaging"``, or a configured :class:`HalfCycle` /
        :class:`AmplitudeAveraging` / :class:`ModalAmplitudeAveraging`.
        For a structure with more than one DOF, Amplitude Averaging (by name
        or object) means the modal method with its default variant, keeping
        the object's `frequency` and `n_envelope`.

    Returns
    -------
    DecayEstimate
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    t_end = _validate.positive("t_end", t_end)
    solver = resolve_method(method, METHODS, "estimate")
    if isinstance(solver, AmplitudeAveraging) and model.structure.n_dof > 1:
        solver = ModalAmplitudeAveraging(frequency=solver.frequency, n_envelope=solver.n_envelope)
    return solver.estimate(model, t_end)
