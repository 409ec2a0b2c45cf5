"""A shape for another number of robots, spaced as widely as a greedy choice can."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.sparse.csgraph
import scipy.spatial

from core.geometry.shapes.points import Points, check_count, check_points
from core.geometry.shapes.spacing import min_spacing
from core.geometry.shapes.thinning import thinned, trimmed

MAX_RESAMPLE_POINTS = 3_000
"""Robots ``resample`` places (seconds at the limit: thinning by bisection over about
CANDIDATES_PER_ROBOT x count candidates); as many as a group may have for the storyboard's assignment (m^2 costs)."""
CANDIDATES_PER_ROBOT = 6
"""``resample`` to more robots: candidate points along the spanning tree per robot placed."""
THINNING_STEPS = 24
"""Bisection steps of ``resample``'s thinning radius (a relative precision of 6e-8 of the shape's size)."""
FARTHEST_POINT_WORK = 20_000_000
"""``resample`` tries farthest-point sampling too when count x m is at most this."""


def resample(points: npt.ArrayLike, count: int) -> Points:
    """A shape for another number of robots, spaced as widely as a greedy choice can.

    The new points are taken from candidates in an order that follows the shape:
    - fewer robots (count < m): the shape's own points, in their order (along the outline for text
      and circles, row by row for grids), so the spacing never shrinks;
    - more robots: the points plus points along the edges of the shape's minimum spanning tree
      (CANDIDATES_PER_ROBOT x count), walked depth first from a leaf, leaving out edges longer than 2.5 x the
      median edge (the gaps between separate parts, such as letters). New robots then fill in
      the outline of text and circles, and the rows of a grid: the spacing shrinks about as m / count.
    The candidates are thinned greedily in that order at the largest radius that still leaves
    ``count`` points (bisection), and the few extra removed where they are most crowded. For
    count < m, farthest-point sampling (each new point the one farthest from those chosen, the
    greedy 2-approximation of the largest minimum spacing) is tried too, and the better spaced
    result kept.

    Args:
        points: (m, 2) shape, m.
        count: robots, 1 <= count <= MAX_RESAMPLE_POINTS (any count = m: the points unchanged).

    Returns:
        (count, 2) points with the same mean as ``points``.
    """
    p = check_points(points)
    count = check_count(count)
    m = len(p)
    if count == m:
        return p.copy()
    if count > MAX_RESAMPLE_POINTS:
        raise ValueError(f"count = {count} is over the limit of {MAX_RESAMPLE_POINTS} robots for resampling")
    centre = p.mean(axis=0)
    candidates = p if count < m else _filled(p, count)
    if len(np.unique(candidates, axis=0)) < count:
        raise ValueError(
            f"a shape of {m} point(s) that all coincide cannot be spread over {count} robots"
            if np.all(p == p[0])
            else f"a shape of {m} points has fewer than {count} distinct places for robots"
        )
    options = [_thinned_to(candidates, count)]
    if count < m and count * m <= FARTHEST_POINT_WORK:
        options.append(candidates[_farthest_points(candidates, count, centre)])
    out = max(options, key=lambda q: min_spacing(q)[0])
    return out - out.mean(axis=0) + centre


def _thinned_to(candidates: Points, count: int) -> Points:
    """Greedy thinning of ``candidates`` (in order) at the largest radius leaving >= ``count``, trimmed to ``count``."""
    lo, hi = 0.0, float(np.linalg.norm(candidates.max(axis=0) - candidates.min(axis=0)))
    for _ in range(THINNING_STEPS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if len(thinned(candidates, mid)) >= count else (lo, mid)
    return trimmed(thinned(candidates, lo), count)


def _filled(p: Points, count: int) -> Points:
    """The points and points along the short edges of their minimum spanning tree, walked depth first."""
    unique = np.unique(p, axis=0)
    n = len(unique)
    if n < 2:
        return unique
    k = min(n - 1, 12)
    dist, idx = scipy.spatial.cKDTree(unique).query(unique, k=k + 1)
    rows = np.repeat(np.arange(n), k)
    graph = scipy.sparse.coo_matrix((dist[:, 1:].ravel(), (rows, idx[:, 1:].ravel())), shape=(n, n))
    tree = scipy.sparse.csgraph.minimum_spanning_tree(graph.tocsr()).tocoo()
    keep = tree.data <= 2.5 * np.median(tree.data)
    a, b, w = tree.row[keep], tree.col[keep], tree.data[keep]
    forest = scipy.sparse.coo_matrix((w, (a, b)), shape=(n, n)).tocsr()
    forest = (forest + forest.T).tocsr()
    degree = np.diff(forest.indptr)
    step = w.sum() / (CANDIDATES_PER_ROBOT * count) if len(w) else math.inf
    seen = np.zeros(n, dtype=bool)
    pieces = []
    for start in np.argsort(degree != 1, kind="stable"):  # leaves first: a path is walked end to end
        if seen[start]:
            continue
        order, parent = scipy.sparse.csgraph.depth_first_order(forest, int(start), directed=False)
        seen[order] = True
        pieces.append(unique[order[:1]])
        for node in order[1:]:
            a_, b_ = unique[parent[node]], unique[node]
            pieces_on = int(np.linalg.norm(b_ - a_) // step)
            t = np.arange(1, pieces_on + 2)[:, None] / (pieces_on + 1)  # ends at the node itself
            pieces.append(a_ + t * (b_ - a_))
    return np.concatenate(pieces)


def _farthest_points(candidates: Points, count: int, centre: Points) -> npt.NDArray[np.int64]:
    first = int(np.argmax(((candidates - centre) ** 2).sum(axis=1)))
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = first
    gap = ((candidates - candidates[first]) ** 2).sum(axis=1)
    for n in range(1, count):
        nxt = int(np.argmax(gap))
        chosen[n] = nxt
        np.minimum(gap, ((candidates - candidates[nxt]) ** 2).sum(axis=1), out=gap)
    return chosen
