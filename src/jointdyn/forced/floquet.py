"""Stability of a periodic forced response: Floquet multipliers from the exact monodromy of the variational equation.

A structure with Jenkins elements (Jenkins and Iwan joints) is piecewise
linear, and so is its equation of motion linearised about a periodic
motion. With every element's stick/slip schedule along the motion
(:func:`~jointdyn.backbone.aft.slip_schedule`: slips start where the
element's force reaches ``+-F``, end at reversals of its stretch), a
perturbation ``z = (dx, dv, dy)`` (``dy`` the sliders of the elements that
slip somewhere) obeys between two switches the constant-coefficient system::

    dx' = dv
    M dv' = -(K + sum_stuck k_e b_e b_e^T) dx - C dv + sum_stuck k_e b_e dy_e
    dy_e' = 0 (stuck),   dy_e' = b_e . dv (slipping, dy_e = b_e . dx)

and at a slip onset of element ``e`` the saltation of the switching
surface ``k_e (b_e . x - y_e) = +-F`` resets ``dy_e := b_e . dx`` (the
onset's shift in time absorbs the spring's perturbation; at the end of a
slip, a reversal, the vector field is continuous and nothing jumps). The
monodromy matrix is the product of the phases' matrix exponentials and the
resets over one period (or the square of the half period's for a
half-wave symmetric motion, whose schedule repeats after ``pi``); its
eigenvalues are the Floquet multipliers ``mu``, the growth rate is
``max ln|mu| / T``. Elements that never slip are springs ``k_e b_e b_e^T``
here; their sliders, which the motion leaves undetermined (a neutral
family of solutions), are not perturbed.

The orbit is the harmonic balance's (truncated at ``H``); the variational
system along it is exact, with no truncation and no approximation of the
sliders' memory (unlike Hill's method, :mod:`jointdyn.forced.stability`).

**Passivity.** ``E = 1/2 dv^T M dv + 1/2 dx^T K dx + sum_stuck 1/2 k_e
(b_e . dx - dy_e)^2`` is non-increasing along the variational system
(``dE/dt = -dv^T C dv`` between switches, the stuck spring's share is lost
at a reset), so with ``K`` and ``C`` positive semi-definite every
multiplier has ``|mu| <= 1``: the steady forced responses of a linear
structure with Jenkins-element joints are never unstable. The test suite
checks the computed multipliers against this bound and against finite
differences of a time integration.
"""

from __future__ import annotations

import math

import numpy as np

from jointdyn.backbone import aft
from jointdyn.backbone.harmonic import HarmonicBasis
from jointdyn.structure import Structure


class Monodromy:
    """The exact monodromy of one structure's variational equation (module docstring).

    Parameters
    ----------
    structure : Structure
        Every joint must have a force law (:meth:`~jointdyn.joints.base.Joint.elements`).
    basis : HarmonicBasis
        The basis of the periodic motions; odd harmonics only means
        half-wave symmetric motions (the half period is used).

    Raises
    ------
    TypeError
        If a joint has no force law, naming it.
    """

    def __init__(self, structure: Structure, basis: HarmonicBasis):
        self.structure = structure
        self.basis = basis
        self.n_dof = structure.n_dof
        self.inverse_mass = np.linalg.inv(structure.mass)
        self.laws = []
        for joint, row in zip(structure.joints, structure.connections):
            elements = joint.elements()
            if elements is None:
                raise TypeError(f"the monodromy needs force laws; joint {joint.name!r} ({type(joint).__name__}) "
                                "has only a describing function (use Hill's method)")
            self.laws.append((elements, row))

    def multipliers(self, coefficients: np.ndarray, omega: float) -> np.ndarray:
        """The Floquet multipliers of the motion with harmonic coefficients `coefficients` at `omega`.

        Parameters
        ----------
        coefficients : ndarray, shape (n_b, n_dof)
            Harmonic-balance coefficients of the displacement (length).
        omega : float
            Fundamental angular frequency (rad/s).

        Returns
        -------
        ndarray of complex, shape (2 n_dof + n_slipping,)
            Multipliers of one period, sorted by decreasing modulus.
        """
        n = self.n_dof
        stiffness = np.array(self.structure.stiffness, dtype=float)
        rows, springs, events = [], [], []
        period = math.pi if self.basis.odd else 2.0 * math.pi
        for elements, row in self.laws:
            schedule = aft.slip_schedule(elements, self.basis, coefficients @ row)
            for e in range(elements.n_elements):
                k = float(elements.stiffness[e])
                if not schedule.slipping[e]:
                    stiffness += k * np.outer(row, row)
                    continue
                index = len(rows)
                rows.append(row)
                springs.append(k)
                for onset, end in zip(schedule.onsets[e], schedule.ends[e]):
                    events.append((onset % (2.0 * math.pi), index, True))
                    events.append((end % (2.0 * math.pi), index, False))
        m = len(rows)
        links = np.array(rows).reshape(m, n)
        springs = np.array(springs)
        size = 2 * n + m
        # which elements slip at phase 0: the last event of each before 2 pi (events repeat every period)
        slipping = np.zeros(m, dtype=bool)
        for phase, index, onset in sorted(events):
            slipping[index] = onset
        events = sorted(event for event in events if event[0] < period)
        monodromy = self._reset(np.eye(size), links, np.flatnonzero(slipping))  # a slipping slider follows its stretch
        # the sliders' block needs no exponential (stuck: constant; slipping: dy_e follows b_e . dx): with more
        # sliders than 2 n_dof, the exponential of the 4 n_dof affine system is the smaller (_advance)
        by_sliders = 4 * n < size
        theta = 0.0
        systems = {}  # by slip pattern
        for phase, index, onset in events + [(period, -1, None)]:
            if phase > theta:
                pattern = slipping.tobytes()
                if pattern not in systems:
                    systems[pattern] = (self._system(stiffness, links, springs, slipping), np.flatnonzero(slipping))
                system, slipping_now = systems[pattern]
                duration = (phase - theta) / omega
                if by_sliders:
                    monodromy = self._advance(monodromy, system, slipping_now, links, duration)
                else:
                    monodromy = expm(system * duration) @ monodromy
                theta = phase
            if index < 0:
                break
            if onset:
                monodromy = self._reset(monodromy, links, [index])
            slipping[index] = onset
        values = np.linalg.eigvals(monodromy)
        if self.basis.odd:
            values = values**2
        return values[np.argsort(-np.abs(values), kind="stable")]

    def _system(self, stiffness, links, springs, slipping) -> np.ndarray:
        n, m = self.n_dof, links.shape[0]
        stuck = ~slipping
        total = stiffness + (links[stuck].T * springs[stuck]) @ links[stuck]
        system = np.zeros((2 * n + m, 2 * n + m))
        system[:n, n:2 * n] = np.eye(n)
        system[n:2 * n, :n] = -self.inverse_mass @ total
        system[n:2 * n, n:2 * n] = -self.inverse_mass @ self.structure.damping
        system[n:2 * n, 2 * n:] = self.inverse_mass @ (links.T * np.where(stuck, springs, 0.0))
        system[2 * n + np.flatnonzero(slipping), n:2 * n] = links[slipping]
        return system

    def _advance(self, matrix: np.ndarray, system: np.ndarray, slipping, links, duration: float) -> np.ndarray:
        """``expm(system * duration) @ matrix`` without the exponential of the sliders' block.

        With ``w = (dx, dv)``, ``w' = A w + B dy`` where only stuck sliders
        enter ``B`` and they are constant, so ``w(t) = e^(A t) w(0) + W B dy``
        with ``W = int_0^t e^(A s) ds`` (both from one exponential of
        ``[[A, I], [0, 0]] t``, size ``4 n_dof``); a slipping slider moves
        with its stretch, ``dy_e(t) = dy_e(0) + b_e . (dx(t) - dx(0))``; a
        stuck one keeps its value.
        """
        n = self.n_dof
        two = 2 * n
        augmented = np.zeros((2 * two, 2 * two))
        augmented[:two, :two] = system[:two, :two] * duration
        augmented[:two, two:] = np.eye(two) * duration
        exponential = expm(augmented)
        out = matrix.copy()
        out[:two] = exponential[:two, :two] @ matrix[:two] + (exponential[:two, two:] @ system[:two, two:]) @ matrix[two:]
        out[two + slipping] += links[slipping] @ (out[:n] - matrix[:n])
        return out

    def _reset(self, matrix: np.ndarray, links, indices) -> np.ndarray:
        """``dy_e := b_e . dx`` for the elements `indices`, applied after `matrix`."""
        matrix = matrix.copy()
        n = self.n_dof
        for index in indices:
            matrix[2 * n + index] = links[index] @ matrix[:n]
        return matrix


#: Coefficients of the [6/6] Pade approximant of exp: ``c_k = (12 - k)! 6! / (12! k! (6 - k)!)``.
_PADE = tuple(math.factorial(12 - k) * math.factorial(6) / (math.factorial(12) * math.factorial(k) *
                                                              math.factorial(6 - k)) for k in range(7))


def expm(matrix: np.ndarray) -> np.ndarray:
    """``exp(matrix)`` by scaling and squaring with the [6/6] Pade approximant.

    The matrix is scaled by ``2^-s`` to a 1-norm of at most 1/2, where the
    approximant's relative backward error is below ``3.4e-16`` (Moler and
    Van Loan, SIAM Review 45, 2003, Eq. 3.2 with ``q = 6``), then squared
    ``s`` times. Plain numpy: scipy's ``expm`` of a small matrix can cost a
    millisecond where BLAS threads compete for a loaded machine's cores, and
    the monodromy takes several per point.
    """
    norm = float(np.max(np.sum(np.abs(matrix), axis=0))) if matrix.size else 0.0
    squarings = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    scaled = matrix / 2.0**squarings
    identity = np.eye(matrix.shape[0])
    power = identity
    even = _PADE[0] * identity
    odd = np.zeros_like(matrix)
    for k in range(1, 7):
        power = power @ scaled
        if k % 2:
            odd = odd + _PADE[k] * power
        else:
            even = even + _PADE[k] * power
    result = np.linalg.solve(even - odd, even + odd)
    for _ in range(squarings):
        result = result @ result
    return result


def growth_rate(multipliers: np.ndarray, omega: float) -> float:
    """``max ln|mu| / T`` (1/time), ``T = 2 pi / omega``; ``-inf`` if every multiplier is zero."""
    moduli = np.abs(multipliers)
    moduli = moduli[moduli > 0.0]
    if moduli.size == 0:
        return -math.inf
    return float(np.log(moduli.max()) * omega / (2.0 * math.pi))
