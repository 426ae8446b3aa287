"""Nastran OP4 matrix files, read with pyNastran (the optional ``op4`` extra).

``pip install 'jointdyn[op4]'`` installs pyNastran; pyNastran 1.4 requires
numpy < 2, so it may replace a newer numpy in the environment. ASCII and
binary OP4 files, dense and sparse (BIGMAT) storage, are read by
:func:`pyNastran.op4.op4.read_op4`. An OP4 file holds matrices only: the DOF
map (the order of the analysis set, e.g. from the ``USET`` table) comes from
a separate ``node, direction`` file or is given.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sparse

from jointdyn.fe.dof_map import DofMap, read_dof_map
from jointdyn.fe.matrices import FEMatrices

_SYMMETRIC_FORM = 6


def _read_op4(path: Path) -> dict:
    try:
        from pyNastran.op4.op4 import read_op4
    except ImportError:
        raise ImportError("reading Nastran OP4 files needs pyNastran: pip install 'jointdyn[op4]'") from None
    try:
        from cpylog import SimpleLogger

        log = SimpleLogger(level="error")
    except ImportError:  # older pyNastran without cpylog
        log = None
    try:
        return read_op4(str(path), debug=False, log=log)
    except Exception as error:  # pyNastran raises several types for a corrupt file
        raise ValueError(f"cannot read {path.name} as a Nastran OP4 file: {error}") from None


def _full(matrix):
    """A form-6 (symmetric) matrix stored as one triangle, completed; else unchanged."""
    data = matrix.data
    form = getattr(matrix, "form", None)
    if form != _SYMMETRIC_FORM:
        return data
    array = sparse.csr_matrix(data)
    lower, upper = sparse.tril(array, k=-1), sparse.triu(array, k=1)
    if lower.nnz and upper.nnz:
        return data
    return (array + lower.T + upper.T).tocsr()


def read_nastran_op4(path, mass: str, stiffness: str, damping: str | None = None,
                     dof_map: DofMap | str | Path | None = None) -> FEMatrices:
    """FE matrices from a Nastran OP4 file.

    Parameters
    ----------
    path : str or Path
        The ``.op4`` file (ASCII or binary).
    mass, stiffness : str
        Names of the mass (mass) and stiffness (force/length) matrices in
        the file, e.g. ``"MAA"`` and ``"KAA"``.
    damping : str or None
        Name of the viscous damping matrix (force*time/length), e.g. ``"BAA"``.
    dof_map : DofMap or str or Path or None
        The DOF map, or a file of ``node, direction`` lines; None gives
        generalised coordinates ``q1 .. qn``.

    Returns
    -------
    FEMatrices
        Checked (shape, symmetry, definiteness, finite, real). A symmetric
        (form 6) matrix stored as one triangle is completed first.

    Raises
    ------
    ImportError
        Without pyNastran.
    ValueError
        For a missing matrix (the message lists those in the file), an
        unreadable file, and every check of :class:`FEMatrices`.
    """
    path = Path(path)
    contents = _read_op4(path)
    wanted = {"mass": mass, "stiffness": stiffness}
    if damping is not None:
        wanted["damping"] = damping
    matrices = {}
    for label, name in wanted.items():
        if not isinstance(name, str):
            raise TypeError(f"`{label}` must be a matrix name, got {type(name).__name__}")
        if name not in contents:
            raise ValueError(f"{path.name} has no matrix {name!r} for `{label}`; its matrices are {sorted(contents)}")
        matrices[label] = _full(contents[name])
    if dof_map is None:
        dof_map = DofMap.generalised(int(np.shape(matrices["mass"])[0]))
    elif not isinstance(dof_map, DofMap):
        dof_map = read_dof_map(dof_map)
    return FEMatrices(matrices["mass"], matrices["stiffness"], matrices.get("damping"), dof_map, source=str(path))
