"""The designer's handlers, called from Python on a real viser server (no browser): the ``designer``
fixture of tests/app/designer/conftest.py, whose GUI values set from Python run their callbacks
inline, as a browser's do."""

from __future__ import annotations

import copy
import io
import json
import time
from pathlib import Path

import numpy as np
import pytest
import viser

import core
from app.designer.document import Document
from app.designer.session import Session
from core.results import words

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def test_viser_binds_loopback_in_the_fixture(designer):
    assert designer.server.get_host() == "127.0.0.1"


def test_add_group_from_the_template_panel(designer):
    panel = designer.groups
    panel.template.value = "circle"
    panel.count.value = 8
    panel.spacing.value = 0.6
    panel.add_button.value = True  # a click
    scenario = designer.session.document.scenario
    assert [g.name for g in scenario.groups] == ["red", "blue", "group1"]
    circle = scenario.groups[2].formation
    assert len(circle) == 8
    np.testing.assert_allclose(
        np.linalg.norm(circle - circle.mean(axis=0), axis=1), 0.6 / (2 * np.sin(np.pi / 8)), rtol=1e-5
    )
    local = designer.local.person
    assert local.selected_index == 2 and local.selected_group == designer.session.document.ids[2]
    designer.render_now()
    assert designer.groups.group.value == "group1"


def test_ground_click_appends_a_waypoint_and_gizmo_edit_moves_it(designer):
    session = designer.session
    before = len(session.document.doc["groups"][0]["path"]["waypoints"])
    designer.groups.click_mode.value = "add waypoint"  # the person picks it (a click does nothing by default)
    # A ray from above hitting the ground at (1, 2).
    designer.ground_click(None, np.array([1.0, -3.0, 5.0]), np.array([0.0, 5.0, -5.0]) / np.sqrt(50))
    waypoints = session.document.doc["groups"][0]["path"]["waypoints"]
    assert len(waypoints) == before + 1
    assert waypoints[-1]["at"] == pytest.approx([1.0, 2.0])
    person = designer.local.person
    assert person.selected_waypoint == len(waypoints) - 1
    designer.render_now()  # the gizmo is drawn at the new waypoint
    red = session.document.ids[0]
    assert person.try_edit(None, "move_waypoint", red, len(waypoints) - 1, (1.5, 2.5))
    assert session.document.doc["groups"][0]["path"]["waypoints"][-1]["at"] == [1.5, 2.5]
    # The autosave holds the edit (written by its own thread).
    assert session.wait_autosaved()
    saved = json.loads(session.autosave_path.read_text())
    assert saved["groups"][0]["path"]["waypoints"][-1]["at"] == [1.5, 2.5]


def test_click_mode_add_robot(designer):
    designer.groups.click_mode.value = "add robot"
    designer.ground_click(None, np.array([3.0, 3.0, 5.0]), np.array([0.0, 0.0, -1.0]))
    red = designer.session.document.scenario.groups[0]
    assert red.size == 4
    np.testing.assert_allclose(red.start + red.formation[-1], [3.0, 3.0])


def test_an_edit_invalidates_the_run_and_the_next_play_starts_at_zero(designer):
    player = designer.session.player
    player.set_speed(50.0)
    designer.playback.press("Play")
    deadline = time.monotonic() + 20
    while len(player.frames) < 20 and time.monotonic() < deadline:
        time.sleep(0.05)
    designer.playback.press("Pause")
    assert player.status == "paused" and len(player.frames) >= 20
    designer.params.numbers["safe_radius"].value = 0.4  # an edit while paused
    assert player.status == "idle" and len(player.frames) == 0
    assert designer.session.document.scenario.params.safe_radius == 0.4
    designer.playback.press("Step")
    deadline = time.monotonic() + 10
    while not player.frames and time.monotonic() < deadline:
        time.sleep(0.05)
    assert player.frames[0].t == 0.0


def test_a_refused_edit_keeps_the_scenario(designer):
    before = copy.deepcopy(designer.session.document.doc)
    designer.groups.name.value = "blue"  # the other group's name: refused
    assert designer.session.document.doc == before
    designer.render_now()
    assert designer.groups.name.value == "red"  # the field shows the kept value again


def test_smooth_path_raises_a3_and_a_flag_button_jumps_there(designer):
    session = designer.session
    designer.path.interpolation.value = "smooth"
    assert session.document.doc["groups"][0]["path"]["interpolation"] == "smooth"
    player = session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(60)
    a3 = [f for f in core.checks.dynamic.order_flags(player.flags) if f.check == "A3"]
    assert a3, [f.check for f in player.flags]
    designer.render_now()
    assert designer.flags.banner.visible and "A3" in designer.flags.banner.content
    labels = [b.label for b in designer.flags._buttons]
    target = next(i for i, label in enumerate(labels) if label.startswith("A3"))
    designer.flags._buttons[target].value = True  # click the flag
    flag = a3[0]
    me = designer.local.person
    assert me.view_frame == round(flag.t_start / session.document.scenario.params.control_period)
    assert set(me.highlight) == set(flag.ringed)  # the robots flagged at its start
    designer.render_now()
    assert designer.playback.time.value == pytest.approx(flag.t_start)


def test_time_slider_scrubs_computed_frames(designer):
    player = designer.session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(60) and player.status == "finished"
    designer.playback.time.value = 12.3
    frame = player.frame(designer.local.person.view_frame)
    assert frame.t == pytest.approx(12.3)
    designer.render_now()
    np.testing.assert_allclose(designer.layer._robots.batched_positions[:, :2], frame.z, atol=1e-5)


def test_upload_of_a_bad_file_changes_nothing(designer, tmp_path):
    before = copy.deepcopy(designer.session.document.doc)
    assert not designer.files.load_upload(None, "bad.json", b'{"format": "massgame.scenario/1", "name": 1}')
    assert designer.session.document.doc == before
    good = (PRESETS / "simulation2.json").read_bytes()
    assert designer.files.load_upload(None, "simulation2.json", good)
    assert designer.session.document.scenario.name.startswith("Simulation 2")


def test_save_and_open_by_name(designer, tmp_path):
    files = designer.files
    files.save_name.value = "../escape"
    files.save.value = True
    assert not list(tmp_path.glob("**/escape*"))
    files.save_name.value = "crossing-1"
    files.save.value = True
    assert (tmp_path / "scenarios" / "crossing-1.json").exists()
    assert "crossing-1" in files.saved.options
    files.preset.value = "simulation1"
    files.load_preset.value = True
    assert designer.session.document.scenario.name.startswith("Simulation 1")
    files.saved.value = "crossing-1"
    files.open_saved.value = True
    assert designer.session.document.scenario.name == "crossing-1"  # Save as names the program (issue 24 item 6)
    assert designer.session.document.scenario.description.startswith("The paper's experiment")  # the program saved


def test_autosave_survives_a_restart(tmp_path):
    path = tmp_path / "autosave.json"
    session = Session(Document.new(), path)
    session.edit("add_group", "line", count=3, spacing=1.0, start=(1.0, 1.0))
    session.close()  # the writer finishes the newest revision first
    restored = Session.restore(path)
    assert restored is not None and restored.document.doc == session.document.doc
    restored.close()
    path.write_text("{ not json")
    assert Session.restore(path) is None


def test_compare_with_orca_shows_ghosts_and_curves(designer):
    session = designer.session
    designer.playback.compare.value = True
    assert session.compare_orca and session.baseline.wait(60)
    assert session.baseline.status == "finished"
    assert session.baseline.scenario.controller == "orca" and session.document.scenario.controller == "crossing"
    player = session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(60)
    designer.render_now()
    designer.render_now()
    assert designer.layer._ghosts.visible
    ghost = session.baseline.frame(player.frame().k)
    np.testing.assert_allclose(designer.layer._ghosts.batched_positions[:, :2], ghost.z, atol=1e-5)
    mixup = designer.plots._plots["mixup"].data
    assert len(mixup) == 1 + 2 + 1 + 1  # t, two groups, eps, ORCA
    eps = session.document.scenario.params.epsilon
    assert np.nanmax(mixup[-1]) > eps > np.nanmax(np.stack(mixup[1:3]))  # ORCA above eps, the controller below
    designer.playback.compare.value = False
    designer.render_now()
    designer.render_now()
    assert not designer.layer._ghosts.visible and len(designer.plots._plots["mixup"].data) == 4


def test_rosbag_and_report_downloads_of_the_finished_run(designer):
    import zipfile

    files = designer.files
    assert files.export_current(None, "report") is None  # nothing finished yet
    player = designer.session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    assert player.wait(60)
    bag = files.export_current(None, "rosbag")
    with zipfile.ZipFile(io.BytesIO(bag)) as zf:
        names = zf.namelist()
    assert "massgame-rosbag/metadata.yaml" in names and any(n.endswith(".mcap") for n in names)
    report = files.export_current(None, "report").decode()
    assert report.count("data:image/png") == 4 and "Experiment" in report


def test_tune_panel_sweeps_and_applies_a_combination(designer):
    tune = designer.tune
    tune.vary_a.value = "safe_radius=0.3,0.4"
    tune.vary_b.value = "c3v=0.2,0.3"
    tune.run.value = True
    assert tune.wait(120)
    assert len(tune.rows) == 4 and "keep all three conditions" in tune.status.content
    target = next(label for label in tune.choice.options if label.startswith("safe_radius=0.4, c3v=0.3"))
    tune.choice.value = target
    tune.apply.value = True
    params = designer.session.document.scenario.params
    assert params.safe_radius == 0.4 and params.c3v == 0.3
    tune.vary_a.value = "nonsense"
    assert not tune.start(None)


def test_undo_redo_buttons_and_new_program(designer):
    session = designer.session
    designer.groups.name.value = "crimson"
    edits = designer.edits
    assert edits.press(None, "Undo").startswith("Undid: renamed red to")
    assert session.document.group_names == ["red", "blue"]
    edits.press(None, "Redo")
    assert session.document.group_names == ["crimson", "blue"]
    edits.buttons.value = "New program"  # a click on the button group
    assert session.document.group_names == []
    edits.press(None, "Undo")
    assert session.document.group_names == ["crimson", "blue"]
    assert {c.modifier for c in edits.commands} == {"cmd/ctrl", "cmd/ctrl+shift"}  # Ctrl+Z, Ctrl+Shift+Z


def test_deleting_a_group_asks_first(designer):
    session = designer.session
    designer.groups.delete_group.value = True
    assert session.document.group_names == ["red", "blue"]  # nothing yet: a question
    assert designer.groups.confirm is not None
    designer.groups.confirm_delete.value = True
    assert session.document.group_names == ["blue"]
    designer.edits.press(None, "Undo")
    assert session.document.group_names == ["red", "blue"]


def test_numbers_for_start_waypoint_and_robot_and_the_path_tab_names_its_group(designer):
    session = designer.session
    person = designer.local.person
    blue = session.document.ids[1]
    person.select(group=blue)
    designer.render_now()
    assert "blue" in designer.path.title.content and designer.groups.group.value == "blue"
    designer.groups.start.value = (1.25, -2.5)
    designer.path.at.value = (3.5, 4.0)
    designer.render_now()
    designer.groups.robot.value = 1
    designer.render_now()
    designer.groups.robot_at.value = (2.0, -1.0)
    g = session.document.group(blue)
    assert g["start"] == [1.25, -2.5]
    assert g["path"]["waypoints"][0]["at"] == [3.5, 4.0]
    assert [g["start"][0] + g["formation"][1][0], g["start"][1] + g["formation"][1][1]] == pytest.approx([2.0, -1.0])
    assert session.document.group(session.document.ids[0]) == session.initial.group(session.document.ids[0])


def _failing_crossing() -> dict:
    """Two 2 x 2 swarms crossing at once: at 10 Hz the collision barrier is stepped past (t = 24 s)."""
    square = [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]

    def grp(name, start, goal):
        return {"name": name, "formation": square, "graph": "complete", "start": start,
                "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": goal}]}}  # fmt: skip

    return {"format": "massgame.scenario/1", "name": "crossing", "duration": 250.0,
            "groups": [grp("red", [-4.0, 0.0], [4.0, 0.0]), grp("blue", [0.0, -4.0], [0.0, 4.0])]}  # fmt: skip


def stagger_fixes_found(designer):
    """The Repair tab after a stagger-only Find a fix on ``_failing_crossing`` (two fixes kept), drawn: the
    set-up of the tests of what the tab shows once it has fixes. Returns the panel."""
    designer.session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    panel.search_options = {"levers": ("stagger",), "stagger_grid": (5.0, 20.0), "keep": 2}
    panel.find.value = True
    assert panel.wait(150) and panel.report is not None and panel.report.fixes, panel.status.content
    designer.render_now()
    return panel


def test_repair_panel_finds_a_fix_in_the_background_and_applies_it_as_one_undoable_edit(designer):
    session = designer.session
    session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    panel.budget.value = 120.0
    panel.find.value = True  # a click
    assert panel.find.disabled  # the search runs in the background: the click returned
    assert panel.wait(150)
    assert panel.report is not None and panel.report.fixes, panel.status.content
    assert "verified fix" in panel.status.content and not panel.apply.disabled
    revision = session.revision
    panel.choice.value = panel.choice.options[0]
    panel.apply.value = True
    assert session.revision == revision + 1  # one edit
    fixed = session.document.scenario
    assert fixed.duration > 250.0
    summary = core.summarize(core.simulate(fixed, record=False))
    assert summary["stop"] is None and not summary["flags"]
    designer.edits.press(None, "Undo")
    assert session.document.scenario.duration == 250.0


def test_repair_panel_cancel_ends_the_search(designer):
    designer.session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    panel.budget.value = 600.0
    panel.find.value = True
    deadline = time.monotonic() + 30
    while not designer.session.studies.pids and time.monotonic() < deadline:  # its first run is under way
        time.sleep(0.1)
    time.sleep(1.0)
    clicked = time.monotonic()
    panel.cancel_button.value = True
    assert panel.cancel_button.disabled  # at once, in the click
    assert panel.wait(20)
    assert time.monotonic() - clicked < 5.0  # its runs are killed (issue 21 item 3), not waited for
    assert not panel.find.disabled and panel.cancel_button.disabled
    assert panel.report is None or panel.report.cancelled  # None: killed during the program's own run
    assert "cancelled after" in panel.status.content
    if panel.report is None or not panel.report.fixes:  # no stale list of an earlier search's fixes
        assert panel.choice.options == ("(find a fix first)",) and panel.apply.disabled


def test_repair_panel_previews_the_chosen_fix_as_ghost_paths_until_applied(designer):
    session = designer.session
    session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    panel.search_options = {"levers": ("stagger", "rate"), "stagger_grid": (5.0, 20.0), "keep": 2}
    panel.find.value = True
    assert panel.wait(150)
    assert panel.report is not None and panel.report.fixes, panel.status.content
    designer.render_now()
    assert not panel.preview_nodes  # nothing drawn before the toggle
    panel.preview_toggle.value = True
    designer.render_now()
    tried = panel.chosen()
    change = tried.candidate.changes[0]
    fixed = tried.candidate.apply(session.document.scenario)
    g = next(x for x in fixed.groups if x.name == change.group)
    lines = [h for h in panel.preview_nodes if isinstance(h, viser.LineSegmentsHandle)]
    labels = [h.text for h in panel.preview_nodes if isinstance(h, viser.LabelHandle)]
    assert len(lines) == 1, "only the staggered group's path changes"
    # the ghost goes through the fixed program's desired points: held at the start, then the goal
    drawn = lines[0].points[:, :, :2]
    expected = np.concatenate([g.start[None], g.path.points])
    np.testing.assert_allclose(drawn[:, 0], expected[:-1], atol=1e-6)
    np.testing.assert_allclose(drawn[:, 1], expected[1:], atol=1e-6)
    assert f"{g.name}: t = 0.0 s -> {words.seconds(change.amount)}" in labels, labels  # the goal, due later
    # another choice redraws; the toggle off removes the ghosts
    panel.choice.value = panel.choice.options[-1]
    designer.render_now()
    assert panel.preview_nodes and panel.chosen() is not tried
    panel.preview_toggle.value = False
    designer.render_now()
    assert not panel.preview_nodes
    # an edit makes the preview go: it is the program the fix was found for, or nothing
    panel.preview_toggle.value = True
    designer.render_now()
    assert panel.preview_nodes
    panel.choice.value = panel.choice.options[0]
    panel.apply.value = True
    designer.render_now()
    assert not panel.preview_nodes and panel.preview is None


def test_the_repair_report_shows_one_line_of_the_report_a_line():
    """md_escape turns line breaks into spaces: the panel's report came out as one paragraph (wave-3 trial)."""
    from app.designer.panels.repair import report_markdown

    shown = report_markdown("original (ZOH Ts 0.1 s): fails\n2 verified fix(es):\n  1. [cost 0.194] stagger <red>\n")
    assert shown.split("  \n") == [
        "original \\(ZOH Ts 0\\.1 s\\)\\: fails",
        "2 verified fix\\(es\\)\\:",
        "1\\. \\[cost 0\\.194\\] stagger &lt;red&gt;",
    ]


def test_the_plots_show_the_last_frames_of_a_run_that_has_ended(designer):
    """The plots skip a frame refresh within REFRESH_S of the last: the refresh that follows the end of
    a run must not be skipped, or the plots stop seconds before the run did (wave-3 trial: a barrier
    stop at 18 s, the plots ending at 13 s)."""
    player = designer.session.player
    player.set_speed(float("inf"))
    designer.playback.press("Play")
    designer.render_now()  # the press's own refresh, while the run goes on: from here on only frames are marked
    assert player.wait(60) and player.status == "finished"
    last = player.frame()
    designer.plots._last = time.monotonic()  # as if the plots had just been refreshed mid-run
    designer.session.player._on_change()  # the player's last mark, after the run ended
    designer.render_now()
    t = np.asarray(designer.plots._plots["mixup"].data[0])
    assert abs(t[-1] - last.t) < 1e-9, (t[-1], last.t)
