"""Lane formations: a group in parallel lanes, for a pass-through (two blocks that interleave while crossing).

A lane block of ``count`` robots stands in ``lanes`` parallel lines along a direction e (a unit vector):
lane i lies ``lane_spacing`` from lane i + 1 across e, its robots ``along_spacing`` apart along e. Two
groups whose lanes are parallel to their relative velocity, the lanes of one half a lane across from
the other's, slide through each other: seen from one group, each robot of the other moves along a line
half a lane from every robot of the first, so (lane_spacing / 2 > R_safe) no pair comes inside R_safe
and no relative velocity points into a velocity cone (the cone of (37)-(38) is the set of directions
whose line passes within R_safe of the other robot): neither collision term acts.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def lane_counts(count: int, lanes: int) -> list[int]:
    """Robots in each lane: ``count`` spread over ``lanes`` lanes, the longer lanes in the middle."""
    if lanes < 1 or count < 1:
        raise ValueError(f"a lane block needs at least one robot and one lane, got {count} robots, {lanes} lanes")
    lanes = min(lanes, count)
    base, extra = divmod(count, lanes)
    # The extra robots go to the middle lanes, so that the block is symmetric about its centre line.
    order = sorted(range(lanes), key=lambda i: (abs(i - (lanes - 1) / 2), i))
    counts = [base] * lanes
    for i in order[:extra]:
        counts[i] += 1
    return counts


def lane_block(
    count: int,
    *,
    lanes: int,
    lane_spacing: float,
    along_spacing: float,
    direction: Array,
    shift: float = 0.0,
) -> Array:
    """The offsets of a lane block, centred on the representative point (then shifted across the lanes).

    Args:
        count: robots.
        lanes: lanes (at most ``count``).
        lane_spacing: m between neighbouring lanes.
        along_spacing: m between neighbouring robots of a lane.
        direction: (2,) the lanes' direction (normalised here).
        shift: m: the block moved across its lanes by this (towards e rotated by +90 degrees), so that two
            blocks interleave.

    Returns:
        (count, 2) offsets, m, lane by lane (lane 0 on the -90 degree side), front to back along e.
    """
    if not (lane_spacing > 0 and along_spacing > 0 and math.isfinite(lane_spacing) and math.isfinite(along_spacing)):
        raise ValueError(f"lane and along spacings must be positive, got {lane_spacing!r} and {along_spacing!r}")
    e = np.asarray(direction, dtype=np.float64)
    norm = float(np.hypot(e[0], e[1]))
    if not norm > 0:
        raise ValueError(f"the lanes' direction must be a non-zero vector, got {direction!r}")
    e = e / norm
    across = np.array([-e[1], e[0]])
    counts = lane_counts(count, lanes)
    rows = []
    for i, n in enumerate(counts):
        lateral = (i - (len(counts) - 1) / 2) * lane_spacing + shift
        along = (np.arange(n)[::-1] - (n - 1) / 2) * along_spacing
        rows.append(along[:, None] * e[None, :] + lateral * across[None, :])
    return np.concatenate(rows).astype(np.float64)


def across(direction: Array) -> Array:
    """(2,) the unit vector across lanes of direction e: e turned by +90 degrees."""
    e = np.asarray(direction, dtype=np.float64)
    e = e / float(np.hypot(e[0], e[1]))
    return np.array([-e[1], e[0]])


def lane_count_for(picture: Array, *, direction: Array, lane_spacing: float, along_spacing: float) -> int:
    """How many lanes make a block shaped most like ``picture`` (its spread along and across the lanes),
    so that the morph between them is short.

    Args:
        picture: (m, 2) the shape the group stands in before the lanes, m.
        direction: (2,) the lanes' direction.
        lane_spacing, along_spacing: m.
    """
    m = picture.shape[0]
    e = np.asarray(direction, dtype=np.float64) / float(np.hypot(*direction))
    centred = picture - picture.mean(axis=0)
    spread = np.array([np.std(centred @ e), np.std(centred @ across(e))]) + 1e-9
    best, best_cost = 1, float("inf")
    for k in range(1, m + 1):
        per_lane = math.ceil(m / k)
        block = np.array([along_spacing * math.sqrt((per_lane**2 - 1) / 12), lane_spacing * math.sqrt((k**2 - 1) / 12)])
        cost = float(np.sum(np.log((block + 1e-9) / spread) ** 2))
        if cost < best_cost:
            best, best_cost = k, cost
        if per_lane == 1:
            break
    return best


def interleave_shift(lateral: float, lanes_a: int, lanes_b: int, lane_spacing: float) -> tuple[float, float]:
    """The shifts across the lanes (``lane_block``'s ``shift``) that put a's lanes half a lane from b's.

    Args:
        lateral: m: the across-lane coordinate of a's unshifted block centre minus b's, while they cross.
        lanes_a, lanes_b: lanes of each block.
        lane_spacing: w, m.

    Returns:
        (shift_a, shift_b), m, each at most w / 4 in size (the two blocks move apart by halves).
    """
    w = lane_spacing
    base = lateral + 0.5 * (lanes_b - lanes_a) * w  # lane 0 of a minus lane 0 of b, modulo w
    q = (0.5 * w - base) % w
    if q > 0.5 * w:
        q -= w
    return 0.5 * q, -0.5 * q
