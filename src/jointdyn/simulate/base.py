"""The contract of a time integration method: :class:`Integrator`."""

from __future__ import annotations

import abc
from typing import ClassVar


class Integrator(abc.ABC):
    """Base class of the time integration methods of :func:`jointdyn.simulate.simulate`.

    A method is a frozen dataclass holding its options (validated in
    ``__post_init__``), registered by :attr:`name` in
    :data:`jointdyn.simulate.METHODS`. :func:`~jointdyn.simulate.simulate`
    validates the model, the end time and what to record, then calls
    :meth:`integrate`.

    The model is released at ``t = 0`` with zero velocity from its initial
    displacement, reached by a quasi-static push from rest (sliders from
    :meth:`~jointdyn.structure.JointElements.release`, NOTES.md §1); joints
    enter through their Jenkins elements
    (:meth:`~jointdyn.structure.Structure.joint_elements`). The shared
    plumbing (free-motion removal, extrema, history, the result) is in
    :mod:`jointdyn.simulate._common`.

    Attributes
    ----------
    name : str
        Registry name, also ``TimeResponse.method``.
    """

    name: ClassVar[str]

    @abc.abstractmethod
    def integrate(self, model, t_end: float, recording, progress=None):
        """Integrate `model` from release to `t_end` (time), recording what `recording` asks.

        Parameters
        ----------
        model : Model
        t_end : float
            End time (time), > 0.
        recording : jointdyn.simulate._common.Recording
            Validated output times, modes and tracked DOFs.
        progress : callable or None
            ``progress(done, total)`` for long runs
            (:class:`jointdyn.simulate._common.Progress` rate-limits it).

        Returns
        -------
        TimeResponse
            Extrema of the tracked DOFs (None for the others) and modal
            coordinates (``0 < t <= t_end``), stick/slip events, energy
            account, rest position if certain, final sliders, history.

        Raises
        ------
        ValueError
            If the run's predicted work exceeds the method's bound, naming
            the option that raises it (refused before starting).
        """
