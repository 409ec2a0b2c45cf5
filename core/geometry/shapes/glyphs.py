"""A string's glyph outlines as closed polylines, from matplotlib's TextPath (imported here only, inside
``outlines``, so that ``import core.control.controller`` never loads matplotlib)."""

from __future__ import annotations

import unicodedata

import numpy as np

from core.geometry.shapes.points import Points

DEFAULT_FONT = "DejaVu Sans:bold"
"""A fontconfig pattern; DejaVu Sans ships with matplotlib, so the shapes are the same everywhere."""


LINE_SPACING_EM = 1.25
"""Distance between the baselines of the lines of a multi-line text, in font sizes (em)."""
_BEZIER_SAMPLES = 24  # polyline points per curved outline segment (a glyph's curves are short)


def outlines(text: str, font: str | None) -> tuple[list[Points], float]:
    """Closed outlines of ``text`` as polylines (first point repeated last), in em, and the cap height."""
    import os

    from matplotlib import font_manager
    from matplotlib.ft2font import FT2Font
    from matplotlib.textpath import TextPath

    pattern = DEFAULT_FONT if font is None else font
    if not isinstance(pattern, str) or not pattern.strip():
        raise ValueError(f"font must be a font name or file, got {font!r}")
    if os.path.isfile(pattern):
        prop = font_manager.FontProperties(fname=pattern)
        path = pattern
    else:
        prop = font_manager.FontProperties(pattern)
        try:
            path = font_manager.findfont(prop, fallback_to_default=False)
        except ValueError:
            raise ValueError(f"font {pattern!r} is not installed") from None
    charmap = FT2Font(path).get_charmap()
    for ch in text:
        if ch != "\n" and not ch.isspace() and ord(ch) not in charmap:
            name = unicodedata.name(ch, "unnamed")
            raise ValueError(f"character {ch!r} ({name}) has no glyph in font {os.path.basename(path)}")
    cap_box = TextPath((0, 0), "H", size=1, prop=prop).vertices
    cap = float(cap_box[:, 1].max() - cap_box[:, 1].min())
    lines = text.split("\n")
    contours: list[Points] = []
    for row, line in enumerate(lines):
        if not line.strip():
            continue
        tp = TextPath((0, 0), line, size=1, prop=prop)
        width = float(tp.vertices[:, 0].max() + tp.vertices[:, 0].min()) if len(tp.vertices) else 0.0
        offset = np.array([-width / 2, -row * LINE_SPACING_EM])  # lines centred on x = 0
        current: list[Points] = []
        for segment, _code in tp.iter_bezier():
            if segment.degree == 0:  # MOVETO: a new outline
                _close(current, contours, offset)
                current = [segment.control_points[:1]]
            elif segment.degree == 1:
                current.append(segment.control_points[1:])
            else:
                current.append(segment(np.linspace(0, 1, _BEZIER_SAMPLES + 1)[1:]))
        _close(current, contours, offset)
    return contours, cap


def _close(pieces: list[Points], contours: list[Points], offset: Points) -> None:
    if not pieces:
        return
    c = np.concatenate(pieces) + offset
    if not np.array_equal(c[0], c[-1]):
        c = np.vstack([c, c[:1]])
    keep = np.concatenate([[True], np.any(np.diff(c, axis=0) != 0, axis=1)])  # no zero-length steps
    c = c[keep]
    if len(c) >= 3 and polyline_length(c) > 0:
        contours.append(c)


def polyline_length(polyline: Points) -> float:
    return float(np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum())
