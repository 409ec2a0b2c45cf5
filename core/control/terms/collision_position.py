"""Collision avoidance on positions, eqs. (23)-(32): J_2z, a barrier at 2r acting inside R_safe.

N^z_ij holds every robot (any group, own group included) closer than R_safe. The pair functions
work on unordered pairs (i < j); J_2z sums G^z over ordered pairs, so each unordered pair counts twice.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.geometry.neighbors import Pairs, scatter_pair_force

Array = npt.NDArray[np.float64]


def in_range(pairs: Pairs, *, safe_radius: float) -> npt.NDArray[np.bool_]:
    """Mask of the pairs in N^z: L < R_safe."""
    return pairs.dist < safe_radius


def coefficient(dist: Array, *, safe_radius: float, robot_radius: float) -> Array:
    """c^z of eq. (32): (R_safe^2 - L^2) / (L^2 - (2r)^2)^3, (P,). Requires 2r < L."""
    return coefficient_sq(dist, safe_radius**2, (2.0 * robot_radius) ** 2)


def coefficient_sq(dist: Array, safe_sq: float | Array, two_r_sq: float | Array) -> Array:
    """c^z of eq. (32) from R_safe^2 and (2r)^2: numbers, or (P,) arrays (each pair's run's own, in a batch)."""
    dist_sq = dist * dist
    return (safe_sq - dist_sq) / (dist_sq - two_r_sq) ** 3


def cost(pairs: Pairs, *, safe_radius: float, robot_radius: float, c2z: float) -> float:
    """J_2z = c2z sum_ij sum_{kl in N^z_ij} g^z, eqs. (23), (26), over pairs with L < R_safe.

    Args:
        pairs: unordered pairs (i < j); those at L >= R_safe contribute nothing.

    Returns:
        The cost; infinite when a pair is at or below 2r.
    """
    near = pairs.dist[pairs.dist < safe_radius]
    dist_sq = near * near
    two_r_sq = (2.0 * robot_radius) ** 2
    if np.any(dist_sq <= two_r_sq):
        return float("inf")
    g = (safe_radius**2 - dist_sq) ** 2 / (8.0 * (safe_radius**2 - two_r_sq) * (dist_sq - two_r_sq) ** 2)
    return float(2.0 * c2z * np.sum(g))


def force(n: int, pairs: Pairs, *, safe_radius: float, robot_radius: float, c2z: float) -> Array:
    """-dJ_2z/dz, (N, 2): + c2z sum_{kl in N^z_ij} c^z (z_ij - z_kl), eq. (31), repulsive.

    Args:
        n: number of robots.
        pairs: the pairs in N^z (L < R_safe), all with L > 2r.
    """
    c = coefficient(pairs.dist, safe_radius=safe_radius, robot_radius=robot_radius)
    return force_of(n, pairs, c, c2z)


def force_of(n: int, pairs: Pairs, c: Array, c2z: float | Array) -> Array:
    """Eq. (31) from the pairs' c^z: c2z a number, or (P,) one per pair (a batch's runs' own gains)."""
    return scatter_pair_force(n, pairs, pair_force(pairs, c, c2z))


def pair_force(pairs: Pairs, c: Array, c2z: float | Array) -> Array:
    """(P, 2) the force of eq. (31) each pair exerts on its robot i, from its c^z."""
    # z_i - z_j = -d for the pair (i, j).
    return -(c2z * c)[:, None] * pairs.d


def grad(n: int, pairs: Pairs, *, safe_radius: float, robot_radius: float, c2z: float) -> Array:
    """dJ_2z/dz, (N, 2), eq. (31)."""
    return -force(n, pairs, safe_radius=safe_radius, robot_radius=robot_radius, c2z=c2z)
