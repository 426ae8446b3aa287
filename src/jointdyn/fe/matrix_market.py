"""Matrix Market (``.mtx``) mass, stiffness and damping files.

Coordinate (sparse) and array (dense) files, ``general`` or ``symmetric``
storage, are read by :func:`scipy.io.mmread`; the DOF map comes from a
separate file (:func:`~jointdyn.fe.dof_map.read_dof_map`) or is given.
"""

from __future__ import annotations

from pathlib import Path

import scipy.io

from jointdyn.fe.dof_map import DofMap, read_dof_map
from jointdyn.fe.matrices import FEMatrices


def read_mtx(path, name: str = "matrix"):
    """One matrix from a Matrix Market file (sparse stays sparse).

    Raises
    ------
    ValueError
        If the file cannot be parsed (the message names `name` and the file).
    """
    path = Path(path)
    try:
        return scipy.io.mmread(path)
    except Exception as error:  # scipy raises several types for a corrupt file
        raise ValueError(f"cannot read `{name}` file {path.name} as Matrix Market: {error}") from None


def read_matrix_market(mass, stiffness, dof_map, damping=None) -> FEMatrices:
    """FE matrices from Matrix Market files.

    Parameters
    ----------
    mass, stiffness : str or Path
        The ``.mtx`` files of the mass (mass) and stiffness (force/length).
    dof_map : DofMap or str or Path
        The DOF map, or a file of ``node, direction`` lines.
    damping : str or Path or None
        The ``.mtx`` file of the viscous damping (force*time/length).

    Returns
    -------
    FEMatrices
        Checked (shape, symmetry, definiteness, finite, real).
    """
    if not isinstance(dof_map, DofMap):
        dof_map = read_dof_map(dof_map)
    matrices = {key: read_mtx(path, key) for key, path in (("mass", mass), ("stiffness", stiffness),
                                                           ("damping", damping)) if path is not None}
    return FEMatrices(matrices["mass"], matrices["stiffness"], matrices.get("damping"), dof_map,
                      source=str(Path(stiffness)))
