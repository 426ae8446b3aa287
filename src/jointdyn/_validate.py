"""Argument checks shared by the model constructors.

Every check raises ``ValueError`` or ``TypeError`` whose message names the
argument and states the requirement, e.g. `` `slip_force` must be positive,
got -1.0``.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

#: Largest magnitude of a model value (masses, stiffnesses, forces, lengths, times): products of two
#: must stay finite in double precision, with room for the sums of an integration.
MAGNITUDE_LIMIT = 1e100


def real_scalar(name: str, value) -> float:
    """Return `value` as a finite float of magnitude at most :data:`MAGNITUDE_LIMIT`, or raise naming `name`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"`{name}` must be a real number, got {type(value).__name__} {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"`{name}` must be finite, got {value}")
    if abs(value) > MAGNITUDE_LIMIT:
        raise ValueError(f"`{name}` must be of magnitude below {MAGNITUDE_LIMIT:g} (products of model values must "
                         f"stay finite), got {value:g}")
    return value


def bounded_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """:func:`finite_array` whose entries are at most :data:`MAGNITUDE_LIMIT` in magnitude."""
    array = finite_array(name, value, ndim)
    if array.size and float(np.max(np.abs(array))) > MAGNITUDE_LIMIT:
        raise ValueError(f"`{name}` must hold values of magnitude below {MAGNITUDE_LIMIT:g} (products of model "
                         f"values must stay finite), got {float(np.max(np.abs(array))):g}")
    return array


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


def integer(name: str, value, minimum: int) -> int:
    """Return `value` as an int >= `minimum`, or raise naming `name` (a bool is not an integer)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"`{name}` must be an integer, got {type(value).__name__} {value!r}")
    if value < minimum:
        raise ValueError(f"`{name}` must be an integer >= {minimum}, got {value}")
    return int(value)


def finite_array(name: str, value, ndim: int | None = None) -> np.ndarray:
    """Return `value` as a float array with no NaN or inf, or raise naming `name` (complex values refused)."""
    if np.iscomplexobj(value) or (isinstance(value, (list, tuple)) and any(isinstance(v, complex) for v in value)):
        raise TypeError(f"`{name}` must hold real numbers, got complex values")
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


def method(name: str, value, registry: dict, what: str):
    """A method object from a name in `registry` (default options) or a configured instance.

    Raises ValueError for an unknown name and TypeError for anything else,
    naming the argument `name` and listing the choices.
    """
    if isinstance(value, str):
        if value not in registry:
            raise ValueError(f"unknown `{name}` {value!r}; valid names are {sorted(registry)}")
        return registry[value]()
    if isinstance(value, tuple(registry.values())):
        return value
    raise TypeError(
        f"`{name}` must be one of {sorted(registry)} or a configured {what} method object "
        f"({', '.join(cls.__name__ for cls in registry.values())}), got {type(value).__name__}"
    )


def configure(name: str, registry: dict, options: dict, what: str, labels: dict | None = None):
    """``registry[name](**options)`` with the options that are not None; ValueError names an option that does not apply.

    For the command line: ``configure("rk4", simulate.METHODS, {"dt": 0.01, "n_modes": None}, "time integration",
    labels={"dt": "--dt", "n_modes": "--n-modes"})``; `labels` says how to name an option in the message.
    """
    import dataclasses

    if name not in registry:
        raise ValueError(f"unknown {what} method {name!r}; valid names are {sorted(registry)}")
    cls = registry[name]
    allowed = {field.name for field in dataclasses.fields(cls) if field.init}
    given = {key: value for key, value in options.items() if value is not None}
    labels = labels or {}
    for key in given:
        if key not in allowed:
            applies = sorted(label for label, cls_ in registry.items() if key in {f.name for f in dataclasses.fields(cls_)})
            raise ValueError(f"`{labels.get(key, key)}` does not apply to method {name!r}"
                             + (f" (only to {', '.join(applies)})" if applies else ""))
    return cls(**given)
