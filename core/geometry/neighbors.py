"""Neighbour search: the robot pairs within a radius, found with a k-d tree (never N x N)."""

from __future__ import annotations

import dataclasses
import functools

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

    def select(self, mask: npt.NDArray[np.bool_] | IndexArray) -> Pairs:
        """The pairs where ``mask`` is true (or at the given indices), in their order."""
        keep = mask.nonzero()[0] if mask.dtype == np.bool_ else mask
        # take along an axis is several times faster than boolean indexing of the (P, 2) array (and the
        # methods skip numpy's Python wrappers: a microsecond each, a step makes dozens of these calls).
        return Pairs(self.i[keep], self.j[keep], self.d.take(keep, axis=0), self.dist[keep])

    def as_array(self) -> IndexArray:
        """(P, 2) int array of the pairs."""
        out = np.empty((self.i.shape[0], 2), np.int64)
        out[:, 0] = self.i
        out[:, 1] = self.j
        return out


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
    d = difference(z, i, j)
    return Pairs(i, j, d, np.hypot(d[:, 0], d[:, 1]))


def difference(x: Array, i: IndexArray, j: IndexArray) -> Array:
    """x_j - x_i for each pair, (P, 2): the same numbers as ``x[j] - x[i]``, gathered faster."""
    return x.take(j, axis=0) - x.take(i, axis=0)


@dataclasses.dataclass(frozen=True)
class CloseRobots:
    """The robot pairs within a radius, counted but not listed.

    Attributes:
        pairs: how many unordered pairs are at distance <= radius.
        robots: (R,) sorted indices of every robot in at least one such pair.
        closest: (distance in m, i, j) of the closest pair, i < j; (inf, -1, -1) when there is none.
    """

    pairs: int
    robots: IndexArray
    closest: tuple[float, int, int]


def close_robots(z: Array, radius: float) -> CloseRobots:
    """The pairs of robots at distance <= radius, in O(N) memory however many there are.

    ``pairs_within`` lists every pair: 50,000 robots at one point are 1.25e9 pairs (tens of GB).
    Here coincident robots are merged first (one k-d tree point with a weight), the pairs are
    counted with ``count_neighbors`` (whole tree nodes at once), and each robot's nearest other
    point says whether it is in a pair.

    Args:
        z: (N, 2) finite positions, m.
        radius: search radius, m.
    """
    n = z.shape[0]
    none = CloseRobots(0, np.zeros(0, dtype=np.int64), (float("inf"), -1, -1))
    if n < 2:
        return none
    points, first, inverse, counts = np.unique(z, axis=0, return_index=True, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    tree = scipy.spatial.cKDTree(points)
    weights = counts.astype(np.float64)
    ordered = float(tree.count_neighbors(tree, radius, weights=(weights, weights)))  # self pairs included
    pairs = int(round((ordered - n) / 2))
    if pairs <= 0:
        return none
    if len(points) > 1:
        dist, idx = tree.query(points, k=2, distance_upper_bound=float(np.nextafter(radius, np.inf)))
        found = np.isfinite(dist[:, 1])
        other = np.where(found, idx[:, 1], 0)
        # Squared distances against radius^2, as the k-d tree's own pair searches compare them.
        near = np.where(found, ((points[other] - points) ** 2).sum(axis=1), np.inf)
    else:
        near, other = np.full(1, np.inf), np.zeros(1, dtype=np.int64)
    involved = (counts > 1) | (near <= radius * radius)
    robots = np.flatnonzero(involved[inverse]).astype(np.int64)
    if not robots.size:  # only pairs exactly on the radius, where the two searches' rounding differ
        return none
    if np.any(counts > 1):
        u = int(np.flatnonzero(counts > 1)[0])
        i, j = (int(k) for k in np.flatnonzero(inverse == u)[:2])
    else:
        u = int(np.argmin(near))
        i, j = sorted((int(first[u]), int(first[other[u]])))
    d = z[j] - z[i]
    return CloseRobots(pairs, robots, (float(np.hypot(d[0], d[1])), i, j))


KD_LEAF_SIZE = 16
"""scipy's ``cKDTree`` leaf size (its default): a tree on at most this many points is one leaf, whose
pair searches list the pairs in index order (i, then j)."""


SMALL_SWARM = 128
"""Up to this many robots, pairs are enumerated directly: cheaper than k-d trees at that size."""


@functools.lru_cache(maxsize=8)
def _all_pairs(n: int) -> tuple[IndexArray, IndexArray]:
    i, j = np.triu_indices(n, k=1)
    return i.astype(np.int64), j.astype(np.int64)


def all_pairs(z: Array) -> Pairs:
    """Every pair of a small swarm (N <= SMALL_SWARM), i < j."""
    i, j = _all_pairs(z.shape[0])
    d = difference(z, i, j)
    return Pairs(i, j, d, np.hypot(d[:, 0], d[:, 1]))


def cross_group_pairs_within(z: Array, group_start: IndexArray, radius: float) -> Pairs:
    """All pairs of robots of different groups at distance <= radius, with one k-d tree per group.

    Same-group pairs, the bulk of the pairs within a sensing radius, are never formed.

    Args:
        z: (N, 2) positions, ordered by group.
        group_start: (n + 1,) first robot index of each group, then N.
        radius: search radius, m.

    Returns:
        The pairs, each once with i < j (i in the earlier group).
    """
    i, j = cross_group_index_pairs(z, group_start, radius)
    d = difference(z, i, j)
    return Pairs(i, j, d, np.hypot(d[:, 0], d[:, 1]))


def cross_group_index_pairs(z: Array, group_start: IndexArray, radius: float) -> tuple[IndexArray, IndexArray]:
    """The robots (i, j) of ``cross_group_pairs_within``, in its order, without their geometry."""
    spans = _spans(np.asarray(group_start, dtype=np.int64).tobytes())
    trees = [scipy.spatial.cKDTree(z[a:b]) for a, b in spans]
    found_i, found_j = [], []
    for ga in range(len(spans)):
        for gb in range(ga + 1, len(spans)):
            hits = trees[ga].sparse_distance_matrix(trees[gb], radius, output_type="ndarray")
            # The fields are intp (int64 here); adding the offset casts and copies them in one operation.
            found_i.append(np.add(hits["i"], spans[ga][0], dtype=np.int64))
            found_j.append(np.add(hits["j"], spans[gb][0], dtype=np.int64))
    if not found_i:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    if len(found_i) == 1:
        return found_i[0], found_j[0]
    return np.concatenate(found_i), np.concatenate(found_j)


@functools.lru_cache(maxsize=64)
def _spans(group_start: bytes) -> tuple[tuple[int, int], ...]:
    """(first, end) of each non-empty group, from the bytes of an int64 ``group_start`` (the same every step)."""
    starts = np.frombuffer(group_start, dtype=np.int64).tolist()
    return tuple((a, b) for a, b in zip(starts[:-1], starts[1:], strict=True) if b > a)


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


NEAREST_SAMPLE = 32
"""Robots whose nearest neighbour bounds the closest distance before the pairs within it are listed."""


def nearest_pair(
    z: Array, tree: scipy.spatial.cKDTree | None = None, within: Pairs | None = None, radius: float = 0.0
) -> tuple[float, int, int]:
    """The closest pair of robots: the answer of a k = 2 search of every robot in a k-d tree (the
    robot of smallest index at the smallest distance, and its nearest other robot), to the last bit,
    without searching from every robot.

    Args:
        z: (N, 2) positions, m.
        tree: a k-d tree already built on z, if there is one.
        within: every pair at distance <= radius (``pairs_within``), if known. When its closest
            pair is closer than the radius, it holds the closest pairs of all and no other pairs
            are listed.
        radius: the radius of ``within``, m.

    Returns:
        (distance in m, i, j) with i < j; (inf, -1, -1) when there are fewer than two robots.
    """
    if z.shape[0] < 2:
        return float("inf"), -1, -1
    if tree is None:
        tree = scipy.spatial.cKDTree(z)
    if within is not None and len(within):
        found = _closest_of(z, tree, within, radius)
        if found is not None:
            return found
    # The nearest neighbours of a few robots bound the closest distance from above (each is the
    # distance of a real pair): every closest pair is within that bound, so listing the pairs within
    # it finds them (about 2 N pairs on a grid, a third of the time of searching from every robot).
    sample = z[:: max(1, z.shape[0] // NEAREST_SAMPLE)]
    bound = float(tree.query(sample, k=2)[0][:, 1].min())
    reach = bound * (1.0 + 1e-9)
    found = _closest_of(z, tree, pairs_within(z, reach, tree), reach)
    if found is not None:
        return found
    dist, idx = tree.query(z, k=2)  # not reached for finite positions: kept as the definition
    a = int(np.argmin(dist[:, 1]))
    b = int(idx[a, 1])
    return float(dist[a, 1]), min(a, b), max(a, b)


def _closest_of(z: Array, tree: scipy.spatial.cKDTree, within: Pairs, radius: float) -> tuple[float, int, int] | None:
    """The search's closest pair read from ``within`` (every pair at distance <= radius), or None when
    its closest pair is not closer than the radius (then closer pairs may be missing from it)."""
    if not len(within):
        return None
    # sqrt(dx^2 + dy^2), the k-d tree's own rounding (np.hypot may differ in the last bit).
    dist = np.sqrt(within.d[:, 0] * within.d[:, 0] + within.d[:, 1] * within.d[:, 1])
    best = dist.min()
    if not best < radius * (1.0 - 1e-12):
        return None
    # Any pair closer than the closest found is within the radius too, so the closest found are the
    # closest of all. The search's answer among them: its first robot is the lowest-numbered robot of
    # those pairs (i < j, so an i), and when that robot is in only one of them, its nearest other
    # robot is known too. Otherwise (that robot equally near two others, or coincident robots), the
    # search from that robot alone decides, as the search from every robot did.
    tied = np.flatnonzero(dist == best)
    first = within.i[tied]
    a = int(first.min())
    if best > 0.0 and np.count_nonzero(first == a) == 1:
        k = int(tied[np.argmin(first)])
        return float(best), int(within.i[k]), int(within.j[k])
    d_a, idx_a = tree.query(z[a], k=2)
    b = int(idx_a[1])
    return float(d_a[1]), min(a, b), max(a, b)
