"""Neighbour search: the robot pairs within a radius, found with a k-d tree (never N x N)."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import scipy.spatial

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True)
class Pairs:
    """Unordered robot pairs (i < j) with their geometry.

    Attributes:
        i: (P,) first robot of each pair.
        j: (P,) second robot of each pair.
        d: (P, 2) z_j - z_i, m.
        dist: (P,) ||z_j - z_i||, m.
    """

    i: IndexArray
    j: IndexArray
    d: Array
    dist: Array

    def __len__(self) -> int:
        return int(self.i.shape[0])

    def select(self, mask: npt.NDArray[np.bool_]) -> Pairs:
        return Pairs(self.i[mask], self.j[mask], self.d[mask], self.dist[mask])

    def as_array(self) -> IndexArray:
        """(P, 2) int array of the pairs."""
        return np.stack([self.i, self.j], axis=1)


def pairs_within(z: Array, radius: float, tree: scipy.spatial.cKDTree | None = None) -> Pairs:
    """All pairs of robots at distance <= radius.

    Args:
        z: (N, 2) positions, m.
        radius: search radius, m.
        tree: a k-d tree already built on z, if there is one.

    Returns:
        The pairs, each once with i < j.
    """
    if tree is None:
        tree = scipy.spatial.cKDTree(z)
    found = tree.query_pairs(radius, output_type="ndarray")
    i = found[:, 0].astype(np.int64)
    j = found[:, 1].astype(np.int64)
    d = z[j] - z[i]
    return Pairs(i, j, d, np.hypot(d[:, 0], d[:, 1]))


def scatter_pair_force(n: int, pairs: Pairs, force_on_i: Array) -> Array:
    """Sum a pairwise force onto robots: +force on i, -force on j (equal and opposite).

    Args:
        n: number of robots N.
        pairs: P pairs.
        force_on_i: (P, 2) force that pair p exerts on its robot i.

    Returns:
        (N, 2) summed forces.
    """
    out = np.empty((n, 2))
    for axis in range(2):
        out[:, axis] = np.bincount(pairs.i, weights=force_on_i[:, axis], minlength=n) - np.bincount(
            pairs.j, weights=force_on_i[:, axis], minlength=n
        )
    return out


def nearest_pair(z: Array, tree: scipy.spatial.cKDTree | None = None) -> tuple[float, int, int]:
    """The closest pair of robots.

    Returns:
        (distance in m, i, j) with i < j; (inf, -1, -1) when there are fewer than two robots.
    """
    if z.shape[0] < 2:
        return float("inf"), -1, -1
    if tree is None:
        tree = scipy.spatial.cKDTree(z)
    dist, idx = tree.query(z, k=2)
    a = int(np.argmin(dist[:, 1]))
    b = int(idx[a, 1])
    return float(dist[a, 1]), min(a, b), max(a, b)
