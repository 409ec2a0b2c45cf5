"""The designer's storyboard commands (issue 15): add, time, morph, shape, reorder and delete keys,
each undoable and redoable, refused edits that change nothing, and the format a document saves as."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from app.designer.document import Document, EditRefused
from app.designer.session import Session
from core.files import scenario_file
from core.geometry import shapes
from core.geometry.storyboard import Formation
from core.model.scenario import Swarm

CIRCLE = {"template": {"kind": "circle", "spacing": 1.0}}
GRID = {"template": {"kind": "grid", "spacing": 1.0, "cols": 3}}


def line_program() -> tuple[Document, int]:
    """One group of six robots in a line, 1 m apart (format 1)."""
    doc, gid = Document.new().edit("add_group", None, "line", start=(0.0, 0.0), count=6, spacing=1.0)
    assert doc.doc["format"] == scenario_file.FORMAT
    return doc, gid


def key_times(doc: Document, gi: int = 0) -> list[tuple[float, float]]:
    return [(k["time"], k["morph"]) for k in doc.doc["groups"][gi]["shapes"]]


def same_points(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as sets of points, to 1 um (the assignment decides the order)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and max(cKDTree(b).query(a)[0].max(), cKDTree(a).query(b)[0].max()) < 1e-6


def test_a_second_key_makes_format_2_and_the_run_morphs_into_it():
    doc, gid = line_program()
    doc, k = doc.edit("add_key", gid, CIRCLE)
    assert k == 1 and doc.doc["format"] == scenario_file.FORMAT_2
    assert key_times(doc) == [(0.0, 0.0), (20.0, 10.0)]  # DEFAULT_KEY_GAP, DEFAULT_MORPH
    group = doc.scenario.groups[0]
    assert len(group.keys) == 2
    assert same_points(group.keys[1].offsets, shapes.template("circle", 6, 1.0))  # the group's six, by default
    # sigma(t) at the key's time is the circle, and it still is the line when the morph starts.
    swarm = Swarm.from_scenario(doc.scenario)
    formation = Formation(doc.scenario, swarm)
    assert same_points(formation(20.0)[0], shapes.template("circle", 6, 1.0))
    assert same_points(formation(10.0)[0], shapes.template("line", 6, 1.0))
    assert not same_points(formation(15.0)[0], formation(20.0)[0])
    # Saved, it is format 2, and it loads back the same.
    text = scenario_file.dumps(doc.scenario)
    assert json.loads(text)["format"] == scenario_file.FORMAT_2
    again = scenario_file.parse_scenario(text, "saved.json")
    assert Document.from_scenario(again).same_content(doc)


def test_time_morph_shape_and_order_edits():
    doc, gid = line_program()
    doc, _ = doc.edit("add_key", gid, CIRCLE)
    doc, k = doc.edit("add_key", gid, GRID, time=50.0, morph=5.0)
    assert k == 2 and key_times(doc) == [(0.0, 0.0), (20.0, 10.0), (50.0, 5.0)]
    doc, k = doc.edit("add_key", gid, {"points": [[x, 0.0] for x in (-5, -3, -1, 1, 3, 5)]}, time=35.0)
    assert k == 2 and key_times(doc) == [(0.0, 0.0), (20.0, 10.0), (35.0, 10.0), (50.0, 5.0)]  # where 35 s falls
    doc, _ = doc.edit("set_key_time", gid, 1, 22.0)
    doc, _ = doc.edit("set_key_morph", gid, 1, 4.0)
    assert key_times(doc)[1] == (22.0, 4.0)
    doc, _ = doc.edit("set_key_shape", gid, 3, {"template": {"kind": "wedge", "spacing": 1.0}})
    assert doc.doc["groups"][0]["shapes"][3]["template"]["kind"] == "wedge"
    # Reordering moves shapes between the places; the times and morphs stay with their places.
    kinds = lambda d: [next(k for k in ("points", "template") if k in key) for key in d.doc["groups"][0]["shapes"]]  # noqa: E731
    before = key_times(doc)
    doc, _ = doc.edit("move_key", gid, 3, 1)
    assert key_times(doc) == before
    assert [key.get("template", {}).get("kind") for key in doc.doc["groups"][0]["shapes"]] == [
        None, "wedge", "circle", None
    ]  # fmt: skip
    # Into the start: the template gets the group's robot count (the first shape sets it), and the
    # group's formation is that shape.
    doc, _ = doc.edit("move_key", gid, 2, 0)
    first = doc.doc["groups"][0]["shapes"][0]
    assert first["template"] == {"kind": "circle", "spacing": 1.0, "count": 6, "heading": 0.0}
    assert same_points(doc.scenario.groups[0].formation, shapes.template("circle", 6, 1.0))
    assert kinds(doc) == ["template", "points", "template", "points"]
    doc, _ = doc.edit("delete_key", gid, 1)
    assert key_times(doc) == [(0.0, 0.0), (35.0, 10.0), (50.0, 5.0)]


@pytest.mark.parametrize(
    ("edit", "args", "words"),
    [
        ("set_key_time", (1, 60.0), "would not come before shape 2 at 50 s: shapes stay in time order"),
        ("set_key_time", (2, 15.0), "would not come after shape 1 at 20 s: shapes stay in time order"),
        ("set_key_time", (1, 42.0), "would overlap the morph into shape 2, which starts at 40 s"),
        ("set_key_morph", (2, 40.0), "would start at 10 s, before shape 1 is reached at 20 s: morphs cannot overlap"),
        ("set_key_morph", (1, -1.0), "must be 0 or more"),
        ("set_key_time", (0, 3.0), "shape 0 of 'group1' is its start"),
        ("delete_key", (0,), "shape 0 of 'group1' is its start"),
        ("delete_key", (5,), "has no shape 5 (it has shapes 0 to 2)"),
        ("add_key", ({"points": [[0.0, 0.0]]},), "1 points, but the group has 6 robots"),
        ("add_key", ({"square": {}},), "a shape is one of points, template, text, captured"),
        ("add_key", (CIRCLE, 25.0, 10.0), "would start at 15 s, before shape 1 is reached at 20 s"),
        ("add_key", (CIRCLE, 45.0, 1.0), "reached at 45 s would overlap the morph into shape 3, which starts at 40 s"),
        ("add_key", (CIRCLE, 20.0), "shape 1 of 'group1' is reached at 20 s already: two shapes cannot share a time"),
        ("add_key", (CIRCLE, -1.0), "shape 0 of 'group1' is its start at 0 s: a new shape comes after it"),
        ("set_key_shape", (1, {"template": {"kind": "star", "spacing": 1.0}}), "unknown template 'star'"),
        ("add_robot", ((9.0, 9.0),), "group 'group1', shape 2, points: 6 points, but the group has 7 robots"),
    ],
)
def test_refused_edits_say_why_and_change_nothing(edit, args, words):
    doc, gid = line_program()
    doc, _ = doc.edit("add_key", gid, CIRCLE)
    doc, _ = doc.edit("add_key", gid, {"points": [[x, 1.0] for x in range(6)]}, time=50.0)
    session = Session(doc)
    try:
        revision, before = session.revision, session.document
        with pytest.raises(EditRefused) as err:
            session.edit(edit, gid, *args)
        assert words in str(err.value), str(err.value)
        assert session.revision == revision and session.document is before
    finally:
        session.close()


def test_a_jump_that_mixes_up_the_formation_is_refused():
    doc, gid = line_program()
    doc, _ = doc.edit("add_key", gid, {"template": {"kind": "circle", "spacing": 3.0}})
    with pytest.raises(EditRefused, match=r"zero-length morph jumps the formation mix-up index .*condition \(6\)"):
        doc.edit("set_key_morph", gid, 1, 0.0)


def test_undo_and_redo_every_key_edit_back_to_format_1(tmp_path):
    doc, gid = line_program()
    session = Session(doc, tmp_path / "autosave.json")
    try:
        steps = [
            ("add_key", (gid, CIRCLE)),
            ("add_key", (gid, GRID), {"time": 50.0}),
            ("set_key_time", (gid, 1, 25.0)),
            ("set_key_morph", (gid, 2, 3.0)),
            ("set_key_shape", (gid, 1, {"template": {"kind": "wedge", "spacing": 1.0}})),
            ("move_key", (gid, 2, 1)),
            ("delete_key", (gid, 2)),
        ]
        revisions = [session.document]
        for op, args, *kw in steps:
            session.edit(op, *args, **(kw[0] if kw else {}))
            revisions.append(session.document)
        assert session.replay().same_content(session.document)
        for k in range(len(steps), 0, -1):
            session.undo()
            assert session.document.same_content(revisions[k - 1]), steps[k - 1]
        assert session.document.doc["format"] == scenario_file.FORMAT  # no storyboard: format 1 again
        assert session.document.same_content(doc)
        for k in range(1, len(steps) + 1):
            session.redo()
            assert session.document.same_content(revisions[k]), steps[k - 1]
        assert session.wait_autosaved()
        saved = json.loads((tmp_path / "autosave.json").read_text())
        assert saved["format"] == scenario_file.FORMAT_2 and len(saved["groups"][0]["shapes"]) == 2
    finally:
        session.close()


def test_formation_edits_on_a_format_2_group():
    """Formation commands work on a storyboard group; keys made from a template follow its size."""
    doc, gid = line_program()
    doc, _ = doc.edit("add_key", gid, CIRCLE)
    doc, _ = doc.edit("add_robot", gid, (9.0, 0.0))
    group = doc.scenario.groups[0]
    assert group.size == 7 and group.keys[1].offsets.shape == (7, 2)
    assert doc.doc["groups"][0]["shapes"][0]["points"][-1] == [9.0, 0.0]
    doc, _ = doc.edit("set_template", gid, "grid", rows=2, cols=4, spacing=1.0)
    assert doc.scenario.groups[0].size == 8 and doc.scenario.groups[0].keys[1].offsets.shape == (8, 2)
    doc, _ = doc.edit("rename_group", gid, "dancers")
    circle = {"kind": "circle", "spacing": 1.0, "heading": 0.0}
    assert doc.doc["groups"][0]["shapes"][1] == {"time": 20.0, "morph": 10.0, "template": circle}
    # A new group in a format-2 document gets its formation as its one shape.
    doc, other = doc.edit("add_group", None, "line", count=3, spacing=1.0)
    assert doc.doc["format"] == scenario_file.FORMAT_2
    assert doc.group(other)["shapes"] == [{"time": 0.0, "morph": 0.0, "points": [[-1.0, 0.0], [0.0, 0.0], [1.0, 0.0]]}]
    assert "formation" not in doc.group(other)


def test_a_format_2_file_stays_format_2_and_keeps_its_template():
    data = {
        "format": scenario_file.FORMAT_2, "name": "two", "duration": 60.0,
        "groups": [{
            "name": "a", "graph": "delaunay", "start": [0.0, 0.0],
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
            "shapes": [{"time": 0.0, "morph": 0.0, "template": {"kind": "grid", "spacing": 1.0, "count": 6}}],
        }],
    }  # fmt: skip
    doc = Document.new(data)
    assert doc.doc["format"] == scenario_file.FORMAT_2  # a template key is a format-2 feature
    doc, _ = doc.edit("set_param", None, "epsilon", 0.3)
    assert doc.doc["format"] == scenario_file.FORMAT_2
    assert doc.doc["groups"][0]["shapes"][0]["template"]["kind"] == "grid"
    # A robot moved: the first shape becomes plain points, no format-2 feature is left: format 1.
    doc, _ = doc.edit("move_robot", 1, 0, (-3.0, -3.0))
    assert doc.doc["format"] == scenario_file.FORMAT and doc.doc["groups"][0]["formation"][0] == [-3.0, -3.0]
