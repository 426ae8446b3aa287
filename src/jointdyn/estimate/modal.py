"""Modal linearisation of multi-DOF structures (paper, MDF section and Appendix).

Shared by the modal Amplitude Averaging and Half-Cycle estimates and by the
optimiser: :class:`ModalLinearization` holds the options and finds the
converged modes (:meth:`ModalLinearization.mode_shapes`,
:meth:`ModalLinearization.modes`).

The structure ``M x'' + C x' + K_o x = -sum_j b_j f_j`` is split into modes of
a linear(ised) stiffness ``K``. With mass-normalised shapes ``u_i``
(``u_i^T M u_i = 1``), joint ``j`` takes part in mode ``i`` with
``phi_ij = b_j @ u_i``; mode ``i`` alone stretches it by ``phi_ij y_i``, so
the *modal SDF* of mode ``i`` is the single-DOF structure (NOTES.md §2, §4)::

    y_i'' + c_i y_i' + k_i y_i = -sum_j phi_ij f_j(phi_ij y_i)
    k_i = u_i^T K_o u_i,   c_i = u_i^T C u_i,   y_i(0) = u_i^T M x0

(off-diagonal modal damping neglected, as in the paper). Its linear stiffness
``k_i`` is that of the structure *without* joints: the joints come back
through the modal friction elements, so nothing is counted twice. Each modal
SDF is linearised with :func:`~jointdyn.estimate.averaging.linearize` and
decays like the single-DOF AA estimate, handing over to the stuck state when
its amplitude reaches ``min_j linear_limit_j / |phi_ij|``.

Two ways to find the modes (``variant``):

``"appendix"``
    The Appendix as printed, with the corrections of NOTES.md §2:
    ``K_(n+1) = K_o + U^-T K_q U^-1``, ``K_q = diag(kbar_e,i)`` the modal
    friction stiffnesses. For mass-normalised ``U`` this is
    ``K_o + M U K_q U^T M``, whose eigenvectors are those of ``K_o``
    (NOTES.md §3): the first pass only shifts the eigenvalues to
    ``lambda_i + kbar_e,i`` and the second finds nothing left to change.
``"physical"``
    The linearised joints go back where they are:
    ``K_(n+1) = K_o + sum_j kbar_j b_j b_j^T``, with ``kbar_j`` the joint's
    averaged stiffness (see :func:`joint_stiffness`), iterated to a fixed
    point of frequencies and mode shapes. Mode shapes then depend on the
    amplitude. Modes closer than ``cluster_tolerance`` (relative eigenvalue
    gap, 3e-3 by default) form one cluster whose basis is aligned with the
    release (:func:`align_repeated`); without that the fixed point of a
    structure with many nearly repeated local modes is unstable (see
    :class:`ModalLinearization`, Notes).

Both start from the modes of ``K_(0) = K_o`` (Appendix, step 2). A pass
builds ``K_(n)`` from the modes of ``K_(n-1)`` and is converged when no
frequency changes by more than ``tolerance`` (relative) and no shape, or
subspace of a cluster of close frequencies, turns by more than
``tolerance`` (sine of the angle in the mass inner product, so neither the
sign of a shape nor the basis inside a cluster counts; :func:`_change`).

Limitations, stated rather than hidden:

- Each modal friction element acts on its own mode (the paper's assumption);
  in the ``"physical"`` variant a joint stretched by several modes gets one
  stiffness in ``K_(n)`` (see :func:`joint_stiffness`) while each mode keeps
  its own averaged value, so ``omega_i`` and ``sqrt(eigenvalue_i)`` differ
  slightly.
- After the handover each mode decays with its stuck modal parameters in the
  *converged* basis; the stuck structure's own modes are not used.
- Repeated frequencies make the shapes non-unique; the convergence test
  compares the clusters' subspaces, and the release-aligned basis makes the
  excited shape unique. A truncation (``n_modes``) never cuts such a cluster:
  the count is extended to the cluster's end
  (:meth:`ModalLinearization.mode_count`), since a cut pair hands the
  iteration a different member each pass.
- ``"appendix"`` keeps the modes of ``K_o`` and their identity (its
  ``K_(n)`` has exactly their eigenvectors), so it converges in two passes
  with any number of modes; only the order of the returned modes follows
  the shifted frequencies.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from jointdyn import _validate
from jointdyn.estimate import _single_dof
from jointdyn.joints.base import b0_star
from jointdyn.modes import (DEGENERACY_TOLERANCE, align_repeated, clusters, eigenmodes, eigenmodes_near,
                            modal_structure, participation)
from jointdyn.estimate.averaging import FREQUENCIES, linearize
from jointdyn.results import DecayEstimate, LinearizedMode
from jointdyn.structure import Structure

VARIANTS = ("appendix", "physical")

#: Default of :attr:`ModalLinearization.cluster_tolerance` (physical variant).
CLUSTER_TOLERANCE = 3e-3


class ModalIterationError(RuntimeError):
    """The modal fixed-point iteration did not converge.

    Attributes
    ----------
    iterations : int
        Passes made.
    change : float
        Change of frequencies and mode shapes (cluster subspaces) in the
        last pass (-), as compared with `tolerance`.
    """

    def __init__(self, message: str, iterations: int, change: float):
        super().__init__(message)
        self.iterations = iterations
        self.change = change


def _modal_joint_stiffness(structure: Structure, phi: np.ndarray, y0: np.ndarray) -> np.ndarray:
    """``kbar_j^(i)``: joint ``j``'s averaged stiffness as mode ``i``'s modal SDF sees it.

    The modal SDF of mode ``i`` averages over modal amplitudes
    ``[y_lin,i, |y_i0|]``, ``y_lin,i = min_j linear_limit_j / |phi_ij|``, so
    joint ``j`` is averaged over stretches ``|phi_ij| [y_lin,i, |y_i0|]``
    (exactly as :func:`~jointdyn.estimate.averaging.linearize` does it). The
    mode's friction stiffness is then ``sum_j phi_ij^2 kbar_j^(i)``.

    Returns
    -------
    ndarray, shape (n_joints, n_modes)
        Force/length; the stuck stiffness where ``phi_ij = 0``.
    """
    joints = structure.joints
    n_joints, n_modes = phi.shape
    table = np.array([[joint.stuck_stiffness] * n_modes for joint in joints], dtype=float).reshape(n_joints, n_modes)
    limits = [joint.linear_limit for joint in joints]
    for i in range(n_modes):
        active = np.flatnonzero(phi[:, i])
        if active.size == 0 or y0[i] == 0.0:
            continue  # not stretched: stuck
        factors = np.abs(phi[active, i]).tolist()
        active = active.tolist()
        lower = min(limits[j] / f for j, f in zip(active, factors))
        amplitude = abs(float(y0[i]))
        for j, f in zip(active, factors):
            if amplitude <= lower:  # below every slip onset of the mode: the instantaneous value
                stretch = f * amplitude
                table[j, i] = joints[j].fourier_coefficients(stretch)[0] / stretch
            else:
                table[j, i] = joints[j].mean_coefficients(f * lower, f * amplitude)[0]
    return table


def joint_stiffness(structure: Structure, shapes: np.ndarray, initial_displacement) -> np.ndarray:
    """Averaged stiffness of each joint for the ``"physical"`` variant (force/length).

    Parameters
    ----------
    structure : Structure
    shapes : ndarray, shape (n_dof, n_modes)
        Mass-normalised mode shapes.
    initial_displacement : array_like, shape (n_dof,)
        ``x0`` (length).

    Returns
    -------
    ndarray, shape (n_joints,)
        ``kbar_j``.

    Notes
    -----
    Mode ``i`` stretches joint ``j`` with amplitude ``A_ij = |phi_ij y_i0|``
    and, in its modal SDF, averages it to ``kbar_j^(i)``
    (:func:`_modal_joint_stiffness`). The joint gets the mean weighted by the
    squared stretch amplitudes::

        kbar_j = sum_i A_ij^2 kbar_j^(i) / sum_i A_ij^2

    Why: (1) when one mode carries the joint's stretch, ``kbar_j`` is exactly
    the stiffness that mode's friction element adds, so the mode's
    linearised frequency equals ``sqrt`` of the eigenvalue of
    ``K_o + sum_j kbar_j b_j b_j^T`` and an SDF structure reduces to the
    single-DOF AA; (2) the modes have different frequencies, so the
    time-averaged squared stretch is ``sum_i A_ij^2 / 2`` (cross terms
    average out), and the weights make the joint's mean strain energy
    ``kbar_j <e_j^2> / 2`` the sum of what the modes store in it. The
    alternative ``A_j = sum_i A_ij`` (the peak stretch if all modes add in
    phase) would average the joint over an amplitude no single mode
    produces, against the paper's assumption that each modal friction
    element acts on its own. A joint no mode stretches is stuck.
    """
    x0 = np.asarray(initial_displacement, dtype=float)
    phi = participation(structure, shapes)
    y0 = shapes.T @ structure.mass @ x0
    table = _modal_joint_stiffness(structure, phi, y0)
    weights = (phi * y0[None, :]) ** 2
    total = weights.sum(axis=1)
    stuck = np.array([joint.stuck_stiffness for joint in structure.joints], dtype=float)
    combined = np.divide((weights * table).sum(axis=1), total, out=stuck.copy(), where=total > 0.0)
    return combined


class _AndersonMixing:
    """Anderson mixing (type II) of the fixed-point iteration ``kbar -> G(kbar)`` of the physical variant.

    Pass ``n`` has built ``K_(n)`` from ``x_n`` and its modes give
    ``g_n = G(x_n)``. With the residuals ``f_i = g_i - x_i`` of the last
    ``m + 1`` passes (``m`` = `depth`), the next input is::

        x_(n+1) = g_n - sum_i gamma_i (g_(i+1) - g_i),
        gamma = argmin | f_n - sum_i gamma_i (f_(i+1) - f_i) |

    (least squares), which is the plain step ``x_(n+1) = g_n`` for
    ``m = 0`` or on the first pass. A fixed point of ``G`` is a fixed point
    of the mixed iteration, so the converged modes are the same; the
    stopping rule (the change of the modes in one pass) is unchanged.
    Safeguards: each mixed stiffness stays between 0 and the larger of
    the joint's stuck stiffness and the largest ``g`` seen, and the history
    is dropped (a plain step is taken) when the residual more than doubles,
    where the map is not smooth (a joint crossing its slip onset).
    """

    def __init__(self, depth: int, start: np.ndarray, stuck: np.ndarray):
        self.depth = depth
        self.inputs = [np.array(start, dtype=float)]
        self.outputs = []
        self.upper = np.array(stuck, dtype=float)

    def next(self, output: np.ndarray) -> np.ndarray:
        """The input of the next pass, given ``g = G(x)`` of the input `x` this object returned last."""
        output = np.array(output, dtype=float)
        self.upper = np.maximum(self.upper, output)
        self.outputs.append(output)
        residuals = [g - x for x, g in zip(self.inputs, self.outputs)]
        if len(residuals) > 1 and np.linalg.norm(residuals[-1]) > 2.0 * np.linalg.norm(residuals[-2]):
            self.inputs, self.outputs, residuals = self.inputs[-1:], self.outputs[-1:], residuals[-1:]
        self.inputs, self.outputs = self.inputs[-self.depth - 1:], self.outputs[-self.depth - 1:]
        residuals = residuals[-self.depth - 1:]
        mixed = output
        if self.depth and len(residuals) > 1:
            d_residual = np.diff(np.array(residuals), axis=0).T
            d_output = np.diff(np.array(self.outputs), axis=0).T
            gamma = np.linalg.lstsq(d_residual, residuals[-1], rcond=None)[0]
            mixed = np.clip(output - d_output @ gamma, 0.0, self.upper)
        self.inputs.append(mixed)
        return mixed


def _frequency_change(old_values, new_values) -> float:
    """Largest relative change of a frequency, mode by mode (same order) (-)."""
    old_omega = np.sqrt(np.maximum(old_values, 0.0))
    new_omega = np.sqrt(np.maximum(new_values, 0.0))
    scale = np.maximum(np.maximum(old_omega, new_omega), np.finfo(float).tiny)
    return float(np.max(np.abs(new_omega - old_omega) / scale))


def _change(old_values, old_shapes, new_values, new_shapes, mass, tolerance: float) -> float:
    """Largest relative change of a frequency or of a cluster's subspace in one pass (-).

    Frequencies are compared in increasing order, so the measure does not
    depend on how `eigh` orders or signs the shapes. Shapes are compared
    cluster by cluster (:func:`clusters` of `new_values` with `tolerance`,
    the same clusters :func:`align_repeated` aligned): the change is the
    sine of the largest principal angle between ``span(old)`` and
    ``span(new)`` in the mass inner product, ``|N - O O^T M N|_M`` for
    mass-orthonormal blocks ``O``, ``N``. For a single mode this is
    ``|sin theta|`` between the old and the new shape, blind to the sign
    (the sign-fixed difference ``|u_new - u_old|_M = 2 sin(theta/2)`` agrees
    to first order, but jumps to 2 when the sign rule of
    :func:`_fix_signs` flips between passes). Computed from the residual,
    not as ``sqrt(1 - cos^2)``, so changes down to round-off are resolved.
    """
    old_omega = np.sqrt(np.maximum(old_values, 0.0))
    new_omega = np.sqrt(np.maximum(new_values, 0.0))
    scale = np.maximum(np.maximum(old_omega, new_omega), np.finfo(float).tiny)
    frequency = np.max(np.abs(new_omega - old_omega) / scale)
    mass_new = mass @ new_shapes
    shape = 0.0
    for start, stop in clusters(new_values, tolerance):
        old, new = old_shapes[:, start:stop], new_shapes[:, start:stop]
        residual = new - old @ (old.T @ mass_new[:, start:stop])
        gram = residual.T @ mass @ residual
        largest = gram[0, 0] if stop - start == 1 else linalg.eigvalsh(gram)[-1]
        shape = max(shape, float(np.sqrt(max(largest, 0.0))))
    return float(max(frequency, shape))


#: Structures up to this many DOF keep every mode by default (``n_modes="auto"``); larger ones the lowest
#: :data:`AUTO_MODES`.
AUTO_ALL_MODES_LIMIT = 50

#: Modes kept by default (``n_modes="auto"``) on structures of more than :data:`AUTO_ALL_MODES_LIMIT` DOF.
AUTO_MODES = 10


@dataclass(frozen=True, kw_only=True)
class ModalLinearization:
    """How the modes of a multi-DOF structure are found: the options the modal methods share.

    :class:`~jointdyn.estimate.amplitude_averaging.AmplitudeAveraging` and
    :class:`~jointdyn.estimate.half_cycle.HalfCycle` take these options; a
    single-DOF structure has one mode and ignores them.

    Parameters
    ----------
    variant : {"physical", "appendix"}
        How the modes are found (see the module docstring). ``"physical"``
        (default) puts the linearised joints back where they are; the
        paper's ``"appendix"`` keeps the modes of the structure without its
        joints, which is wrong when joints carry load in series with members
        (a stuck frequency 33% too high on a 4-bay mast).
    tolerance : float
        Convergence: largest relative change of a frequency and largest
        change of a shape in one pass (-), > 0. A shape's change is the sine
        of the angle between its old and new subspace in the mass inner
        product, so it ignores the sign and, within a cluster of close
        frequencies, the arbitrary basis (see :func:`_change`).
    cluster_tolerance : float
        ``"physical"`` variant only: modes whose eigenvalues differ by less
        than this (relative, -) form one cluster, in ``(0, 1)``. Each
        cluster's basis is aligned with the release
        (:func:`~jointdyn.modes.align_repeated`), so the cluster acts as one
        excited mode carrying the release's component in it and the
        cluster's other modes are not excited. The ``"appendix"`` variant
        keeps the modes of ``K_o`` and groups only repeated eigenvalues
        (:data:`~jointdyn.modes.DEGENERACY_TOLERANCE`). See Notes.
    max_iterations : int
        Passes allowed, >= 1; more raises :class:`ModalIterationError`.
    frequency : {"averaged", "instantaneous"}
        How each mode's averaged friction damping is made a damping
        coefficient (:func:`~jointdyn.estimate.averaging.linearize`).
    n_modes : int, None or "auto"
        Keep the lowest `n_modes` modes (the iteration then uses only them);
        None keeps all; ``"auto"`` (default) keeps all up to
        :data:`AUTO_ALL_MODES_LIMIT` DOF and the lowest :data:`AUTO_MODES`
        above.
    warm_start : bool
        ``"physical"`` variant, fewer modes than a third of the DOF: True
        (default) refines the previous pass's modes by one block
        inverse-iteration step with Rayleigh-Ritz
        (:func:`~jointdyn.modes.eigenmodes_near`, a Cholesky factorisation
        instead of a full eigen-solve per pass) and confirms the converged
        modes by one full eigen-solve, which must pass the same `tolerance`
        (otherwise the iteration goes on with full solves). False: a full
        eigen-solve every pass.
    anderson_depth : int
        ``"physical"`` variant: the joint stiffnesses of each pass are
        Anderson-mixed from the last ``anderson_depth + 1`` passes (the
        fixed point is the same; it is reached in fewer passes: 46 -> 16
        on the built-in truss with 10 modes); 0 is the plain fixed-point
        iteration. >= 0. See :class:`_AndersonMixing`.

    Notes
    -----
    Why ``"physical"`` groups close modes (`cluster_tolerance`, default
    :data:`CLUSTER_TOLERANCE` = 3e-3) and not only repeated ones
    (:data:`~jointdyn.modes.DEGENERACY_TOLERANCE` = 1e-6). The fixed-point map
    ``kbar -> kbar(modes of K_o + sum_j kbar_j b_j b_j^T)`` averages each
    joint per mode, so it depends on the individual shapes, not only on the
    subspace of a group of close modes. Two modes a relative gap ``g``
    apart mix by an angle of order ``(change of kbar) / g``: a structure
    with mirror-image joints (the fitting modes of the built-in truss,
    about 3 kHz, relative gaps 1e-4 and below, each localised on one
    joint) turns a joint-stiffness asymmetry ``delta`` into a mixing of
    order ``delta / g`` and into an asymmetry of ``kbar`` larger than
    ``delta``. On the built-in truss with all 280 modes the symmetric fixed
    point exists (residual 6e-12) but the map's Jacobian there has
    eigenvalues 169 and -146: round-off asymmetry grew a hundredfold per
    pass (5e-12, 4e-10, 5e-8, 4e-5, 1e-2) and the iteration wandered at a
    residual of about 0.5 % of ``kd``; neither under-relaxation (which
    cannot tame a positive eigenvalue above 1) nor Anderson mixing of
    ``kbar`` (depth 5 to 40) converged, because the map is that steep only
    within about 1e-6 of the fixed point and discontinuous where a gap
    crosses the degeneracy threshold. The method does not determine the
    individual shapes of modes that close anyway: the terms it neglects
    (each mode's own ``kbar_j^(i)`` against the shared ``kbar_j`` in
    ``K_(n)``, the off-diagonal friction damping) are larger than their
    separation. Treating them as one cluster aligned with the release
    makes the map depend on the cluster's subspace only, which moves with
    the joint stiffnesses like ``1 / G``, ``G`` the (larger) gap to the
    next cluster. The built-in truss with all modes converges for
    `cluster_tolerance` from 7e-4 to 1e-2 (44 passes at 3e-3, the same
    lowest frequency to 1e-6) and not for 5e-4 or less; the default sits
    in the middle of that window on a log scale, well below the relative
    gaps of genuinely distinct modes in the small examples (1.6e-2 and up).
    A gap that sits at the cluster threshold at the fixed point can still
    make the iteration fail; a slightly different `cluster_tolerance` then
    moves the threshold off it.
    """

    variant: str = "physical"
    tolerance: float = 1e-10
    cluster_tolerance: float = CLUSTER_TOLERANCE
    max_iterations: int = 200
    frequency: str = "averaged"
    n_modes: int | str | None = "auto"
    warm_start: bool = True
    anderson_depth: int = 4

    def __post_init__(self):
        if self.variant not in VARIANTS:
            raise ValueError(f"`variant` must be one of {VARIANTS}, got {self.variant!r}")
        object.__setattr__(self, "tolerance", _validate.positive("tolerance", self.tolerance))
        cluster_tolerance = _validate.positive("cluster_tolerance", self.cluster_tolerance)
        if cluster_tolerance >= 1.0:
            raise ValueError(f"`cluster_tolerance` must be below 1 (a relative eigenvalue gap), "
                             f"got {cluster_tolerance}")
        if self.variant == "appendix" and cluster_tolerance != CLUSTER_TOLERANCE:
            raise ValueError("`cluster_tolerance` applies to the 'physical' variant only (the appendix "
                             "variant groups repeated eigenvalues only)")
        object.__setattr__(self, "cluster_tolerance", cluster_tolerance)
        _validate.integer("max_iterations", self.max_iterations, 1)
        _validate.integer("anderson_depth", self.anderson_depth, 0)
        if not isinstance(self.warm_start, bool):
            raise TypeError(f"`warm_start` must be True or False, got {self.warm_start!r}")
        if self.frequency not in FREQUENCIES:
            raise ValueError(f"`frequency` must be one of {FREQUENCIES}, got {self.frequency!r}")
        if self.n_modes is not None and self.n_modes != "auto" and (
            isinstance(self.n_modes, bool) or not isinstance(self.n_modes, (int, np.integer)) or self.n_modes < 1
        ):
            raise ValueError(f"`n_modes` must be None, 'auto' or an integer >= 1, got {self.n_modes!r}")

    @property
    def linearization(self) -> "ModalLinearization":
        """The modal options alone (what the modes depend on)."""
        return ModalLinearization(variant=self.variant, tolerance=self.tolerance,
                                  cluster_tolerance=self.cluster_tolerance, max_iterations=self.max_iterations,
                                  frequency=self.frequency, n_modes=self.n_modes, warm_start=self.warm_start,
                                  anderson_depth=self.anderson_depth)

    def mode_count(self, structure: Structure) -> int:
        """How many modes are kept for `structure` (-).

        `n_modes`, except that a truncation never cuts a cluster of (nearly)
        repeated frequencies: if mode ``n_modes`` and mode ``n_modes + 1``
        are closer than the cluster tolerance (relative), in the structure
        without its joints or with them stuck (the ends between which the
        iteration moves), the count is extended to the cluster's end, with a
        UserWarning. Cutting a pair of repeated modes (the two bending
        directions of a symmetric truss) leaves the iteration a different
        member of the pair each pass, and it cannot converge.
        """
        n = structure.n_dof
        if self.n_modes == "auto":
            count = n if n <= AUTO_ALL_MODES_LIMIT else AUTO_MODES
        elif self.n_modes is not None and self.n_modes > n:
            raise ValueError(f"`n_modes` must be at most n_dof = {n}, got {self.n_modes}")
        else:
            count = n if self.n_modes is None else int(self.n_modes)
        if count >= n:
            return count
        tolerance = self.cluster_tolerance if self.variant == "physical" else DEGENERACY_TOLERANCE
        ends = [structure.stiffness] if self.variant == "appendix" else [structure.stiffness, structure.stuck_stiffness()]
        extended = count
        for stiffness in ends:
            top = min(n, count + 16) - 1
            values = linalg.eigvalsh(0.5 * (stiffness + stiffness.T), structure.mass, subset_by_index=[0, top])
            for start, stop in clusters(values, tolerance):
                if start < count < stop:
                    extended = max(extended, stop if stop <= top else n)
        if extended > count:
            warnings.warn(f"`n_modes` = {count} would cut a cluster of (nearly) repeated frequencies (relative gap "
                          f"below {tolerance:g}); keeping {extended} modes", UserWarning, stacklevel=3)
        return extended

    def modal_result(self, model, modes, t_end: float, extrema, envelope_time, envelope,
                     wall_time_s: float) -> DecayEstimate:
        """The :class:`~jointdyn.results.DecayEstimate` of a modal method: one row per mode of `modes`."""
        return DecayEstimate(
            method=self.name,
            labels=tuple(mode.label for mode in modes),
            t_end=float(t_end),
            extrema=tuple(extrema),
            envelope_time=envelope_time,
            envelope=envelope,
            modes=modes,
            dof_names=model.structure.dof_names,
            variant=self.variant,
            wall_time_s=wall_time_s,
        )

    def mode_shapes(self, structure: Structure, initial_displacement) -> tuple[np.ndarray, np.ndarray, int]:
        """Iterate the modes to convergence.

        Parameters
        ----------
        structure : Structure
        initial_displacement : array_like, shape (n_dof,)
            ``x0`` (length).

        Returns
        -------
        eigenvalues : ndarray, shape (n_modes,)
            Eigenvalues of the converged ``K_(n)`` (1/time^2).
        shapes : ndarray, shape (n_dof, n_modes)
            Converged mass-normalised shapes.
        iterations : int
            Passes made; pass ``n`` builds ``K_(n)`` from the modes of
            ``K_(n-1)`` (``K_(0) = K_o``) and compares the modes of the two.

        Raises
        ------
        ModalIterationError
            After `max_iterations` passes without convergence.
        """
        count = self.mode_count(structure)
        x0 = np.asarray(initial_displacement, dtype=float)
        mass, k_o, b = structure.mass, structure.stiffness, structure.connections
        cluster_tolerance = self.cluster_tolerance if self.variant == "physical" else DEGENERACY_TOLERANCE
        eigenvalues, shapes = eigenmodes(k_o, mass, count)
        shapes = align_repeated(eigenvalues, shapes, mass, x0, cluster_tolerance)
        base_eigenvalues = eigenvalues
        # physical variant: passes after the first refine the previous modes (eigenmodes_near) instead of
        # a full eigen-solve; the converged modes are confirmed by one full solve
        warm = self.warm_start and 3 * count < structure.n_dof
        stuck = np.array([joint.stuck_stiffness for joint in structure.joints], dtype=float)
        mixing = _AndersonMixing(self.anderson_depth, np.zeros(structure.n_joints), stuck)  # K_(0) = K_o
        change = np.inf
        for iteration in range(1, self.max_iterations + 1):
            if self.variant == "appendix":
                # K_(n) = K_o + U^-T K_q U^-1 = K_o + M U K_q U^T M has exactly the eigenvectors U of K_o
                # (U^T K_(n) U = diag(lambda_o + k_q), NOTES.md §3): the modes keep their shapes and
                # identity, only their eigenvalues move. An eigen-solve of K_(n) would only re-sort them
                # and, where two shifted eigenvalues nearly coincide, mix their shapes at random.
                phi = participation(structure, shapes)
                y0 = shapes.T @ mass @ x0
                k_q = np.sum(phi**2 * _modal_joint_stiffness(structure, phi, y0), axis=0)
                new_eigenvalues, new_shapes = base_eigenvalues + k_q, shapes
                change = _frequency_change(eigenvalues, new_eigenvalues)
            else:
                k_joint = mixing.next(joint_stiffness(structure, shapes, x0))
                stiffness = k_o + (b.T * k_joint) @ b
                near = eigenmodes_near(stiffness, mass, shapes) if warm else None
                new_eigenvalues, new_shapes = near if near is not None else eigenmodes(stiffness, mass, count)
                new_shapes = align_repeated(new_eigenvalues, new_shapes, mass, x0, cluster_tolerance)
                change = _change(eigenvalues, shapes, new_eigenvalues, new_shapes, mass, cluster_tolerance)
                if near is not None and change <= self.tolerance:
                    # converged with warm-started solves: the modes are those of one full solve of the last
                    # K_(n), accepted if they are as close (else the iteration goes on with full solves)
                    full_eigenvalues, full_shapes = eigenmodes(stiffness, mass, count)
                    full_shapes = align_repeated(full_eigenvalues, full_shapes, mass, x0, cluster_tolerance)
                    change = _change(eigenvalues, shapes, full_eigenvalues, full_shapes, mass, cluster_tolerance)
                    new_eigenvalues, new_shapes, warm = full_eigenvalues, full_shapes, False
            eigenvalues, shapes = new_eigenvalues, new_shapes
            if change <= self.tolerance:
                order = np.argsort(eigenvalues, kind="stable")
                return eigenvalues[order], shapes[:, order], iteration
        raise ModalIterationError(
            f"modal linearisation ({self.variant!r}) did not converge in {self.max_iterations} "
            f"iteration(s): last change {change:.3e} > tolerance {self.tolerance:.3e}",
            iterations=self.max_iterations,
            change=change,
        )

    def modes(self, structure: Structure, initial_displacement) -> tuple[LinearizedMode, ...]:
        """Converged linearised modes, lowest frequency first.

        Parameters
        ----------
        structure : Structure
        initial_displacement : array_like, shape (n_dof,)
            ``x0`` (length), reached by a quasi-static push, released at rest.

        Returns
        -------
        tuple of LinearizedMode
        """
        if not isinstance(structure, Structure):
            raise TypeError(f"`structure` must be a Structure, got {type(structure).__name__}")
        x0 = np.asarray(initial_displacement, dtype=float).reshape(-1)
        if x0.shape != (structure.n_dof,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"`initial_displacement` must be {structure.n_dof} finite numbers")
        stuck_lowest = linalg.eigh(structure.stuck_stiffness(), structure.mass, eigvals_only=True, subset_by_index=[0, 0])[0]
        if stuck_lowest <= 1e-12 * max(float(np.max(np.abs(structure.stuck_stiffness()))), np.finfo(float).tiny):
            raise ValueError("`structure` with its joints stuck must have no rigid-body mode (stuck stiffness singular)")
        _, shapes, iterations = self.mode_shapes(structure, x0)
        y0 = shapes.T @ structure.mass @ x0
        phi = participation(structure, shapes)
        modes = []
        for i in range(shapes.shape[1]):
            sdf = modal_structure(structure, shapes[:, i])
            linear = linearize(sdf, abs(float(y0[i])), frequency=self.frequency)
            stuck = linearize(sdf, 0.0)
            modes.append((i, sdf, linear, stuck))
        modes.sort(key=lambda item: item[2].omega)
        result = []
        for number, (i, sdf, linear, stuck) in enumerate(modes, start=1):
            b0 = {joint.name: b0_star(joint, abs(phi[j, i] * y0[i])) for j, joint in enumerate(structure.joints)}
            result.append(
                LinearizedMode(
                    index=number,
                    omega=linear.omega,
                    zeta=linear.zeta,
                    viscous_zeta=float(sdf.damping[0, 0] / (2.0 * np.sqrt(linear.stiffness))),
                    shape=_readonly(shapes[:, i]),
                    modal_initial_displacement=float(y0[i]),
                    b0_star=b0,
                    participation={joint.name: float(phi[j, i]) for j, joint in enumerate(structure.joints)},
                    friction_stiffness=linear.friction_stiffness,
                    friction_damping=linear.friction_damping,
                    iterations=iterations,
                    linearized=linear,
                    stuck=stuck,
                    handover_amplitude=_single_dof.linear_limit(sdf),
                )
            )
        return tuple(result)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array
