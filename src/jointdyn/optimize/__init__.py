"""Design: choosing joints' slip forces (normal loads) for damping, checking the choice, ranking joints.

- :func:`optimize`: the slip forces of chosen joints (each alone, or groups
  sharing one normal-load factor) that maximise a criterion of one mode or
  a weighted sum over modes; a single-DOF model is the one-mode case;
- :func:`verify`: a slip-force sweep of one joint, the criterion predicted
  from the describing functions against the same quantity measured on
  exact (or other) time integration;
- :func:`rank_joints`: candidate joint designs ordered by averaged damping
  over an amplitude range (paper, Conclusion).

The criteria (:data:`CRITERIA`, formulas in :mod:`jointdyn.optimize.criteria`)
each mean one thing: the paper's ``cbar_e*`` (``"average-damping"``, and over
a chosen range ``"range"``), the instantaneous ``c_e*`` at release
(``"first-swing"``), and the damping ratios (``"friction-damping-ratio"``,
``"average-damping-ratio"``, ``"first-swing-damping-ratio"``).
"""

from jointdyn import _face
from jointdyn.optimize.criteria import CRITERIA, measured, predicted
from jointdyn.optimize.design import mode_systems, optimize, rank_joints, verify, with_slip_forces

__all__ = ["CRITERIA", "measured", "mode_systems", "optimize", "predicted", "rank_joints", "verify",
           "with_slip_forces"]


_face.make_callable(__name__, optimize)
