"""What a design sweep returns: :class:`SweepTable`."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Text columns of a sweep table (every other column is numeric).
TEXT_COLUMNS = ("error",)


@dataclass(frozen=True, eq=False)
class SweepTable:
    """The rows of a sweep, sorted by point.

    Attributes
    ----------
    columns : tuple of str
        Column names (see :mod:`jointdyn.sweep`).
    rows : tuple of tuple
        One per finished point, sorted by ``point``; values are int, float,
        str, or None for an empty cell (its reason in ``error``).
    n_points : int
        Points of the full grid (``len(rows) < n_points`` for an interrupted sweep).
    n_amplitudes : int
        Releases per load (``point % n_amplitudes`` is the release index).
    joints : tuple of str
        Swept joints.
    modes : tuple of int
        Tabulated modes (1 = lowest).
    mode_labels : tuple of str
        Their column labels.
    method : str
        Integrator name.
    path : Path or None
        Where the table is stored.
    n_computed : int
        Points computed by the call that returned this table.
    n_resumed : int
        Points read back from an earlier, interrupted run.
    wall_time_s : float
        Wall time of that call (s).
    """

    columns: tuple
    rows: tuple
    n_points: int
    n_amplitudes: int
    joints: tuple
    modes: tuple
    mode_labels: tuple
    method: str
    path: Path | None = None
    n_computed: int = 0
    n_resumed: int = 0
    wall_time_s: float = 0.0

    @property
    def complete(self) -> bool:
        """Whether every grid point has its row."""
        return len(self.rows) == self.n_points

    @property
    def n_errors(self) -> int:
        """Rows with a non-empty ``error``."""
        index = self.columns.index("error")
        return sum(1 for row in self.rows if row[index])

    def column(self, name: str) -> np.ndarray:
        """Column `name`: float array (NaN marks an empty cell; ``error`` says why), or str array for ``error``."""
        if name not in self.columns:
            raise ValueError(f"unknown column {name!r}; columns are {list(self.columns)}")
        index = self.columns.index(name)
        if name in TEXT_COLUMNS:
            return np.array([row[index] for row in self.rows], dtype=str)
        return np.array([np.nan if row[index] is None else row[index] for row in self.rows], dtype=float)

    def records(self) -> list[dict]:
        """The rows as dicts, column name -> value."""
        return [dict(zip(self.columns, row)) for row in self.rows]

    def plot(self, ax=None, mode: int | None = None, quantity: str = "zeta_friction"):
        """Measured and AA-predicted damping ratio of `mode` against slip force, one curve per release.

        Parameters
        ----------
        mode : int or None
            One of :attr:`modes`; None for the first.
        quantity : {"zeta_friction", "zeta"}
            Friction or total damping ratio.
        """
        from jointdyn.plot import sweep

        return sweep.plot_sweep(self, ax=ax, mode=mode, quantity=quantity)


