"""A string's glyph outlines as closed polylines, from matplotlib's TextPath (imported here only, inside
``outlines``, so that ``import core.control.controller`` never loads matplotlib)."""

from __future__ import annotations

import functools
import unicodedata
from typing import Any

import numpy as np

from core.geometry.shapes.points import Points

DEFAULT_FONT = "DejaVu Sans:bold"
"""A fontconfig pattern; DejaVu Sans ships with matplotlib, so the shapes are the same everywhere."""


LINE_SPACING_EM = 1.25
"""Distance between the baselines of the lines of a multi-line text, in font sizes (em)."""
_BEZIER_SAMPLES = 24  # polyline points per curved outline segment (a glyph's curves are short)


def outlines(text: str, font: str | None) -> tuple[list[Points], float]:
    """Closed outlines of ``text`` as polylines (first point repeated last), in em, and the cap height.

    The font, its cap height and each line's glyph curves are cached (``_font``, ``_line_pieces``), so a
    line or a font used again costs nothing more; the cached arrays are read-only.
    """
    import os

    pattern = DEFAULT_FONT if font is None else font
    if not isinstance(pattern, str) or not pattern.strip():
        raise ValueError(f"font must be a font name or file, got {font!r}")
    path, charmap, cap = _font(pattern)
    for ch in text:
        if ch != "\n" and not ch.isspace() and ord(ch) not in charmap:
            name = unicodedata.name(ch, "unnamed")
            raise ValueError(f"character {ch!r} ({name}) has no glyph in font {os.path.basename(path)}")
    lines = text.split("\n")
    contours: list[Points] = []
    for row, line in enumerate(lines):
        if not line.strip():
            continue
        width, outlines_of_line = _line_pieces(line, pattern)
        offset = np.array([-width / 2, -row * LINE_SPACING_EM])  # lines centred on x = 0
        for pieces in outlines_of_line:
            _close(list(pieces), contours, offset)
    return contours, cap


@functools.lru_cache(maxsize=16)
def _font(pattern: str) -> tuple[str, frozenset[int], float]:
    """(the font file, its characters' code points, its cap height in em) of a pattern or a file."""
    from matplotlib.ft2font import FT2Font
    from matplotlib.textpath import TextPath

    prop, path = _prop(pattern)
    charmap = frozenset(FT2Font(path).get_charmap())
    cap_box = TextPath((0, 0), "H", size=1, prop=prop).vertices
    return path, charmap, float(cap_box[:, 1].max() - cap_box[:, 1].min())


def _prop(pattern: str) -> tuple[Any, str]:
    import os

    from matplotlib import font_manager

    if os.path.isfile(pattern):
        return font_manager.FontProperties(fname=pattern), pattern
    prop = font_manager.FontProperties(pattern)
    try:
        return prop, font_manager.findfont(prop, fallback_to_default=False)
    except ValueError:
        raise ValueError(f"font {pattern!r} is not installed") from None


@functools.lru_cache(maxsize=1024)
def _line_pieces(line: str, pattern: str) -> tuple[float, tuple[tuple[Points, ...], ...]]:
    """One line's width (em) and its outlines, each as the polyline pieces of its curves (read-only arrays)."""
    from matplotlib.textpath import TextPath

    prop, _ = _prop(pattern)
    tp = TextPath((0, 0), line, size=1, prop=prop)
    width = float(tp.vertices[:, 0].max() + tp.vertices[:, 0].min()) if len(tp.vertices) else 0.0
    found: list[tuple[Points, ...]] = []
    current: list[Points] = []
    for segment, _code in tp.iter_bezier():
        if segment.degree == 0:  # MOVETO: a new outline
            if current:
                found.append(tuple(current))
            current = [segment.control_points[:1]]
        elif segment.degree == 1:
            current.append(segment.control_points[1:])
        else:
            current.append(segment(np.linspace(0, 1, _BEZIER_SAMPLES + 1)[1:]))
    if current:
        found.append(tuple(current))
    for pieces in found:
        for piece in pieces:
            piece.setflags(write=False)
    return width, tuple(found)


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
