"""Points thinned in order to a minimum spacing, and trimmed to a count where they are most crowded."""

from __future__ import annotations

import numpy as np
import scipy.spatial

from core.geometry.shapes.points import Points


def thinned(points: Points, spacing: float) -> Points:
    """Points in order, dropping each that is within ``spacing`` of one kept before it.

    A hash of square cells ``spacing`` wide holds the kept points: each point is compared with the
    kept ones of its 3 x 3 cells, at most a few each (kept points are more than ``spacing`` apart),
    so time and memory stay O(n) whatever the radius.
    """
    if spacing <= 0:
        _, first = np.unique(points, axis=0, return_index=True)
        return points[np.sort(first)]
    cells = np.floor(points / spacing).astype(np.int64).tolist()
    xs, ys = points[:, 0].tolist(), points[:, 1].tolist()
    r2 = spacing * spacing
    kept: dict[tuple[int, int], list[int]] = {}
    keep = []
    for i, (cx, cy) in enumerate(cells):
        x, y = xs[i], ys[i]
        free = True
        for key in (
            (cx - 1, cy - 1), (cx, cy - 1), (cx + 1, cy - 1),
            (cx - 1, cy), (cx, cy), (cx + 1, cy),
            (cx - 1, cy + 1), (cx, cy + 1), (cx + 1, cy + 1),
        ):  # fmt: skip
            for j in kept.get(key, ()):
                if (xs[j] - x) ** 2 + (ys[j] - y) ** 2 <= r2:
                    free = False
                    break
            if not free:
                break
        if free:
            kept.setdefault((cx, cy), []).append(i)
            keep.append(i)
    return points[np.array(keep, dtype=np.int64)]


def trimmed(points: Points, count: int) -> Points:
    """``points`` less their most crowded ones down to ``count``.

    Each round sorts the points by their nearest-neighbour distance and drops, closest first, one
    point of each closest pair that shares no point with a pair already used this round.
    """
    keep = np.arange(len(points))
    while len(keep) > count:
        dist, idx = scipy.spatial.cKDTree(points[keep]).query(points[keep], k=2)
        touched = np.zeros(len(keep), dtype=bool)
        drop = []
        for i in np.argsort(dist[:, 1], kind="stable").tolist():
            j = int(idx[i, 1])
            if touched[i] or touched[j]:
                continue
            touched[i] = touched[j] = True
            drop.append(i)
            if len(drop) == len(keep) - count:
                break
        keep = np.delete(keep, drop)
    return points[keep]
