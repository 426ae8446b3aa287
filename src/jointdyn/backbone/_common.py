"""What the backbone routes share: the structure, the mode they follow, the amplitude grid."""

from __future__ import annotations

import math
import numbers

import numpy as np

from jointdyn import _validate
from jointdyn.modes import DEGENERACY_TOLERANCE, align_repeated, clusters, eigenmodes, participation
from jointdyn.structure import Model, Structure

#: Points of the default amplitude grid (:func:`default_amplitudes`).
DEFAULT_POINTS = 61

#: The default grid spans these multiples of the mode's slip amplitude (:func:`slip_amplitude`).
DEFAULT_SPAN = (0.1, 100.0)


def read_model(model) -> tuple[Structure, np.ndarray | None]:
    """``(structure, release)`` of a Model or a Structure; the release is None when zero or absent."""
    if isinstance(model, Model):
        x0 = np.asarray(model.initial_displacement, dtype=float)
        return model.structure, (x0 if np.any(x0) else None)
    if isinstance(model, Structure):
        return model, None
    raise TypeError(f"`model` must be a Model or a Structure, got {type(model).__name__}")


def check_mode(structure: Structure, mode) -> int:
    """`mode` as an int in ``1 .. n_dof`` (1 = lowest)."""
    if isinstance(mode, bool) or not isinstance(mode, numbers.Integral):
        raise TypeError(f"`mode` must be an integer (1 = lowest), got {type(mode).__name__} {mode!r}")
    if not 1 <= mode <= structure.n_dof:
        raise ValueError(f"`mode` must be between 1 and n_dof = {structure.n_dof}, got {mode}")
    return int(mode)


def stuck_mode(structure: Structure, mode: int, release=None, stiffness=None) -> tuple[float, np.ndarray]:
    """``(omega^2, shape)`` of mode `mode` of the stuck structure, mass-normalised.

    A repeated frequency leaves the shape's direction in its cluster free;
    it is then aligned with the release when there is one
    (:func:`jointdyn.modes.align_repeated`), so a backbone of a model
    follows the motion its release excites.

    Parameters
    ----------
    stiffness : ndarray or None
        The stuck stiffness to use (default ``structure.stuck_stiffness()``).
    """
    omega2, shape, _ = stuck_cluster(structure, mode, release, stiffness)
    return omega2, shape


def stuck_cluster(structure: Structure, mode: int, release=None, stiffness=None):
    """``(omega^2, shape, partners)``: :func:`stuck_mode` and the other shapes of its repeated-frequency cluster.

    `partners` has shape ``(n_dof, m)`` (``m = 0`` for a simple frequency),
    mass-normalised and aligned like `shape` (so a release does not excite
    them); clusters as in :func:`jointdyn.modes.clusters` with
    :data:`~jointdyn.modes.DEGENERACY_TOLERANCE`.
    """
    stiffness = structure.stuck_stiffness() if stiffness is None else stiffness
    values, shapes = eigenmodes(stiffness, structure.mass, min(structure.n_dof, mode + 8))
    if release is not None:
        shapes = align_repeated(values, shapes, structure.mass, release)
    scale = max(float(np.max(np.abs(stiffness))), np.finfo(float).tiny)
    if values[0] <= 1e-12 * scale:
        raise ValueError("the structure with its joints stuck must have no rigid-body mode to have backbones "
                         "(stuck stiffness singular)")
    others = []
    for start, stop in clusters(values, DEGENERACY_TOLERANCE):
        if start <= mode - 1 < stop:
            others = [k for k in range(start, stop) if k != mode - 1]
    return float(values[mode - 1]), shapes[:, mode - 1].copy(), shapes[:, others].copy()


def slip_amplitude(structure: Structure, shape: np.ndarray) -> float:
    """The modal amplitude at which mode `shape` first loads a joint to its slip force (length sqrt(mass)).

    ``min_j (slip_force_j / stuck_stiffness_j) / |phi_j|`` over the joints
    the shape stretches (``phi_j = b_j . shape``); for a Jenkins joint the
    slip onset. inf if the shape stretches no joint.
    """
    phi = participation(structure, shape[:, None])[:, 0]
    values = [joint.slip_force / joint.stuck_stiffness / abs(p)
              for joint, p in zip(structure.joints, phi) if p != 0.0]
    return min(values, default=math.inf)


def linear_amplitude(structure: Structure, shape: np.ndarray) -> float:
    """The modal amplitude below which every joint the mode stretches is linear (``linear_limit / |phi_j|``)."""
    phi = participation(structure, shape[:, None])[:, 0]
    return min((joint.linear_limit / abs(p) for joint, p in zip(structure.joints, phi) if p != 0.0),
               default=math.inf)


def amplitude_ceiling(structure: Structure, shape: np.ndarray) -> float:
    """Largest modal amplitude every joint's describing function is known at (inf unless a joint has a range)."""
    phi = participation(structure, shape[:, None])[:, 0]
    tops = [joint.amplitude_range[1] / abs(p) for joint, p in zip(structure.joints, phi)
            if p != 0.0 and joint.amplitude_range is not None]
    return min(tops, default=math.inf)


def default_amplitudes(structure: Structure, shape: np.ndarray, n_points: int = DEFAULT_POINTS) -> np.ndarray:
    """The default grid: :data:`DEFAULT_POINTS` log-spaced amplitudes over :data:`DEFAULT_SPAN` times the slip amplitude.

    Capped at the joints' known range (a measured joint). ValueError if the
    mode stretches no joint (its backbone is linear; give amplitudes).
    """
    reference = slip_amplitude(structure, shape)
    if not math.isfinite(reference):
        raise ValueError("the mode stretches no joint, so it is linear and has no natural amplitude scale; "
                         "give `amplitudes`")
    low, high = DEFAULT_SPAN[0] * reference, DEFAULT_SPAN[1] * reference
    high = min(high, amplitude_ceiling(structure, shape))
    if high <= low:
        raise ValueError("the joints' known amplitude range is too narrow for the default grid; give `amplitudes`")
    return np.geomspace(low, high, n_points)


def check_amplitudes(amplitudes) -> np.ndarray:
    """`amplitudes` as a 1-D float array, positive and strictly increasing."""
    values = _validate.finite_array("amplitudes", amplitudes)
    values = np.atleast_1d(values).astype(float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"`amplitudes` must be a non-empty 1-D array, got shape {values.shape}")
    if np.any(values <= 0.0) or np.any(np.diff(values) <= 0.0):
        raise ValueError("`amplitudes` must be positive and strictly increasing")
    return values


def start_amplitude(structure: Structure, shape: np.ndarray, first: float) -> float:
    """An amplitude at which the mode is (nearly) linear, to start the continuation from.

    Half the linear amplitude when the joints have a linear range (the
    motion is then exactly the stuck mode), else ``1e-4`` of the slip
    amplitude; never above `first`.
    """
    linear = linear_amplitude(structure, shape)
    if 0.0 < linear < math.inf:
        return min(first, 0.5 * linear)
    reference = slip_amplitude(structure, shape)
    return min(first, 1e-4 * reference) if math.isfinite(reference) else first
