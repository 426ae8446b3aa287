"""CalculiX's assembled matrices: ``jobname.sti``, ``jobname.mas``, ``jobname.dof``.

A last step ``*FREQUENCY, SOLVER=MATRIXSTORAGE`` makes ``ccx`` (2.20) store
the assembled stiffness and mass matrices and stop (CalculiX manual,
``*FREQUENCY``). As ``ccx`` 2.20 writes them:

- ``jobname.sti`` and ``jobname.mas``: one nonzero entry per line, ``row
  column value`` with 1-based indices, column by column, the upper triangle
  only (``row <= column``) of the symmetric matrix;
- ``jobname.dof``: one line per row, ``node.direction`` (``12.3`` is node 12,
  ``z``), in the global system unless ``GLOBAL=NO``.

Only the active DOFs appear: DOFs fixed by ``*BOUNDARY`` and the dependent
DOFs of ``*EQUATION`` constraints are not rows. Beam and shell elements are
expanded by CalculiX into solid elements with new nodes, so name nodes of
solid or truss-free models (or the expanded ones) in joints.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import scipy.sparse as sparse

from jointdyn.fe.dof_map import DofMap
from jointdyn.fe.matrices import FEMatrices


def _job_path(jobname, suffix: str) -> Path:
    path = Path(jobname)
    if path.suffix in (".sti", ".mas", ".dof", ".inp", ".dat"):
        path = path.with_suffix("")
    return path.with_name(path.name + suffix)


def read_dof_file(path) -> DofMap:
    """The DOF map of a CalculiX ``jobname.dof`` file (``node.direction`` per line)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"CalculiX DOF file {str(path)!r} does not exist (run ccx with *FREQUENCY, "
                         f"SOLVER=MATRIXSTORAGE)")
    nodes, directions = [], []
    for number, line in enumerate(path.read_text(encoding="ascii", errors="replace").splitlines(), start=1):
        text = line.strip()
        if not text:
            continue
        match = re.fullmatch(r"(\d+)\.(\d+)", text)
        if match is None:
            raise ValueError(f"{path.name} line {number}: expected 'node.direction', got {text!r}")
        node, direction = int(match.group(1)), int(match.group(2))
        if not 1 <= direction <= 6:
            raise ValueError(f"{path.name} line {number}: direction {direction} of node {node} is not a "
                             f"displacement or rotation (1..6); only mechanical DOFs are read")
        nodes.append(node)
        directions.append(direction)
    if not nodes:
        raise ValueError(f"{path.name}: the DOF file is empty")
    try:
        return DofMap(np.array(nodes), np.array(directions))
    except ValueError as error:
        raise ValueError(f"{path.name}: {error}") from None


def read_matrix_file(path, n: int, name: str) -> sparse.csr_matrix:
    """A ``row column value`` file of `n` x `n` entries (one triangle completed)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"CalculiX {name} file {str(path)!r} does not exist")
    try:
        values = np.array(path.read_text(encoding="ascii").split(), dtype=float)
    except ValueError as error:
        raise ValueError(f"{path.name}: not a 'row column value' file ({error})") from None
    if values.size % 3:
        raise ValueError(f"{path.name}: not a 'row column value' file ({values.size} numbers)")
    triplets = values.reshape(-1, 3)
    rows, cols = triplets[:, 0], triplets[:, 1]
    if np.any(rows != np.round(rows)) or np.any(cols != np.round(cols)):
        raise ValueError(f"{path.name}: row and column indices must be integers")
    rows = rows.astype(np.int64) - 1
    cols = cols.astype(np.int64) - 1
    if rows.size and (min(rows.min(), cols.min()) < 0 or max(rows.max(), cols.max()) >= n):
        raise ValueError(f"`{name}` in {path.name} has indices outside 1..{n}, the size of the DOF file")
    matrix = sparse.csr_matrix((triplets[:, 2], (rows, cols)), shape=(n, n))
    below, above = np.any(rows > cols), np.any(rows < cols)
    if below != above:  # one triangle stored: complete it
        off = sparse.triu(matrix, k=1) if above else sparse.tril(matrix, k=-1)
        matrix = (matrix + off.T).tocsr()
    return matrix


def read_calculix(jobname) -> FEMatrices:
    """Stiffness, mass and DOF map stored by ``ccx`` with ``SOLVER=MATRIXSTORAGE``.

    Parameters
    ----------
    jobname : str or Path
        The job (``path/lap`` for ``path/lap.sti``, ``.mas``, ``.dof``); a
        path with one of these suffixes is taken as its job.

    Returns
    -------
    FEMatrices
        Checked (shape, symmetry, definiteness, finite); no damping
        (CalculiX stores none).
    """
    dof_map = read_dof_file(_job_path(jobname, ".dof"))
    n = dof_map.n_dof
    stiffness = read_matrix_file(_job_path(jobname, ".sti"), n, "stiffness")
    mass = read_matrix_file(_job_path(jobname, ".mas"), n, "mass")
    return FEMatrices(mass, stiffness, None, dof_map, source=str(_job_path(jobname, "")))


def read_frequencies(path) -> np.ndarray:
    """Eigenfrequencies of the ``*FREQUENCY`` steps in a CalculiX ``.dat`` file.

    Parameters
    ----------
    path : str or Path
        ``jobname.dat``.

    Returns
    -------
    ndarray
        ``omega`` (rad/time) of each mode, in file order (all frequency
        steps in turn), from the ``E I G E N V A L U E   O U T P U T``
        tables (column "REAL PART (RAD/TIME)").
    """
    path = Path(path)
    omega = []
    state = "outside"  # "header" after the title, "table" once its first row was read
    for line in path.read_text(encoding="ascii", errors="replace").splitlines():
        fields = line.split()
        if "E I G E N V A L U E   O U T P U T" in line:
            state = "header"
        elif state != "outside" and len(fields) >= 4 and fields[0].isdigit():
            omega.append(float(fields[2]))
            state = "table"
        elif state == "table" and fields:
            state = "outside"
    if not omega:
        raise ValueError(f"{path.name} has no eigenvalue output (a *FREQUENCY step)")
    return np.array(omega)
