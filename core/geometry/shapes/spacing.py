"""The shape check against A4: the closest pair of a shape, and every pair not farther apart than R_safe
(with a k-d tree); every shape is checked before it is accepted."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.geometry.neighbors import close_robots
from core.geometry.shapes.points import check_points, check_positive

LISTED_PROBLEMS = 5
"""Closest pairs ``a4_problems`` names; the rest are counted."""


def min_spacing(points: npt.ArrayLike) -> tuple[float, int, int]:
    """The closest pair of a shape, found with a k-d tree.

    Args:
        points: (m, 2) shape, m.

    Returns:
        (distance m, i, j) with i < j; (inf, -1, -1) for a single point.
    """
    p = check_points(points)
    if len(p) < 2:
        return math.inf, -1, -1
    dist, idx = scipy.spatial.cKDTree(p).query(p, k=2)
    # With coincident points the tree may list the twin first and the point itself second.
    other = np.where(idx[:, 0] != np.arange(len(p)), idx[:, 0], idx[:, 1])
    gap = np.where(idx[:, 0] != np.arange(len(p)), dist[:, 0], dist[:, 1])
    i = int(np.argmin(gap))
    j = int(other[i])
    return float(gap[i]), min(i, j), max(i, j)


def a4_problems(points: npt.ArrayLike, safe_radius: float) -> list[str]:
    """A4 for one shape: every two of its points farther apart than R_safe.

    The pairs within R_safe are counted first (O(m) memory, core.geometry.neighbors.close_robots), and only
    the LISTED_PROBLEMS closest are named, so a dense blob of 50,000 points costs no 1.25e9 pairs.

    Args:
        points: (m, 2) shape, m.
        safe_radius: R_safe, m.

    Returns:
        One sentence per pair named (closest first: ``points 3 and 7 are 0.2 m apart, not farther
        than R_safe = 0.36 m``) and one for the pairs not named; empty when the shape keeps A4.
    """
    p = check_points(points)
    r_safe = check_positive(safe_radius, "safe_radius")
    if len(p) < 2:
        return []
    close = close_robots(p, r_safe)
    if not close.pairs:
        return []
    tree = scipy.spatial.cKDTree(p)
    if close.pairs <= 10 * LISTED_PROBLEMS:
        pairs = tree.query_pairs(r_safe, output_type="ndarray")
    else:  # many: the nearest neighbours of the robots in a pair hold the closest pairs
        robots = close.robots[:100_000]
        _, idx = tree.query(p[robots], k=min(len(p), LISTED_PROBLEMS + 2))
        pairs = np.array([(a, b) for a, row in zip(robots, idx, strict=True) for b in row if a != b])
        pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    length = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
    pairs, length = pairs[length <= r_safe], length[length <= r_safe]
    order = np.lexsort((pairs[:, 1], pairs[:, 0], length))[:LISTED_PROBLEMS]
    out = [
        f"points {pairs[k, 0]} and {pairs[k, 1]} are {length[k]:.4g} m apart, not farther than "
        f"R_safe = {r_safe:g} m (A4)"
        for k in order
    ]
    if close.pairs > len(out):
        out.append(f"{close.pairs - len(out)} more pair(s) of points are not farther apart than R_safe = {r_safe:g} m")
    return out
