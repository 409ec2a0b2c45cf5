"""Shapes of a group: the offsets sigma_ij of its robots, centred on the representative point.

Every function here returns ``(m, 2)`` float64 offsets in metres, index order = robot (or slot)
order, centred on their mean (``resample`` keeps the input's centre). They are used alike by the
scenario file (a storyboard key made from a template, a text or captured positions), by the
designer, and by the presets' generators.

- ``template``: grids, lines, circles, wedges, discs.
- ``text_points``: a string sampled along its glyph outlines (matplotlib's TextPath; matplotlib is
  imported inside that function only, so ``import core.control.controller`` never loads it).
- ``resample``: a shape to another robot count, by farthest-point sampling.
- ``capture``: robots' current positions as a shape.
- ``min_spacing`` and ``a4_problems``: the shape check against A4 (every two robots of a group
  farther apart than R_safe in the desired formation), with a k-d tree; every shape is checked
  before it is accepted.

Bad input raises ``ValueError`` with a message that names the argument and the bad value.
"""

from __future__ import annotations

import functools
import math
import numbers
import unicodedata
from typing import Any

import numpy as np
import numpy.typing as npt
import scipy.sparse.csgraph
import scipy.spatial

from core.geometry.neighbors import close_robots

Points = npt.NDArray[np.float64]

TEMPLATES: tuple[str, ...] = ("grid", "line", "circle", "wedge", "disc")

MAX_SHAPE_POINTS = 50_000
"""Points of one shape (as many as core.files.scenario_file.MAX_ROBOTS robots in a whole scenario)."""
MAX_RESAMPLE_POINTS = 3_000
"""Robots ``resample`` places (seconds at the limit: thinning by bisection over about
CANDIDATES_PER_ROBOT x count candidates); as many as a group may have for the storyboard's assignment (m^2 costs)."""
CANDIDATES_PER_ROBOT = 6
"""``resample`` to more robots: candidate points along the spanning tree per robot placed."""
THINNING_STEPS = 24
"""Bisection steps of ``resample``'s thinning radius (a relative precision of 6e-8 of the shape's size)."""
FARTHEST_POINT_WORK = 20_000_000
"""``resample`` tries farthest-point sampling too when count x m is at most this."""
MAX_TEXT_CHARS = 200
"""Characters of a ``text_points`` string."""
LISTED_PROBLEMS = 5
"""Closest pairs ``a4_problems`` names; the rest are counted."""

DEFAULT_FONT = "DejaVu Sans:bold"
"""A fontconfig pattern; DejaVu Sans ships with matplotlib, so the shapes are the same everywhere."""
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
LINE_SPACING_EM = 1.25
"""Distance between the baselines of the lines of a multi-line text, in font sizes (em)."""
PHASES = 8
"""Starting offsets along the outlines tried by ``text_points``; the best spaced one is kept."""
STEP_RUNGS = 40
"""Arc steps ``text_points`` tries for a given count (a geometric ladder, then bisection)."""
_BEZIER_SAMPLES = 24  # polyline points per curved outline segment (a glyph's curves are short)


# ---------------------------------------------------------------------------------------------
# Checks of arguments


def _count(count: Any, name: str = "count", limit: int = MAX_SHAPE_POINTS) -> int:
    if isinstance(count, bool) or not isinstance(count, numbers.Integral):
        raise ValueError(f"{name} must be a whole number of robots, got {count!r}")
    if count < 1:
        raise ValueError(f"{name} must be at least 1, got {count}")
    if count > limit:
        raise ValueError(f"{name} = {count} is over the limit of {limit} points per shape")
    return int(count)


def _positive(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"{name} must be positive, got {value!r} (a distance in m)")
    return float(value)


def _points(points: Any, name: str = "points") -> Points:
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


def _centred(points: Points) -> Points:
    return points - points.mean(axis=0)


def _rotated(points: Points, heading_deg: float) -> Points:
    c, s = math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))
    return np.column_stack([c * points[:, 0] - s * points[:, 1], s * points[:, 0] + c * points[:, 1]])


# ---------------------------------------------------------------------------------------------
# Templates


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
    count = _count(count)
    spacing = _positive(spacing, "spacing")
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
    return _rotated(_centred(points), float(heading))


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


# ---------------------------------------------------------------------------------------------
# Text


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


def _text_points(text, spacing, count, height, font) -> Points:
    spacing = _positive(spacing, "spacing")
    if count is not None:
        count = _count(count)
    if height is not None:
        height = _positive(height, "height")
    if not isinstance(text, str):
        raise ValueError(f"text must be a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT_CHARS:
        raise ValueError(f"text has {len(text)} characters, over the limit of {MAX_TEXT_CHARS}")
    if not text.strip():
        raise ValueError("text is empty: nothing to draw")
    contours, cap = _outlines(text, font)  # in font sizes (em), origin at the first baseline
    if not contours:
        raise ValueError(f"text {text!r} has no visible outline to place robots on")
    lengths = np.array([_length(c) for c in contours])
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
    return _centred(points)


def _sampled(
    contours: list[Points], lengths: npt.NDArray[np.float64], scale: float, step: float, spacing: float, phase: float
) -> Points:
    """Points every ``step`` m along the outlines at ``scale`` m per em, thinned to ``spacing``."""
    shares = np.maximum(np.floor(lengths * scale / step), 1).astype(np.int64)
    return _thinned(_along(contours, shares, phase) * scale, spacing)


def _scale_for(
    contours: list[Points], lengths: npt.NDArray[np.float64], spacing: float, count: int, smallest: float
) -> float:
    """The smallest scale >= ``smallest`` whose sampling every ARC_STEP x spacing holds ``count`` points."""
    step = ARC_STEP * spacing

    def enough(scale: float) -> bool:
        return len(_sampled(contours, lengths, scale, step, spacing, 0.0)) >= count

    if enough(smallest):
        return smallest
    lo, hi = smallest, smallest
    while not enough(hi):  # terminates: the points grow as the outline, and count <= MAX_SHAPE_POINTS
        lo, hi = hi, 2 * hi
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
        if len(dense) < count:
            return None, len(dense)
        return _trimmed(dense, count), len(dense)
    rung = int(np.flatnonzero(found >= count).max())
    lo = float(ladder[rung])
    hi = float(ladder[rung + 1]) if rung + 1 < STEP_RUNGS else lo
    for _ in range(20):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if len(sampled(mid)) >= count else (lo, mid)
    tries = [p for p in (sampled(lo, phase) for phase in _phases()) if len(p) >= count]
    return max((_trimmed(p, count) for p in tries), key=lambda p: min_spacing(p)[0]), int(found.max())


def _trimmed(points: Points, count: int) -> Points:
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


def _phases() -> npt.NDArray[np.float64]:
    return np.arange(PHASES, dtype=np.float64) / PHASES


def _outlines(text: str, font: str | None) -> tuple[list[Points], float]:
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
    if len(c) >= 3 and _length(c) > 0:
        contours.append(c)


def _length(polyline: Points) -> float:
    return float(np.linalg.norm(np.diff(polyline, axis=0), axis=1).sum())


def _shares(lengths: npt.NDArray[np.float64], count: int) -> npt.NDArray[np.int64]:
    """``count`` split among the outlines by their length (largest remainders)."""
    exact = lengths / lengths.sum() * count
    shares = np.floor(exact).astype(np.int64)
    rest = count - int(shares.sum())
    shares[np.argsort(-(exact - shares), kind="stable")[:rest]] += 1
    return shares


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


def _thinned(points: Points, spacing: float) -> Points:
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


# ---------------------------------------------------------------------------------------------
# Resampling and capture


def resample(points: npt.ArrayLike, count: int) -> Points:
    """A shape for another number of robots, spaced as widely as a greedy choice can.

    The new points are taken from candidates in an order that follows the shape:
    - fewer robots (count < m): the shape's own points, in their order (along the outline for text
      and circles, row by row for grids), so the spacing never shrinks;
    - more robots: the points plus points along the edges of the shape's minimum spanning tree
      (CANDIDATES_PER_ROBOT x count), walked depth first from a leaf, leaving out edges longer than 2.5 x the
      median edge (the gaps between separate parts, such as letters). New robots then fill in
      the outline of text and circles, and the rows of a grid: the spacing shrinks about as m / count.
    The candidates are thinned greedily in that order at the largest radius that still leaves
    ``count`` points (bisection), and the few extra removed where they are most crowded. For
    count < m, farthest-point sampling (each new point the one farthest from those chosen, the
    greedy 2-approximation of the largest minimum spacing) is tried too, and the better spaced
    result kept.

    Args:
        points: (m, 2) shape, m.
        count: robots, 1 <= count <= MAX_RESAMPLE_POINTS (any count = m: the points unchanged).

    Returns:
        (count, 2) points with the same mean as ``points``.
    """
    p = _points(points)
    count = _count(count)
    m = len(p)
    if count == m:
        return p.copy()
    if count > MAX_RESAMPLE_POINTS:
        raise ValueError(f"count = {count} is over the limit of {MAX_RESAMPLE_POINTS} robots for resampling")
    centre = p.mean(axis=0)
    candidates = p if count < m else _filled(p, count)
    if len(np.unique(candidates, axis=0)) < count:
        raise ValueError(
            f"a shape of {m} point(s) that all coincide cannot be spread over {count} robots"
            if np.all(p == p[0])
            else f"a shape of {m} points has fewer than {count} distinct places for robots"
        )
    options = [_thinned_to(candidates, count)]
    if count < m and count * m <= FARTHEST_POINT_WORK:
        options.append(candidates[_farthest_points(candidates, count, centre)])
    out = max(options, key=lambda q: min_spacing(q)[0])
    return out - out.mean(axis=0) + centre


def _thinned_to(candidates: Points, count: int) -> Points:
    """Greedy thinning of ``candidates`` (in order) at the largest radius leaving >= ``count``, trimmed to ``count``."""
    lo, hi = 0.0, float(np.linalg.norm(candidates.max(axis=0) - candidates.min(axis=0)))
    for _ in range(THINNING_STEPS):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if len(_thinned(candidates, mid)) >= count else (lo, mid)
    return _trimmed(_thinned(candidates, lo), count)


def _filled(p: Points, count: int) -> Points:
    """The points and points along the short edges of their minimum spanning tree, walked depth first."""
    unique = np.unique(p, axis=0)
    n = len(unique)
    if n < 2:
        return unique
    k = min(n - 1, 12)
    dist, idx = scipy.spatial.cKDTree(unique).query(unique, k=k + 1)
    rows = np.repeat(np.arange(n), k)
    graph = scipy.sparse.coo_matrix((dist[:, 1:].ravel(), (rows, idx[:, 1:].ravel())), shape=(n, n))
    tree = scipy.sparse.csgraph.minimum_spanning_tree(graph.tocsr()).tocoo()
    keep = tree.data <= 2.5 * np.median(tree.data)
    a, b, w = tree.row[keep], tree.col[keep], tree.data[keep]
    forest = scipy.sparse.coo_matrix((w, (a, b)), shape=(n, n)).tocsr()
    forest = (forest + forest.T).tocsr()
    degree = np.diff(forest.indptr)
    step = w.sum() / (CANDIDATES_PER_ROBOT * count) if len(w) else math.inf
    seen = np.zeros(n, dtype=bool)
    pieces = []
    for start in np.argsort(degree != 1, kind="stable"):  # leaves first: a path is walked end to end
        if seen[start]:
            continue
        order, parent = scipy.sparse.csgraph.depth_first_order(forest, int(start), directed=False)
        seen[order] = True
        pieces.append(unique[order[:1]])
        for node in order[1:]:
            a_, b_ = unique[parent[node]], unique[node]
            pieces_on = int(np.linalg.norm(b_ - a_) // step)
            t = np.arange(1, pieces_on + 2)[:, None] / (pieces_on + 1)  # ends at the node itself
            pieces.append(a_ + t * (b_ - a_))
    return np.concatenate(pieces)


def _farthest_points(candidates: Points, count: int, centre: Points) -> npt.NDArray[np.int64]:
    first = int(np.argmax(((candidates - centre) ** 2).sum(axis=1)))
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = first
    gap = ((candidates - candidates[first]) ** 2).sum(axis=1)
    for n in range(1, count):
        nxt = int(np.argmax(gap))
        chosen[n] = nxt
        np.minimum(gap, ((candidates - candidates[nxt]) ** 2).sum(axis=1), out=gap)
    return chosen


def capture(positions: npt.ArrayLike) -> Points:
    """Robots' current positions as a shape.

    Args:
        positions: (m, 2) positions, m, robot order kept.

    Returns:
        (m, 2) offsets from the positions' mean.
    """
    return _centred(_points(positions, "positions"))


# ---------------------------------------------------------------------------------------------
# The check against A4


def min_spacing(points: npt.ArrayLike) -> tuple[float, int, int]:
    """The closest pair of a shape, found with a k-d tree.

    Args:
        points: (m, 2) shape, m.

    Returns:
        (distance m, i, j) with i < j; (inf, -1, -1) for a single point.
    """
    p = _points(points)
    if len(p) < 2:
        return math.inf, -1, -1
    dist, idx = scipy.spatial.cKDTree(p).query(p, k=2)
    # With coincident points the tree may list the twin first and the point itself second.
    other = np.where(idx[:, 0] != np.arange(len(p)), idx[:, 0], idx[:, 1])
    gap = np.where(idx[:, 0] != np.arange(len(p)), dist[:, 0], dist[:, 1])
    i = int(np.argmin(gap))
    j = int(other[i])
    return float(gap[i]), min(i, j), max(i, j)


def a4_problems(points: npt.ArrayLike, safe_radius: float) -> list[str]:
    """A4 for one shape: every two of its points farther apart than R_safe.

    The pairs within R_safe are counted first (O(m) memory, core.geometry.neighbors.close_robots), and only
    the LISTED_PROBLEMS closest are named, so a dense blob of 50,000 points costs no 1.25e9 pairs.

    Args:
        points: (m, 2) shape, m.
        safe_radius: R_safe, m.

    Returns:
        One sentence per pair named (closest first: ``points 3 and 7 are 0.2 m apart, not farther
        than R_safe = 0.36 m``) and one for the pairs not named; empty when the shape keeps A4.
    """
    p = _points(points)
    r_safe = _positive(safe_radius, "safe_radius")
    if len(p) < 2:
        return []
    close = close_robots(p, r_safe)
    if not close.pairs:
        return []
    tree = scipy.spatial.cKDTree(p)
    if close.pairs <= 10 * LISTED_PROBLEMS:
        pairs = tree.query_pairs(r_safe, output_type="ndarray")
    else:  # many: the nearest neighbours of the robots in a pair hold the closest pairs
        robots = close.robots[:100_000]
        _, idx = tree.query(p[robots], k=min(len(p), LISTED_PROBLEMS + 2))
        pairs = np.array([(a, b) for a, row in zip(robots, idx, strict=True) for b in row if a != b])
        pairs = np.unique(np.sort(pairs, axis=1), axis=0)
    length = np.linalg.norm(p[pairs[:, 0]] - p[pairs[:, 1]], axis=1)
    pairs, length = pairs[length <= r_safe], length[length <= r_safe]
    order = np.lexsort((pairs[:, 1], pairs[:, 0], length))[:LISTED_PROBLEMS]
    out = [
        f"points {pairs[k, 0]} and {pairs[k, 1]} are {length[k]:.4g} m apart, not farther than "
        f"R_safe = {r_safe:g} m (A4)"
        for k in order
    ]
    if close.pairs > len(out):
        out.append(f"{close.pairs - len(out)} more pair(s) of points are not farther apart than R_safe = {r_safe:g} m")
    return out
