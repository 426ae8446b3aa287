"""jointdyn's own ``.npz`` archive of FE matrices with their DOF map.

``jointdyn reduce`` writes the reduced model in this form and a model file
reads it back with ``[matrices] file = "reduced.npz"``. Keys:

- ``format``: ``"jointdyn-fe-1"``;
- ``mass``, ``stiffness`` and optionally ``damping``: dense arrays, or for a
  sparse matrix ``<name>_data``, ``<name>_indices``, ``<name>_indptr`` and
  ``<name>_shape`` (CSR);
- ``dof_nodes``, ``dof_directions``: the :class:`~jointdyn.fe.dof_map.DofMap`;
- ``source``: free text;
- any further arrays (``info_<key>``) are kept as metadata, e.g. the
  reduction's frequencies and errors.

No pickled objects: the file loads with ``allow_pickle=False``.
"""

from __future__ import annotations

import io as _bytes_io
from pathlib import Path

import numpy as np
import scipy.sparse as sparse

from jointdyn import output
from jointdyn.fe.dof_map import DofMap
from jointdyn.fe.matrices import FEMatrices

FORMAT = "jointdyn-fe-1"
_MATRICES = ("mass", "stiffness", "damping")


def write_npz(path, matrices: FEMatrices, info: dict | None = None, dense: bool | None = None) -> None:
    """Write `matrices` (and numeric `info`) to `path` (:func:`jointdyn.output.write`; contents: :func:`encode_npz`)."""
    output.write(Path(path), encode_npz(matrices, info, dense))


def encode_npz(matrices: FEMatrices, info: dict | None = None, dense: bool | None = None) -> bytes:
    """The ``.npz`` archive of `matrices` (and numeric `info`), in memory.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.
    matrices : FEMatrices
    info : dict or None
        Extra arrays (numbers, numeric arrays or strings) stored as ``info_<key>``.
    dense : bool or None
        Store the matrices dense (small reduced models) or as CSR; None:
        dense up to 2000 DOFs.
    """
    if not isinstance(matrices, FEMatrices):
        raise TypeError(f"`matrices` must be FEMatrices, got {type(matrices).__name__}")
    dense = matrices.n_dof <= 2000 if dense is None else bool(dense)
    arrays = {"format": np.array(FORMAT), "source": np.array(matrices.source),
              "dof_nodes": matrices.dof_map.nodes, "dof_directions": matrices.dof_map.directions}
    for name in _MATRICES:
        matrix = getattr(matrices, name)
        if matrix is None:
            continue
        if dense:
            arrays[name] = matrix.toarray()
        else:
            arrays[f"{name}_data"] = matrix.data
            arrays[f"{name}_indices"] = matrix.indices
            arrays[f"{name}_indptr"] = matrix.indptr
            arrays[f"{name}_shape"] = np.array(matrix.shape)
    for key, value in (info or {}).items():
        array = np.asarray(value)
        if array.dtype == object:
            raise TypeError(f"`info[{key!r}]` must be numbers or strings, got {type(value).__name__}")
        arrays[f"info_{key}"] = array
    buffer = _bytes_io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def is_archive(path) -> bool:
    """Whether `path` is an ``.npz`` written by :func:`write_npz`."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            return "format" in archive.files and str(archive["format"]) == FORMAT
    except (OSError, ValueError):
        return False


def read_npz(path) -> tuple[FEMatrices, dict]:
    """Read an archive written by :func:`write_npz`.

    Returns
    -------
    matrices : FEMatrices
        Checked like any FE input.
    info : dict
        The ``info_<key>`` arrays, keyed without the prefix.

    Raises
    ------
    ValueError
        If the file is not such an archive or misses a matrix.
    """
    path = Path(path)
    with np.load(path, allow_pickle=False) as archive:
        files = set(archive.files)
        if "format" not in files or str(archive["format"]) != FORMAT:
            raise ValueError(f"{path.name} is not a jointdyn FE archive (no `format` = {FORMAT!r}); a plain .npz "
                             f"holds one matrix per file (`mass = \"M.npz\"`)")
        loaded = {}
        for name in _MATRICES:
            if name in files:
                loaded[name] = archive[name]
            elif f"{name}_data" in files:
                shape = tuple(int(v) for v in archive[f"{name}_shape"])
                loaded[name] = sparse.csr_matrix((archive[f"{name}_data"], archive[f"{name}_indices"],
                                                  archive[f"{name}_indptr"]), shape=shape)
            elif name != "damping":
                raise ValueError(f"{path.name}: the archive has no `{name}` matrix")
        dof_map = DofMap(archive["dof_nodes"], archive["dof_directions"])
        source = str(archive["source"]) if "source" in files else str(path)
        info = {key[len("info_"):]: archive[key] for key in archive.files if key.startswith("info_")}
    matrices = FEMatrices(loaded["mass"], loaded["stiffness"], loaded.get("damping"), dof_map, source)
    return matrices, info
