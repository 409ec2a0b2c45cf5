"""What every shape maker shares: the checks of its arguments (a message naming the argument and the bad
value), centring, and ``capture`` (robots' positions as a shape)."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
import numpy.typing as npt

Points = npt.NDArray[np.float64]


MAX_SHAPE_POINTS = 50_000
"""Points of one shape (as many as core.files.scenario_file.MAX_ROBOTS robots in a whole scenario)."""


def check_count(count: Any, name: str = "count", limit: int = MAX_SHAPE_POINTS) -> int:
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise ValueError(f"{name} must be a whole number of robots, got {count!r}")
    if count < 1:
        raise ValueError(f"{name} must be at least 1, got {count}")
    if count > limit:
        raise ValueError(f"{name} = {count} is over the limit of {limit} points per shape")
    return int(count)


def check_positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be positive, got {value!r} (a distance in m)")
    return float(value)


def check_points(points: Any, name: str = "points") -> Points:
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (m, 2) array of numbers") from None
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name} must be an (m, 2) array of x, y, got shape {p.shape}")
    if len(p) < 1:
        raise ValueError(f"{name} is empty: a shape needs at least one point")
    if len(p) > MAX_SHAPE_POINTS:
        raise ValueError(f"{name} has {len(p)} points, over the limit of {MAX_SHAPE_POINTS} per shape")
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if len(bad):
        raise ValueError(f"{name}[{bad[0]}] is not finite: {p[bad[0]].tolist()}")
    return p


def centred(points: Points) -> Points:
    return points - points.mean(axis=0)


def capture(positions: npt.ArrayLike) -> Points:
    """Robots' current positions as a shape.

    Args:
        positions: (m, 2) positions, m, robot order kept.

    Returns:
        (m, 2) offsets from the positions' mean.
    """
    return centred(check_points(positions, "positions"))
