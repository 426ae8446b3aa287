"""Harmonic balance: the real Fourier basis and the linear part of the balance.

Shared by the backbone routes (:mod:`jointdyn.backbone.epmc`) and the forced
response. A periodic displacement of angular frequency ``omega`` is
truncated to harmonics of the basis (:class:`HarmonicBasis`)::

    x(theta) = sum_i psi_i b_i(theta),   theta = omega t,
    b = [1, cos theta, sin theta, cos 2 theta, sin 2 theta, ..., cos H theta, sin H theta]

(or the odd harmonics only, ``[cos theta, sin theta, cos 3 theta, ...]``).
Coefficients of a periodic function are ``c_i = w_i integral_0^2pi f b_i
dtheta`` with ``w = 1/(2 pi)`` for the constant and ``1/pi`` otherwise
(:attr:`HarmonicBasis.weights`), so that ``f = sum_i c_i b_i`` for a
trigonometric polynomial.

Balancing ``M x'' + D x' + K x + f_nl(x) = f_ext`` harmonic by harmonic
gives, for harmonic ``p`` with cosine and sine coefficient vectors ``c_p``,
``s_p`` (each ``n_dof`` long)::

    (K - p^2 omega^2 M) c_p + p omega D s_p + F_c,p = ...
    (K - p^2 omega^2 M) s_p - p omega D c_p + F_s,p = ...

and ``K c_0 + F_0 = ...`` for the constant: :func:`linear_matrix` is the
matrix of the left-hand side's linear part acting on the coefficients
ordered harmonic-major (``z[i * n_dof + d]`` is basis function ``i`` of
DOF ``d``).
"""

from __future__ import annotations

import math
import numbers

import numpy as np


class HarmonicBasis:
    """The real Fourier basis of harmonics ``0`` to ``H`` (or the odd ones).

    Parameters
    ----------
    harmonics : int
        Highest harmonic ``H``, >= 1.
    odd : bool
        Keep only the odd harmonics ``1, 3, .. <= H`` (no constant): the
        basis of half-wave symmetric motions, ``x(theta + pi) = -x(theta)``.

    Attributes
    ----------
    orders : ndarray of int, shape (n,)
        Harmonic number of each basis function (0 for the constant).
    is_sine : ndarray of bool, shape (n,)
        True for ``sin(p theta)``, False for ``cos(p theta)`` and the constant.
    weights : ndarray, shape (n,)
        ``1/(2 pi)`` for the constant, ``1/pi`` otherwise.
    n : int
        Number of basis functions, ``2H + 1`` (all) or ``2 ceil(H/2)`` (odd).
    """

    def __init__(self, harmonics: int, odd: bool = False):
        if isinstance(harmonics, bool) or not isinstance(harmonics, numbers.Integral):
            raise TypeError(f"`harmonics` must be an integer, got {type(harmonics).__name__} {harmonics!r}")
        if harmonics < 1:
            raise ValueError(f"`harmonics` must be at least 1, got {harmonics}")
        self.harmonics = int(harmonics)
        self.odd = bool(odd)
        orders = range(1, self.harmonics + 1, 2) if self.odd else range(1, self.harmonics + 1)
        order_list, sine = ([] if self.odd else [0]), ([] if self.odd else [False])
        for p in orders:
            order_list += [p, p]
            sine += [False, True]
        self.orders = np.array(order_list, dtype=int)
        self.is_sine = np.array(sine, dtype=bool)
        self.n = self.orders.size
        self.weights = np.where(self.orders == 0, 0.5 / np.pi, 1.0 / np.pi)
        self._product = _product_tensor(self.orders, self.is_sine, self.harmonics)
        self._extended = _extended_index(self.orders, self.is_sine)
        self._extended_orders = np.arange(1, 2 * self.harmonics + 1, dtype=float)
        pairs = {}
        for i, (p, sine) in enumerate(zip(self.orders.tolist(), self.is_sine.tolist())):
            pairs.setdefault(p, [None, None])[1 if sine else 0] = i
        self._pairs = [(p, cosine, sine) for p, (cosine, sine) in sorted(pairs.items())]
        self.grid = None  # phases and basis derivatives there, set by :meth:`sampling_grid`
        self._grid_derivatives = None

    def sampling_grid(self, count: int):
        """``(theta, b, d b / d theta)`` on the `count` equally spaced phases ``2 pi k / count`` (cached)."""
        if self.grid is None or self.grid.size != count:
            self.grid = 2.0 * np.pi * np.arange(count) / count
            self._grid_values = self.values(self.grid)
            self._grid_derivatives = self.derivatives(self.grid)
        return self.grid, self._grid_values, self._grid_derivatives

    def __eq__(self, other):
        return isinstance(other, HarmonicBasis) and (self.harmonics, self.odd) == (other.harmonics, other.odd)

    def __hash__(self):
        return hash((self.harmonics, self.odd))

    def __repr__(self):
        return f"HarmonicBasis(harmonics={self.harmonics}, odd={self.odd})"

    @property
    def first(self) -> tuple[int, int]:
        """Indices of ``cos theta`` and ``sin theta`` in the basis."""
        cosine = int(np.flatnonzero((self.orders == 1) & ~self.is_sine)[0])
        return cosine, cosine + 1

    def values(self, theta) -> np.ndarray:
        """``b_i(theta)``, shape ``theta.shape + (n,)``."""
        angle = np.asarray(theta, dtype=float)[..., None] * self.orders
        return np.where(self.is_sine, np.sin(angle), np.cos(angle))

    def derivatives(self, theta) -> np.ndarray:
        """``d b_i / d theta``, shape ``theta.shape + (n,)``."""
        angle = np.asarray(theta, dtype=float)[..., None] * self.orders
        return self.orders * np.where(self.is_sine, np.cos(angle), -np.sin(angle))

    def evaluate(self, theta, q, derivatives: int = 1):
        """``u = q . b(theta)`` and its first `derivatives` phase derivatives, from one trigonometric evaluation.

        Returns a tuple ``(u, u', ...)`` of arrays shaped like `theta`.
        """
        angle = np.asarray(theta, dtype=float)[..., None] * self.orders
        cos, sin = np.cos(angle), np.sin(angle)
        even = np.where(self.is_sine, sin, cos)  # b, and -b'' / p^2
        odd = np.where(self.is_sine, cos, -sin)  # b' / p
        out = [even @ q]
        weights = q
        for order in range(1, derivatives + 1):
            weights = weights * self.orders
            sign = -1.0 if order % 4 in (2, 3) else 1.0
            out.append(sign * ((odd if order % 2 else even) @ weights))
        return tuple(out)

    def evaluate_scalar(self, theta: float, q, derivatives: int = 1) -> tuple:
        """:meth:`evaluate` at one phase with plain floats (``q`` a list): the fast path for a few roots.

        ``cos(p theta) + i sin(p theta)`` comes from powers of ``exp(i theta)``
        (two trigonometric calls in all); derivatives up to the second.
        """
        z = complex(math.cos(theta), math.sin(theta))
        u = du = d2u = 0.0
        power = 1.0 + 0.0j
        order = 0
        for p, cosine, sine in self._pairs:
            while order < p:
                power *= z
                order += 1
            a = q[cosine] if cosine is not None else 0.0
            b = q[sine] if sine is not None else 0.0
            c, s = power.real, power.imag
            u += a * c + b * s
            du += p * (b * c - a * s)
            d2u -= p * p * (a * c + b * s)
        return (u, du, d2u)[:derivatives + 1]

    def second_derivatives(self, theta) -> np.ndarray:
        """``d^2 b_i / d theta^2``, shape ``theta.shape + (n,)``."""
        return -(self.orders**2) * self.values(theta)

    def primitives(self, theta) -> np.ndarray:
        """A primitive of the extended basis (see :meth:`extended_integrals`) at `theta`, shape ``theta.shape + (4H+1,)``.

        ``[theta, sin(p theta)/p, -cos(p theta)/p]`` for ``p = 1 .. 2H``.
        """
        theta = np.asarray(theta, dtype=float)
        p = self._extended_orders
        angle = theta[..., None] * p
        out = np.empty(theta.shape + (2 * p.size + 1,))
        out[..., 0] = theta
        out[..., 1::2] = np.sin(angle) / p
        out[..., 2::2] = -np.cos(angle) / p
        return out

    def product_integrals(self, primitives: np.ndarray) -> np.ndarray:
        """``integral b_i b_j dtheta`` from the integrals of :meth:`extended_integrals` (summed as wanted).

        Parameters
        ----------
        primitives : ndarray, shape (4H + 1,)
            Integrals of the extended basis ``[1, cos, sin, .., cos 2H, sin 2H]``
            over the pieces of interest (weighted and summed by the caller).

        Returns
        -------
        ndarray, shape (n, n)
        """
        return self._product @ primitives

    def extended_integrals(self, start, stop) -> np.ndarray:
        """``integral_start^stop e_m dtheta`` of the extended basis up to harmonic ``2H``.

        ``e = [1, cos theta, sin theta, .., cos 2H theta, sin 2H theta]``; its
        first ``n`` entries are the basis itself when all harmonics are kept
        (:meth:`basis_integrals` picks the basis entries in either case).

        Parameters
        ----------
        start, stop : ndarray, shape (m,)
            Interval ends (radians).

        Returns
        -------
        ndarray, shape (m, 4H + 1)
        """
        start = np.asarray(start, dtype=float)
        stop = np.asarray(stop, dtype=float)
        top = 2 * self.harmonics
        p = np.arange(1, top + 1)
        sin_b, sin_a = np.sin(stop[:, None] * p), np.sin(start[:, None] * p)
        cos_b, cos_a = np.cos(stop[:, None] * p), np.cos(start[:, None] * p)
        out = np.empty((start.size, 2 * top + 1))
        out[:, 0] = stop - start
        out[:, 1::2] = (sin_b - sin_a) / p
        out[:, 2::2] = (cos_a - cos_b) / p
        return out

    def basis_integrals(self, extended: np.ndarray) -> np.ndarray:
        """The basis functions' entries of :meth:`extended_integrals` output, shape (..., n)."""
        return extended[..., self._extended]


def _extended_index(orders, is_sine) -> np.ndarray:
    """Index of ``cos(p theta)`` (``2p - 1``, 0 for ``p = 0``) or ``sin(p theta)`` (``2p``) in the extended basis."""
    orders = np.asarray(orders)
    return np.where(orders == 0, 0, np.where(is_sine, 2 * orders, 2 * orders - 1))


def _product_tensor(orders: np.ndarray, is_sine: np.ndarray, harmonics: int) -> np.ndarray:
    """``T`` with ``b_i b_j = sum_m T[i, j, m] e_m`` (product-to-sum formulas), shape (n, n, 4H + 1).

    ``cos p cos q = (cos(p-q) + cos(p+q))/2``, ``sin p sin q = (cos(p-q) - cos(p+q))/2``,
    ``cos p sin q = (sin(p+q) - sin(p-q))/2``, ``sin p cos q = (sin(p+q) + sin(p-q))/2``;
    the constant is ``cos(0 theta)``.
    """
    n = orders.size
    top = 2 * int(harmonics)
    tensor = np.zeros((n, n, 2 * top + 1))

    def add(i, j, order, sine, value):
        if sine:
            if order == 0:
                return
            if order < 0:
                order, value = -order, -value
            tensor[i, j, 2 * order] += value
        else:
            tensor[i, j, 0 if order == 0 else 2 * abs(order) - 1] += value

    for i in range(n):
        p, sp = int(orders[i]), bool(is_sine[i])
        for j in range(n):
            q, sq = int(orders[j]), bool(is_sine[j])
            if not sp and not sq:
                add(i, j, p - q, False, 0.5)
                add(i, j, p + q, False, 0.5)
            elif sp and sq:
                add(i, j, p - q, False, 0.5)
                add(i, j, p + q, False, -0.5)
            elif not sp and sq:
                add(i, j, p + q, True, 0.5)
                add(i, j, p - q, True, -0.5)
            else:
                add(i, j, p + q, True, 0.5)
                add(i, j, p - q, True, 0.5)
    return tensor


def linear_matrix(basis: HarmonicBasis, mass, damping, stiffness, omega: float):
    """The linear part of the harmonic balance and its derivatives.

    Parameters
    ----------
    basis : HarmonicBasis
    mass, damping, stiffness : ndarray, shape (n_dof, n_dof)
        ``M`` (mass), ``D`` (force*time/length; the EPMC passes
        ``C - xi M``), ``K`` (force/length).
    omega : float
        Angular frequency of the fundamental (rad/s).

    Returns
    -------
    matrix : ndarray, shape (n n_dof, n n_dof)
        ``S(omega)`` acting on harmonic-major coefficients (module docstring).
    d_omega : ndarray, same shape
        ``dS / d omega``.
    velocity : ndarray, same shape
        The velocity operator ``V`` with ``S = K_blocks - omega^2 M_blocks +
        omega (V ⊗ D)``, as ``kron(V, I)`` pattern ``(n, n)`` (the caller
        builds ``dS/dD``-type terms, e.g. the EPMC's ``-xi M``, with it).

    Notes
    -----
    ``S = I ⊗ K - omega^2 (P^2 ⊗ M) + omega (V ⊗ D)`` with ``P = diag(p_i)``
    and ``V`` the derivative operator of the basis (``d cos(p theta)/dtheta
    = -p sin(p theta)``): row (cosine of ``p``) gets ``+p`` in the column
    of the sine of ``p``, row (sine) ``-p`` in the column of the cosine.
    """
    velocity = velocity_operator(basis)
    square = np.diag(basis.orders.astype(float) ** 2)
    identity = np.eye(basis.n)
    matrix = np.kron(identity, stiffness) - omega**2 * np.kron(square, mass) + omega * np.kron(velocity, damping)
    d_omega = -2.0 * omega * np.kron(square, mass) + np.kron(velocity, damping)
    return matrix, d_omega, velocity


def velocity_operator(basis: HarmonicBasis) -> np.ndarray:
    """``V`` such that the balance of ``x'`` (per unit ``omega``) is ``V psi``, shape (n, n).

    With ``x' = omega sum_p p (-c_p sin + s_p cos)``, the cosine row of
    harmonic ``p`` collects ``p s_p`` and the sine row ``-p c_p``.
    """
    velocity = np.zeros((basis.n, basis.n))
    for i in range(basis.n):
        p = basis.orders[i]
        if p == 0:
            continue
        if basis.is_sine[i]:
            velocity[i, i - 1] = -p
        else:
            velocity[i, i + 1] = p
    return velocity
