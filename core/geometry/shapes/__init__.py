"""Shapes of a group: the offsets sigma_ij of its robots, centred on the representative point.

Every function here returns ``(m, 2)`` float64 offsets in metres, index order = robot (or slot)
order, centred on their mean (``resample`` keeps the input's centre). They are used alike by the
scenario file (a storyboard key made from a template, a text or captured positions), by the
designer, and by the presets' generators.

- ``template`` (``templates``): grids, lines, circles, wedges, discs.
- ``text_points`` (``text``): a string sampled along its glyph outlines; ``robots_to_read``: how many robots
  a text needs to read as letters (``glyphs``: matplotlib's
  TextPath; matplotlib is imported inside it only, so ``import core.control.controller`` never loads it).
- ``resample`` (``resample``): a shape to another robot count, by farthest-point sampling.
- ``capture`` (``points``, with the argument checks every maker shares): robots' current positions as a shape.
- ``min_spacing`` and ``a4_problems`` (``spacing``): the shape check against A4 (every two robots of a
  group farther apart than R_safe in the desired formation), with a k-d tree; every shape is checked
  before it is accepted. ``thinning`` keeps points a spacing apart, for ``text`` and ``resample``.

Bad input raises ``ValueError`` with a message that names the argument and the bad value.
"""

from __future__ import annotations

from core.geometry.shapes.glyphs import DEFAULT_FONT, LINE_SPACING_EM
from core.geometry.shapes.points import MAX_SHAPE_POINTS, Points, capture
from core.geometry.shapes.resample import (
    CANDIDATES_PER_ROBOT,
    FARTHEST_POINT_WORK,
    MAX_RESAMPLE_POINTS,
    THINNING_STEPS,
    resample,
)
from core.geometry.shapes.spacing import LISTED_PROBLEMS, a4_problems, min_spacing
from core.geometry.shapes.templates import TEMPLATES, template
from core.geometry.shapes.text import (
    ARC_STEP,
    DEFAULT_HEIGHT_SPACINGS,
    MAX_TEXT_CHARS,
    MIN_HEIGHT_SPACINGS,
    PHASES,
    STEP_RUNGS,
    robots_to_read,
    text_points,
)

__all__ = [
    "ARC_STEP", "CANDIDATES_PER_ROBOT", "DEFAULT_FONT", "DEFAULT_HEIGHT_SPACINGS", "FARTHEST_POINT_WORK",
    "LINE_SPACING_EM", "LISTED_PROBLEMS", "MAX_RESAMPLE_POINTS", "MAX_SHAPE_POINTS", "MAX_TEXT_CHARS",
    "MIN_HEIGHT_SPACINGS", "PHASES", "STEP_RUNGS", "TEMPLATES", "THINNING_STEPS", "Points", "a4_problems",
    "capture", "min_spacing", "resample", "robots_to_read", "template", "text_points",
]  # fmt: skip
