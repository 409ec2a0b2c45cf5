"""Formation maintenance, eqs. (14)-(22): J_1z (barrier on the mix-up) and J_1v (velocity mismatch).

All functions take the sparse graph Laplacian L' (N, N) of every group (block diagonal) and act on
(N, 2) arrays; L = L' (x) I_2 is applied to each coordinate column.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

from core.geometry import sparse_product

Array = npt.NDArray[np.float64]


def mixup(laplacian: scipy.sparse.csr_matrix, z: Array, sigma: Array) -> Array:
    """L'(z - sigma): per robot, sum over its graph neighbours of (z_ij - sigma_ij) - (z_il - sigma_il).

    Args:
        laplacian: (N, N) graph Laplacian L'.
        z: (N, 2) positions, m.
        sigma: (N, 2) formation offsets, m.

    Returns:
        (N, 2) mix-up entries, m. Condition (6) asks |entry| <= eps for every entry.
    """
    return np.asarray(laplacian @ (z - sigma))


def barrier_angle(mix: Array, epsilon: float) -> Array:
    """D of eq. (17)-(18): (pi / (2 eps)) L'(z - sigma), (N, 2), rad. |D| < pi/2 inside the barrier."""
    return (np.pi / (2.0 * epsilon)) * mix


def cost_z(laplacian: scipy.sparse.csr_matrix, z: Array, sigma: Array, *, epsilon: float, c1z: float) -> float:
    """J_1z = (2 eps c1z / pi) (sum over entries of 1/cos(D) - 2N), eq. (14). Infinite outside the barrier."""
    angle = barrier_angle(mixup(laplacian, z, sigma), epsilon)
    if np.any(np.abs(angle) >= np.pi / 2):
        return float("inf")
    return float(2.0 * epsilon * c1z / np.pi * (np.sum(1.0 / np.cos(angle)) - angle.size))


def grad_z_from_mixup(laplacian: scipy.sparse.csr_matrix, mix: Array, *, epsilon: float, c1z: float) -> Array:
    """dJ_1z/dz = c1z L D^sc, eq. (20), given the mix-up entries L'(z - sigma).

    Args:
        laplacian: (N, N) graph Laplacian L'.
        mix: (N, 2) mix-up entries; every |entry| must be < eps (the caller checks the barrier).
        epsilon: eps, m.
        c1z: gain.

    Returns:
        (N, 2) gradient.
    """
    angle = barrier_angle(mix, epsilon)
    cos = np.cos(angle)
    d_sc = np.sin(angle) / (cos * cos)
    return c1z * sparse_product.matmul(laplacian, d_sc)


def grad_z(laplacian: scipy.sparse.csr_matrix, z: Array, sigma: Array, *, epsilon: float, c1z: float) -> Array:
    """dJ_1z/dz, (N, 2), eq. (20)."""
    return grad_z_from_mixup(laplacian, mixup(laplacian, z, sigma), epsilon=epsilon, c1z=c1z)


def cost_v(laplacian: scipy.sparse.csr_matrix, v: Array, *, c1v: float) -> float:
    """J_1v = (c1v / 2) v^T L v, eq. (15)."""
    return float(0.5 * c1v * np.sum(v * np.asarray(laplacian @ v)))


def grad_v(laplacian: scipy.sparse.csr_matrix, v: Array, *, c1v: float) -> Array:
    """dJ_1v/dv = c1v L v, (N, 2), eq. (21)."""
    return c1v * np.asarray(laplacian @ v)
