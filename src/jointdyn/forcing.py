"""Harmonic external forcing on named DOFs: :class:`HarmonicForce`.

The load is ``f(t) = F cos(omega t)``: one amplitude per forced DOF, all in
phase, at one angular frequency. The forced response
(:func:`jointdyn.forced.forced_response`) takes it with or without
`omega` (it sweeps the frequency itself); a time integrator takes it with
`omega` set. This module depends only on the validation helpers, so any
layer can import it.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from jointdyn import _validate


@dataclass(frozen=True)
class HarmonicForce:
    """A harmonic load ``f(t) = F cos(omega t)`` (force), validated once.

    Parameters
    ----------
    amplitudes : mapping of str to float, or array_like of shape (n_dof,)
        The amplitude ``F_d`` of each forced DOF (force): a mapping from
        DOF names to amplitudes (DOFs not named are not forced), or the full
        vector ``F`` in the structure's DOF order. Finite, not all zero.
        Stored read-only (a mapping keeps its order).
    omega : float or None
        Angular frequency (rad/s), > 0; None for a load whose frequency the
        caller sets (a frequency sweep).

    Raises
    ------
    TypeError, ValueError
        Naming the field: a DOF name that is not a non-empty string, an
        amplitude that is not a finite real number, all amplitudes zero, a
        non-positive `omega`.

    Examples
    --------
    >>> force = HarmonicForce({"x1": 0.1})
    >>> force.vector(("x1", "x2"))
    array([0.1, 0. ])
    """

    amplitudes: object
    omega: float | None = None

    def __post_init__(self):
        amplitudes = self.amplitudes
        if isinstance(amplitudes, Mapping):
            if not amplitudes:
                raise ValueError("`amplitudes` must name at least one forced DOF")
            checked = {}
            for name, value in amplitudes.items():
                if not isinstance(name, str) or not name:
                    raise TypeError(f"`amplitudes` keys must be DOF names (non-empty str), got {name!r}")
                checked[name] = _validate.real_scalar(f"amplitudes[{name!r}]", value)
            if not any(checked.values()):
                raise ValueError("`amplitudes` must not all be zero (an unforced structure stays at rest)")
            stored = MappingProxyType(checked)
        else:
            if isinstance(amplitudes, (str, bytes)) or isinstance(amplitudes, numbers.Number):
                raise TypeError("`amplitudes` must be a mapping of DOF names to amplitudes or a vector, got "
                                f"{type(amplitudes).__name__} {amplitudes!r}")
            stored = _validate.bounded_array("amplitudes", amplitudes)
            if stored.ndim != 1 or stored.size == 0:
                raise ValueError(f"`amplitudes` as a vector must be 1-D with one entry per DOF, got shape "
                                 f"{stored.shape}")
            if not np.any(stored):
                raise ValueError("`amplitudes` must not all be zero (an unforced structure stays at rest)")
        object.__setattr__(self, "amplitudes", stored)
        if self.omega is not None:
            object.__setattr__(self, "omega", _validate.positive("omega", self.omega))

    @property
    def named(self) -> bool:
        """True if the amplitudes are given by DOF name."""
        return isinstance(self.amplitudes, Mapping)

    def vector(self, dof_names) -> np.ndarray:
        """The amplitude vector ``F`` (force) in the order of `dof_names`, shape (n_dof,).

        Parameters
        ----------
        dof_names : sequence of str
            The structure's DOF names (``structure.dof_names``).

        Raises
        ------
        ValueError
            For a DOF name the structure does not have, or a vector of the
            wrong length.
        """
        names = tuple(dof_names)
        if not self.named:
            if self.amplitudes.size != len(names):
                raise ValueError(f"`amplitudes` has {self.amplitudes.size} entries but the structure has "
                                 f"{len(names)} DOFs")
            return np.array(self.amplitudes, dtype=float)
        unknown = [name for name in self.amplitudes if name not in names]
        if unknown:
            raise ValueError(f"`amplitudes`: unknown DOF {unknown[0]!r}; DOFs are {list(names)[:10]}"
                             + (" ..." if len(names) > 10 else ""))
        out = np.zeros(len(names))
        for name, value in self.amplitudes.items():
            out[names.index(name)] = value
        return out

    def scaled(self, factor: float) -> "HarmonicForce":
        """The same load with every amplitude multiplied by `factor` (-), a real number other than 0."""
        factor = _validate.real_scalar("factor", factor)
        if factor == 0.0:
            raise ValueError("`factor` must not be zero")
        if self.named:
            return HarmonicForce({name: factor * value for name, value in self.amplitudes.items()}, self.omega)
        return HarmonicForce(factor * self.amplitudes, self.omega)

    def with_omega(self, omega: float | None) -> "HarmonicForce":
        """The same amplitudes at angular frequency `omega` (rad/s)."""
        return HarmonicForce(self.amplitudes, omega)

    def at(self, dof_names, time) -> np.ndarray:
        """``F cos(omega t)`` (force) at `time`, shape ``(n_dof,) + time.shape``; needs `omega`."""
        if self.omega is None:
            raise ValueError("the load has no `omega`; set it with `with_omega`")
        t = np.asarray(time, dtype=float)
        return np.multiply.outer(self.vector(dof_names), np.cos(self.omega * t))

    def to_dict(self, dof_names=None) -> dict:
        """``{DOF name: amplitude}`` of the forced DOFs (zeros left out); a vector load needs `dof_names`."""
        if self.named:
            return {name: float(value) for name, value in self.amplitudes.items()}
        if dof_names is None:
            raise ValueError("a load given as a vector needs `dof_names` to be written by name")
        return {name: float(value) for name, value in zip(dof_names, self.vector(dof_names)) if value != 0.0}

    def label(self, dof_names=None) -> str:
        """``"x1=0.1, x2=0.05"`` for legends and summaries."""
        items = self.to_dict(dof_names).items()
        text = ", ".join(f"{name}={value:.4g}" for name, value in items)
        return text if self.omega is None or not math.isfinite(self.omega) else f"{text} at {self.omega:.6g} rad/s"


def as_harmonic_force(name: str, value) -> HarmonicForce:
    """`value` as a :class:`HarmonicForce`: one already, or its `amplitudes` (a mapping or a vector)."""
    if isinstance(value, HarmonicForce):
        return value
    try:
        return HarmonicForce(value)
    except (TypeError, ValueError) as error:
        raise type(error)(f"`{name}`: {error}") from None
