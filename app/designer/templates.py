"""Formation templates: offsets sigma_ij of a group's robots, centred on the representative point."""

from __future__ import annotations

import math

TEMPLATES: tuple[str, ...] = ("grid", "line", "circle", "wedge")


def _rotate(points: list[tuple[float, float]], heading_deg: float) -> list[list[float]]:
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    return [[round(c * x - s * y, 6), round(s * x + c * y, 6)] for x, y in points]


def _centred(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    mx = sum(p[0] for p in points) / len(points)
    my = sum(p[1] for p in points) / len(points)
    return [(x - mx, y - my) for x, y in points]


def formation(
    template: str, *, count: int = 6, rows: int = 2, cols: int = 3, spacing: float = 1.0, heading: float = 0.0
) -> list[list[float]]:
    """Offsets of a formation template.

    Args:
        template: ``grid`` (rows x cols), ``line`` (count robots), ``circle`` (count robots on a circle
            whose neighbours are ``spacing`` apart), ``wedge`` (a V of count robots, the tip ahead).
        count: robots for line, circle and wedge.
        rows, cols: grid size.
        spacing: distance between neighbours, m.
        heading: rotation of the formation, degrees (0: rows along x).

    Returns:
        (m, 2) offsets as lists, centred on (0, 0).
    """
    if spacing <= 0:
        raise ValueError(f"spacing must be positive, got {spacing:g}")
    if template == "grid":
        if rows < 1 or cols < 1:
            raise ValueError(f"a grid needs at least 1 x 1 robots, got {rows} x {cols}")
        points = [(c * spacing, r * spacing) for r in range(rows) for c in range(cols)]
    else:
        if count < 1:
            raise ValueError(f"a formation needs at least one robot, got {count}")
        if template == "line":
            points = [(k * spacing, 0.0) for k in range(count)]
        elif template == "circle":
            radius = spacing / (2 * math.sin(math.pi / count)) if count > 1 else 0.0
            points = [
                (radius * math.cos(2 * math.pi * k / count), radius * math.sin(2 * math.pi * k / count))
                for k in range(count)
            ]
        elif template == "wedge":
            # Tip first, then alternating arms going back at 45 degrees.
            points = [(0.0, 0.0)]
            for k in range(1, count):
                rank = (k + 1) // 2
                side = 1 if k % 2 else -1
                d = rank * spacing / math.sqrt(2)
                points.append((-d, side * d))
        else:
            raise ValueError(f"unknown template {template!r}; expected one of {', '.join(TEMPLATES)}")
    return _rotate(_centred(points), heading)
