"""Formation templates: grids, lines, circles, wedges, discs."""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from core.geometry.shapes.points import Points, centred, check_count, check_positive

TEMPLATES: tuple[str, ...] = ("grid", "line", "circle", "wedge", "disc")


def template(kind: str, count: int, spacing: float, **kw: Any) -> Points:
    """Offsets of a formation template.

    Args:
        kind: ``grid`` (rows of ``cols`` robots, the last row centred when it is short), ``line``
            (along x), ``circle`` (neighbours ``spacing`` apart along the chord), ``wedge`` (a V,
            the tip ahead at +x, arms back at 45 degrees), ``disc`` (the ``count`` points of a
            hexagonal lattice nearest the centre: a filled round blob).
        count: robots, >= 1.
        spacing: distance between neighbours, m (the shape's minimum pairwise distance for every
            kind; a circle of 2 or 3 robots too).
        **kw: ``heading`` (degrees, rotation counter-clockwise, default 0), and for a grid ``rows``
            and/or ``cols`` (default: cols = ceil(sqrt(count)); with both, rows x cols = count).

    Returns:
        (count, 2) offsets, m, centred on their mean.
    """
    count = check_count(count)
    spacing = check_positive(spacing, "spacing")
    allowed = {"heading", "rows", "cols"} if kind == "grid" else {"heading"}
    unknown = sorted(set(kw) - allowed)
    if unknown:
        raise ValueError(
            f"template {kind!r} takes no {', '.join(unknown)}; its options are {', '.join(sorted(allowed))}"
        )
    heading = kw.get("heading", 0.0)
    if isinstance(heading, bool) or not isinstance(heading, numbers.Real) or not math.isfinite(heading):
        raise ValueError(f"heading must be a number of degrees, got {heading!r}")
    k = np.arange(count, dtype=np.float64)
    if kind == "grid":
        points = _grid(count, spacing, kw.get("rows"), kw.get("cols"))
    elif kind == "line":
        points = np.column_stack([k * spacing, np.zeros(count)])
    elif kind == "circle":
        radius = spacing / (2 * math.sin(math.pi / count)) if count > 1 else 0.0
        angle = 2 * math.pi * k / count
        points = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    elif kind == "wedge":
        # Tip first, then alternating arms going back at 45 degrees.
        rank = np.floor((k + 1) / 2)
        side = np.where(k % 2 == 1, 1.0, -1.0)
        d = rank * spacing / math.sqrt(2)
        points = np.column_stack([-d, side * d]) + 0.0  # + 0.0: the tip at 0.0, not -0.0
    elif kind == "disc":
        points = _disc(count, spacing)
    else:
        raise ValueError(f"unknown template {kind!r}; expected one of {', '.join(TEMPLATES)}")
    return _rotated(centred(points), float(heading))


def _grid(count: int, spacing: float, rows: Any, cols: Any) -> Points:
    for name, value in (("rows", rows), ("cols", cols)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1):
            raise ValueError(f"a grid's {name} must be a whole number >= 1, got {value!r}")
    if rows is not None and cols is not None:
        if rows * cols != count:
            raise ValueError(f"a grid of {rows} x {cols} holds {rows * cols} robots, not count = {count}")
    elif cols is None:
        cols = math.ceil(count / rows) if rows is not None else math.ceil(math.sqrt(count))
    rows = math.ceil(count / cols)
    r, c = np.divmod(np.arange(count), cols)
    short = count - (rows - 1) * cols  # robots in the last row
    shift = np.where(r == rows - 1, (cols - short) / 2, 0.0)
    return np.column_stack([(c + shift) * spacing, r * spacing]).astype(np.float64)


def _disc(count: int, spacing: float) -> Points:
    # Enough hexagonal lattice rings for count points: ring n holds 6n of them.
    n = 1
    while 1 + 3 * n * (n + 1) < count:
        n += 1
    n += 1
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1))
    i, j = i.ravel().astype(np.float64), j.ravel().astype(np.float64)
    x, y = spacing * (i + j / 2), spacing * (math.sqrt(3) / 2) * j
    r = np.round(np.hypot(x, y) / spacing, 9)  # equal radii compare equal, the angle breaks ties
    order = np.lexsort((np.round(np.arctan2(y, x), 9), r))[:count]
    return np.column_stack([x[order], y[order]])


def _rotated(points: Points, heading_deg: float) -> Points:
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    return np.column_stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1]])
