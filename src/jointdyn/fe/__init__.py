"""Finite-element matrices with node numbering, from the files FE codes write.

One reader per format, each returning :class:`FEMatrices` (sparse mass,
stiffness and optional damping with a :class:`DofMap` of node id and
direction per row), checked once when built:

- :func:`read_matrix_market` (``.mtx``, with a ``node, direction`` file),
- :func:`read_matlab` (``.mat`` v4-v7, sparse or dense, e.g. ``M``, ``K``
  and an ``n x 2`` ``[node, component]`` DOF map),
- :func:`read_nastran_op4` (``.op4``, through pyNastran: the ``op4`` extra),
- :func:`read_calculix` (``ccx``'s ``jobname.sti``, ``.mas``, ``.dof``),
- :func:`read_npz` (jointdyn's own archive, e.g. a reduced model).

Large models are reduced with :func:`jointdyn.reduce.craig_bampton`.
"""

from jointdyn.fe.archive import encode_npz, read_npz, write_npz
from jointdyn.fe.calculix import read_calculix, read_frequencies
from jointdyn.fe.dof_map import DIRECTIONS, DofMap, parse_label, read_dof_map
from jointdyn.fe.matlab import read_matlab
from jointdyn.fe.matrices import FEMatrices, MatrixError
from jointdyn.fe.matrix_market import read_matrix_market
from jointdyn.fe.nastran_op4 import read_nastran_op4

__all__ = ["DIRECTIONS", "DofMap", "FEMatrices", "MatrixError", "parse_label", "read_calculix", "read_dof_map",
           "read_frequencies", "read_matlab", "read_matrix_market", "read_nastran_op4", "read_npz", "write_npz",
           "encode_npz"]
