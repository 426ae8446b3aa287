"""Argument checks shared by the model constructors.

Every check raises ``ValueError`` or ``TypeError`` whose message names the
argument and states the requirement, e.g. `` `slip_force` must be positive,
got -1.0``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np


def real_scalar(name: str, value) -> float:
    """Return `value` as a finite float, or raise naming `name`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be finite, got {value}")
    return value


def positive(name: str, value) -> float:
    """Return `value` as a float > 0, or raise naming `name`."""
    value = real_scalar(name, value)
    if value <= 0.0:
        raise ValueError(f"`{name}` must be positive, got {value}")
    return value


def non_negative(name: str, value) -> float:
    """Return `value` as a float >= 0, or raise naming `name`."""
    value = real_scalar(name, value)
    if value < 0.0:
        raise ValueError(f"`{name}` must be non-negative, got {value}")
    return value


def finite_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """Return `value` as a float array with no NaN or inf, or raise naming `name`."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise TypeError(f"`{name}` must be an array of real numbers ({error})") from None
    if ndim is not None and array.ndim != ndim:
        raise ValueError(f"`{name}` must have {ndim} dimension(s), got shape {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"`{name}` must contain only finite numbers")
    array.setflags(write=False)
    return array
