"""The protocol every joint model follows.

A joint is a two-terminal hysteretic element. The structure sees it only
through its stretch ``b @ x`` (``b`` the connection vector, see
:mod:`jointdyn.structure`) and its force ``f``, which acts as ``-b f`` on the
structure.

What the estimators need is the describing function: the first Fourier
coefficients of the steady periodic force when the stretch is
``B cos(theta)``,

    f(theta) ~ F_c(B) cos(theta) + F_s(B) sin(theta)      (paper, Eq. 3)

Joints with a closed form (Jenkins) return it directly; joints known from
measured loops compute it by quadrature (:mod:`jointdyn.joints.describing`).
Time integration needs a force law with state, which only some joints have
(:class:`jointdyn.joints.jenkins.JenkinsJoint`).
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Joint(Protocol):
    """What a joint model provides to the estimators and the optimiser.

    Attributes
    ----------
    name : str
        Identifier used in model files, results and messages.
    stuck_stiffness : float
        Stiffness for vanishing amplitude, ``lim F_c(B)/B`` as ``B -> 0``
        (force/length).
    linear_limit : float
        Amplitude (length) below which the joint behaves as a linear spring
        of `stuck_stiffness` and dissipates nothing. For a Jenkins joint this
        is ``x_crit = slip_force / stiffness``.
    slip_force : float
        Force scale of the joint (force). Scaling it by ``s`` (see
        :meth:`with_slip_force`) is what a change of normal load does.
    """

    name: str

    @property
    def stuck_stiffness(self) -> float: ...

    @property
    def linear_limit(self) -> float: ...

    @property
    def slip_force(self) -> float: ...

    def fourier_coefficients(self, amplitude) -> tuple[np.ndarray, np.ndarray]:
        """``(F_c(B), F_s(B))`` for stretch amplitudes `amplitude` (length).

        Same shape as `amplitude`; force units. ``F_s <= 0`` for a
        dissipative joint.
        """
        ...

    def with_slip_force(self, slip_force: float) -> "Joint":
        """The same joint with its force scale changed to `slip_force`.

        For a Coulomb contact this is a change of normal load at fixed
        friction coefficient and contact stiffness.
        """
        ...
