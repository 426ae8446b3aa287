"""A parametric deployable truss beam with friction joints in series with chosen members.

Geometry (SI units in the defaults; any consistent units work). The beam axis
is ``x``; station ``s = 0 .. n_bays`` lies at ``x = s * side`` and carries four
nodes at the corners of a square of side `side` in the ``y``-``z`` plane,
numbered counter-clockwise about ``+x``::

    corner 0: (y, z) = (-side/2, -side/2)      corner 1: (+side/2, -side/2)
    corner 2: (+side/2, +side/2)               corner 3: (-side/2, +side/2)

Node ``k = 4 s + c`` is corner ``c`` of station ``s``; side face ``c`` holds
corners ``c`` and ``c + 1`` (mod 4). Bay ``i`` (stations ``i`` to ``i + 1``)
has these pin-jointed axial members, in this order (``position`` is the
member's index within its kind and bay):

- 4 ``"longeron"``: corner ``c`` of station ``i`` to corner ``c`` of station ``i + 1``;
- 8 ``"face_diagonal"`` (crossed, the default): in face ``c``, position ``c``
  runs from corner ``c`` at station ``i`` to corner ``c + 1`` at station
  ``i + 1`` and position ``4 + c`` from corner ``c + 1`` to corner ``c``.
  With ``crossed_face_diagonals=False`` only 4, one per face: position ``c``
  as above in even bays, reversed (``c + 1`` to ``c``) in odd bays, a helix
  whose hand alternates from bay to bay;
- 4 ``"batten"``: the sides of the square of station ``i + 1``, corner ``c`` to ``c + 1``;
- 2 ``"batten_diagonal"``: the crossed diagonals of that square, corners 0-2 and 1-3.

So member ``index = n_per_bay * bay + offset`` with ``n_per_bay`` 18 (14)
and ``offset`` the running number in this list. The root station (nodes 0-3)
is clamped and has no battens.

Why crossed face diagonals. A bay with single face diagonals has
``14 - 12 = 2`` redundant members, and not in the longerons: when two
longerons of one bay slip, the bay is a mechanism (checked numerically), so
jointed longerons turn the bay into a plastic hinge and a tip load cannot
exceed the first slip. Crossed diagonals (the pretensioned cross cables of
masts such as ADAM) carry bending through their axial components when the
longerons slip, the elastic path in parallel with the joints that a friction
joint needs to damp (the paper's spring ``k``). Why two batten diagonals: the
clamped truss is stiff without them, but a free-free truss is not (its end
squares shear into rhombi); the crossed pair, rather than one, keeps the
truss invariant under a quarter turn about ``x`` (corner ``c -> c + 1``), so
bending in ``y`` and in ``z`` have exactly equal frequencies whenever the
jointed set has the same symmetry (as the default has).

DOFs: three translations per free node, named ``"n{k}.x"``, ``"n{k}.y"``,
``"n{k}.z"``, then one axial DOF per joint fitting, ``"fit{j}"`` for joint
``"J{j}"`` (``j = 1 .. n_joints``, in member order).

Entry points: :class:`TrussSpec` (every parameter, validated),
:meth:`TrussSpec.default` (the built-in default) and :func:`build_truss`,
which returns a :class:`Truss`: the :class:`~jointdyn.structure.Model`
(structure and release displacement) with node coordinates, the member table
and the tip nodes for labelling plots and reports.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from types import MappingProxyType

import numpy as np
import scipy.linalg

from jointdyn import _validate
from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.structure import Model, Structure

#: Member kinds, in the order they are listed within a bay.
MEMBER_KINDS = ("longeron", "face_diagonal", "batten", "batten_diagonal")


def members_per_bay(crossed_face_diagonals: bool = True) -> dict:
    """Number of members of each kind in one bay."""
    return {"longeron": 4, "face_diagonal": 8 if crossed_face_diagonals else 4, "batten": 4, "batten_diagonal": 2}


_CORNERS = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])

# Relative tolerances of the quasi-static push (round-off scale, see _push).
_EVENT_TOLERANCE = 1e-9
_MECHANISM_TOLERANCE = 1e-10


#: Most bays of a truss: its dense matrices have ``12 n_bays`` DOF plus the fittings (2400 and more at 200
#: bays, about 50 MB each) and its push and modes factorise them.
MAX_BAYS = 200


@dataclass(frozen=True)
class MemberSelection:
    """Members chosen by kind, bay range and position within the bay.

    Parameters
    ----------
    kinds : sequence of str
        Member kinds, from ``MEMBER_KINDS``: ``"longeron"`` (the default),
        ``"face_diagonal"``, ``"batten"``, ``"batten_diagonal"``.
    bays : (int, int) or None
        First and last bay, inclusive (bay 0 is at the root); None for all.
    positions : sequence of int or None
        Index of the member within its kind and bay (the corner of a
        longeron, the face or side of a face diagonal or batten, 0 or 1 for
        the batten diagonals 0-2 and 1-3); None for all.
    """

    kinds: tuple = ("longeron",)
    bays: tuple | None = None
    positions: tuple | None = None

    def __post_init__(self):
        if isinstance(self.kinds, str):
            raise TypeError(f"`jointed.kinds` must be a sequence of kind names, got the string {self.kinds!r}")
        kinds = tuple(self.kinds)
        for kind in kinds:
            if kind not in MEMBER_KINDS:
                raise ValueError(f"`jointed.kinds`: unknown member kind {kind!r}; kinds are {list(MEMBER_KINDS)}")
        if not kinds:
            raise ValueError("`jointed.kinds` must name at least one member kind")
        object.__setattr__(self, "kinds", kinds)
        if self.bays is not None:
            bays = tuple(self.bays)
            if len(bays) != 2 or not all(_is_int(b) for b in bays) or not 0 <= bays[0] <= bays[1]:
                raise ValueError(f"`jointed.bays` must be (first, last) with 0 <= first <= last, got {self.bays!r}")
            object.__setattr__(self, "bays", (int(bays[0]), int(bays[1])))
        if self.positions is not None:
            positions = tuple(self.positions)
            if not positions or not all(_is_int(p) and 0 <= p < 8 for p in positions):
                raise ValueError(f"`jointed.positions` must be a non-empty list of integers 0..7, got "
                                 f"{self.positions!r}")
            object.__setattr__(self, "positions", tuple(int(p) for p in positions))

    def selects(self, kind: str, bay: int, position: int) -> bool:
        """Whether the member ``(kind, bay, position)`` is chosen."""
        return (kind in self.kinds
                and (self.bays is None or self.bays[0] <= bay <= self.bays[1])
                and (self.positions is None or position in self.positions))


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class TrussSpec:
    """Every parameter of the truss beam (consistent units; SI in the defaults).

    The defaults are the built-in model, :meth:`default`.

    Parameters
    ----------
    n_bays : int
        Number of cubic bays, >= 1.
    side : float
        Bay length and side of the square cross-section (length), > 0.
    crossed_face_diagonals : bool
        Two crossed diagonals per side face and bay (True), or one.
    axial_rigidity : float
        ``EA`` of every member (force), > 0. A member of length ``l`` is an
        axial spring of stiffness ``EA / l``.
    mass_per_length : float
        Mass per unit length of every member (mass/length), >= 0
        (``density * area``). Lumped half to each end node.
    node_mass : float
        Mass of each node hub (mass), >= 0.
    fitting_mass : float
        Mass of each joint fitting (mass), > 0 (it keeps the mass matrix
        positive definite, see :func:`build_truss`).
    joint : Joint
        Prototype of the joint in series with each jointed member: a
        :class:`~jointdyn.joints.jenkins.JenkinsJoint` or any joint type of
        the package (a frozen dataclass with a `name` field); each jointed
        member gets a copy named ``"J{j}"``.
    joint_by_kind : mapping of str to Joint
        Per member kind, a prototype that replaces `joint` (optional).
    jointed : MemberSelection or sequence of int
        The jointed members: a selection by kind, bays and positions, or
        member indices (see the module docstring for the numbering).
    zeta : float or None
        Damping ratio (-) of the lowest stuck mode under stiffness-
        proportional damping of the members, ``C = beta K`` (see Notes);
        in ``(0, 1)``. None to give the Rayleigh coefficients instead.
    mass_proportional_damping : float
        Rayleigh ``alpha`` (1/time) in ``C = alpha M + beta K``; only with
        ``zeta = None``.
    stiffness_proportional_damping : float
        Rayleigh ``beta`` (time); only with ``zeta = None``.
    tip_load : (float, float) or None
        Total transverse tip force ``(F_y, F_z)`` (force), shared equally by
        the four tip nodes, that pushes the truss to its release state.
    tip_displacement : (float, float) or None
        Instead of `tip_load`: the transverse tip displacement
        ``(u_y, u_z)`` (length, the mean of the four tip nodes) reached by a
        tip force of fixed direction ``(u_y, u_z) / |u|`` (see Notes).
    name : str
        Free text shown in reports; a description by default.

    Notes
    -----
    **Damping.** With `zeta`, ``C = beta K`` where ``K`` is the stiffness of
    the members alone (the joints' springs excluded: it models the members'
    material damping; a viscous damper across a slipping joint would be
    unphysical), and ``beta = 2 zeta omega_1 / (phi_1^T K phi_1)`` with
    ``(omega_1, phi_1)`` the lowest mode of the stuck structure, ``phi_1``
    mass-normalised, so that ``phi_1^T C phi_1 / (2 omega_1) = zeta``.
    Stiffness-proportional damping grows with frequency: the fitting modes
    (kHz) are overdamped.

    **Release state.** The truss is pushed quasi-statically from rest by a
    tip force growing from zero and released at rest; for Jenkins joints the
    push is solved exactly as an elastic-plastic problem (:func:`build_truss`).
    """

    n_bays: int = 20
    side: float = 0.5
    crossed_face_diagonals: bool = True
    axial_rigidity: float = 5.0e6
    mass_per_length: float = 0.3
    node_mass: float = 0.2
    fitting_mass: float = 0.05
    joint: Joint = field(default_factory=lambda: JenkinsJoint("J", stiffness=1.0e7, slip_force=300.0))
    joint_by_kind: Mapping = field(default_factory=dict)
    jointed: object = field(default_factory=lambda: MemberSelection(("longeron",), (0, 9)))
    zeta: float | None = 0.002
    mass_proportional_damping: float = 0.0
    stiffness_proportional_damping: float = 0.0
    tip_load: tuple | None = (60.0, 0.0)
    tip_displacement: tuple | None = None
    name: str = ""

    def __post_init__(self):
        if not _is_int(self.n_bays) or self.n_bays < 1:
            raise ValueError(f"`n_bays` must be an integer >= 1, got {self.n_bays!r}")
        if self.n_bays > MAX_BAYS:
            raise ValueError(f"`n_bays` must be at most {MAX_BAYS} (MAX_BAYS), got {self.n_bays}: the truss is "
                             f"assembled in dense matrices of 12 n_bays DOF squared and every method factorises "
                             f"them; a larger structure wants a finite-element model reduced to its joints")
        object.__setattr__(self, "n_bays", int(self.n_bays))
        if not isinstance(self.crossed_face_diagonals, bool):
            raise TypeError(f"`crossed_face_diagonals` must be True or False, got {self.crossed_face_diagonals!r}")
        for key in ("side", "axial_rigidity", "fitting_mass"):
            object.__setattr__(self, key, _validate.positive(key, getattr(self, key)))
        for key in ("mass_per_length", "node_mass", "mass_proportional_damping", "stiffness_proportional_damping"):
            object.__setattr__(self, key, _validate.non_negative(key, getattr(self, key)))
        if self.mass_per_length == 0.0 and self.node_mass == 0.0:
            raise ValueError("`mass_per_length` and `node_mass` must not both be zero (the nodes would have no mass)")
        if self.zeta is not None:
            zeta = _validate.positive("zeta", self.zeta)
            if zeta >= 1.0:
                raise ValueError(f"`zeta` must be below 1 (a fraction of critical damping), got {zeta}")
            if self.mass_proportional_damping or self.stiffness_proportional_damping:
                raise ValueError("give `zeta` or the Rayleigh coefficients `mass_proportional_damping` and "
                                 "`stiffness_proportional_damping`, not both (set `zeta` to None)")
            object.__setattr__(self, "zeta", zeta)
        if not isinstance(self.joint, Joint):
            raise TypeError(f"`joint` must be a joint model, got {type(self.joint).__name__}")
        if not isinstance(self.joint_by_kind, Mapping):
            raise TypeError(f"`joint_by_kind` must be a mapping of member kind to joint, got "
                            f"{type(self.joint_by_kind).__name__}")
        for kind, joint in self.joint_by_kind.items():
            if kind not in MEMBER_KINDS:
                raise ValueError(f"`joint_by_kind`: unknown member kind {kind!r}; kinds are {list(MEMBER_KINDS)}")
            if not isinstance(joint, Joint):
                raise TypeError(f"`joint_by_kind[{kind!r}]` must be a joint model, got {type(joint).__name__}")
        object.__setattr__(self, "joint_by_kind", MappingProxyType(dict(self.joint_by_kind)))
        counts = members_per_bay(self.crossed_face_diagonals)
        n_members = sum(counts.values()) * self.n_bays
        if isinstance(self.jointed, MemberSelection):
            if self.jointed.bays is not None and self.jointed.bays[1] >= self.n_bays:
                raise ValueError(f"`jointed.bays` must lie within bays 0..{self.n_bays - 1}, got "
                                 f"{list(self.jointed.bays)}")
            if self.jointed.positions is not None:
                limit = min(counts[kind] for kind in self.jointed.kinds)
                if max(self.jointed.positions) >= limit:
                    raise ValueError(f"`jointed.positions` must be below {limit} for kinds {list(self.jointed.kinds)}, "
                                     f"got {list(self.jointed.positions)}")
        else:
            if isinstance(self.jointed, (str, bytes)) or not hasattr(self.jointed, "__iter__"):
                raise TypeError(f"`jointed` must be a MemberSelection or a sequence of member indices, got "
                                f"{type(self.jointed).__name__}")
            indices = tuple(self.jointed)
            if not all(_is_int(i) and 0 <= i < n_members for i in indices):
                raise ValueError(f"`jointed` member indices must be integers in 0..{n_members - 1}, got "
                                 f"{list(indices)}")
            if len(set(indices)) != len(indices):
                raise ValueError(f"`jointed` member indices must be unique, got {list(indices)}")
            object.__setattr__(self, "jointed", tuple(sorted(int(i) for i in indices)))
        if (self.tip_load is None) == (self.tip_displacement is None):
            raise ValueError("give exactly one of `tip_load` and `tip_displacement`")
        for key in ("tip_load", "tip_displacement"):
            value = getattr(self, key)
            if value is None:
                continue
            vector = _validate.finite_array(key, value).reshape(-1)
            if vector.shape != (2,):
                raise ValueError(f"`{key}` must be two numbers (y, z), got {value!r}")
            if not np.any(vector):
                raise ValueError(f"`{key}` must not be zero (a release from rest at zero gives no motion)")
            object.__setattr__(self, key, (float(vector[0]), float(vector[1])))
        if not isinstance(self.name, str):
            raise TypeError(f"`name` must be a string, got {type(self.name).__name__}")

    @classmethod
    def default(cls) -> "TrussSpec":
        """The built-in default: a 10 m mast of 20 bays, 40 joints, 280 DOF.

        Aluminium-alloy tubes (``EA = 5e6 N``, ``0.3 kg/m`` with their end
        fittings) in 0.5 m cubic bays with crossed face diagonals, 0.2 kg
        node hubs, 0.05 kg joint fittings; first bending frequency (stuck)
        1.8 Hz. Jenkins joints of ``k_d = 1e7 N/m`` (``= EA / side``: a
        jointed longeron is half as stiff as a plain one) slipping at 300 N
        (e.g. friction coefficient 0.3 at a 1 kN bolt preload), in series
        with the four longerons of the ten root bays. Member damping
        ``zeta = 0.2 %`` in the first stuck mode. Released from a 60 N
        transverse tip load in ``y`` (tip deflection about 27 mm), at which
        the joints of the six root bays have slipped, with stretch
        amplitudes up to about 3 ``x_crit`` (near the paper's optimum
        ``B0* = 3.16`` of the averaged damping).

        Why the root longerons: bending is carried by the longerons and the
        bending moment is largest at the root, so root joints see the
        largest stretch for a given tip motion and damp the bending modes
        best; the outer joints barely move. With crossed face diagonals a
        bay whose longerons slip still carries bending (module docstring),
        so slip spreads gradually from the root as the load grows, and the
        load range with partial slip is where friction damping is
        effective. (Bay 1 slips first, not bay 0: next to the clamp the
        diagonals take a larger share of the moment, an end effect.)
        """
        return cls()

    def joint_for(self, kind: str) -> Joint:
        """The joint prototype used for members of `kind`."""
        return self.joint_by_kind.get(kind, self.joint)


@dataclass(frozen=True)
class Member:
    """One axial member of the truss.

    Attributes
    ----------
    index : int
        Position in :attr:`Truss.members` (``n_per_bay * bay + offset``, module docstring).
    kind : str
        ``"longeron"``, ``"face_diagonal"``, ``"batten"`` or ``"batten_diagonal"``.
    bay : int
        Bay number, 0 at the root.
    position : int
        Index within its kind and bay (module docstring).
    nodes : (int, int)
        Start and end node; the member's direction points from start to end.
    length : float
        Member length (length).
    joint : str or None
        Name of the joint in series with the member, at its start node.
    fitting_dof : int or None
        DOF index of that joint's fitting.
    """

    index: int
    kind: str
    bay: int
    position: int
    nodes: tuple
    length: float
    joint: str | None = None
    fitting_dof: int | None = None


@dataclass(frozen=True, eq=False)
class Truss:
    """A built truss: the model and what is needed to label its parts.

    Attributes
    ----------
    spec : TrussSpec
    model : Model
        Structure and release displacement (length).
    node_positions : ndarray, shape (n_nodes, 3)
        Undeformed coordinates of every node, the clamped root nodes 0-3
        included (length).
    node_dofs : ndarray of int, shape (n_nodes, 3)
        DOF index of each node's ``x``, ``y``, ``z`` translation; -1 for the
        clamped root nodes.
    members : tuple of Member
    tip_nodes : ndarray of int, shape (4,)
        The nodes of the tip station.
    tip_load : ndarray, shape (2,)
        Total transverse tip force ``(F_y, F_z)`` at release (force); the
        spec's `tip_load`, or the force found for its `tip_displacement`.
    sliders : ndarray, shape (n_elements,)
        Slider positions at release from the exact push (length); they
        equal ``model.structure.release_sliders(model.initial_displacement)``
        unless a joint unloaded during the push (then a warning was given).
    slip_onset : ndarray, shape (n_elements,)
        Fraction of the release tip load at which each joint first slipped
        (-); ``inf`` for joints that did not slip.
    """

    spec: TrussSpec
    model: Model
    node_positions: np.ndarray
    node_dofs: np.ndarray
    members: tuple
    tip_nodes: np.ndarray
    tip_load: np.ndarray
    sliders: np.ndarray
    slip_onset: np.ndarray

    def __post_init__(self):
        for key in ("node_positions", "node_dofs", "tip_nodes", "tip_load", "sliders", "slip_onset"):
            value = np.array(getattr(self, key))
            value.setflags(write=False)
            object.__setattr__(self, key, value)

    @property
    def structure(self) -> Structure:
        return self.model.structure

    @property
    def n_slipped(self) -> int:
        """Number of joints that slipped during the push."""
        return int(np.sum(np.isfinite(self.slip_onset)))

    def tip_matrix(self) -> np.ndarray:
        """``T``, shape (3, n_dof): ``T @ x`` is the mean tip displacement (x, y, z) (length)."""
        return _tip_matrix(self.node_dofs, self.tip_nodes, self.structure.n_dof)

    def tip_displacement(self, displacement) -> np.ndarray:
        """Mean displacement of the tip nodes, shape (3,) or (3, n_times) (length).

        Parameters
        ----------
        displacement : array_like, shape (n_dof,) or (n_dof, n_times)
            DOF displacements (length).
        """
        return self.tip_matrix() @ np.asarray(displacement, dtype=float)


def _tip_matrix(node_dofs: np.ndarray, tip_nodes: np.ndarray, n_dof: int) -> np.ndarray:
    matrix = np.zeros((3, n_dof))
    for node in tip_nodes:
        matrix[np.arange(3), node_dofs[node]] += 1.0 / len(tip_nodes)
    return matrix


# -- geometry and assembly ------------------------------------------------------


def _geometry(n_bays: int, side: float, crossed: bool):
    """Node coordinates and the member list ``(kind, bay, position, start, end)``."""
    stations = np.arange(n_bays + 1)
    positions = np.zeros((4 * (n_bays + 1), 3))
    positions[:, 0] = np.repeat(stations * side, 4)
    positions[:, 1:] = np.tile(_CORNERS * side, (n_bays + 1, 1))
    members = []
    for bay in range(n_bays):
        low, high = 4 * bay, 4 * (bay + 1)
        for c in range(4):
            members.append(("longeron", bay, c, low + c, high + c))
        for c in range(4):
            d = (c + 1) % 4
            start, end = (low + c, high + d) if crossed or bay % 2 == 0 else (low + d, high + c)
            members.append(("face_diagonal", bay, c, start, end))
        if crossed:
            for c in range(4):
                members.append(("face_diagonal", bay, 4 + c, low + (c + 1) % 4, high + c))
        for c in range(4):
            members.append(("batten", bay, c, high + c, high + (c + 1) % 4))
        members.append(("batten_diagonal", bay, 0, high + 0, high + 2))
        members.append(("batten_diagonal", bay, 1, high + 1, high + 3))
    return positions, members


def _jointed_indices(spec: TrussSpec, members: list) -> list:
    if isinstance(spec.jointed, MemberSelection):
        return [i for i, (kind, bay, position, _, _) in enumerate(members) if spec.jointed.selects(kind, bay, position)]
    return list(spec.jointed)


def _assemble(spec: TrussSpec, clamp_root: bool = True):
    """Mass, member stiffness and joint connections.

    Returns ``(mass, stiffness, connections, joints, node_dofs, members,
    positions, dof_names)``. With ``clamp_root=False`` the root nodes keep
    their DOFs (a free-free truss, for checks of the rigid-body modes).
    """
    positions, raw = _geometry(spec.n_bays, spec.side, spec.crossed_face_diagonals)
    n_nodes = positions.shape[0]
    node_dofs = -np.ones((n_nodes, 3), dtype=int)
    first_free = 4 if clamp_root else 0
    node_dofs[first_free:] = np.arange(3 * (n_nodes - first_free)).reshape(-1, 3)
    dof_names = [f"n{k}.{axis}" for k in range(first_free, n_nodes) for axis in "xyz"]
    jointed = set(_jointed_indices(spec, raw))
    n_joints = len(jointed)
    n_dof = len(dof_names) + n_joints
    mass = np.zeros((n_dof, n_dof))
    stiffness = np.zeros((n_dof, n_dof))
    connections = np.zeros((n_joints, n_dof))
    joints, members = [], []

    def add_block(matrix, node, block):
        dofs = node_dofs[node]
        if dofs[0] >= 0:
            matrix[np.ix_(dofs, dofs)] += block

    def axial_vector(node, direction, out):
        dofs = node_dofs[node]
        if dofs[0] >= 0:
            out[dofs] += direction

    for node in range(first_free, n_nodes):
        add_block(mass, node, spec.node_mass * np.eye(3))
    for index, (kind, bay, position, start, end) in enumerate(raw):
        delta = positions[end] - positions[start]
        length = float(np.linalg.norm(delta))
        direction = delta / length
        member_mass = spec.mass_per_length * length
        add_block(mass, start, 0.5 * member_mass * np.eye(3))
        add_block(mass, end, 0.5 * member_mass * np.eye(3))
        vector = np.zeros(n_dof)
        axial_vector(end, direction, vector)
        joint_name = fitting = None
        if index in jointed:
            j = len(joints)
            fitting = len(dof_names)
            joint_name = f"J{j + 1}"
            dof_names.append(f"fit{j + 1}")
            # member: fitting -> end node; joint: start node -> fitting (see build_truss, Notes)
            vector[fitting] = -1.0
            connections[j, fitting] = 1.0
            axial_vector(start, -direction, connections[j])
            mass[fitting, fitting] += spec.fitting_mass
            add_block(mass, start, spec.fitting_mass * (np.eye(3) - np.outer(direction, direction)))
            joints.append(_renamed(spec.joint_for(kind), joint_name))
        else:
            axial_vector(start, -direction, vector)
        dofs = np.flatnonzero(vector)
        stiffness[np.ix_(dofs, dofs)] += (spec.axial_rigidity / length) * np.outer(vector[dofs], vector[dofs])
        members.append(Member(index, kind, bay, position, (start, end), length, joint_name, fitting))
    return mass, stiffness, connections, tuple(joints), node_dofs, tuple(members), positions, tuple(dof_names)


def _renamed(joint: Joint, name: str) -> Joint:
    try:
        return replace(joint, name=name)
    except TypeError:
        raise TypeError(f"`joint` of type {type(joint).__name__} cannot be copied under a new name: joint "
                        f"prototypes must be dataclasses with a `name` field") from None


def _lowest_mode(stiffness: np.ndarray, mass: np.ndarray):
    values, vectors = scipy.linalg.eigh(stiffness, mass, subset_by_index=[0, 0])
    return math.sqrt(max(float(values[0]), 0.0)), vectors[:, 0]


def _damping(spec: TrussSpec, mass, stiffness, stuck_stiffness) -> np.ndarray:
    if spec.zeta is None:
        return spec.mass_proportional_damping * mass + spec.stiffness_proportional_damping * stiffness
    omega, shape = _lowest_mode(stuck_stiffness, mass)
    beta = 2.0 * spec.zeta * omega / float(shape @ stiffness @ shape)
    return beta * stiffness


# -- the quasi-static push ------------------------------------------------------


def _tangent_solve(stiffness: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """``K^-1 rhs`` for a symmetric positive semi-definite ``K``, or None if ``K`` is singular.

    Cholesky factorisation; ``K`` counts as singular (a mechanism) if it
    fails or if a pivot ``l_ii^2`` falls below ``_MECHANISM_TOLERANCE * K_ii``
    (the stiffness left in DOF ``i`` once the previous DOFs are held is
    round-off of its own diagonal stiffness).
    """
    try:
        factor = scipy.linalg.cho_factor(stiffness, lower=True, check_finite=False)
    except np.linalg.LinAlgError:
        return None
    if np.any(np.diag(factor[0]) ** 2 <= _MECHANISM_TOLERANCE * np.diag(stiffness)):
        return None
    return scipy.linalg.cho_solve(factor, rhs, check_finite=False)


def _push(structure: Structure, load: np.ndarray, tip_row: np.ndarray | None, target: float | None):
    """Exact quasi-static push of a truss with Jenkins joints under the load ``lambda * load``.

    Load control (``target`` None): ``lambda`` from 0 to 1. Displacement
    control: ``lambda`` grows until ``tip_row @ x = target``.

    Returns ``(x, sliders, slip_onset_lambda, lambda_end)``.

    Notes
    -----
    The joints' law is elastic-perfectly-plastic, so the path is piecewise
    linear in ``lambda``: with ``S`` the set of slipping joints the tangent
    problem is ``K_t dx/dlambda = load``, ``K_t = K + sum_{j not in S} k_j
    b_j b_j^T``. Each segment ends when a stuck joint's force reaches its slip
    force (it starts to slip) and a slipping joint whose stretch rate turns
    against its force sticks again (unloading). Events are found in closed
    form, so the push is exact to round-off; a singular ``K_t`` (a mechanism)
    means the load exceeds the truss's collapse load.
    """
    elements = structure.joint_elements()
    b = elements.connections
    k = elements.stiffness
    slip = elements.slip_force
    n_joints = elements.n_elements
    x = np.zeros(structure.n_dof)
    sliders = np.zeros(n_joints)
    forces = np.zeros(n_joints)
    slipping = np.zeros(n_joints, dtype=bool)
    onset = np.full(n_joints, np.inf)
    lam = 0.0
    for _ in range(4 * n_joints + 2):
        for _ in range(n_joints + 1):  # stick the slipping joints that would unload
            stuck = ~slipping
            tangent = structure.stiffness + (b[stuck].T * k[stuck]) @ b[stuck]
            rate = _tangent_solve(tangent, load)
            if rate is None:
                raise ValueError(f"the tip load exceeds the collapse load of the truss: with {int(slipping.sum())} "
                                 f"joints slipping at {lam:.6g} times the requested tip load the truss is a "
                                 f"mechanism; lower `tip_load` or `tip_displacement`, or raise the slip force")
            stretch_rate = b @ rate
            unloading = slipping & (np.sign(forces) * stretch_rate < 0.0)
            if not unloading.any():
                break
            slipping &= ~unloading
        else:
            raise RuntimeError("quasi-static push: no consistent set of slipping joints was found")
        force_rate = np.where(slipping, 0.0, k * stretch_rate)
        with np.errstate(divide="ignore", invalid="ignore"):
            to_slip = np.where(~slipping & (force_rate != 0.0),
                               (np.sign(force_rate) * slip - forces) / force_rate, np.inf)
        to_slip = np.maximum(to_slip, 0.0)
        if target is None:
            to_end = 1.0 - lam
        else:
            tip_rate = float(tip_row @ rate)
            to_end = (target - float(tip_row @ x)) / tip_rate
        step = min(float(np.min(to_slip, initial=np.inf)), to_end)
        x = x + step * rate
        forces = forces + step * force_rate
        lam += step
        if step >= to_end:
            break
        starting = ~slipping & (to_slip <= step + _EVENT_TOLERANCE * max(step, lam))
        slipping |= starting
        onset[starting] = lam
        forces[slipping] = np.sign(forces[slipping]) * slip[slipping]
        sliders[slipping] = b[slipping] @ x - forces[slipping] / k[slipping]
    else:
        raise RuntimeError("quasi-static push: too many stick-slip events")
    sliders[slipping] = b[slipping] @ x - forces[slipping] / k[slipping]
    return x, sliders, onset, lam


def _linear_push(structure: Structure, load, tip_row, target):
    stuck = structure.stuck_stiffness()
    x = scipy.linalg.solve(stuck, load, assume_a="pos")
    lam = 1.0 if target is None else target / float(tip_row @ x)
    x = lam * x
    stretch = np.abs(structure.connections @ x)
    limits = np.array([joint.linear_limit for joint in structure.joints])
    beyond = [joint.name for joint, e, limit in zip(structure.joints, stretch, limits) if e > limit]
    if beyond:
        warnings.warn(f"the joints have no force law, so the push uses their stuck stiffness, but {len(beyond)} of "
                      f"them are stretched beyond their linear limit ({', '.join(beyond[:5])}...): the release "
                      f"state is only approximate", stacklevel=3)
    return x, np.zeros(structure.n_joints), np.full(structure.n_joints, np.inf), lam


def build_truss(spec: TrussSpec | None = None) -> Truss:
    """Assemble the truss of `spec` and push it to its release state.

    Parameters
    ----------
    spec : TrussSpec or None
        The parameters; None for :meth:`TrussSpec.default`.

    Returns
    -------
    Truss
        ``.model`` is the :class:`~jointdyn.structure.Model` to simulate.

    Notes
    -----
    **Members.** A member from node ``A`` to node ``B`` with unit vector
    ``e`` and length ``l`` is a spring ``EA / l`` on the stretch
    ``e . (x_B - x_A)``: element stiffness ``(EA / l) [e e^T, -e e^T; -e e^T,
    e e^T]``. Its mass ``mass_per_length * l`` is lumped half to each node.

    **Jointed members** carry the joint at their start node ``A``, between
    the node and a fitting with one DOF ``u_F`` (displacement along ``e``)::

        joint stretch   u_F - e . x_A        (connection vector b: +1 at u_F, -e at A)
        member stretch  e . x_B - u_F        (stiffness EA / l)

    The two stretches add up to the member's elongation: the joint is exactly
    in series with the member. The fitting's axial inertia is
    ``fitting_mass`` on ``u_F``; across the member it moves with node ``A``,
    so ``fitting_mass (I - e e^T)`` is added to ``A``'s mass block, and a rigid
    translation sees the full mass. No mass matrix is singular and no joint
    is massless; the price is a fitting mode near ``sqrt((k_d + EA/l) /
    fitting_mass)`` (3.2 kHz in the default), which stiffness-
    proportional damping makes overdamped. (Eliminating ``u_F`` statically
    would be better conditioned when the joint is stuck but leaves a massless
    DOF when it slips.)

    **The push** is the tip force ``lambda * F`` with ``lambda`` growing from
    0 (``F`` from `tip_load`, or in the direction of `tip_displacement`,
    ``lambda`` then growing until the mean tip displacement along that
    direction reaches ``|tip_displacement|``: a displacement-controlled push
    by a force of fixed direction). For Jenkins joints it is solved exactly
    as an elastic-plastic path (piecewise linear, events in closed form).
    The model keeps only the release displacement ``x0``; the simulators
    rebuild the sliders by the package's convention (NOTES.md §1): the push
    follows the straight path ``s * x0``, so joint ``j``'s stretch grows
    monotonically to ``b_j . x0`` and its slider ends at
    ``sign(e_j) max(|e_j| - x_crit, 0)``. That is the state of the exact
    push, and so balances the tip load at ``x0``, if and only if no joint's
    stretch reversed during the push (no joint unloaded after slipping).
    That holds for a monotone tip load on this truss in the cases tested;
    if it fails a warning names the joints. A tip load above the collapse
    load (slipping joints making a mechanism) raises ``ValueError``.
    For joints without a force law the push uses their stuck stiffness,
    with a warning if any joint is stretched beyond its linear limit.
    """
    spec = TrussSpec.default() if spec is None else spec
    if not isinstance(spec, TrussSpec):
        raise TypeError(f"`spec` must be a TrussSpec, got {type(spec).__name__}")
    mass, stiffness, connections, joints, node_dofs, members, positions, dof_names = _assemble(spec)
    n_dof = mass.shape[0]
    stuck = stiffness + (connections.T * np.array([j.stuck_stiffness for j in joints])) @ connections
    damping = _damping(spec, mass, stiffness, stuck)
    name = spec.name or f"truss, {spec.n_bays} bays, {len(joints)} joints"
    structure = Structure(mass=mass, stiffness=stiffness, damping=damping, joints=joints,
                          connections=connections, dof_names=dof_names, name=name)
    tip_nodes = np.arange(4 * spec.n_bays, 4 * spec.n_bays + 4)
    tip = _tip_matrix(node_dofs, tip_nodes, n_dof)
    if spec.tip_load is not None:
        direction = np.array([0.0, *spec.tip_load])
        tip_row, target = None, None
    else:
        displacement = np.array([0.0, *spec.tip_displacement])
        target = float(np.linalg.norm(displacement))
        direction = displacement / target
        tip_row = direction @ tip
    load = tip.T @ direction  # the total force `direction` shared by the four tip nodes
    if all(joint.elements() is not None for joint in joints):
        x0, sliders, onset, lam = _push(structure, load, tip_row, target)
        elements = structure.joint_elements()
        convention = elements.release(x0)
        scale = float(np.max(elements.slip_force / elements.stiffness, initial=1.0))
        differ = np.abs(convention - sliders) > 1e-9 * scale
        if np.any(differ):
            names = list(dict.fromkeys(joints[j].name for j in elements.joint[differ]))
            warnings.warn(f"joints {', '.join(names[:5])} unloaded during the push, so the straight-path release "
                          f"convention gives other sliders than the push; the release state is then not in static "
                          f"equilibrium", stacklevel=2)
    else:
        x0, sliders, onset, lam = _linear_push(structure, load, tip_row, target)
    return Truss(spec=spec, model=Model(structure, x0, name=name), node_positions=positions, node_dofs=node_dofs,
                 members=members, tip_nodes=tip_nodes, tip_load=lam * direction[1:], sliders=sliders,
                 slip_onset=onset / lam if lam > 0 else onset)
