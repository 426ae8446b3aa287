"""Time integration of structures with Jenkins joints.

One driver, :func:`simulate`, and one class per method in :data:`METHODS`:

- :class:`~jointdyn.simulate.exact.Exact` (``"exact"``): event-driven, each
  linear phase in closed form; exact up to round-off. The reference.
- :class:`~jointdyn.simulate.rk4.RK4` (``"rk4"``): fixed-step classical
  Runge-Kutta, the paper's reference; its order drops at stick/slip switches.
- :class:`~jointdyn.simulate.stuck_modal.StuckModal` (``"stuck-modal"``):
  fixed steps, exact in the modes of the all-stuck structure with the
  slider positions as held inputs; one eigen-decomposition in all, so it
  scales to many joints (the exact method decomposes once per stick/slip
  pattern). Fourth order in the step with located switches.

A method is a frozen dataclass holding its options, with a class attribute
``name`` and ``integrate(model, t_end, output_times, modes) -> TimeResponse``
(called by :func:`simulate` with validated arguments). Both return the same
:class:`~jointdyn.results.TimeResponse`, so comparing a method with the
exact one is one loop.
"""

from __future__ import annotations

import numpy as np

from jointdyn import _validate
from jointdyn.modes import default_t_end
from jointdyn.simulate import _phase
from jointdyn.simulate.exact import Exact
from jointdyn.simulate.rk4 import RK4
from jointdyn.simulate.stuck_modal import StuckModal
from jointdyn.structure import Model

#: Method names and their classes (default options).
METHODS = {"exact": Exact, "rk4": RK4, "stuck-modal": StuckModal}

__all__ = ["METHODS", "Exact", "RK4", "StuckModal", "simulate"]


def _extrema_dofs(structure, extrema_dofs):
    """Validated DOF indices whose extrema are tracked (int array)."""
    n = structure.n_dof
    if isinstance(extrema_dofs, str):
        if extrema_dofs != "all":
            raise ValueError(f"`extrema_dofs` must be 'all' or a sequence of DOF indices or names, got {extrema_dofs!r}")
        return np.arange(n)
    try:
        items = list(extrema_dofs)
    except TypeError:
        raise TypeError(
            f"`extrema_dofs` must be 'all' or a sequence of DOF indices or names, got {type(extrema_dofs).__name__}"
        ) from None
    names = {name: i for i, name in enumerate(structure.dof_names)}
    out = []
    for item in items:
        if isinstance(item, str):
            if item not in names:
                raise ValueError(f"`extrema_dofs`: no DOF named {item!r}")
            out.append(names[item])
        elif isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= item < n:
                raise ValueError(f"`extrema_dofs`: DOF index {item} is outside [0, {n - 1}]")
            out.append(int(item))
        else:
            raise TypeError(f"`extrema_dofs` entries must be DOF indices (int) or names (str), got {item!r}")
    if len(set(out)) != len(out):
        raise ValueError("`extrema_dofs` must not repeat a DOF")
    return np.array(sorted(out), dtype=int)


def simulate(model: Model, t_end: float | None = None, method="exact", output_times=None, modes=None,
             extrema_dofs="all"):
    """Transient response of `model` released from its initial displacement.

    The structure is pushed quasi-statically from rest to
    ``model.initial_displacement`` (sliders from
    :meth:`~jointdyn.structure.Structure.release_sliders`, NOTES.md §1) and
    released with zero velocity at ``t = 0``.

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

    Returns
    -------
    TimeResponse
        Extrema per DOF (``0 < t <= t_end``), stick/slip events, energy
        account, rest position (if no joint can slip again), optional
        history. The exact method also attaches ``result.diagnostics``, a dict of
        cost counters (``n_factorizations``: pattern decompositions computed,
        ``n_patterns``, ``n_fallback_phases``).

    Raises
    ------
    TypeError
        If a joint is not a Jenkins joint (a measured joint has only a
        describing function), or `method` is not a method.
    ValueError
        For a non-positive `t_end`, an unknown method name, or badly shaped
        `output_times` / `modes`.

    Notes
    -----
    Equation of motion (NOTES.md §1, paper Eq. 1 for one DOF)::

        M x'' + C x' + K x = - sum_j b_j f_j,   f_j = k_j (b_j @ x - y_j),  |f_j| <= muN_j
    """
    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    t_end = default_t_end(model.structure) if t_end is None else _validate.positive("t_end", t_end)
    solver = _validate.method("method", method, METHODS, "time integration")
    model.structure.joint_elements()  # TypeError for a joint without a force law
    n = model.structure.n_dof
    if output_times is not None:
        output_times = _validate.finite_array("output_times", output_times, ndim=1)
        if output_times.size and (output_times[0] < 0.0 or output_times[-1] > t_end):
            raise ValueError(f"`output_times` must lie in [0, t_end] = [0, {t_end}]")
        if np.any(np.diff(output_times) <= 0.0):
            raise ValueError("`output_times` must be strictly increasing")
        output_times = np.array(output_times)
    if modes is not None:
        modes = _validate.finite_array("modes", modes)
        if modes.ndim == 1:
            modes = modes.reshape(n, 1) if modes.size == n else modes
        if modes.ndim != 2 or modes.shape[0] != n:
            raise ValueError(f"`modes` must have shape (n_dof, n_modes) = ({n}, n_modes), got {modes.shape}")
    tracked = _extrema_dofs(model.structure, extrema_dofs)
    if isinstance(solver, Exact):
        # the exact integrator takes one Jenkins element per joint: a joint of several elements (a
        # discretised Iwan joint) is integrated as that many joints on its connection vector
        model = Model(model.structure.elements_as_joints(), model.initial_displacement, model.name)
    return solver.integrate(model, t_end, output_times, modes, tracked)
