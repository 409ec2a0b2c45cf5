"""What a choreographer expects of the designer's explanations (issue 14, points 4-6), on a real viser
server driven from Python (the ``designer`` fixture of conftest.py)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import core
from app.designer.panels import files as files_panel
from core.checks import dynamic
from core.errors import ScenarioError
from core.files import scenario_file
from core.model.scenario import Swarm

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def moving_crossing() -> dict:
    """Simulation 1 with every group's path smooth (a 30 s move): the paths cross other groups while
    moving (A3), and at 10 Hz two robots collide between control steps (a barrier stop)."""
    doc = json.loads((PRESETS / "simulation1.json").read_text())
    for g in doc["groups"]:
        g["path"]["interpolation"] = "smooth"
        goal = g["path"]["waypoints"][0]["at"]
        g["path"]["waypoints"] = [{"t": 0.0, "at": g["start"]}, {"t": 30.0, "at": goal}]
    return doc


def play_to_end(designer, doc: dict | None = None):
    session = designer.session
    if doc is not None:
        session.load_document(doc)
    player = session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(60)
    designer.render_now()
    return player


def test_flags_are_listed_stop_first_then_assumptions_then_conditions():
    run = core.simulate(scenario_file.scenario_from_data(moving_crossing()))
    checks = [f["check"] for f in core.summarize(run)["flags"]]
    assert run.stop is not None and run.stop.reason == "barrier"
    assert checks[0] == "barrier", checks
    rank = [dynamic.FLAG_ORDER.index(c) for c in checks if c in dynamic.FLAG_ORDER]
    assert rank == sorted(rank), checks
    assert checks.index("A3") < checks.index("A6") < checks.index("(8)")


def test_the_stop_hint_names_a3_when_a_path_crossed_another_group_while_moving(designer):
    player = play_to_end(designer, moving_crossing())
    assert player.status == "stopped"
    barrier = next(f for f in player.flags if f.check == "barrier")
    assert "A3" in barrier.detail and "shorter control period" not in barrier.detail
    assert "A3" in designer.playback.status.content  # the status line quotes the cause too
    labels = [b.label for b in designer.flags._buttons]
    assert labels[0].startswith("barrier") and labels[1].startswith("A3"), labels


def test_without_a3_the_stop_keeps_the_control_period_hint():
    run = core.simulate(core.load_scenario(PRESETS / "four-swarms-centre.json"))
    barrier = next(f for f in core.summarize(run)["flags"] if f["check"] == "barrier")
    assert "shorter control period" in barrier["detail"] and "A3" not in barrier["detail"]


def test_a_run_that_cannot_start_raises_the_banner(designer):
    doc = json.loads((PRESETS / "experiment.json").read_text())
    red = doc["groups"][0]
    red["formation"][1] = list(red["formation"][0])  # two robots on one spot: A1 (condition (7) at t = 0)
    player = play_to_end(designer, doc)
    assert player.status == "refused" and "A1" in player.message
    banner = designer.flags.banner
    assert banner.visible and "Cannot start" in banner.content and "A1" in banner.content


def test_a_flag_rings_only_the_robots_flagged_at_its_start():
    sc = core.load_scenario(PRESETS / "experiment.json")
    checker = dynamic.RunChecker(sc, Swarm.from_scenario(sc))
    n = checker.swarm.n_robots
    zero, none = np.zeros((n, 2)), np.zeros((0, 2), np.int64)
    for k, over in enumerate(([0], [0, 1, 2], [0, 1, 2, 3, 4])):  # mix-up above eps, more robots each step
        mix = np.zeros((n, 2))
        mix[over] = 1.0
        checker.add_state(
            k, 0.1 * k, z=zero, v=zero, v_d=zero, mix=mix, nz_pairs=none, nv_pairs=none,
            min_distance=1.0, min_pair=(0, 1), tracking_error=0.0,
        )  # fmt: skip
    (flag,) = [f for f in checker.flags_so_far() if f.check == "(6)"]
    assert len(flag.robots) == 5
    assert flag.ringed == tuple(checker.swarm.robot_ids([0]))


def test_clicking_a_flag_rings_its_first_robots(designer):
    session = designer.session
    designer.path.interpolation.value = "smooth"
    play_to_end(designer)
    target = next(i for i, b in enumerate(designer.flags._buttons) if b.label.startswith("A3"))
    flag = next(f for f in dynamic.order_flags(session.player.flags) if f.check == "A3")
    designer.flags._buttons[target].value = True
    assert set(designer.local.person.highlight) == set(flag.ringed) and flag.first_robots


def test_the_mixup_plot_shows_the_value_the_stop_quotes(designer):
    player = play_to_end(designer, json.loads((PRESETS / "four-swarms-centre.json").read_text()))
    stop = player.run.stop
    assert stop.condition == "formation" and stop.value > player.run.mixup.max()  # between samples
    designer.plots._last = 0.0
    designer.plots.refresh("frame")
    data = designer.plots._plots["mixup"].data
    groups = np.array(data[1 : 1 + len(designer.plots._groups)])
    assert np.nanmax(groups) == pytest.approx(stop.value)
    assert data[0][np.nanargmax(np.nanmax(groups, axis=0))] == pytest.approx(stop.t)
    assert np.all(np.diff(data[0]) > 0)


def test_a_refused_upload_lists_every_problem_by_group_name(designer):
    before = designer.session.document.doc
    doc = json.loads((PRESETS / "simulation1.json").read_text())
    names = [g["name"] for g in doc["groups"]]
    doc["groups"][2]["graph"] = [[0, 1], [1, 99]]  # robot 99 does not exist
    doc["groups"][3]["graph"] = [[0, 77]]
    doc["groups"][1]["name"] = names[0]  # a duplicate name
    content = json.dumps(doc).encode()
    with pytest.raises(ScenarioError) as err:
        scenario_file.parse_scenario(content)
    assert len(err.value.problems) >= 3
    assert not designer.files.load_upload(None, "broken.json", content)
    assert designer.session.document.doc == before
    shown = designer.files.upload_problems
    assert shown.visible and f"{len(err.value.problems)} problems" in shown.content
    items = [line for line in shown.content.splitlines() if line.startswith("- ")]
    assert len(items) == len(err.value.problems)
    lines = files_panel.describe_problems(err.value.problems, content)
    assert not any("groups[" in line for line in lines), lines
    assert any(f"group '{names[2]}'" in line and "graph edge 1" in line for line in lines), lines
    assert any(f"group '{names[3]}'" in line and "graph edge 0" in line for line in lines), lines
    assert designer.files.load_upload(None, "simulation2.json", (PRESETS / "simulation2.json").read_bytes())
    assert not shown.visible


def test_the_report_keeps_the_description_marks_it_edited_and_names_no_deleted_folder(designer):
    session = designer.session
    description = session.document.scenario.description
    play_to_end(designer)
    page = designer.files.export_current(None, "report").decode()
    assert "Description marked edited" not in page and "massgame-export-" not in page
    designer.params.numbers["c1z"].value = 0.02  # an edit
    assert session.document.scenario.description == description
    play_to_end(designer)
    page = designer.files.export_current(None, "report").decode()
    import html

    assert html.escape(description) in page
    assert "Description marked edited: the program has been edited" in page
    assert "massgame-export-" not in page and "Exported from the designer" in page


def test_orca_mixup_has_its_own_axis_so_the_crossing_is_not_flat(designer):
    session = designer.session
    designer.playback.compare.value = True
    assert session.baseline.wait(60)
    play_to_end(designer)
    designer.render_now()
    plot = designer.plots._plots["mixup"]
    scales = [s.get("scale") for s in plot.series]
    assert scales[-1] == "orca" and set(scales[1:-1]) == {"m"}, scales
    assert any(a.get("scale") == "orca" and a.get("side") == 1 for a in plot.axes)
    assert any(a.get("scale") == "m" for a in plot.axes)
    assert np.nanmax(plot.data[-1]) > np.nanmax(np.stack(plot.data[1:3]))  # ORCA's scale is the larger


def test_a_big_program_is_drawn_as_points_without_edges(designer, monkeypatch):
    from app.designer import scene

    layer = designer.layer
    assert scene.level_of_detail(10_000) == "points" and scene.level_of_detail(1_024) == "meshes"
    designer.render_now()
    assert layer._robots.visible and "/graph" in layer._segments
    monkeypatch.setattr(scene, "POINTS_ABOVE", 5)  # the 6 robots of the experiment count as big
    designer.stage.rebuild_soon()
    designer.render_now()
    points = layer._lod_points
    assert points is not None and len(points.points) == 6
    np.testing.assert_allclose(points.points[:, :2], layer.positions(None)[0], atol=1e-6)
    assert not layer._robots.visible and not layer._rings.visible
    assert "/graph" not in layer._segments and "/velocity" not in layer._segments
    monkeypatch.setattr(scene, "POINTS_ABOVE", 2000)
    designer.stage.rebuild_soon()  # back to meshes
    designer.render_now()
    assert layer._lod_points is None and layer._robots.visible and "/graph" in layer._segments
