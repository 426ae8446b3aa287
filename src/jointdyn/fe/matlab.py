"""MATLAB ``.mat`` files (v4 to v7), as NLvib and tmdsimpy users export them.

Sparse MATLAB matrices stay sparse (:func:`scipy.io.loadmat` returns them as
CSC); dense ones are accepted too. The usual variable names are ``M`` and
``K`` (and ``C`` or ``D`` for damping); a DOF map is an ``n_dof x 2``
numeric variable of ``[node, component]`` rows (component 1..6 for ``x, y,
z, rx, ry, rz``), e.g. saved from MATLAB as ``dofs = [nodes(:), comps(:)]``.
MATLAB v7.3 files are HDF5 and are refused with that reason (save with
``-v7``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sparse

from jointdyn.fe.dof_map import DofMap
from jointdyn.fe.matrices import FEMatrices


def load_variables(path) -> dict:
    """The variables of a ``.mat`` file (MATLAB's own ``__header__`` etc. dropped)."""
    path = Path(path)
    try:
        data = scipy.io.loadmat(path)
    except NotImplementedError:
        raise ValueError(f"{path.name} is a MATLAB v7.3 (HDF5) file, which is not read; save it with "
                         f"save(..., '-v7')") from None
    except Exception as error:  # corrupt or not a .mat file
        raise ValueError(f"cannot read {path.name} as a MATLAB file: {error}") from None
    return {key: value for key, value in data.items() if not key.startswith("__")}


def dof_map_from_array(name: str, array) -> DofMap:
    """A DOF map from an ``n_dof x 2`` array of ``[node, component]`` rows."""
    if sparse.issparse(array):
        array = array.toarray()
    array = np.asarray(array)
    if array.ndim != 2 or array.shape[1] != 2 or not np.issubdtype(array.dtype, np.number):
        raise ValueError(f"DOF map variable `{name}` must be an n_dof x 2 numeric array of [node, component] "
                         f"rows, got shape {array.shape} ({array.dtype})")
    if not np.all(np.isfinite(array)) or np.any(array != np.round(array)):
        raise ValueError(f"DOF map variable `{name}` must hold integers")
    try:
        return DofMap.from_pairs(array.astype(np.int64).tolist())
    except ValueError as error:
        raise ValueError(f"DOF map variable `{name}`: {error}") from None


def read_matlab(path, mass: str = "M", stiffness: str = "K", damping: str | None = None,
                dof_map: str | DofMap | None = None) -> FEMatrices:
    """FE matrices from a MATLAB ``.mat`` file.

    Parameters
    ----------
    path : str or Path
        The file.
    mass, stiffness : str
        Names of the mass (mass) and stiffness (force/length) variables.
    damping : str or None
        Name of the viscous damping variable (force*time/length), if any.
    dof_map : str or DofMap or None
        Name of the ``n_dof x 2`` ``[node, component]`` variable, or a
        DofMap; None gives generalised coordinates ``q1 .. qn`` (no node can
        then be named).

    Returns
    -------
    FEMatrices
        Checked (shape, symmetry, definiteness, finite, real).

    Raises
    ------
    ValueError
        For a missing variable (the message lists those in the file) and for
        every check of :class:`~jointdyn.fe.matrices.FEMatrices`.
    """
    path = Path(path)
    variables = load_variables(path)

    def get(label, key):
        if not isinstance(key, str):
            raise TypeError(f"`{label}` must be a variable name, got {type(key).__name__}")
        if key not in variables:
            raise ValueError(f"{path.name} has no variable {key!r} for `{label}`; its variables are "
                             f"{sorted(variables)}")
        return variables[key]

    matrices = {"mass": get("mass", mass), "stiffness": get("stiffness", stiffness)}
    if damping is not None:
        matrices["damping"] = get("damping", damping)
    if isinstance(dof_map, DofMap):
        mapping = dof_map
    elif dof_map is None:
        mapping = DofMap.generalised(np.shape(matrices["mass"])[0])
    else:
        mapping = dof_map_from_array(dof_map, get("dof_map", dof_map))
    for label, value in matrices.items():
        if not (sparse.issparse(value) or isinstance(value, np.ndarray)) or (
                isinstance(value, np.ndarray) and value.dtype.names is not None):
            raise TypeError(f"`{label}` variable of {path.name} must be a numeric matrix, got "
                            f"{type(value).__name__}")
    return FEMatrices(matrices["mass"], matrices["stiffness"], matrices.get("damping"), mapping, source=str(path))
