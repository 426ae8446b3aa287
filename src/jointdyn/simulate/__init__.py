"""Time integration of structures with Jenkins joints.

One driver, :func:`simulate`, and one class per method in :data:`METHODS`:

- :class:`~jointdyn.simulate.exact.Exact` (``"exact"``): event-driven, each
  linear phase in closed form; exact up to round-off. The reference. A
  single DOF runs entirely in closed form (switches and extrema too,
  :mod:`jointdyn.simulate._closed_form`).
- :class:`~jointdyn.simulate.rk4.RK4` (``"rk4"``): fixed-step classical
  Runge-Kutta, the paper's reference; its order drops at stick/slip switches.
  Steps between changes of joint state are computed in affine blocks.
- :class:`~jointdyn.simulate.stuck_modal.StuckModal` (``"stuck-modal"``):
  fixed steps, exact in the modes of the all-stuck structure with the
  slider positions as held inputs; one eigen-decomposition in all, so it
  scales to many joints (the exact method decomposes once per stick/slip
  pattern). Fourth order in the step with located switches.

A method is an :class:`~jointdyn.simulate.base.Integrator`: a frozen
dataclass holding its options, with a class attribute ``name`` and
``integrate(model, t_end, recording) -> TimeResponse`` (called by
:func:`simulate` with validated arguments; ``recording`` is a
:class:`~jointdyn.simulate._common.Recording`). All return the same
:class:`~jointdyn.results.TimeResponse`, so comparing a method with the
exact one is one loop.
"""

from __future__ import annotations

import dataclasses

from jointdyn import _face, _validate
from jointdyn.forcing import HarmonicForce
from jointdyn.modes import default_t_end
from jointdyn.simulate._common import HarmonicLoad, Recording
from jointdyn.simulate.base import Integrator
from jointdyn.simulate.exact import Exact
from jointdyn.simulate.rk4 import RK4
from jointdyn.simulate.stuck_modal import StuckModal
from jointdyn.structure import Model

#: Method names and their classes (default options).
METHODS = {"exact": Exact, "rk4": RK4, "stuck-modal": StuckModal}

__all__ = ["METHODS", "Exact", "Integrator", "RK4", "Recording", "StuckModal", "simulate"]


def simulate(model: Model, t_end: float | None = None, method="exact", output_times=None, modes=None,
             extrema_dofs="all", progress=None, force=None):
    """Transient response of `model` released from its initial displacement, free or under a harmonic load.

    The structure is pushed quasi-statically from rest to
    ``model.initial_displacement`` (sliders from
    :meth:`~jointdyn.structure.Structure.release_sliders`, NOTES.md §1) and
    released with zero velocity at ``t = 0``; with `force`, the load
    ``F cos(omega t)`` acts from ``t = 0`` on (a zero initial displacement
    starts the forced structure from rest).

    Parameters
    ----------
    model : Model
        Structure (Jenkins joints only) and initial displacement (length).
    t_end : float or None
        End time (time), > 0; None: :data:`~jointdyn.modes.DEFAULT_PERIODS`
        periods of the lowest stuck mode (:func:`jointdyn.modes.default_t_end`).
    method : str or method object
        ``"exact"`` (default), ``"rk4"``, ``"stuck-modal"``, or a configured
        ``Exact(...)`` / ``RK4(dt=...)`` / ``StuckModal(dt=...)``; see :data:`METHODS`.
    output_times : array_like or None, shape (n_times,)
        Increasing times in ``[0, t_end]`` (time) at which to return
        displacement and velocity. None: no time history.
    modes : array_like or None, shape (n_dof, n_modes)
        Mass-normalised mode shapes; then ``modal_extrema`` holds the extrema
        of the modal coordinates ``y_i = modes[:, i] @ M @ x``.
    extrema_dofs : "all" or sequence of int or str
        DOFs (indices or names) whose extrema are located; ``"all"``
        (default). On a large structure the extrema search of every DOF
        costs more than the integration; track the DOFs (or modes) you need.
        ``result.extrema[i]`` is None for a DOF not tracked.
    progress : callable or None
        ``progress(done, total)``, called about every 0.25 s of a run with
        the time reached and `t_end` (exact) or the steps done and their
        total (rk4, stuck-modal); the library never draws (the command line
        shows a bar from it). None: no reports.
    force : HarmonicForce or None
        External load ``F cos(omega t)`` (force; :class:`~jointdyn.forcing.HarmonicForce`
        with `omega` set, rad/time), the time origin at the release. None
        (default): free motion. Every method takes it: exact (each phase
        gains its particular solution, switches still located to
        round-off), stuck-modal (the particular solution of the stuck
        system), rk4 (the load in the right-hand side). The steady state's
        first harmonic: :meth:`~jointdyn.results.TimeResponse.steady_state`.

    Returns
    -------
    TimeResponse
        Extrema per DOF (``0 < t <= t_end``), stick/slip events, energy
        account (with the load's work when forced), rest position (if no
        joint can slip again; None when forced), optional history, the
        load. The exact method also attaches ``result.diagnostics``, a dict of
        cost counters (``n_factorizations``: pattern decompositions computed,
        ``n_patterns``, ``n_fallback_phases``; forced: ``t_certified``, the
        time from which no joint can slip again, or None).

    Raises
    ------
    TypeError
        If a joint is not a Jenkins joint (a measured joint has only a
        describing function), `method` is not a method, `progress` not
        callable or `force` not a HarmonicForce.
    ValueError
        For a non-positive `t_end`, an unknown method name, badly shaped
        `output_times` / `modes`, a `force` without `omega` or naming an
        unknown DOF, forcing at an undamped natural frequency of a
        stick/slip pattern met (no periodic particular solution; the message
        names both frequencies), or a run whose predicted work exceeds the
        method's bound (``max_steps`` of rk4 and stuck-modal, ``max_extrema``
        of exact when nothing damps the motion) or, for rk4, a step beyond
        its stability limit; the message names the option that raises it.
    RuntimeError
        If a numerical failure stops the run, or it records more extrema
        than the method's ``max_extrema``.

    Notes
    -----
    Equation of motion (NOTES.md §1, paper Eq. 1 for one DOF)::

        M x'' + C x' + K x = - sum_j b_j f_j + F cos(omega t),   f_j = k_j (b_j @ x - y_j),  |f_j| <= muN_j

    (``F = 0`` without `force`). Energy: ``initial + work = remaining +
    viscous + friction``, ``work = integral_0^t_end F^T v cos(omega t) dt``
    (:class:`~jointdyn.results.EnergyAccount`).
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    t_end = default_t_end(model.structure) if t_end is None else _validate.positive("t_end", t_end)
    solver = _validate.method("method", method, METHODS, "time integration")
    model.structure.joint_elements()  # TypeError for a joint without a force law
    recording = Recording.of(model.structure, t_end, output_times, modes, extrema_dofs)
    if progress is not None and not callable(progress):
        raise TypeError(f"`progress` must be a callable progress(done, total) or None, got {type(progress).__name__}")
    options = {} if progress is None else {"progress": progress}
    if force is None:
        return solver.integrate(model, t_end, recording, **options)
    load = _load(force, model.structure)
    response = solver.integrate(model, t_end, recording, force=load, **options)
    return dataclasses.replace(response, force=force)


def _load(force, structure) -> HarmonicLoad:
    """The validated `force` as the load of a run on `structure`."""
    if not isinstance(force, HarmonicForce):
        raise TypeError(f"`force` must be a HarmonicForce or None, got {type(force).__name__}")
    if force.omega is None:
        raise ValueError("`force` needs its `omega` (rad/time) for a time integration: HarmonicForce(..., omega=W)")
    try:
        return HarmonicLoad.of(force, structure)
    except ValueError as error:
        raise ValueError(f"`force`: {error}") from None


_face.make_callable(__name__, simulate)
