"""A string as a shape: points at equal arc length along its glyph outlines, more than the spacing apart."""

from __future__ import annotations

import functools

import numpy as np
import numpy.typing as npt

from core.geometry.shapes.glyphs import outlines, polyline_length
from core.geometry.shapes.points import MAX_SHAPE_POINTS, Points, centred, check_count, check_positive
from core.geometry.shapes.spacing import min_spacing
from core.geometry.shapes.thinning import thinned, trimmed

MAX_TEXT_CHARS = 200
"""Characters of a ``text_points`` string."""


DEFAULT_HEIGHT_SPACINGS = 8.0
"""``text_points`` without height or count: capital letters this many spacings tall (the stems of
DejaVu Sans Bold are then about 3 spacings wide, so both edges of a stroke keep their points)."""
MIN_HEIGHT_SPACINGS = 8.0
"""``text_points`` with a count and no height: capital letters at least this many spacings tall
(taller when the count needs more outline), so that both edges of a stroke stay apart. A capital
letter's outline is about 5.5 heights long, so a legible letter takes about 40 points; with fewer
they spread out along the outline and the letter gets hard to read (look at the shape)."""
ARC_STEP = 1.15
"""``text_points`` without count: points along the outline every ARC_STEP x spacing of arc length,
so that chords on gentle curves stay above the spacing; corners and narrow gaps are then thinned."""
PHASES = 8
"""Starting offsets along the outlines tried by ``text_points``; the best spaced one is kept."""
STEP_RUNGS = 40
"""Arc steps ``text_points`` tries for a given count (a geometric ladder, then bisection)."""
TEXT_CACHE = 256
"""Text shapes kept once made (by their arguments): the designer validates the whole program at every
edit, and placing a text's points is the costliest part of it (a mass-game letter takes about 0.1 s)."""


def text_points(
    text: str,
    *,
    spacing: float,
    count: int | None = None,
    height: float | None = None,
    font: str | None = None,
) -> Points:
    """Points along the outlines of a string's glyphs, at equal arc length (made once per arguments:
    a later call with equal arguments returns a copy of the same points).

    The outlines come from ``matplotlib.textpath.TextPath`` (the font's curves, sampled finely).
    Each closed outline gets points at equal arc length, ``floor(length / step)`` of them; a point
    that comes within ``spacing`` of one placed before it (at a sharp corner, across a thin stroke
    or a narrow gap) is dropped. PHASES starting offsets along the outlines are tried and the best
    kept. The result's minimum pairwise distance is checked with a k-d tree: it is > ``spacing``.

    - ``count`` not given: step = ARC_STEP x spacing; ``height`` defaults to
      DEFAULT_HEIGHT_SPACINGS x spacing.
    - ``count`` given: exactly ``count`` points: the step is the longest that leaves at least
      ``count`` points (bisection), the few extra removed where they are most crowded. Without
      ``height`` the letters are the shortest (not under MIN_HEIGHT_SPACINGS x spacing) whose
      outline holds ``count`` points at ARC_STEP x spacing; with ``height`` a count the outline
      cannot hold more than ``spacing`` apart is refused, saying how many it can.

    Args:
        text: the string; ``\\n`` starts a new line (lines centred). At most MAX_TEXT_CHARS
            characters, each with a glyph in the font.
        spacing: minimum distance between any two points, m (choose it > R_safe).
        count: number of points, or None to derive it from the outline length.
        height: height of the capital letters, m (an ``H`` is this tall), or None.
        font: a fontconfig pattern (``"DejaVu Sans"``, ``"DejaVu Serif:bold"``) or a font file
            path; default DEFAULT_FONT.

    Returns:
        (m, 2) points, m, centred on their mean; ordered along the outlines.
    """
    try:
        made = _text_points_once(text, spacing, count, height, font)
    except TypeError:  # unhashable arguments: the checks below say what is wrong with them
        return _text_points(text, spacing, count, height, font)
    return made.copy()


@functools.lru_cache(maxsize=TEXT_CACHE)
def _text_points_once(text, spacing, count, height, font) -> Points:
    points = _text_points(text, spacing, count, height, font)
    points.flags.writeable = False
    return points


def robots_to_read(text: str, *, spacing: float, height: float | None = None, font: str | None = None) -> int:
    """How many robots a text needs to read as letters: about its strokes' length divided by the spacing.

    It is the number of points ``text_points`` places without a count: the glyph outlines (at ``height``,
    default DEFAULT_HEIGHT_SPACINGS x spacing, the shortest letters whose strokes keep both edges) every
    ARC_STEP x spacing of arc length, less the few thinned at corners. With fewer robots the points spread
    out along the outlines and the letters stop reading (6 robots on "HI" are a scatter of dots).

    Args:
        text: the string, as for ``text_points``.
        spacing: the shape's spacing, m.
        height: height of the capital letters, m, or None.
        font: a fontconfig pattern or font file, or None for DEFAULT_FONT.

    Returns:
        The robot count (>= 1).

    Raises:
        ValueError: the arguments ``text_points`` refuses.
    """
    return len(text_points(text, spacing=spacing, height=height, font=font))


def _text_points(text, spacing, count, height, font) -> Points:
    spacing = check_positive(spacing, "spacing")
    if count is not None:
        count = check_count(count)
    if height is not None:
        height = check_positive(height, "height")
    if not isinstance(text, str):
        raise ValueError(f"text must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT_CHARS:
        raise ValueError(f"text has {len(text)} characters, over the limit of {MAX_TEXT_CHARS}")
    if not text.strip():
        raise ValueError("text is empty: nothing to draw")
    contours, cap = outlines(text, font)  # in font sizes (em), origin at the first baseline
    if not contours:
        raise ValueError(f"text {text!r} has no visible outline to place robots on")
    lengths = np.array([polyline_length(c) for c in contours])
    step = ARC_STEP * spacing
    if height is not None:
        scale = height / cap
    elif count is None:
        scale = DEFAULT_HEIGHT_SPACINGS * spacing / cap
    else:  # the shortest letters (not under MIN_HEIGHT_SPACINGS) that hold count points
        scale = _scale_for(contours, lengths, spacing, count, MIN_HEIGHT_SPACINGS * spacing / cap)
    expected = float(lengths.sum()) * scale / step
    if expected > MAX_SHAPE_POINTS:
        raise ValueError(
            f"text {text!r} at {scale * cap:g} m tall with spacing {spacing:g} m needs about {expected:,.0f} "
            f"points, over the limit of {MAX_SHAPE_POINTS} per shape: make the letters smaller"
        )
    if count is None:
        points = max((_sampled(contours, lengths, scale, step, spacing, phase) for phase in _phases()), key=len)
    else:
        points, room = _exactly(contours, lengths, scale, spacing, count)
        if points is None:
            outline = float(lengths.sum()) * scale
            raise ValueError(
                f"count = {count} points cannot be spaced more than {spacing:g} m apart on the outline of {text!r} "
                f"at height {scale * cap:g} m (outline {outline:.3g} m long, room for {room} points): use fewer "
                "points, taller letters, or no height"
            )
    found = min_spacing(points)[0]
    if found < spacing:  # the placement above guarantees it; a k-d tree confirms
        raise ArithmeticError(f"text points are {found:g} m apart, under the spacing {spacing:g} m")
    return centred(points)


def _sampled(
    contours: list[Points], lengths: npt.NDArray[np.float64], scale: float, step: float, spacing: float, phase: float
) -> Points:
    """Points every ``step`` m along the outlines at ``scale`` m per em, thinned to ``spacing``."""
    shares = np.maximum(np.floor(lengths * scale / step), 1).astype(np.int64)
    return thinned(_along(contours, shares, phase) * scale, spacing)


def _scale_for(
    contours: list[Points], lengths: npt.NDArray[np.float64], spacing: float, count: int, smallest: float
) -> float:
    """The smallest scale >= ``smallest`` whose sampling every ARC_STEP x spacing holds ``count`` points."""
    step = ARC_STEP * spacing

    def enough(scale: float) -> bool:
        return len(_sampled(contours, lengths, scale, step, spacing, 0.0)) >= count

    def finite(scale: float) -> bool:  # a spacing of 1e308 overflows the scale; sampling inf warns and hangs
        return bool(np.isfinite(float(lengths.sum()) * scale / step))

    if finite(smallest) and enough(smallest):
        return smallest
    lo, hi = smallest, smallest
    for _ in range(64):  # the points grow as the outline: 2**64 times the letters' size is far past any count
        if not finite(hi) or enough(hi):
            break
        lo, hi = hi, 2 * hi
    if not finite(hi) or not enough(hi):
        raise ValueError(f"no letter height holds {count} points {spacing:g} m apart: use a spacing in m near 1")
    for _ in range(24):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if enough(mid) else (mid, hi)
    return hi


def _exactly(
    contours: list[Points], lengths: npt.NDArray[np.float64], scale: float, spacing: float, count: int
) -> tuple[Points | None, int]:
    """``count`` points along the outlines at ``scale``, more than ``spacing`` apart (or None), and
    the most points found.

    Thinning makes the number of points left no monotone function of the arc step (a step just
    over the spacing loses every other point on a curve), so the steps are scanned first, on a
    geometric ladder from the spacing to the whole outline: the longest step on it that leaves
    ``count`` points, refined by bisection towards the next rung, is used; the few extra points are
    then removed where they are most crowded.
    """
    outline = float(lengths.sum()) * scale

    def sampled(step: float, phase: float = 0.0) -> Points:
        return _sampled(contours, lengths, scale, step, spacing, phase)

    ladder = spacing * (max(outline / spacing, 1.0) ** (np.arange(STEP_RUNGS) / (STEP_RUNGS - 1)))
    found = np.array([len(sampled(step)) for step in ladder])
    if found.max() < count:  # the other phases at the best rung, before giving up
        best = int(np.argmax(found))
        dense = max((sampled(ladder[best], phase) for phase in _phases()), key=len)
        if len(dense) < count:  # the sampling of a count-less text (every ARC_STEP x spacing, its best phase)
            dense = max((sampled(ARC_STEP * spacing, phase) for phase in _phases()), key=len)
        if len(dense) < count:
            return None, len(dense)
        return trimmed(dense, count), len(dense)
    rung = int(np.flatnonzero(found >= count).max())
    lo = float(ladder[rung])
    hi = float(ladder[rung + 1]) if rung + 1 < STEP_RUNGS else lo
    for _ in range(20):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if len(sampled(mid)) >= count else (lo, mid)
    tries = [p for p in (sampled(lo, phase) for phase in _phases()) if len(p) >= count]
    return max((trimmed(p, count) for p in tries), key=lambda p: min_spacing(p)[0]), int(found.max())


def _phases() -> npt.NDArray[np.float64]:
    return np.arange(PHASES, dtype=np.float64) / PHASES


def _along(contours: list[Points], shares: npt.NDArray[np.int64], phase: float) -> Points:
    """``shares[c]`` points at equal arc length along each closed outline, the first at ``phase`` of a step."""
    out = []
    for c, n in zip(contours, shares, strict=True):
        if n == 0:
            continue
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
        at = (np.arange(n) + phase) * (s[-1] / n)
        out.append(np.column_stack([np.interp(at, s, c[:, 0]), np.interp(at, s, c[:, 1])]))
    return np.concatenate(out)
