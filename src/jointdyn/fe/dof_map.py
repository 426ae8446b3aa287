"""Which node and direction each row of a finite-element matrix belongs to.

A DOF is either nodal, a node id with one of the directions ``x, y, z, rx,
ry, rz`` (component numbers 1 to 6 of Nastran and CalculiX), or a
generalised coordinate ``q1, q2, ...`` (the fixed-interface modal
coordinates of a Craig-Bampton model). Model files name nodal DOFs as
``"node 1203 x"``; the DOF names of the structure are ``"n1203.x"`` and
``"q1"``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

#: Direction names in the order of their component numbers 1..6.
DIRECTIONS = ("x", "y", "z", "rx", "ry", "rz")
#: Code of a generalised coordinate (``q``); its "node" is its number.
GENERALISED = 0

_LABEL = re.compile(r"^\s*node\s+(-?\d+)\s+(\S+)\s*$", re.IGNORECASE)
_NAME = re.compile(r"^n(\d+)\.([a-z]+)$")
_MODAL = re.compile(r"^q(\d+)$")


def direction_code(direction) -> int:
    """Component number 1..6 of `direction` (a name such as ``"x"`` or a number 1..6)."""
    if isinstance(direction, str):
        text = direction.strip().lower()
        if text in DIRECTIONS:
            return DIRECTIONS.index(text) + 1
        if text.isdigit() and 1 <= int(text) <= 6:
            return int(text)
    elif isinstance(direction, (int, np.integer)) and not isinstance(direction, bool) and 1 <= direction <= 6:
        return int(direction)
    raise ValueError(f"direction must be one of {', '.join(DIRECTIONS)} (or component 1..6), got {direction!r}")


def parse_label(label: str) -> tuple[int, int]:
    """``(node, code)`` of a label ``"node 1203 x"``.

    Raises
    ------
    ValueError
        If `label` is not ``"node <id> <direction>"`` or the direction is unknown.
    """
    if not isinstance(label, str):
        raise TypeError(f"a DOF label must be a string such as 'node 12 x', got {type(label).__name__}")
    match = _LABEL.match(label)
    if match is None:
        raise ValueError(f"a DOF label must read 'node <id> <direction>', e.g. 'node 12 x', got {label!r}")
    return int(match.group(1)), direction_code(match.group(2))


def is_label(text) -> bool:
    """Whether `text` is written as a node label (``"node ..."``), well formed or not."""
    return isinstance(text, str) and text.strip().lower().startswith("node ")


@dataclass(frozen=True)
class DofMap:
    """Node id and direction of every DOF, in matrix row order.

    Parameters
    ----------
    nodes : array_like of int, shape (n_dof,)
        Node id of each DOF (>= 1); for a generalised coordinate its number.
    directions : array_like of int, shape (n_dof,)
        Component 1..6 (``x, y, z, rx, ry, rz``), or 0 for a generalised
        coordinate. Each (node, direction) pair appears once.
    """

    nodes: np.ndarray
    directions: np.ndarray

    def __post_init__(self):
        nodes = np.asarray(self.nodes)
        directions = np.asarray(self.directions)
        for name, array in (("nodes", nodes), ("directions", directions)):
            if array.ndim != 1:
                raise ValueError(f"`{name}` must be one-dimensional, got shape {array.shape}")
            if array.size and not np.issubdtype(array.dtype, np.integer):
                if not (np.issubdtype(array.dtype, np.floating) and np.all(array == np.round(array))):
                    raise TypeError(f"`{name}` must hold integers, got {array.dtype}")
        nodes = nodes.astype(np.int64)
        directions = directions.astype(np.int64)
        if nodes.shape != directions.shape:
            raise ValueError(f"`nodes` and `directions` must have the same length, got {nodes.size} and "
                             f"{directions.size}")
        if nodes.size and nodes.min() < 1:
            raise ValueError(f"node ids must be >= 1, got {int(nodes.min())}")
        if directions.size and (directions.min() < 0 or directions.max() > 6):
            bad = directions[(directions < 0) | (directions > 6)][0]
            raise ValueError(f"directions must be components 1..6 (x, y, z, rx, ry, rz) or 0 (generalised), "
                             f"got {int(bad)}")
        keys = nodes * 8 + directions
        order = np.argsort(keys, kind="stable")
        sorted_keys = keys[order]
        repeated = np.flatnonzero(np.diff(sorted_keys) == 0)
        if repeated.size:
            i = order[repeated[0]]
            raise ValueError(f"the DOF map lists {self._describe(int(nodes[i]), int(directions[i]))} twice")
        for name, value in (("nodes", nodes), ("directions", directions), ("_order", order),
                            ("_sorted_keys", sorted_keys)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @staticmethod
    def _describe(node: int, code: int) -> str:
        return f"q{node}" if code == GENERALISED else f"node {node} {DIRECTIONS[code - 1]}"

    @classmethod
    def from_pairs(cls, pairs) -> "DofMap":
        """A map from ``(node, direction)`` pairs; a direction is a name or a component 1..6."""
        nodes, codes = [], []
        for i, pair in enumerate(pairs):
            try:
                node, direction = pair
            except (TypeError, ValueError):
                raise ValueError(f"DOF map entry {i + 1} must be a (node, direction) pair, got {pair!r}") from None
            if isinstance(node, (bool, np.bool_)) or not float(node).is_integer():
                raise ValueError(f"DOF map entry {i + 1}: node id must be an integer, got {node!r}")
            nodes.append(int(node))
            try:
                codes.append(direction_code(direction))
            except ValueError as error:
                raise ValueError(f"DOF map entry {i + 1}: {error}") from None
        return cls(np.array(nodes, dtype=np.int64), np.array(codes, dtype=np.int64))

    @classmethod
    def generalised(cls, n: int) -> "DofMap":
        """``n`` generalised coordinates ``q1 .. qn``."""
        return cls(np.arange(1, n + 1), np.zeros(n, dtype=np.int64))

    @property
    def n_dof(self) -> int:
        return int(self.nodes.size)

    def __len__(self) -> int:
        return self.n_dof

    def _lookup(self, node: int, code: int) -> int:
        key = node * 8 + code
        position = int(np.searchsorted(self._sorted_keys, key))
        if position < self._sorted_keys.size and self._sorted_keys[position] == key:
            return int(self._order[position])
        return -1

    def index(self, node: int, direction) -> int:
        """Row of the DOF of `node` in `direction` (a name or component 1..6).

        Raises
        ------
        ValueError
            For an unknown node, or a direction the node has no DOF in (for
            example a constrained one).
        """
        code = direction_code(direction)
        found = self._lookup(int(node), code)
        if found >= 0:
            return found
        at_node = self.directions[(self.nodes == int(node)) & (self.directions > 0)]
        if at_node.size == 0:
            nodal = self.nodes[self.directions > 0]
            span = f"{int(nodal.min())}..{int(nodal.max())}, {np.unique(nodal).size} nodes" if nodal.size else "none"
            raise ValueError(f"unknown node {int(node)}: the model has no DOF at it (nodes {span})")
        have = ", ".join(DIRECTIONS[c - 1] for c in sorted(at_node))
        raise ValueError(f"node {int(node)} has no DOF in direction {DIRECTIONS[code - 1]!r} (it is constrained or "
                         f"not in the model); its DOFs are {have}")

    def find(self, text: str) -> int:
        """Row of a DOF written ``"node 1203 x"``, ``"n1203.x"`` or ``"q3"``."""
        if is_label(text):
            return self.index(*parse_label(text))
        if isinstance(text, str):
            match = _NAME.match(text.strip())
            if match:
                return self.index(int(match.group(1)), match.group(2))
            match = _MODAL.match(text.strip())
            if match:
                found = self._lookup(int(match.group(1)), GENERALISED)
                if found >= 0:
                    return found
                raise ValueError(f"unknown generalised coordinate {text!r}; the model has "
                                 f"{int(np.sum(self.directions == GENERALISED))}")
        raise ValueError(f"a DOF must be written 'node <id> <direction>' (e.g. 'node 12 x'), got {text!r}")

    def names(self) -> tuple:
        """DOF names: ``"n<node>.<direction>"`` and ``"q<k>"``."""
        return tuple(f"q{node}" if code == GENERALISED else f"n{node}.{DIRECTIONS[code - 1]}"
                     for node, code in zip(self.nodes.tolist(), self.directions.tolist()))

    def label(self, i: int) -> str:
        """``"node 1203 x"`` (or ``"q3"``) for row `i`."""
        return self._describe(int(self.nodes[i]), int(self.directions[i]))

    def take(self, rows) -> "DofMap":
        """The map of the DOFs in `rows`, in that order."""
        rows = np.asarray(rows, dtype=np.int64)
        return DofMap(self.nodes[rows], self.directions[rows])

    def append(self, other: "DofMap") -> "DofMap":
        """This map followed by `other`."""
        return DofMap(np.concatenate([self.nodes, other.nodes]), np.concatenate([self.directions, other.directions]))


def read_dof_map(path) -> DofMap:
    """Read a DOF map file: one ``node, direction`` pair per line.

    Fields are separated by a comma or white space; the direction is a name
    (``x, y, z, rx, ry, rz``) or a component number 1..6. Blank lines, lines
    starting with ``#`` and a first line ``node, direction`` are skipped.

    Parameters
    ----------
    path : str or Path
        The file; line ``k`` is matrix row ``k``.

    Returns
    -------
    DofMap
    """
    path = Path(path)
    pairs = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        fields = [f for f in re.split(r"[,\s]+", text) if f]
        if not pairs and [f.lower() for f in fields] == ["node", "direction"]:
            continue
        if len(fields) != 2 or not re.fullmatch(r"\d+", fields[0]):
            raise ValueError(f"{path.name} line {number}: expected 'node, direction', got {line.strip()!r}")
        try:
            pairs.append((int(fields[0]), direction_code(fields[1])))
        except ValueError as error:
            raise ValueError(f"{path.name} line {number}: {error}") from None
    if not pairs:
        raise ValueError(f"{path.name}: the DOF map is empty")
    try:
        return DofMap.from_pairs(pairs)
    except ValueError as error:
        raise ValueError(f"{path.name}: {error}") from None
