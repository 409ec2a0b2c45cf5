"""The designer's editing model: templates and every edit, refused edits change nothing."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from app.designer import templates
from app.designer.document import Document, EditRefused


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
    doc = Document()
    g = doc.add_group("grid", start=(2.0, 1.0), rows=2, cols=3, spacing=1.0)
    group = doc.scenario.groups[g]
    assert group.size == 6 and group.name == "group1"
    np.testing.assert_allclose(group.start, [2.0, 1.0])
    np.testing.assert_allclose(group.path.points, [[2.0, 1.0]])  # holds still until a waypoint is added
    doc.rename_group(g, "dancers")
    doc.recolor_group(g, "#123456")
    assert doc.doc["groups"][0]["name"] == "dancers" and doc.doc["groups"][0]["color"] == "#123456"
    second = doc.add_group("line", count=4, spacing=0.5, start=(0, 5))
    assert doc.group_names == ["dancers", "group1"] and second == 1  # the first free name


def test_refused_edits_change_nothing():
    doc = Document()
    doc.add_group("grid", rows=1, cols=2, spacing=1.0)
    doc.add_group("grid", rows=1, cols=2, spacing=1.0, start=(5, 0))
    single = Document()
    single.add_group("line", count=1, spacing=1.0)
    refused = [
        (doc, lambda: doc.rename_group(1, "group1"), "duplicate group name"),
        (doc, lambda: doc.recolor_group(0, "red"), "expected one of|pattern"),
        (doc, lambda: doc.set_template(0, "grid", spacing=0.0), "spacing must be positive"),
        (single, lambda: single.delete_robot(0, 0), "last of group"),
    ]
    for document, edit, message in refused:
        before = copy.deepcopy(document.doc)
        with pytest.raises(EditRefused, match=message):
            edit()
        assert document.doc == before  # every group, the program and the parameters


def test_waypoints_append_move_time_delete():
    doc = Document()
    g = doc.add_group("grid", rows=2, cols=2, spacing=1.0)
    w1 = doc.append_waypoint(g, (4.0, 3.0))
    w2 = doc.append_waypoint(g, (8.0, 0.0))
    times = [w["t"] for w in doc.doc["groups"][g]["path"]["waypoints"]]
    assert (w1, w2) == (1, 2) and times == [0.0, 20.0, 40.0]
    doc.move_waypoint(g, 1, (5.0, 5.0))
    doc.set_waypoint_time(g, 1, 12.5)
    with pytest.raises(EditRefused, match="times must increase"):
        doc.set_waypoint_time(g, 2, 10.0)
    doc.delete_waypoint(g, 0)
    path = doc.scenario.groups[g].path
    np.testing.assert_allclose(path.points, [[5.0, 5.0], [8.0, 0.0]])
    np.testing.assert_allclose(path.times, [12.5, 40.0])
    doc.delete_waypoint(g, 0)
    with pytest.raises(EditRefused, match="at least one waypoint"):
        doc.delete_waypoint(g, 0)


def test_robots_placed_moved_deleted_and_edges_renumbered():
    doc = Document()
    g = doc.add_group("line", count=3, spacing=1.0, start=(10.0, 0.0))
    doc.add_robot(g, (10.0, 2.0))  # at a ground point: the offset is relative to the start
    assert doc.doc["groups"][g]["formation"][-1] == [0.0, 2.0]
    doc.move_robot(g, 3, (11.0, 2.0))
    assert doc.doc["groups"][g]["formation"][-1] == [1.0, 2.0]
    doc.set_graph(g, [[0, 1], [1, 2], [2, 3]])
    with pytest.raises(EditRefused, match="disconnected"):
        doc.delete_robot(g, 1)  # a path 0-1-2-3 without robot 1 falls apart
    assert len(doc.doc["groups"][g]["formation"]) == 4


def test_deleting_a_robot_from_an_edge_list():
    doc = Document()
    g = doc.add_group("line", count=4, spacing=1.0)
    doc.set_graph(g, [[0, 1], [1, 2], [2, 3], [0, 3]])
    doc.delete_robot(g, 1)
    assert doc.doc["groups"][g]["graph"] == [[0, 2], [1, 2]]  # 2-3 became 1-2, 0-3 became 0-2
    with pytest.raises(EditRefused, match="disconnected"):
        doc.toggle_edge(g, 0, 2)


def test_smooth_one_waypoint_path_becomes_a_timed_move():
    doc = Document()
    g = doc.add_group("grid", rows=1, cols=2, spacing=1.0, start=(0.0, 0.0))
    doc.move_waypoint(g, 0, (9.0, 12.0))
    note = doc.set_interpolation(g, "smooth")
    waypoints = doc.doc["groups"][g]["path"]["waypoints"]
    assert waypoints[0] == {"t": 0.0, "at": [0.0, 0.0]} and waypoints[1]["at"] == [9.0, 12.0]
    assert waypoints[1]["t"] == 100.0  # 15 m at 0.15 m/s
    assert "t = 100 s" in note
    assert doc.set_interpolation(g, "step") == ""


def test_program_settings_and_parameters():
    doc = Document()
    doc.set_param("safe_radius", 0.5)
    doc.set_setting("duration", 60.0)
    doc.set_setting("integration.method", "rk4")
    assert doc.scenario.params.safe_radius == 0.5 and doc.scenario.duration == 60.0
    assert doc.scenario.integration.method == "rk4"
    with pytest.raises(EditRefused):
        doc.set_param("safe_radius", -1.0)
    with pytest.raises(EditRefused, match="unknown parameter"):
        doc.set_param("gain", 1.0)
    assert math.isclose(doc.scenario.params.safe_radius, 0.5)
