"""The Storyboard panel and the stage's storyboard drawing, called from Python on a real viser server
(no browser): setting a GUI value runs its callback inline, as a browser's does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

import core
from app import viser_compat
from core.geometry import shapes

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def same_points(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as sets of points, to 0.1 mm (every point of each is that close to one of the other)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        return False
    return max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max()) < 1e-4


@pytest.fixture
def designer(make_designer):
    return make_designer(autosave=None)


def test_add_a_shape_from_the_panel_then_time_it_and_see_it_on_the_stage(designer):
    session, panel = designer.session, designer.storyboard
    red = session.document.ids[0]
    m = session.document.scenario.groups[0].size
    panel.kind.value = "line"
    panel.spacing.value = 0.8
    panel.at.value = 30.0
    panel.new_morph.value = 12.0
    panel.add.value = True  # a click
    g = session.document.doc["groups"][0]
    assert session.document.doc["format"] == core.files.scenario_file.FORMAT_2
    assert [(k["time"], k["morph"]) for k in g["shapes"]] == [(0.0, 0.0), (30.0, 12.0)]
    designer.render_now()
    assert panel.selected == 1 and panel.key.value.startswith("1: line 0.8 m at 30 s")
    panel.time.value = 25.0
    panel.morph.value = 6.0
    assert [(k["time"], k["morph"]) for k in session.document.doc["groups"][0]["shapes"]] == [(0.0, 0.0), (25.0, 6.0)]
    designer.render_now()
    assert "| 1 | line 0\\.8 m | 25 | 6 |" in panel.table.content  # markdown-escaped
    # The slider is marked at the key's time; the ghosts are the line, at red's desired position then.
    ends = [0.0, session.document.scenario.duration]  # the slider's ends are marked too
    assert [value for value, _ in viser_compat.marks_of(designer.playback.time)] == [ends[0], 25.0, ends[1]]
    ghosts = designer.layer._next_shape
    assert ghosts.visible and len(ghosts.batched_positions) == m
    scenario = session.document.scenario
    centre = scenario.groups[0].path.evaluate(25.0)[0]
    placed = np.asarray(ghosts.batched_positions)[:, :2] - centre
    assert same_points(placed, shapes.template("line", m, 0.8))  # the assignment orders the robots
    # The assignment lines: one per robot, from it to its own place (robot j to P_1[j]).
    panel.lines.value = True
    designer.render_now()
    lines = np.asarray(designer.layer._segments["/assignment"][0].points)
    assert lines.shape == (m, 2, 3)
    start = scenario.groups[0].start + scenario.groups[0].formation
    np.testing.assert_allclose(lines[:, 0, :2], start, atol=1e-4)
    offsets = core.geometry.storyboard.composed_offsets(scenario.groups[0])
    np.testing.assert_allclose(lines[:, 1, :2], offsets[1] + centre, atol=1e-4)
    # A refused edit names the reason and keeps the value.
    revision = session.revision
    panel.morph.value = 40.0  # would start before the start
    assert session.revision == revision
    designer.render_now()
    assert panel.morph.value == 6.0
    # Undo twice and once more: back to format 1, no marks, no ghosts.
    for _ in range(3):
        session.undo()
    designer.render_now()
    assert session.document.doc["format"] == core.files.scenario_file.FORMAT
    assert viser_compat.marks_of(designer.playback.time) == [] and not designer.layer._next_shape.visible
    assert red == session.document.ids[0]


def test_capture_current_positions_as_a_shape(designer):
    session, panel = designer.session, designer.storyboard
    blue = session.document.scenario.groups[1]
    panel.session.select(group=session.document.ids[1])
    designer.render_now()
    panel.kind.value = "capture current positions"
    panel.add.value = True
    key = session.document.doc["groups"][1]["shapes"][1]
    start = blue.start + blue.formation
    np.testing.assert_allclose(key["captured"], start - start.mean(axis=0), atol=1e-6)


def test_a_morph_that_breaks_a4_is_flagged_with_the_others(designer):
    """The notes' construction: a line spaced d (R_safe < d < 1.3 R_safe) turned by 80 degrees about
    its centre: halfway, neighbours are d cos 40 deg apart, inside R_safe. Built in the panel, the
    flag appears in the Flags panel at the morph's middle and its robots are ringed."""
    session, panel = designer.session, designer.storyboard
    red = session.document.ids[0]
    r_safe = session.document.scenario.params.safe_radius
    d = 1.1 * r_safe
    assert d * np.cos(np.radians(40)) < r_safe
    session.edit("set_template", red, "line", count=6, spacing=d)
    panel.kind.value = "line"
    panel.spacing.value = round(d, 4)
    panel.heading.value = 80.0
    panel.at.value = 40.0
    panel.new_morph.value = 10.0
    panel.add.value = True
    assert len(session.document.doc["groups"][0]["shapes"]) == 2
    player = session.player
    player.set_speed(float("inf"))
    player.play()
    assert player.wait(120)
    designer.render_now()
    a4 = [f for f in player.flags if f.check == "A4" and f.robots and f.robots[0].startswith("red/")]
    assert a4, [f"{f.check} {f.t_start} {f.detail}" for f in player.flags]
    # Inside R_safe on an interval about the middle of the morph [30, 40] s (the profile is symmetric).
    assert any(30 < f.t_start < 35 < f.t_end < 40 and abs(f.t_start + f.t_end - 70) < 1e-6 for f in a4), [
        (f.t_start, f.t_end) for f in a4
    ]
    labels = [b.label for b in designer.flags._buttons]
    assert any(label.startswith("A4 · t = 3") for label in labels), labels
    assert "A4" in designer.flags.summary.content
    assert designer.layer._halo.visible  # the robots of the flags are ringed


def test_text_and_explicit_points_from_the_panel(designer):
    session, panel = designer.session, designer.storyboard
    red = session.document.ids[0]
    session.edit("set_template", red, "line", count=24, spacing=0.5)
    panel.kind.value = "text"
    panel.text.value = "A"
    panel.spacing.value = 0.45
    panel.add.value = True
    group = session.document.scenario.groups[0]
    assert session.document.doc["groups"][0]["shapes"][1]["text"] == {"text": "A", "spacing": 0.45}
    letter = group.keys[1].offsets
    assert letter.shape == (24, 2) and shapes.min_spacing(letter)[0] > 0.45  # the group's 24, spaced as asked
    # Explicit points: bad JSON is refused before any edit; the right count is accepted.
    revision = session.revision
    panel.kind.value = "points"
    panel.points.value = "[[0, 0], [1"
    panel.add.value = True
    assert session.revision == revision
    points = [[0.6 * k, 0.0] for k in range(24)]
    panel.points.value = str(points)
    panel.add.value = True
    assert session.document.doc["groups"][0]["shapes"][2] == {"time": 40.0, "morph": 10.0, "points": points}


def test_the_mass_game_preset_in_the_designer(make_designer):
    """The storyboard preset loads in the designer: every group's shapes (three pictures and the lanes of its
    pass-through) in its panel, the slider marked at the key times, and at t = 0 each group's ghosts at its
    second shape, placed at the group's desired position then (the path's point at that time, and the
    composed offsets)."""
    scenario = core.load_scenario(PRESETS / "mass-game.json")
    app = make_designer(scenario, autosave=None)
    session = app.session
    document = session.document
    assert document.doc["format"] == core.files.scenario_file.FORMAT_2
    for gid, g in zip(document.ids, scenario.groups, strict=True):
        app.local.person.select(group=gid)
        app.render_now()
        assert f"Storyboard of **{g.name}**: {len(g.keys)} shapes" in app.storyboard.title.content
        assert len(g.keys) == 4 and g.keys[1].transit  # the lanes, then M A S S and circles
    times = sorted({key.time for g in scenario.groups for key in g.keys[1:]})
    ends = {0.0, scenario.duration}
    assert [value for value, _ in viser_compat.marks_of(app.playback.time)] == sorted(set(times) | ends)
    ghosts = np.asarray(app.layer._next_shape.batched_positions)[:, :2]
    start = 0
    for g, doc in zip(scenario.groups, document.doc["groups"], strict=True):
        t_1 = doc["shapes"][1]["time"]
        # mass-game's lanes are due while the group walks its timed path: the centre is the path's point then.
        centre, _, _ = g.path.evaluate(t_1)
        assert not np.allclose(centre, doc["path"]["waypoints"][0]["at"])  # on its way, not at a waypoint
        mine = ghosts[start : start + g.size] - centre
        start += g.size
        assert same_points(mine, g.keys[1].offsets), g.name  # the second picture's places, whoever takes which
    assert start == len(ghosts)


def test_a_page_opened_later_shows_the_shared_stage_options_as_they_are(designer):
    """The stage options are the shared stage's: a page opened (or reloaded) after someone turned the
    assignment lines on must show them ticked, not the defaults (found in the wave-3 trial)."""
    from app.designer.view import View

    designer.storyboard.lines.value = True
    designer.storyboard.ghosts.value = False
    designer.params.trails.value = True
    designer.params.safe.value = True
    stage = designer.stage
    assert (stage.show_assignment, stage.show_next_shape, stage.show_trails, stage.show_safe_circles) == (
        True, False, True, True)  # fmt: skip
    later = View(designer, None, designer.server.gui, designer.server.scene)  # a second page's panels
    assert later.storyboard.lines.value is True and later.storyboard.ghosts.value is False
    assert later.params.trails.value is True and later.params.safe.value is True


def late_program() -> dict:
    """One group of 8: a ring due at 60 s after a 30 m step with Table 1's gains (late by some 145 s), held
    to the end; the path holds still."""
    grid = [[float(x), float(y)] for y in (-0.5, 0.5) for x in (-1.5, -0.5, 0.5, 1.5)]
    ring = [[1.3 * np.cos(a), 1.3 * np.sin(a)] for a in np.linspace(0.0, 2 * np.pi, 8, endpoint=False)]
    group = {"name": "g", "graph": "path", "start": [0.0, 0.0],
             "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [30.0, 0.0]}]},
             "shapes": [{"time": 0.0, "morph": 0.0, "points": grid}, {"time": 60.0, "morph": 20.0, "points": ring}]}
    return {"format": "massgame.scenario/2", "name": "late", "duration": 250.0, "groups": [group]}  # fmt: skip


def test_the_storyboard_tab_lists_each_picture_and_the_slider_marks_a_late_one(designer):
    session = designer.session
    session.load_document(late_program())
    player = session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(120)
    designer.render_now()
    (found,) = player.summary["pictures"]
    # Independent of the checker: the first state from t_k on at which every robot is within 0.09 m of
    # its place zbar^d + P_k; the path holds at (30, 0), the slots are the ring's points.
    run = player.run
    k = run.t >= 60.0 - 1e-9
    ring = np.array(late_program()["groups"][0]["shapes"][1]["points"])
    from scipy.optimize import linear_sum_assignment

    grid = np.array(late_program()["groups"][0]["shapes"][0]["points"])
    rows, cols = linear_sum_assignment(((grid[:, None] - ring[None]) ** 2).sum(axis=2))
    places = np.array([30.0, 0.0]) + ring[cols[np.argsort(rows)]]
    far = np.linalg.norm(run.z[k] - places[None], axis=2).max(axis=1)
    stood = float(run.t[k][np.argmax(far <= 0.09)])
    assert found["stood_at"] == stood and found["late_s"] == pytest.approx(stood - 60.0)
    table = designer.storyboard.pictures.content
    assert "| g | 1 | 60 |" in table and f"| {stood:g} |" in table and f"late by {stood - 60.0:g} s" in table
    marks = viser_compat.marks_of(designer.playback.time)
    assert [m for m in marks if m[0] not in (0.0, session.document.scenario.duration)] == [
        (60.0, f"60 s late +{stood - 60.0:g} s")]  # fmt: skip
    # The stage's ghosts show where the picture should be while it holds (at t = 100 s: on the path's point).
    session.show_frame(1000)
    designer.render_now()
    ghosts = np.asarray(designer.layer._next_shape.batched_positions)[:, :2]
    assert same_points(ghosts, places) and designer.layer._next_shape.visible


def test_a_text_shape_says_how_many_robots_it_needs_and_offers_them(designer):
    """Issue 24 item 4: "HI" on the preset's 3 robots says the count it needs to read; the button gives the
    group that many robots (its start picture, spaced as before), one undoable edit."""
    session, panel = designer.session, designer.storyboard
    m = session.document.scenario.groups[0].size
    needed = shapes.robots_to_read("HI", spacing=1.0)
    assert m < needed
    panel.kind.value = "text"
    panel.spacing.value = 1.0
    panel.text.value = "HI"
    assert f"needs about **{needed} robots**" in panel.guide.content and f"has {m}" in panel.guide.content
    assert panel.use_count.visible and panel.use_count.label == f"Use {needed} robots"
    before = shapes.min_spacing(session.document.scenario.groups[0].formation)[0]
    panel.use_count.value = True  # a click
    group = session.document.scenario.groups[0]
    assert group.size == needed
    assert shapes.min_spacing(group.formation)[0] >= before - 1e-6  # not squeezed
    assert not panel.use_count.visible and f"has {needed}." in panel.guide.content
    panel.add.value = True  # the text picture, now on enough robots
    assert session.document.doc["groups"][0]["shapes"][-1]["text"] == {"text": "HI", "spacing": 1.0}
    assert session.document.scenario.groups[0].keys[-1].offsets.shape == (needed, 2)
    session.undo()
    session.undo()
    assert session.document.scenario.groups[0].size == m
    panel.kind.value = "circle"
    assert panel.guide.content == "" and not panel.use_count.visible


def test_the_next_pictures_marks_are_drawn_unlike_the_desired_positions(designer):
    """Issue 24 item 4: the next picture's ghosts are hollow pale diamonds flat on the ground, the desired
    positions round rings in the group's colour; the legend names both."""
    panel = designer.storyboard
    panel.kind.value = "line"
    panel.at.value = 30.0
    panel.add.value = True
    designer.render_now()
    ghosts, rings = designer.layer._next_shape, designer.layer._rings
    assert ghosts.visible
    assert len(ghosts.vertices) != len(rings.vertices)  # another outline: 4 corners, not a round ring
    flat = np.asarray(ghosts.vertices)
    assert np.ptp(flat[:, 2]) == 0.0  # a flat mark, not a ball
    g = np.asarray(ghosts.batched_colors, dtype=float)
    own = np.asarray(rings.batched_colors, dtype=float)[: len(g)]
    assert (g.mean(axis=1) > own.mean(axis=1) + 40).all()  # paler than the group's own colour
    assert "desired position" in panel.legend.content and "next picture" in panel.legend.content


def test_more_robots_for_a_text_start_keep_the_text(designer):
    """A newcomer's trial: with the start picture a text ('X'), "Use N robots" gave the group N robots but turned
    its start into a grid; the start stays the text, now on N robots."""
    session, panel = designer.session, designer.storyboard
    panel.kind.value = "text"
    panel.spacing.value = 1.0
    panel.text.value = "X"
    panel.selected = 0
    panel.replace.value = True  # shape 0 becomes the text
    assert session.document.doc["groups"][0]["shapes"][0]["text"]["text"] == "X"
    needed = shapes.robots_to_read("X", spacing=1.0)
    assert session.document.scenario.groups[0].size < needed and panel.use_count.visible
    panel.use_count.value = True  # a click
    start = session.document.doc["groups"][0]["shapes"][0]
    assert start == {**start, "text": {"text": "X", "spacing": 1.0, "count": needed}}
    assert session.document.scenario.groups[0].size == needed
