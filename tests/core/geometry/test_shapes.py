"""Shapes (core/geometry/shapes/): templates, text along glyph outlines, resampling, capture, and the A4
check of a shape. Distances are checked by brute force over every pair (scipy's pdist), not by the
k-d trees the module uses."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist, squareform

from core.geometry import shapes

R_SAFE = 0.36
SPACING = 1.2 * R_SAFE  # a designer's choice > R_safe


def brute_min(points: np.ndarray) -> float:
    return float(pdist(points).min())


def outline_fit(points: np.ndarray, text: str, height: float) -> tuple[float, float]:
    """How far the points are from the text's outline, and how far the outline is from the points.

    The outline is matplotlib's own polygon approximation of the glyphs (``to_polygons``), scaled
    to ``height`` (capital H) and placed on the points by a few nearest-point (ICP) translation
    steps: the points are centred by the module, so the translation is not known beforehand.

    Returns:
        (largest point-to-outline distance, largest outline-to-point distance), m.
    """
    from matplotlib.font_manager import FontProperties
    from matplotlib.textpath import TextPath

    prop = FontProperties(shapes.DEFAULT_FONT)
    h = TextPath((0, 0), "H", size=1, prop=prop).vertices[:, 1]
    scale = height / (h.max() - h.min())
    dense, normal = [], []
    for poly in TextPath((0, 0), text, size=1, prop=prop).to_polygons():
        for a, b in zip(poly[:-1], poly[1:], strict=True):
            k = max(1, math.ceil(np.hypot(*(b - a)) * scale / 0.002))  # samples 2 mm apart
            dense.append(a + np.arange(k)[:, None] / k * (b - a))
            n = np.array([a[1] - b[1], b[0] - a[0]]) / max(np.hypot(*(b - a)), 1e-12)
            normal.append(np.broadcast_to(n, (k, 2)))
    outline, normal = np.concatenate(dense) * scale, np.concatenate(normal)
    tree = scipy.spatial.cKDTree(outline)

    def middle(p: np.ndarray) -> np.ndarray:
        return (p.min(axis=0) + p.max(axis=0)) / 2

    shift = middle(outline) - middle(points)
    for _ in range(20):  # point-to-line ICP: the points slide along straight strokes otherwise
        _, idx = tree.query(points + shift)
        n = normal[idx]
        gap = ((outline[idx] - points - shift) * n).sum(axis=1)
        shift = shift + np.linalg.lstsq(n, gap, rcond=None)[0]
    on, _ = tree.query(points + shift)
    cover, _ = scipy.spatial.cKDTree(points + shift).query(outline)
    return float(on.max()), float(cover.max())


# ---------------------------------------------------------------------------------------------
# Text


@pytest.mark.parametrize("text", ["MASS", "GAME", "A", "88"])
def test_text_is_spaced_more_than_r_safe_and_centred(text):
    points = shapes.text_points(text, spacing=SPACING)
    assert points.ndim == 2 and points.shape[1] == 2 and len(points) >= 10
    assert brute_min(points) > SPACING > R_SAFE
    np.testing.assert_allclose(points.mean(axis=0), 0.0, atol=1e-9)
    assert shapes.a4_problems(points, R_SAFE) == []
    # The letters are DEFAULT_HEIGHT_SPACINGS spacings tall (capital height; 8 and S overshoot a little).
    height = points[:, 1].max() - points[:, 1].min()
    assert shapes.DEFAULT_HEIGHT_SPACINGS * SPACING * 0.98 <= height <= shapes.DEFAULT_HEIGHT_SPACINGS * SPACING * 1.05


@pytest.mark.parametrize("text", ["MASS", "GAME", "A", "88"])
def test_text_points_lie_on_the_glyph_outlines_and_cover_them(text):
    # The letters are recognisable: every point is on matplotlib's outline of the string, and no
    # stretch of outline is far from a point (a wrong glyph, a mirror image or scattered points fail).
    height = 4.0
    points = shapes.text_points(text, spacing=SPACING, height=height)
    on, cover = outline_fit(points, text, height)
    assert on < 0.015 * height  # on the outline (to_polygons' chords cut the curves by up to 1 %)
    assert cover < 1.5 * SPACING  # thinning leaves gaps at corners, never a missing stroke


def test_text_outline_check_fails_for_another_string():
    points = shapes.text_points("MASS", spacing=SPACING, height=4.0)
    on, cover = outline_fit(points, "GAME", 4.0)
    assert on > 0.1 * 4.0 and cover > 1.5 * SPACING


@pytest.mark.parametrize("text", ["MASS", "GAME", "A", "88"])
@pytest.mark.parametrize("count", [24, 40, 97])
def test_text_with_a_count_has_exactly_that_many_points(text, count):
    points = shapes.text_points(text, spacing=SPACING, count=count)
    assert points.shape == (count, 2)
    assert brute_min(points) > SPACING
    np.testing.assert_allclose(points.mean(axis=0), 0.0, atol=1e-9)
    height = points[:, 1].max() - points[:, 1].min()
    assert height >= 0.98 * shapes.MIN_HEIGHT_SPACINGS * SPACING


@pytest.mark.parametrize("text", ["B", "HI", "OK", "X", "massgame"])
@pytest.mark.parametrize("spacing", [0.5, 0.9, 1.0])
def test_the_count_a_text_needs_to_read_is_a_count_it_can_be_made_with(text, spacing):
    """The designer offers "Use N robots" with N = robots_to_read: a text picture of N robots must then be made
    (a 'B' at 1 m needed 35 and was refused: "room for 34 points")."""
    needed = shapes.robots_to_read(text, spacing=spacing)
    points = shapes.text_points(text, spacing=spacing, count=needed)
    assert points.shape == (needed, 2)
    assert brute_min(points) > spacing


def test_text_with_count_and_height_is_that_tall():
    points = shapes.text_points("E", spacing=SPACING, count=30, height=4.0)  # E: flat top and bottom
    assert points.shape == (30, 2) and brute_min(points) > SPACING
    assert points[:, 1].max() - points[:, 1].min() == pytest.approx(4.0, rel=0.02)
    on, _ = outline_fit(points, "E", 4.0)
    assert on < 0.04


def test_a_count_too_large_for_the_outline_is_refused_saying_how_many_fit():
    with pytest.raises(ValueError, match=r"count = 200 points cannot be spaced more than 0.5 m .*'A'.*room for (\d+)"):
        shapes.text_points("A", spacing=0.5, count=200, height=2.0)
    # The number it names does fit.
    with pytest.raises(ValueError) as err:
        shapes.text_points("A", spacing=0.5, count=200, height=2.0)
    room = int(str(err.value).split("room for ")[1].split()[0])
    assert 5 < room < 200
    assert shapes.text_points("A", spacing=0.5, count=room, height=2.0).shape == (room, 2)


def test_two_lines_of_text_stack():
    one = shapes.text_points("AB", spacing=SPACING, height=3.0)
    two = shapes.text_points("A\nB", spacing=SPACING, height=3.0)
    assert brute_min(two) > SPACING
    w1, h1 = np.ptp(one, axis=0)
    w2, h2 = np.ptp(two, axis=0)
    assert h2 > 1.8 * h1 and w2 < 0.7 * w1


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"text": "", "spacing": 0.5}, "text is empty"),
        ({"text": "  \n ", "spacing": 0.5}, "text is empty"),
        ({"text": "A", "spacing": 0.5, "count": 0}, "count must be at least 1, got 0"),
        ({"text": "A", "spacing": 0.5, "count": -3}, "count must be at least 1"),
        ({"text": "A", "spacing": 0.5, "count": 2.5}, "count must be a whole number"),
        ({"text": "A", "spacing": 0.5, "count": True}, "count must be a whole number"),
        ({"text": "A", "spacing": 0.0}, "spacing must be positive, got 0.0"),
        ({"text": "A", "spacing": float("nan")}, "spacing must be positive"),
        ({"text": "A", "spacing": 0.5, "height": -1.0}, "height must be positive"),
        ({"text": "A" * 201, "spacing": 0.5}, "201 characters, over the limit of 200"),
        ({"text": "A\u6f22", "spacing": 0.5}, "CJK UNIFIED IDEOGRAPH-6F22.* has no glyph in font"),
        ({"text": "A", "spacing": 0.5, "font": "No Such Font Family 123"}, "is not installed"),
        ({"text": 5, "spacing": 0.5}, "text must be a string"),
        ({"text": "MASS", "spacing": 0.01, "height": 200.0}, "points, over the limit of 50000 per shape"),
    ],
)
def test_text_refuses_bad_input_with_a_clear_message(kwargs, message):
    text = kwargs.pop("text")
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        shapes.text_points(text, **kwargs)


def test_text_keeps_matplotlib_off_the_controller_import_chain():
    import subprocess
    import sys

    code = (
        "import sys, core.control.controller, core.sim.stepper, core.geometry.shapes, core.checks.static\n"
        "assert not [m for m in sys.modules if m.startswith('matplotlib')], 'matplotlib imported'\n"
        "core.geometry.shapes.template('grid', 4, 1.0)\n"
        "assert not [m for m in sys.modules if m.startswith('matplotlib')], 'matplotlib imported by template'\n"
        "core.geometry.shapes.text_points('A', spacing=0.5)\n"
        "assert 'matplotlib.textpath' in sys.modules\n"  # the check can see matplotlib when it is there
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr


# ---------------------------------------------------------------------------------------------
# Templates


@pytest.mark.parametrize("kind", shapes.TEMPLATES)
@pytest.mark.parametrize("count", [1, 2, 3, 7, 24, 50])
def test_templates_have_the_count_the_spacing_and_the_centre(kind, count):
    points = shapes.template(kind, count, 0.8, heading=30.0)
    assert points.shape == (count, 2)
    np.testing.assert_allclose(points.mean(axis=0), 0.0, atol=1e-9)
    if count > 1:
        assert brute_min(points) == pytest.approx(0.8, rel=1e-9)


def test_heading_turns_the_template_and_grid_options():
    flat = shapes.template("line", 3, 1.0)
    turned = shapes.template("line", 3, 1.0, heading=90.0)
    np.testing.assert_allclose(flat, [[-1, 0], [0, 0], [1, 0]], atol=1e-12)
    np.testing.assert_allclose(turned, [[0, -1], [0, 0], [0, 1]], atol=1e-12)
    assert np.ptp(shapes.template("grid", 12, 1.0, rows=2), axis=0) == pytest.approx([5.0, 1.0])
    assert np.ptp(shapes.template("grid", 12, 1.0, cols=2), axis=0) == pytest.approx([1.0, 5.0])
    assert np.ptp(shapes.template("grid", 12, 1.0, rows=3, cols=4), axis=0) == pytest.approx([3.0, 2.0])
    assert np.ptp(shapes.template("grid", 10, 1.0), axis=0) == pytest.approx([3.0, 2.0])  # 4 + 4 + 2 centred


@pytest.mark.parametrize(
    ("args", "kw", "message"),
    [
        (("star", 5, 1.0), {}, "unknown template 'star'; expected one of grid, line, circle, wedge, disc"),
        (("line", 0, 1.0), {}, "count must be at least 1"),
        (("line", 5, -1.0), {}, "spacing must be positive"),
        (("line", 5, 1.0), {"rows": 2}, "template 'line' takes no rows"),
        (("grid", 5, 1.0), {"rows": 2, "cols": 2}, "a grid of 2 x 2 holds 4 robots, not count = 5"),
        (("grid", 5, 1.0), {"rows": 0}, "a grid's rows must be a whole number >= 1"),
        (("circle", 5, 1.0), {"heading": "north"}, "heading must be a number of degrees"),
        (("disc", 60_000, 1.0), {}, "over the limit of 50000 points per shape"),
    ],
)
def test_templates_refuse_bad_input(args, kw, message):
    with pytest.raises(ValueError, match=message):
        shapes.template(*args, **kw)


# ---------------------------------------------------------------------------------------------
# Resampling


@pytest.mark.parametrize(
    ("shape", "count", "at_least"),
    [
        # Fewer robots: a subset, spaced at least as widely; for a ring, every other robot (chord 1.99).
        (shapes.template("circle", 40, 1.0), 20, 1.99),
        (shapes.template("circle", 40, 1.0), 39, 1.0),
        (shapes.template("grid", 25, 1.0), 10, 1.4),
        # More robots: along the shape; a ring of 40 to 80 can at best halve its chord (0.5).
        (shapes.template("circle", 40, 1.0), 41, 0.8),
        (shapes.template("circle", 40, 1.0), 80, 0.45),
        (shapes.template("line", 10, 1.0), 19, 0.45),  # 0.5 at best; candidates every 1/13 m
        (shapes.template("grid", 25, 1.0), 50, 0.4),
    ],
)
def test_resample_keeps_the_count_and_the_spacing(shape, count, at_least):
    out = shapes.resample(shape, count)
    assert out.shape == (count, 2)
    assert brute_min(out) >= at_least - 1e-9
    np.testing.assert_allclose(out.mean(axis=0), shape.mean(axis=0), atol=1e-9)


def test_resample_to_fewer_is_a_subset_spaced_at_least_as_widely():
    text = shapes.text_points("MASS", spacing=SPACING)
    out = shapes.resample(text + [3.0, -1.0], 60)
    assert out.shape == (60, 2)
    centre = (text + [3.0, -1.0]).mean(axis=0)
    np.testing.assert_allclose(out.mean(axis=0), centre, atol=1e-9)
    back = out - out.mean(axis=0) + centre  # the subset, before the re-centring
    moved = back - (out - out.mean(axis=0))
    assert np.allclose(moved, moved[0])
    d = squareform(pdist(np.vstack([out, text + [3.0, -1.0]])))[:60, 60:]
    shift = (text + [3.0, -1.0])[d.argmin(axis=1)] - out  # every point is an input point, shifted alike
    np.testing.assert_allclose(shift, np.broadcast_to(shift[0], shift.shape), atol=1e-9)
    assert brute_min(out) >= brute_min(text)
    # Better than keeping every k-th point, and than a random subset.
    rng = np.random.default_rng(3)
    assert brute_min(out) >= brute_min(text[:: len(text) // 60][:60])
    assert brute_min(out) > brute_min(text[rng.choice(len(text), 60, replace=False)])


def test_resample_to_more_text_robots_stays_on_the_letters_and_off_the_gaps():
    text = shapes.text_points("MA", spacing=SPACING, height=3.0)
    out = shapes.resample(text, 2 * len(text))
    assert out.shape == (2 * len(text), 2)
    assert brute_min(out) > 0.35 * SPACING  # about half the spacing, for twice the robots
    # New robots lie on segments between close old ones, never in the gap between the letters.
    nearest, _ = scipy.spatial.cKDTree(text).query(out)
    assert nearest.max() < 2.0 * SPACING


def test_resample_same_count_is_unchanged_and_bad_input_is_refused():
    ring = shapes.template("circle", 12, 1.0)
    np.testing.assert_array_equal(shapes.resample(ring, 12), ring)
    with pytest.raises(ValueError, match="count must be at least 1, got 0"):
        shapes.resample(ring, 0)
    with pytest.raises(ValueError, match="over the limit of 3000 robots for resampling"):
        shapes.resample(ring, 3001)
    with pytest.raises(ValueError, match="points is empty"):
        shapes.resample(np.zeros((0, 2)), 3)
    with pytest.raises(ValueError, match="all coincide cannot be spread over 5 robots"):
        shapes.resample([[1.0, 2.0]], 5)
    with pytest.raises(ValueError, match=r"points\[1\] is not finite"):
        shapes.resample([[0.0, 0.0], [np.nan, 1.0]], 1)
    with pytest.raises(ValueError, match=r"\(m, 2\) array of x, y, got shape \(3,\)"):
        shapes.resample([1.0, 2.0, 3.0], 2)


# ---------------------------------------------------------------------------------------------
# Capture


def test_capture_centres_the_positions_and_keeps_the_order():
    rng = np.random.default_rng(5)
    positions = rng.uniform(-20, 40, (30, 2))
    shape = shapes.capture(positions)
    np.testing.assert_allclose(shape.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(shape + positions.mean(axis=0), positions, atol=1e-12)
    np.testing.assert_allclose(shapes.capture(shape), shape, atol=1e-12)
    with pytest.raises(ValueError, match=r"positions\[2\] is not finite"):
        shapes.capture([[0, 0], [1, 1], [np.inf, 0]])
    with pytest.raises(ValueError, match="positions is empty"):
        shapes.capture(np.zeros((0, 2)))


# ---------------------------------------------------------------------------------------------
# The check against A4


@settings(max_examples=60, deadline=None)
@given(
    st.integers(min_value=2, max_value=60),
    st.integers(min_value=0, max_value=2**32 - 1),
    st.booleans(),
)
def test_min_spacing_is_the_brute_force_closest_pair(m, seed, with_twins):
    rng = np.random.default_rng(seed)
    points = np.round(rng.uniform(-3, 3, (m, 2)), 2)  # rounding makes ties and twins likely
    if with_twins:
        points[rng.integers(m)] = points[rng.integers(m)]
    d, i, j = shapes.min_spacing(points)
    brute = squareform(pdist(points)) + np.diag(np.full(m, np.inf))
    assert d == pytest.approx(brute.min(), abs=1e-12)
    assert 0 <= i < j < m and math.dist(points[i], points[j]) == pytest.approx(d, abs=1e-12)


def test_min_spacing_of_one_point():
    assert shapes.min_spacing([[1.0, 1.0]]) == (math.inf, -1, -1)


def test_a4_problems_name_the_closest_pairs_like_brute_force():
    rng = np.random.default_rng(8)
    points = rng.uniform(0, 3, (40, 2))
    problems = shapes.a4_problems(points, R_SAFE)
    d = squareform(pdist(points))
    i, j = np.triu_indices(len(points), k=1)
    close = d[i, j] <= R_SAFE
    order = np.argsort(d[i, j][close], kind="stable")[: shapes.LISTED_PROBLEMS]
    named = [f"points {a} and {b} are" for a, b in zip(i[close][order], j[close][order], strict=True)]
    assert [p.split(" are ")[0] + " are" for p in problems[: len(named)]] == named
    assert problems[-1].startswith(f"{int(close.sum()) - len(named)} more pair(s)")


def test_a4_problems_of_a_line():
    assert shapes.a4_problems(shapes.template("line", 10, 0.37), R_SAFE) == []
    tight = shapes.a4_problems(shapes.template("line", 3, 0.3), R_SAFE)
    assert tight == [
        "points 0 and 1 are 0.3 m apart, not farther than R_safe = 0.36 m (A4)",
        "points 1 and 2 are 0.3 m apart, not farther than R_safe = 0.36 m (A4)",
    ]
    # Exactly R_safe apart breaks A4 (it asks for more than R_safe).
    assert shapes.a4_problems([[0.0, 0.0], [0.36, 0.0]], 0.36) == [
        "points 0 and 1 are 0.36 m apart, not farther than R_safe = 0.36 m (A4)"
    ]
    with pytest.raises(ValueError, match="safe_radius must be positive"):
        shapes.a4_problems([[0.0, 0.0]], 0.0)


def test_a4_problems_of_a_dense_blob_are_bounded_and_counted():
    rng = np.random.default_rng(9)
    points = rng.uniform(0, 1.0, (2_000, 2))
    problems = shapes.a4_problems(points, R_SAFE)
    d = pdist(points)
    assert len(problems) == shapes.LISTED_PROBLEMS + 1
    assert problems[-1].startswith(f"{int((d <= R_SAFE).sum()) - shapes.LISTED_PROBLEMS} more pair(s)")
    closest = float(problems[0].split(" are ")[1].split(" m ")[0])
    assert closest == pytest.approx(d.min(), rel=1e-3)


# ---------------------------------------------------------------------------------------------
# Shapes in a format-2 file (core.files.scenario_file resolves text and template keys with these functions)


def storyboard_doc(second_key: dict) -> dict:
    return {
        "format": "massgame.scenario/2",
        "name": "shapes in a file",
        "duration": 20.0,
        "groups": [
            {
                "name": "a",
                "shapes": [
                    {"time": 0, "morph": 0, "template": {"kind": "grid", "spacing": 0.6, "rows": 4, "cols": 10}},
                    {"time": 15, "morph": 10, **second_key},
                ],
                "graph": "path",
                "start": [0.0, 0.0],
                "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
            }
        ],
    }


def test_a_file_key_from_text_or_a_template_is_the_shape_these_functions_make():
    from core.files import scenario_file

    sc = scenario_file.scenario_from_data(storyboard_doc({"text": {"text": "A", "spacing": 0.6}}))
    keys = sc.groups[0].keys
    np.testing.assert_allclose(keys[0].offsets, shapes.template("grid", 40, 0.6, rows=4, cols=10), atol=1e-12)
    np.testing.assert_allclose(keys[1].offsets, shapes.text_points("A", spacing=0.6, count=40), atol=1e-12)
    sc = scenario_file.scenario_from_data(storyboard_doc({"template": {"kind": "disc", "spacing": 0.6}}))
    np.testing.assert_allclose(sc.groups[0].keys[1].offsets, shapes.template("disc", 40, 0.6), atol=1e-12)


def test_a_text_key_that_cannot_hold_the_group_is_refused_with_its_place():
    from core.errors import ScenarioError
    from core.files import scenario_file

    with pytest.raises(ScenarioError, match=r"groups\[0\]\.shapes\[1\]\.text: count = 40 points cannot be spaced"):
        scenario_file.scenario_from_data(storyboard_doc({"text": {"text": "i", "spacing": 0.6, "height": 1.0}}))
    with pytest.raises(ScenarioError, match=r"groups\[0\]\.shapes\[1\]\.template: unknown template 'star'"):
        scenario_file.scenario_from_data(storyboard_doc({"template": {"kind": "star", "spacing": 0.6}}))
