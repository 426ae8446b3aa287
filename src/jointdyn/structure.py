"""The linear structure and where its joints connect.

Equation of motion (consistent units of the user's choosing)::

    M x'' + C x' + K x = - sum_j b_j f_j

``x`` are the DOF displacements, ``b_j`` the connection vector of joint ``j``
(its stretch is ``b_j @ x``) and ``f_j`` its force. A single-DOF system is the
``n_dof = 1`` case with ``b = [1]`` for a joint to ground.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from jointdyn import _validate
from jointdyn.joints.base import Joint


@dataclass(frozen=True)
class JointElements:
    """Every joint's force law as Jenkins elements, stacked: what the time integrators solve.

    Each joint with a force law (:meth:`jointdyn.joints.base.Joint.elements`)
    contributes its elements; all elements of a joint share its connection
    vector.

    Attributes
    ----------
    stiffness : ndarray, shape (n_elements,)
        Element spring stiffness ``k_e`` (force/length).
    slip_force : ndarray, shape (n_elements,)
        Element slip force ``F_e`` (force).
    connections : ndarray, shape (n_elements, n_dof)
        Row ``b_e``, the connection vector of the element's joint.
    joint : ndarray of int, shape (n_elements,)
        Index of the element's joint in ``structure.joints``.
    """

    stiffness: np.ndarray
    slip_force: np.ndarray
    connections: np.ndarray
    joint: np.ndarray

    @property
    def n_elements(self) -> int:
        return len(self.stiffness)

    def forces(self, displacement, sliders):
        """Element forces ``k_e (b_e @ x - y_e)`` (force), no return mapping."""
        return self.stiffness * (self.connections @ displacement - sliders)

    def release(self, displacement) -> np.ndarray:
        """Slider positions after a quasi-static push from rest to `displacement` (length).

        The push follows the straight path ``s * x0``, ``0 <= s <= 1``
        (NOTES.md §1): each element's stretch grows monotonically to
        ``e = b @ x0``, so its slider ends at ``sign(e) max(|e| - x_crit, 0)``.
        """
        stretch = self.connections @ np.asarray(displacement, dtype=float)
        x_crit = self.slip_force / self.stiffness
        return np.sign(stretch) * np.maximum(np.abs(stretch) - x_crit, 0.0)


def _check_square(name: str, matrix: np.ndarray, n: int) -> None:
    if matrix.shape != (n, n):
        raise ValueError(f"`{name}` must be a {n} x {n} matrix, got shape {matrix.shape}")
    scale = max(float(np.max(np.abs(matrix))), np.finfo(float).tiny)
    if np.max(np.abs(matrix - matrix.T)) > 1e-12 * scale:
        raise ValueError(f"`{name}` must be symmetric")


def _above(matrix: np.ndarray, floor: float) -> bool:
    """Whether every eigenvalue of the symmetric `matrix` exceeds `floor`.

    A Cholesky factorisation of ``matrix - floor I`` succeeds exactly then
    (a third of the cost of the eigenvalues; a diagonal matrix is read off).
    """
    if not np.any(matrix - np.diag(np.diag(matrix))):
        return bool(np.all(np.diag(matrix) > floor))
    try:
        np.linalg.cholesky(matrix - floor * np.eye(matrix.shape[0]))
    except np.linalg.LinAlgError:
        return False
    return True


@dataclass(frozen=True)
class Structure:
    """Linear mass, stiffness and damping with joints attached.

    Parameters
    ----------
    mass : array_like, shape (n_dof, n_dof)
        Mass matrix (mass), symmetric positive definite.
    stiffness : array_like, shape (n_dof, n_dof)
        Stiffness of the linear part (force/length), symmetric positive
        semi-definite. The joints' stiffness is not included.
    damping : array_like, shape (n_dof, n_dof)
        Viscous damping (force*time/length), symmetric positive semi-definite.
    joints : sequence of Joint
        The joints, in the order of the rows of `connections`.
    connections : array_like, shape (n_joints, n_dof)
        Row ``j`` is ``b_j``: the stretch of joint ``j`` is ``b_j @ x``.
    dof_names : sequence of str
        One unique name per DOF.
    name : str
        Free text shown in reports.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    joints: tuple = ()
    connections: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    dof_names: tuple = ()
    name: str = ""

    def __post_init__(self):
        mass = np.atleast_2d(_validate.bounded_array("mass", self.mass))
        n = mass.shape[0]
        _check_square("mass", mass, n)
        stiffness = np.atleast_2d(_validate.bounded_array("stiffness", self.stiffness))
        damping = np.atleast_2d(_validate.bounded_array("damping", self.damping))
        _check_square("stiffness", stiffness, n)
        _check_square("damping", damping, n)
        if not _above(mass, 1e-14 * np.max(np.abs(mass))):
            raise ValueError("`mass` must be positive definite")
        for label, matrix in (("stiffness", stiffness), ("damping", damping)):
            scale = max(float(np.max(np.abs(matrix))), np.finfo(float).tiny)
            if not _above(matrix, -1e-10 * scale):
                raise ValueError(f"`{label}` must be positive semi-definite")
        joints = tuple(self.joints)
        for joint in joints:
            if not isinstance(joint, Joint):
                raise TypeError(f"`joints` must hold joint models, got {type(joint).__name__}")
        if len({joint.name for joint in joints}) != len(joints):
            raise ValueError("`joints` must have unique names")
        connections = _validate.bounded_array("connections", self.connections)
        if len(joints) == 0:
            connections = np.zeros((0, n))
        connections = connections.reshape(len(joints), -1) if connections.ndim == 1 else connections
        if connections.shape != (len(joints), n):
            raise ValueError(
                f"`connections` must have shape (n_joints, n_dof) = ({len(joints)}, {n}), got {connections.shape}"
            )
        for joint, row in zip(joints, connections):
            if not np.any(row != 0.0):
                raise ValueError(f"connection vector of joint '{joint.name}' must not be zero")
        dof_names = tuple(self.dof_names) if self.dof_names else tuple(f"x{i + 1}" for i in range(n))
        if len(dof_names) != n or len(set(dof_names)) != n:
            raise ValueError(f"`dof_names` must be {n} unique names, got {dof_names}")
        for name, value in (("mass", mass), ("stiffness", stiffness), ("damping", damping), ("connections", connections)):
            value = np.array(value, dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "dof_names", dof_names)

    @classmethod
    def single_dof(cls, mass: float, stiffness: float, damping: float, joint: Joint | None = None, name: str = ""):
        """The SDF system of the paper's Fig. 1: one mass, spring, damper, joint to ground.

        Parameters
        ----------
        mass : float
            Mass (mass), > 0.
        stiffness : float
            Spring to ground (force/length), >= 0.
        damping : float
            Viscous damper to ground (force*time/length), >= 0.
        joint : Joint or None
            Joint between the mass and ground.
        """
        _validate.positive("mass", mass)
        _validate.non_negative("stiffness", stiffness)
        _validate.non_negative("damping", damping)
        joints = () if joint is None else (joint,)
        return cls(
            mass=[[mass]],
            stiffness=[[stiffness]],
            damping=[[damping]],
            joints=joints,
            connections=np.ones((len(joints), 1)),
            dof_names=("x1",),
            name=name,
        )

    @property
    def n_dof(self) -> int:
        return self.mass.shape[0]

    @property
    def n_joints(self) -> int:
        return len(self.joints)

    def joint_index(self, name: str) -> int:
        """Index of the joint called `name`."""
        for index, joint in enumerate(self.joints):
            if joint.name == name:
                return index
        raise ValueError(f"unknown joint {name!r}; joints are {[joint.name for joint in self.joints]}")

    def joint_indices(self, names, label: str = "joints") -> list[int]:
        """Indices of the joints called `names` (a name or a sequence of distinct names), checked.

        Raises TypeError or ValueError naming `label` for a non-string, an
        unknown or a repeated name, or an empty sequence.
        """
        names = [names] if isinstance(names, str) else names
        try:
            names = list(names)
        except TypeError:
            raise TypeError(f"`{label}` must be joint names, got {type(names).__name__}") from None
        if not names:
            raise ValueError(f"`{label}` must name at least one joint")
        known = [joint.name for joint in self.joints]
        for name in names:
            if not isinstance(name, str):
                raise TypeError(f"`{label}` must hold joint names (str), got {type(name).__name__} {name!r}")
            if name not in known:
                raise ValueError(f"`{label}`: unknown joint {name!r}; joints are {known}")
        if len(set(names)) != len(names):
            raise ValueError(f"`{label}` must not repeat a joint, got {names}")
        return [known.index(name) for name in names]

    def dof_index(self, name: str) -> int:
        """Index of the DOF called `name`."""
        try:
            return self.dof_names.index(name)
        except ValueError:
            raise ValueError(f"unknown DOF {name!r}; DOFs are {list(self.dof_names)}") from None

    def with_joint(self, name: str, joint: Joint) -> "Structure":
        """A copy with joint `name` replaced by `joint`."""
        joints = list(self.joints)
        joints[self.joint_index(name)] = joint
        return replace(self, joints=tuple(joints))

    def stuck_stiffness(self) -> np.ndarray:
        """``K + sum_j k_j b_j b_j^T``: the stiffness with every joint stuck."""
        b = self.connections
        k = np.array([joint.stuck_stiffness for joint in self.joints])
        return self.stiffness + (b.T * k) @ b

    def joint_elements(self) -> JointElements:
        """The joints' force laws as stacked Jenkins elements (:class:`JointElements`).

        Computed once per structure (the arrays are read-only).

        Raises
        ------
        TypeError
            If a joint has no force law (a measured joint is known only by
            its describing function), naming it.
        """
        cached = self.__dict__.get("_joint_elements")
        if cached is None:
            cached = self._stack_joint_elements()
            for array in (cached.stiffness, cached.slip_force, cached.connections, cached.joint):
                array.setflags(write=False)
            object.__setattr__(self, "_joint_elements", cached)
        return cached

    def _stack_joint_elements(self) -> JointElements:
        stiffness, slip_force, rows, owner = [], [], [], []
        for index, (joint, row) in enumerate(zip(self.joints, self.connections)):
            elements = joint.elements()
            if elements is None:
                raise TypeError(f"time integration needs a force law; joint {joint.name!r} "
                                f"({type(joint).__name__}) has only a describing function")
            stiffness.append(elements.stiffness)
            slip_force.append(elements.slip_force)
            rows.append(np.broadcast_to(row, (elements.n_elements, self.n_dof)))
            owner.append(np.full(elements.n_elements, index))
        if not stiffness:
            return JointElements(np.zeros(0), np.zeros(0), np.zeros((0, self.n_dof)), np.zeros(0, dtype=int))
        return JointElements(np.concatenate(stiffness), np.concatenate(slip_force), np.vstack(rows),
                             np.concatenate(owner))

    def elements_as_joints(self) -> "Structure":
        """The same structure with every Jenkins element as a joint of its own.

        Element ``e`` of joint ``J`` becomes a
        :class:`~jointdyn.joints.jenkins.JenkinsJoint` named ``"J[e]"`` (``e``
        from 0) with the element's stiffness and slip force and ``J``'s
        connection vector, in the order of :meth:`joint_elements`; a joint of
        one element keeps its name. The force law, the release state and
        the time response are the same; what changes is that each joint is
        one element, which integrators written for Jenkins joints assume.
        Returns `self` when every joint already is one element.

        Raises
        ------
        TypeError
            As :meth:`joint_elements`, for a joint without a force law.
        """
        from jointdyn.joints.jenkins import JenkinsJoint

        elements = self.joint_elements()
        if elements.n_elements == self.n_joints:
            return self
        joints = []
        for index, joint in enumerate(self.joints):
            owned = np.flatnonzero(elements.joint == index)
            for number, e in enumerate(owned):
                name = joint.name if owned.size == 1 else f"{joint.name}[{number}]"
                joints.append(JenkinsJoint(name, float(elements.stiffness[e]), float(elements.slip_force[e])))
        return replace(self, joints=tuple(joints), connections=np.array(elements.connections))

    def release_sliders(self, displacement) -> np.ndarray:
        """Slider positions after a quasi-static push from rest to `displacement`.

        :meth:`JointElements.release` of :meth:`joint_elements`.

        Parameters
        ----------
        displacement : array_like, shape (n_dof,)
            Initial displacement (length).

        Returns
        -------
        ndarray, shape (n_elements,)
            Slider positions (length), one per Jenkins element (one per
            joint for Jenkins joints).
        """
        return self.joint_elements().release(displacement)


@dataclass(frozen=True)
class Model:
    """A structure and the initial displacement it is released from.

    Parameters
    ----------
    structure : Structure
    initial_displacement : array_like, shape (n_dof,)
        Displacement reached by a quasi-static push from rest, released with
        zero velocity (length).
    name : str
    """

    structure: Structure
    initial_displacement: np.ndarray
    name: str = ""

    def __post_init__(self):
        if not isinstance(self.structure, Structure):
            raise TypeError(f"`structure` must be a Structure, got {type(self.structure).__name__}")
        x0 = _validate.bounded_array("initial_displacement", self.initial_displacement).reshape(-1)
        if x0.shape != (self.structure.n_dof,):
            raise ValueError(
                f"`initial_displacement` must have {self.structure.n_dof} entries, got {x0.shape[0]}"
            )
        x0.setflags(write=False)
        object.__setattr__(self, "initial_displacement", x0)
        if not self.name:
            object.__setattr__(self, "name", self.structure.name)
