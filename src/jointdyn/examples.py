"""Built-in models: the paper's examples, ready to run.

The single-DOF cases use the paper's nondimensionalisation of Fig. 2:
``m = k + k_d = mu N / k_d = 1`` (stuck natural frequency 1, ``x_crit = 1``)
and ``c = 0.02``, so ``eps = k_d / (k + k_d)`` is ``k_d`` itself.
"""

from __future__ import annotations

import numpy as np

from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

FIGURE_2_EPS = (0.1, 0.5, 0.7, 0.9)
FIGURE_2_B0 = 5.0


def single_dof(eps: float, b0: float = FIGURE_2_B0, damping: float = 0.02, slip_force: float | None = None) -> Model:
    """The Fig. 1 system with ``m = k + k_d = 1``, ``k_d = eps``.

    Parameters
    ----------
    eps : float
        ``k_d / (k + k_d)``, in (0, 1].
    b0 : float
        Release displacement (length).
    damping : float
        Viscous ``c``.
    slip_force : float or None
        ``mu N``; default ``k_d`` (``x_crit = 1``).
    """
    if not 0.0 < eps <= 1.0:
        raise ValueError(f"`eps` must be in (0, 1], got {eps}")
    joint = JenkinsJoint("J1", stiffness=eps, slip_force=eps if slip_force is None else slip_force)
    structure = Structure.single_dof(mass=1.0, stiffness=1.0 - eps, damping=damping, joint=joint,
                                     name=f"single DOF, eps = {eps:g}")
    return Model(structure, [b0])


def two_dof(slip_force: float = 0.1, initial_displacement=(1.0, -1.0)) -> Model:
    """The paper's two-DOF system of Figs. 5-8.

    ``m1 = m2 = 1``, ``k1 = k3 = 1``, ``k2 = 2``, ``c1 = c2 = 0.01`` (mass to
    ground), a Jenkins joint between the masses with ``k_d = 0.25`` and
    ``mu N = slip_force`` (0.1 in Fig. 6, 0.35 in Fig. 7).
    """
    k1, k2, k3 = 1.0, 2.0, 1.0
    stiffness = np.array([[k1 + k3, -k3], [-k3, k2 + k3]])
    joint = JenkinsJoint("J1", stiffness=0.25, slip_force=slip_force)
    structure = Structure(
        mass=np.eye(2),
        stiffness=stiffness,
        damping=0.01 * np.eye(2),
        joints=(joint,),
        connections=np.array([[1.0, -1.0]]),
        dof_names=("x1", "x2"),
        name=f"two DOF, muN = {slip_force:g}",
    )
    return Model(structure, np.asarray(initial_displacement, dtype=float))


def chain(n_dof: int = 5, joints_at=(0, 2, 4), stiffness: float = 1.0, joint_stiffness: float = 0.5,
          slip_force: float = 0.2, damping: float = 0.01, initial_displacement=None) -> Model:
    """A fixed-free chain of unit masses and springs with Jenkins joints across chosen springs.

    Spring ``i`` connects DOF ``i-1`` (ground for ``i = 0``) to DOF ``i``; a
    joint at index ``i`` sits in parallel with spring ``i``. Dampers of
    `damping` connect each mass to ground. Default release: the ramp
    ``x_i = 3 (i + 1) / n_dof`` (tip displacement 3).
    """
    n, springs = _chain_springs(n_dof)
    joints = tuple(JenkinsJoint(f"J{i + 1}", joint_stiffness, slip_force) for i in joints_at)
    structure = Structure(mass=np.eye(n), stiffness=stiffness * springs.T @ springs, damping=damping * np.eye(n),
                          joints=joints, connections=springs[list(joints_at)].reshape(len(joints), n),
                          dof_names=tuple(f"x{i + 1}" for i in range(n)), name=f"chain, {n} DOF, {len(joints)} joints")
    return Model(structure, _ramp(n) if initial_displacement is None else np.asarray(initial_displacement, dtype=float))


def ground_chain(n_dof: int = 6, joints_at=(1, 3, 5), joint_stiffness: float = 0.5, slip_force: float = 0.2,
                 damping: float = 0.01, initial_displacement=None) -> Model:
    """The fixed-free chain of :func:`chain` (unit masses and springs) with its Jenkins joints from masses to ground.

    A joint at index ``i`` connects DOF ``i`` to ground (it carries the
    mass's displacement, not a spring's stretch). Dampers of `damping` to
    ground; default release the ramp ``x_i = 3 (i + 1) / n_dof``.
    """
    n, springs = _chain_springs(n_dof)
    joints = tuple(JenkinsJoint(f"J{i + 1}", joint_stiffness, slip_force) for i in joints_at)
    structure = Structure(mass=np.eye(n), stiffness=springs.T @ springs, damping=damping * np.eye(n), joints=joints,
                          connections=np.eye(n)[list(joints_at)].reshape(len(joints), n),
                          dof_names=tuple(f"x{i + 1}" for i in range(n)),
                          name=f"chain, {n} DOF, joints to ground at {[i + 1 for i in joints_at]}")
    return Model(structure, _ramp(n) if initial_displacement is None else np.asarray(initial_displacement, dtype=float))


def _chain_springs(n_dof) -> tuple[int, np.ndarray]:
    """``(n, B)``: row ``i`` of ``B`` is the stretch of spring ``i`` of the fixed-free chain (``x_i - x_(i-1)``)."""
    n = int(n_dof)
    if n < 1:
        raise ValueError(f"`n_dof` must be >= 1, got {n_dof}")
    return n, np.eye(n) - np.eye(n, k=-1)


def _ramp(n: int) -> np.ndarray:
    return 3.0 * np.arange(1, n + 1) / n


def truss() -> Model:
    """The built-in deployable truss beam: 20 bays, 40 Jenkins joints, 280 DOF.

    :meth:`jointdyn.truss.TrussSpec.default` (its docstring gives the numbers
    and the reasons), released from a 60 N transverse tip load. For node
    coordinates, the member table and the tip DOFs use
    ``jointdyn.truss.build_truss()``.
    """
    from jointdyn.truss import build_truss

    return build_truss().model
