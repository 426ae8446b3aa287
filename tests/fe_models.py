"""Finite-element models with known answers, assembled sparse, for the FE and reduction tests.

Element matrices are the textbook ones (consistent mass); nothing here uses
jointdyn beyond the DofMap.
"""

import numpy as np
import scipy.sparse as sparse

from jointdyn.fe import DofMap, FEMatrices


def _assemble(element_dofs, k_element, m_element, n):
    """Sparse K and M from identical element matrices; negative DOF numbers are fixed (dropped)."""
    element_dofs = np.asarray(element_dofs)
    size = k_element.shape[0]
    rows = np.repeat(element_dofs, size, axis=1).ravel()
    cols = np.tile(element_dofs, (1, size)).ravel()
    keep = (rows >= 0) & (cols >= 0)
    count = element_dofs.shape[0]
    k_values = np.tile(k_element.ravel(), count)[keep]
    m_values = np.tile(m_element.ravel(), count)[keep]
    K = sparse.csr_matrix((k_values, (rows[keep], cols[keep])), shape=(n, n))
    M = sparse.csr_matrix((m_values, (rows[keep], cols[keep])), shape=(n, n))
    return K, M


def bar(n_elements, length=1.0, axial_rigidity=1.0, mass_per_length=1.0):
    """Fixed-free bar along x, linear elements: nodes 1 (clamped) .. n_elements + 1 (free tip).

    Axial frequencies ``omega_k = (2k - 1) pi / (2 L) sqrt(EA / m)``.
    """
    h = length / n_elements
    k = axial_rigidity / h * np.array([[1.0, -1.0], [-1.0, 1.0]])
    m = mass_per_length * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
    dofs = np.column_stack([np.arange(n_elements) - 1, np.arange(n_elements)])
    K, M = _assemble(dofs, k, m, n_elements)
    return FEMatrices(M, K, None, DofMap(np.arange(2, n_elements + 2), np.ones(n_elements, dtype=int)), "bar")


def bar_omega(k, length=1.0, axial_rigidity=1.0, mass_per_length=1.0):
    """Exact axial angular frequencies of the fixed-free bar (rad/s)."""
    k = np.asarray(k)
    return (2 * k - 1) * np.pi / (2 * length) * np.sqrt(axial_rigidity / mass_per_length)


def chain_omega(theta, n_elements, length=1.0, axial_rigidity=1.0, mass_per_length=1.0):
    """Exact angular frequencies of the discrete bar (linear elements, consistent mass) at phase `theta`.

    ``K = (EA/h) tridiag(-1, 2, -1)`` and ``M = (m h / 6) tridiag(1, 4, 1)`` share the eigenvectors
    ``sin(j theta)``, so ``omega^2 = 6 EA / (m h^2) (1 - cos theta) / (2 + cos theta)``; fixed-free:
    ``theta = (2k - 1) pi / (2 N)``, fixed-fixed: ``theta = k pi / N``.
    """
    h = length / n_elements
    theta = np.asarray(theta, dtype=float)
    return np.sqrt(6 * axial_rigidity / (mass_per_length * h ** 2) * (1 - np.cos(theta)) / (2 + np.cos(theta)))


def cantilever(n_elements, length=1.0, bending_rigidity=1.0, mass_per_length=1.0):
    """Euler-Bernoulli cantilever in the x-z plane, Hermite elements: DOFs z and ry of nodes 2 .. n + 1.

    Frequencies ``omega_k = (beta_k L)^2 sqrt(EI / (m L^4))`` with ``cos(bL) cosh(bL) = -1``.
    """
    h = length / n_elements
    k = bending_rigidity / h ** 3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                                              [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    m = mass_per_length * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
                                              [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]])
    node = np.arange(n_elements)
    dofs = np.column_stack([2 * node - 2, 2 * node - 1, 2 * node, 2 * node + 1])
    K, M = _assemble(dofs, k, m, 2 * n_elements)
    nodes = np.repeat(np.arange(2, n_elements + 2), 2)
    directions = np.tile([3, 5], n_elements)
    return FEMatrices(M, K, None, DofMap(nodes, directions), "cantilever")


#: Roots of cos(x) cosh(x) = -1 (the fixed-free Euler-Bernoulli beam).
CANTILEVER_BETA_L = np.array([1.8751040687119611, 4.6940911329741745, 7.8547574382376126, 10.995540734875467])


def cantilever_omega(k, length=1.0, bending_rigidity=1.0, mass_per_length=1.0):
    """Exact bending angular frequencies of the cantilever (rad/s), ``k = 1 .. 4``."""
    beta_l = CANTILEVER_BETA_L[np.asarray(k) - 1]
    return beta_l ** 2 * np.sqrt(bending_rigidity / (mass_per_length * length ** 4))


def plane_strip(nx, ny, size=1.0, young=1.0, poisson=0.3, density=1.0, thickness=1.0):
    """Cantilever strip of square bilinear plane-stress elements (x along, z across), clamped at x = 0.

    Node ``1 + i * (ny + 1) + j`` sits at ``(i * size, j * size)``; DOFs x and z.
    ``2 nx (ny + 1)`` DOFs.
    """
    gauss = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    elastic = young / (1 - poisson ** 2) * np.array([[1, poisson, 0], [poisson, 1, 0], [0, 0, (1 - poisson) / 2]])
    k = np.zeros((8, 8))
    m = np.zeros((8, 8))
    jacobian = size / 2.0
    for xi in gauss:
        for eta in gauss:
            shape = 0.25 * (1 + corners[:, 0] * xi) * (1 + corners[:, 1] * eta)
            d_xi = 0.25 * corners[:, 0] * (1 + corners[:, 1] * eta) / jacobian
            d_eta = 0.25 * corners[:, 1] * (1 + corners[:, 0] * xi) / jacobian
            strain = np.zeros((3, 8))
            strain[0, 0::2] = d_xi
            strain[1, 1::2] = d_eta
            strain[2, 0::2] = d_eta
            strain[2, 1::2] = d_xi
            interpolation = np.zeros((2, 8))
            interpolation[0, 0::2] = shape
            interpolation[1, 1::2] = shape
            k += thickness * strain.T @ elastic @ strain * jacobian ** 2
            m += density * thickness * interpolation.T @ interpolation * jacobian ** 2
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    i, j = i.ravel(), j.ravel()

    def node_dofs(a, b):  # x and z DOF numbers of node (a, b); clamped nodes (a = 0) get -1
        base = 2 * ((a - 1) * (ny + 1) + b)
        return np.where(a > 0, base, -1), np.where(a > 0, base + 1, -1)

    element = []
    for da, db in ((0, 0), (1, 0), (1, 1), (0, 1)):
        element.extend(node_dofs(i + da, j + db))
    order = [0, 1, 2, 3, 4, 5, 6, 7]
    dofs = np.column_stack([element[2 * c + d] for c in range(4) for d in range(2)])[:, order]
    n = 2 * nx * (ny + 1)
    K, M = _assemble(dofs, k, m, n)
    a, b = np.meshgrid(np.arange(1, nx + 1), np.arange(ny + 1), indexing="ij")
    nodes = np.repeat(1 + a.ravel() * (ny + 1) + b.ravel(), 2)
    directions = np.tile([1, 3], nodes.size // 2)
    return FEMatrices(M, K, None, DofMap(nodes, directions), f"plane strip {nx} x {ny}")


def strip_node(i, j, ny):
    """Node id of grid point (i, j) of :func:`plane_strip`."""
    return 1 + i * (ny + 1) + j


def solid_block(nx, ny, nz, size=1.0, young=1.0, poisson=0.3, density=1.0):
    """Cantilever block of cubic trilinear (8-node) solid elements, clamped at x = 0; DOFs x, y, z.

    Node ``1 + (i * (ny + 1) + j) * (nz + 1) + k`` sits at ``(i, j, k) * size``; ``3 nx (ny + 1) (nz + 1)`` DOFs.
    """
    lam = young * poisson / ((1 + poisson) * (1 - 2 * poisson))
    mu = young / (2 * (1 + poisson))
    elastic = np.zeros((6, 6))
    elastic[:3, :3] = lam
    elastic[np.arange(3), np.arange(3)] += 2 * mu
    elastic[3:, 3:] = mu * np.eye(3)
    corners = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1],
                        [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], dtype=float)
    gauss = np.array([-1.0, 1.0]) / np.sqrt(3.0)
    jacobian = size / 2.0
    k = np.zeros((24, 24))
    m = np.zeros((24, 24))
    for a in gauss:
        for b in gauss:
            for c in gauss:
                point = np.array([a, b, c])
                factors = 1 + corners * point
                shape = 0.125 * factors.prod(axis=1)
                derivative = np.stack([0.125 * corners[:, d] * np.prod(np.delete(factors, d, axis=1), axis=1)
                                       for d in range(3)]) / jacobian
                strain = np.zeros((6, 24))
                for d in range(3):
                    strain[d, d::3] = derivative[d]
                for row, (p, q) in zip((3, 4, 5), ((0, 1), (1, 2), (0, 2))):
                    strain[row, p::3] = derivative[q]
                    strain[row, q::3] = derivative[p]
                interpolation = np.zeros((3, 24))
                for d in range(3):
                    interpolation[d, d::3] = shape
                k += strain.T @ elastic @ strain * jacobian ** 3
                m += density * interpolation.T @ interpolation * jacobian ** 3

    def node(i, j, kk):
        return (i * (ny + 1) + j) * (nz + 1) + kk

    i, j, kk = (axis.ravel() for axis in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    offsets = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
    nodes = np.stack([node(i + di, j + dj, kk + dk) for di, dj, dk in offsets], axis=1)
    first = (ny + 1) * (nz + 1)  # nodes of the clamped face x = 0
    dofs = (3 * (nodes[:, :, None] - first) + np.arange(3)).reshape(nodes.shape[0], 24)
    dofs[np.repeat(nodes < first, 3, axis=1)] = -1
    n = 3 * ((nx + 1) * (ny + 1) * (nz + 1) - first)
    K, M = _assemble(dofs, k, m, n)
    ids = np.repeat(np.arange(first, (nx + 1) * (ny + 1) * (nz + 1)) + 1, 3)
    return FEMatrices(M, K, None, DofMap(ids, np.tile([1, 2, 3], n // 3)), f"solid block {nx} x {ny} x {nz}")


def block_node(i, j, k, ny, nz):
    """Node id of grid point (i, j, k) of :func:`solid_block`."""
    return 1 + (i * (ny + 1) + j) * (nz + 1) + k
