"""The designer's editing model: templates and every edit, refused edits change nothing."""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
import pytest

from app.designer import templates
from app.designer.document import Document, EditRefused, load_command


@pytest.mark.parametrize("template", templates.TEMPLATES)
def test_templates_are_centred_and_spaced(template):
    offsets = np.array(templates.formation(template, count=7, rows=2, cols=4, spacing=0.8, heading=30.0))
    assert len(offsets) == (8 if template == "grid" else 7)
    np.testing.assert_allclose(offsets.mean(axis=0), 0.0, atol=1e-5)
    gaps = np.linalg.norm(offsets[:, None] - offsets[None], axis=2) + np.eye(len(offsets)) * 1e9
    assert gaps.min() == pytest.approx(0.8, abs=1e-5)  # nearest neighbours are `spacing` apart


def test_grid_heading_rotates_rows():
    flat = np.array(templates.formation("grid", rows=1, cols=2, spacing=1.0, heading=0.0))
    turned = np.array(templates.formation("grid", rows=1, cols=2, spacing=1.0, heading=90.0))
    assert flat[1] - flat[0] == pytest.approx([1.0, 0.0])
    assert turned[1] - turned[0] == pytest.approx([0.0, 1.0], abs=1e-6)


def test_add_group_from_template_and_rename_recolor():
    doc, g = Document.new().edit("add_group", None, "grid", start=(2.0, 1.0), rows=2, cols=3, spacing=1.0)
    group = doc.scenario.groups[doc.index_of(g)]
    assert group.size == 6 and group.name == "group1"
    np.testing.assert_allclose(group.start, [2.0, 1.0])
    np.testing.assert_allclose(group.path.points, [[2.0, 1.0]])  # holds still until a waypoint is added
    doc, _ = doc.edit("rename_group", g, "dancers")
    doc, _ = doc.edit("recolor_group", g, "#123456")
    assert doc.doc["groups"][0]["name"] == "dancers" and doc.doc["groups"][0]["color"] == "#123456"
    doc, second = doc.edit("add_group", None, "line", count=4, spacing=0.5, start=(0, 5))
    assert doc.group_names == ["dancers", "group1"] and doc.index_of(second) == 1  # the first free name


def test_a_document_is_a_value_and_groups_keep_their_ids():
    first = Document.new()
    second, g1 = first.edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0)
    assert first.doc["groups"] == [] and second.doc["groups"]  # the old revision is untouched
    third, g2 = second.edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0, start=(5, 0))
    fourth, _ = third.edit("delete_group", g1)
    assert fourth.ids == (g2,)  # g2 keeps its id though its index moved from 1 to 0
    fifth, _ = fourth.edit("rename_group", g2, "kept")
    assert fifth.group_names == ["kept"]
    with pytest.raises(EditRefused, match="no longer exists"):
        fifth.edit("rename_group", g1, "ghost")  # never applied to whatever sits at its old index


def test_a_new_group_is_placed_clear_of_the_others():
    doc, g1 = Document.new().edit("add_group", None, "grid", rows=3, cols=3, spacing=1.0, start=(0.0, 0.0))
    doc, _ = doc.edit("append_waypoint", g1, (6.0, 0.0))
    doc, g2 = doc.edit("add_group", None, "grid", rows=2, cols=2, spacing=1.0)  # no start given
    a = doc.scenario.groups[doc.index_of(g1)]
    b = doc.scenario.groups[doc.index_of(g2)]
    others = np.concatenate([a.start + a.formation, a.path.points])
    mine = b.start + b.formation
    gap = np.linalg.norm(mine[:, None] - others[None], axis=2).min()
    assert gap >= 2.0, gap


def test_refused_edits_change_nothing():
    doc, g1 = Document.new().edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0)
    doc, g2 = doc.edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0, start=(5, 0))
    before = copy.deepcopy(doc.doc)
    with pytest.raises(EditRefused, match="duplicate group name"):
        doc.edit("rename_group", g2, "group1")
    with pytest.raises(EditRefused, match="Colour must be a colour like"):
        doc.edit("recolor_group", g1, "red")
    with pytest.raises(EditRefused, match="spacing must be positive"):
        doc.edit("set_template", g1, "grid", spacing=0.0)
    one, _ = doc.edit("set_template", g1, "line", count=1)
    with pytest.raises(EditRefused, match="last of group"):
        one.edit("delete_robot", g1, 0)
    assert doc.doc == before


def test_waypoints_append_move_time_delete():
    doc, g = Document.new().edit("add_group", None, "grid", rows=2, cols=2, spacing=1.0)
    doc, w1 = doc.edit("append_waypoint", g, (4.0, 3.0))
    doc, w2 = doc.edit("append_waypoint", g, (8.0, 0.0))
    times = [w["t"] for w in doc.group(g)["path"]["waypoints"]]
    assert (w1, w2) == (1, 2) and times == [0.0, 20.0, 40.0]
    doc, _ = doc.edit("move_waypoint", g, 1, (5.0, 5.0))
    doc, _ = doc.edit("set_waypoint_time", g, 1, 12.5)
    with pytest.raises(EditRefused, match="times must increase") as refused:
        doc.edit("set_waypoint_time", g, 2, 10.0)
    name = doc.group(g)["name"]  # the place in the designer's words, not the file's groups[0].path.waypoints[2].t
    assert str(refused.value).startswith(f"group {name!r}, waypoint 2: Waypoint time (s): "), refused.value
    assert "groups[" not in str(refused.value)
    doc, _ = doc.edit("delete_waypoint", g, 0)
    path = doc.scenario.groups[0].path
    np.testing.assert_allclose(path.points, [[5.0, 5.0], [8.0, 0.0]])
    np.testing.assert_allclose(path.times, [12.5, 40.0])
    doc, _ = doc.edit("delete_waypoint", g, 0)
    with pytest.raises(EditRefused, match="at least one waypoint"):
        doc.edit("delete_waypoint", g, 0)


def test_robots_placed_moved_deleted_and_edges_renumbered():
    doc, g = Document.new().edit("add_group", None, "line", count=3, spacing=1.0, start=(10.0, 0.0))
    doc, _ = doc.edit("add_robot", g, (10.0, 2.0))  # at a ground point: the offset is relative to the start
    assert doc.group(g)["formation"][-1] == [0.0, 2.0]
    doc, _ = doc.edit("move_robot", g, 3, (11.0, 2.0))
    assert doc.group(g)["formation"][-1] == [1.0, 2.0]
    doc, _ = doc.edit("set_graph", g, [[0, 1], [1, 2], [2, 3]])
    with pytest.raises(EditRefused, match="disconnected"):
        doc.edit("delete_robot", g, 1)  # a path 0-1-2-3 without robot 1 falls apart
    assert len(doc.group(g)["formation"]) == 4


def test_deleting_a_robot_from_an_edge_list():
    doc, g = Document.new().edit("add_group", None, "line", count=4, spacing=1.0)
    doc, _ = doc.edit("set_graph", g, [[0, 1], [1, 2], [2, 3], [0, 3]])
    doc, _ = doc.edit("delete_robot", g, 1)
    assert doc.group(g)["graph"] == [[0, 2], [1, 2]]  # 2-3 became 1-2, 0-3 became 0-2
    with pytest.raises(EditRefused, match="disconnected"):
        doc.edit("toggle_edge", g, 0, 2)


def test_smooth_one_waypoint_path_becomes_a_timed_move():
    doc, g = Document.new().edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0, start=(0.0, 0.0))
    doc, _ = doc.edit("move_waypoint", g, 0, (9.0, 12.0))
    doc, note = doc.edit("set_interpolation", g, "smooth")
    waypoints = doc.group(g)["path"]["waypoints"]
    assert waypoints[0] == {"t": 0.0, "at": [0.0, 0.0]} and waypoints[1]["at"] == [9.0, 12.0]
    assert waypoints[1]["t"] == 100.0  # 15 m at 0.15 m/s
    assert "t = 100.0 s" in note
    assert doc.edit("set_interpolation", g, "step")[1] == ""


def test_program_settings_and_parameters():
    doc, _ = Document.new().edit("set_param", None, "safe_radius", 0.5)
    doc, _ = doc.edit("set_setting", None, "duration", 60.0)
    doc, _ = doc.edit("set_setting", None, "integration.method", "rk4")
    assert doc.scenario.params.safe_radius == 0.5 and doc.scenario.duration == 60.0
    assert doc.scenario.integration.method == "rk4"
    with pytest.raises(EditRefused):
        doc.edit("set_param", None, "safe_radius", -1.0)
    with pytest.raises(EditRefused, match="unknown parameter"):
        doc.edit("set_param", None, "gain", 1.0)
    assert math.isclose(doc.scenario.params.safe_radius, 0.5)


def test_restore_puts_back_a_deleted_group_in_its_place_and_a_load():
    doc, g1 = Document.new().edit("add_group", None, "grid", rows=1, cols=2, spacing=1.0)
    doc, g2 = doc.edit("add_group", None, "line", count=2, spacing=1.0, start=(6, 0))
    gone, _ = doc.edit("delete_group", g1)
    back, _ = gone.apply(doc.restore_command(frozenset({g1})))
    assert back.same_content(doc)
    loaded, _ = doc.apply(load_command(Document.new().doc))
    assert loaded.ids == () and loaded.apply(doc.restore_command(frozenset({"all"})))[0].same_content(doc)


def test_a_new_ring_gets_the_cycle_graph_and_moves_without_stepping_past_the_barrier():
    # Every triangulation of points on one circle is Delaunay, so qhull's is arbitrary: for core.geometry.shapes'
    # 40-robot circle a fan (one robot of degree 39, lambda_max(L) = 40), which stopped a lone ring at the
    # formation barrier 2.6 s into a 20 m move at 10 Hz; the designer's rounded offsets give degree 10.
    from core.sim.stepper import simulate

    doc, g = Document.new().edit("add_group", None, "circle", count=40, spacing=0.5, start=(0.0, 0.0))
    doc, _ = doc.edit("append_waypoint", g, (20.0, 0.0), 60.0)
    doc, _ = doc.edit("set_interpolation", g, "smooth")
    group = doc.scenario.groups[0]
    assert doc.doc["groups"][0]["graph"] == "ring"
    degree = np.bincount(group.edges.ravel(), minlength=group.size)
    assert degree.max() == 2 and degree.min() == 2
    run = simulate(dataclasses.replace(doc.scenario, duration=20.0))
    assert run.stop is None, run.stop
    doc, _ = doc.edit("set_template", g, "line", count=40, spacing=0.5)
    assert doc.doc["groups"][0]["graph"] == "path"
