"""Result types: frozen dataclasses with documented fields, ``.to_dict()`` and ``.plot()``.

Every method, exact or approximate, reports the local extrema of the
response in the same form (:class:`Extrema` per DOF or mode), so that
comparing any method with the exact one is one loop. ``to_dict()`` gives
the JSON-ready form the command line writes.

- :mod:`~jointdyn.results.response`: :class:`TimeResponse` (time
  integration), :class:`Extrema`, :class:`EnergyAccount`, :class:`JointEvent`;
- :mod:`~jointdyn.results.estimate`: :class:`DecayEstimate` (approximate
  methods), :class:`LinearizedSystem`, :class:`LinearizedMode`,
  :class:`SwingMapEstimate` and :class:`Swing` (the swing map);
- :mod:`~jointdyn.results.backbone`: :class:`Backbone` (frequency and
  damping against amplitude);
- :mod:`~jointdyn.results.forced`: :class:`ForcedResponse` (steady forced
  response against frequency, one curve per force level);
- :mod:`~jointdyn.results.optimum`: :class:`Optimum`, :class:`Verification`,
  :class:`JointRanking` (design);
- :mod:`~jointdyn.results.comparison`: :class:`Comparison`, :class:`MethodError`;
- :mod:`~jointdyn.results.sweep`: :class:`SweepTable` (design sweeps);
- :mod:`~jointdyn.results.reduction`: :class:`~jointdyn.results.reduction.Reduction`
  (Craig-Bampton), imported from there (it needs the FE matrices).

Modes are numbered from 1 (``"mode 1"`` is the lowest), in labels, arguments
and JSON alike (:func:`mode_label`).
"""

from jointdyn.results.backbone import Backbone
from jointdyn.results.comparison import Comparison, MethodError
from jointdyn.results.estimate import DecayEstimate, LinearizedMode, LinearizedSystem, Swing, SwingMapEstimate
from jointdyn.results.forced import ForcedResponse
from jointdyn.results.optimum import JointRanking, Optimum, Verification
from jointdyn.results.response import EnergyAccount, Extrema, JointEvent, TimeResponse, mode_label, per_dof
from jointdyn.results.sweep import SweepTable

__all__ = [
    "Backbone", "Comparison", "DecayEstimate", "EnergyAccount", "Extrema", "ForcedResponse", "JointEvent",
    "JointRanking", "LinearizedMode", "LinearizedSystem", "MethodError", "Optimum", "Swing", "SwingMapEstimate",
    "SweepTable", "TimeResponse", "Verification", "mode_label", "per_dof",
]
