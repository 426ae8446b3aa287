"""Steady-state forced response: amplitude against forcing frequency, with stability.

``forced_response(model, force=..., omega=(lo, hi), harmonics=..., method=...)``
returns a :class:`~jointdyn.results.forced.ForcedResponse`, one curve per
force level, for the load ``F cos(Omega t)`` on named DOFs
(:class:`~jointdyn.forcing.HarmonicForce`). Methods (:data:`METHODS`):

- ``"hb"`` (:class:`HarmonicBalance`, the default): multi-harmonic balance
  with the joints' steady hysteresis by the backbone core's AFT (exact for
  Jenkins and Iwan joints, analytic Jacobians), pseudo-arclength
  continuation in frequency through folds and corners, stability of every
  point from the exact monodromy of the piecewise-linear variational
  equation (:mod:`jointdyn.forced.floquet`) or by Hill's method
  (:mod:`jointdyn.forced.stability`), optionally on a Ritz reduction of a
  large structure;
- ``"backbone"`` (:class:`BackboneSynthesis`): single nonlinear mode
  theory, the resonance of one mode synthesised in closed form from its
  backbone by any route (:func:`jointdyn.backbone.backbone`), with the slow
  flow's stability: near-instant, for comparison with the full balance.
"""

from __future__ import annotations

from collections.abc import Mapping

from jointdyn import _validate
from jointdyn.backbone._common import read_model
from jointdyn.forced.harmonic_balance import ForcedResponseError, HarmonicBalance
from jointdyn.forced.synthesis import BackboneSynthesis
from jointdyn.forcing import HarmonicForce, as_harmonic_force
from jointdyn.results.forced import ForcedResponse, ResponseCurve, TurningPoint

#: Method names and their classes (default options).
METHODS = {"hb": HarmonicBalance, "backbone": BackboneSynthesis}

__all__ = ["forced_response", "METHODS", "HarmonicBalance", "BackboneSynthesis", "ForcedResponse", "ResponseCurve",
           "TurningPoint", "HarmonicForce", "ForcedResponseError"]


def forced_response(model, force, omega, harmonics: int | None = None, method="hb") -> ForcedResponse:
    """The steady response to ``F cos(Omega t)`` for ``lo <= Omega <= hi``, at one or several force levels.

    Parameters
    ----------
    model : Model or Structure
        The structure (a model's release state is not used).
    force : HarmonicForce, mapping, array_like, or a list or tuple of them
        The load: a :class:`~jointdyn.forcing.HarmonicForce`, or its
        amplitudes (``{DOF name: amplitude}`` or the full vector; force).
        A list or tuple of loads (each a HarmonicForce or a mapping) gives
        one curve per load: a sweep over force levels in one call.
    omega : (float, float)
        ``(lo, hi)``, the forcing frequency range (rad/s), ``0 < lo < hi``.
    harmonics : int or None
        Highest harmonic ``H`` of the balance (>= 1), overriding the method
        object's (default 7); for ``"backbone"`` the EPMC route's ``H``.
    method : str or method object
        ``"hb"`` (default), ``"backbone"``, or a configured
        :class:`HarmonicBalance` / :class:`BackboneSynthesis`.

    Returns
    -------
    ForcedResponse

    Raises
    ------
    ValueError, TypeError
        For bad arguments, naming them (a joint without a force law above
        one harmonic raises TypeError naming the joint).
    RuntimeError
        If the continuation fails (:class:`ForcedResponseError`).

    Examples
    --------
    >>> import jointdyn
    >>> model = jointdyn.examples.single_dof(0.5)
    >>> response = jointdyn.forced_response(model, force={"x1": 0.3}, omega=(0.6, 1.2), harmonics=3)
    >>> response.curves[0].peak(0)[1] > 1.0
    True
    """
    structure, _ = read_model(model)
    solver = _validate.method("method", method, METHODS, "forced-response")
    forces = _forces(force)
    for index, item in enumerate(forces):
        try:
            item.vector(structure.dof_names)  # names and length checked here, once
        except ValueError as error:
            label = "force" if len(forces) == 1 else f"force[{index}]"
            raise ValueError(f"`{label}`: {error}") from None
    omega_range = _omega_range(omega)
    if harmonics is not None:
        harmonics = _validate.integer("harmonics", harmonics, 1)
    return solver.compute(structure, forces, omega_range, harmonics)


def _forces(force) -> tuple:
    """`force` as a tuple of HarmonicForce (one per level)."""
    if isinstance(force, (list, tuple)) and force and all(isinstance(f, (HarmonicForce, Mapping)) for f in force):
        return tuple(as_harmonic_force(f"force[{i}]", f) for i, f in enumerate(force))
    if isinstance(force, (list, tuple)) and not force:
        raise ValueError("`force` must hold at least one load")
    return (as_harmonic_force("force", force),)


def _omega_range(omega) -> tuple[float, float]:
    try:
        lo, hi = omega
    except (TypeError, ValueError):
        raise TypeError(f"`omega` must be a pair (lo, hi) of angular frequencies, got {omega!r}") from None
    lo = _validate.positive("omega[0]", lo)
    hi = _validate.positive("omega[1]", hi)
    if hi <= lo:
        raise ValueError(f"`omega` must be increasing (lo < hi), got ({lo}, {hi})")
    return lo, hi
