"""Formation templates for the designer: core.geometry.shapes.template, as lists for the document."""

from __future__ import annotations

from core.geometry import shapes

TEMPLATES: tuple[str, ...] = shapes.TEMPLATES

MAX_ROBOTS = 10_000
"""Robots of one formation made from a template in the designer at most: the stage draws every robot, and a
browser on a GPU plays about 10,000 (docs/designer.md, Size). A larger group is written in a file."""


def formation(
    template: str, *, count: int = 6, rows: int = 2, cols: int = 3, spacing: float = 1.0, heading: float = 0.0
) -> list[list[float]]:
    """Offsets of a formation template (core.geometry.shapes.template), rounded to the micrometre for the file.

    Args:
        template: one of TEMPLATES; ``grid`` is rows x cols robots, the others ``count`` robots.
        count: robots for every template but the grid.
        rows, cols: grid size.
        spacing: distance between neighbours, m.
        heading: rotation of the formation, degrees (0: rows along x).

    Returns:
        (m, 2) offsets as lists, centred on (0, 0).

    Raises:
        ValueError: a grid under 1 x 1, or more than ``MAX_ROBOTS`` robots (in the words of the fields).
    """
    if template == "grid":
        if rows < 1 or cols < 1:
            raise ValueError(f"a grid needs at least 1 x 1 robots, got {rows} x {cols}")
        if rows * cols > MAX_ROBOTS:
            raise ValueError(
                f"Rows x Columns = {rows:,} x {cols:,} = {rows * cols:,} robots, over the {MAX_ROBOTS:,} a formation"
                " made here may have (the stage draws every robot): fewer Rows or Columns (New formation)"
            )
        offsets = shapes.template("grid", rows * cols, spacing, rows=rows, cols=cols, heading=heading)
    else:
        if count > MAX_ROBOTS:
            raise ValueError(
                f"Robots (line, circle, wedge) = {count:,}, over the {MAX_ROBOTS:,} a formation made here may have"
                " (the stage draws every robot): fewer Robots (New formation)"
            )
        offsets = shapes.template(template, count, spacing, heading=heading)
    return [[round(float(x), 6), round(float(y), 6)] for x, y in offsets]
