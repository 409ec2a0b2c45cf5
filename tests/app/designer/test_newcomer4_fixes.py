"""Issue 24's newcomer trial, round 4, in the designer's panels (a real viser server, callbacks driven from
Python as viser runs them)."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np

import core
from app.designer.document import Document
from app.designer.panels.flags import EARLY_STOP
from core.files import scenario_file
from tests.app.designer.test_designer import _failing_crossing, stagger_fixes_found
from tests.core.studies import crossing_programs as programs

DOCS = Path(__file__).resolve().parents[3] / "docs"


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def waypoints(session, gid) -> list[dict]:
    return session.document.group(gid)["path"]["waypoints"]


def test_moving_a_groups_start_moves_the_waypoints_that_stand_at_it(designer):
    """Start x, y moved the robots but left the path's t = 0 waypoint at the old place (the group set off
    for it at once); the waypoints at the start (a hold there too) move with it, the others stay."""
    session = designer.session
    doc = copy.deepcopy(session.document.doc)
    red = doc["groups"][0]
    x, y = red["start"]
    red["path"] = {"interpolation": "timed", "waypoints": [
        {"t": 0.0, "at": [x, y]}, {"t": 10.0, "at": [x, y]}, {"t": 30.0, "at": [x + 5.0, y]}]}  # fmt: skip
    session.load_document(doc)
    designer.render_now()
    gid = session.document.ids[0]
    designer.groups.group.value = session.document.group(gid)["name"]
    designer.render_now()
    designer.groups.start.value = (x + 2.0, y - 1.0)  # as the page sends it
    assert session.document.group(gid)["start"] == [x + 2.0, y - 1.0]
    assert [w["at"] for w in waypoints(session, gid)] == [[x + 2.0, y - 1.0], [x + 2.0, y - 1.0], [x + 5.0, y]]
    designer.edits.press(None, "Undo")  # one edit: one undo puts both back
    assert session.document.group(gid)["start"] == [x, y]
    assert [w["at"] for w in waypoints(session, gid)] == [[x, y], [x, y], [x + 5.0, y]]


def test_a_first_waypoint_placed_away_from_the_start_stays():
    first = (3.0, 4.0)
    doc = Document.new()
    doc, gid = doc.edit("add_group", None, "line", count=3, spacing=1.0, start=(0.0, 0.0), name="g")
    doc, _ = doc.edit("move_waypoint", gid, 0, first)
    doc, _ = doc.edit("set_start", gid, (1.0, 1.0))
    assert doc.group(gid)["path"]["waypoints"][0]["at"] == list(first)


def test_the_flags_of_a_run_that_stopped_early_name_the_stop_as_their_cause(designer):
    """Two swarms crossing at once stop at a barrier at 23.9 s of 250 s; A6 and (8) then said "give it more
    time" (a longer duration), which cannot help: the run never reached the program's end."""
    session = designer.session
    session.load_document(_failing_crossing())
    designer.render_now()
    session.player.set_speed(float("inf"))
    session.player.play()
    assert session.player.wait(180)
    designer.render_now()
    checks = {f.check for f in session.player.flags}
    assert {"barrier", "A6", "(8)"} <= checks, checks
    said = words(designer.flags.summary.content).replace("\\", "")  # md_escape's backslashes
    for check in ("A6", "(8)"):
        line = re.search(rf"\*\*{re.escape(check)}\*\*: ([^\n]*?)(?= - \*\*|$)", said)
        assert line is not None, said
        assert "more time" not in line.group(1) and "longer duration" not in line.group(1), line.group(1)
        assert "stopped" in line.group(1) and "t = 23.9 s" in line.group(1), line.group(1)
    assert words(EARLY_STOP.format(t=23.9, duration=250)) in words((DOCS / "checks.md").read_text())


def test_find_a_fix_says_why_fixes_show_the_same_margins_and_what_it_did_not_try(designer):
    """On the letters crossing, the holds of 10 s and 20 s showed the same margins: each is its own run's
    worst (checked here from the fixes' own runs: their distances between groups differ), the same because
    the worst distance is within a group, at a picture every fix keeps. The panel says so, and says in plain
    words the waits it did not try (it said "... not proposed: its next picture is due at t = 90 s, 90 s later")."""
    session = designer.session
    session.load_document(scenario_file.to_document(programs.letters(90.0)))
    designer.render_now()
    panel = designer.repair
    panel.search_options = {"levers": ("stagger",), "keep": 3}
    panel.find.value = True
    assert panel.wait(300) and panel.report is not None, panel.status.content
    fixes = panel.report.fixes
    assert len(fixes) >= 2, panel.status.content
    shown = [(round(t.verdict.margins()["min_distance"], 4), round(t.verdict.margins()["max_mixup"], 7)) for t in fixes]
    same = [i for i, m in enumerate(shown, 1) if shown.count(m) > 1]
    assert len(same) >= 2, shown  # the newcomer's case: two fixes, one set of margins
    text = words(panel.status.content).replace("\\", "")
    assert f"Fixes {', '.join(map(str, same[:-1]))} and {same[-1]} show the same margins" in text, text
    scenario = session.document.scenario
    between = []
    for i in same:  # each fix's own run: the margins shown are its own, and its groups' distances differ
        run = core.simulate(fixes[i - 1].candidate.apply(scenario))
        z = np.asarray(run.z)[::5]
        d = np.linalg.norm(z[:, :, None, :] - z[:, None, :, :], axis=-1)
        gof = np.repeat(np.arange(len(scenario.groups)), [g.size for g in scenario.groups])
        n = len(gof)
        d[:, np.arange(n), np.arange(n)] = np.inf
        own = float(d.min())
        assert abs(own - shown[i - 1][0]) < 0.01, (i, own, shown[i - 1])
        between.append(float(d[:, gof[:, None] != gof[None, :]].min()))
    assert len({round(b, 2) for b in between}) == len(between), between  # different runs, one shared worst
    assert "not tried: its next picture is due at t = 90.0 s, and a wait that long cannot be made up" in text, text
    assert "s later" not in text and "not proposed" not in text, text


def test_waypoint_times_show_to_a_tenth_of_a_second(designer):
    session = designer.session
    red = session.document.ids[0]
    w = session.edit("append_waypoint", red, (3.0, 3.0))
    session.edit("set_waypoint_time", red, w, 73.5294)
    designer.groups.group.value = session.document.group(red)["name"]
    designer.render_now()
    shown = [n.text for name, n in designer.stage._path_nodes.items() if name.startswith("/paths/0/t") and n.visible]
    assert any(text.endswith("t = 73.5 s") for text in shown), shown
    assert not any("73.52" in text for text in shown), shown
    assert f"{w}: t = 73.5 s" in designer.path.waypoint.options, designer.path.waypoint.options


def test_after_new_program_the_greyed_group_fields_are_empty(designer):
    session = designer.session
    red = session.document.ids[0]
    session.edit("set_start", red, (3.0, 4.0))
    designer.render_now()
    assert designer.groups.name.value and designer.groups.start.value == (3.0, 4.0)
    designer.edits.press(None, "New program")
    designer.render_now()
    groups, path = designer.groups, designer.path
    assert groups.name.disabled and groups.start.disabled
    assert groups.name.value == "" and groups.start.value == (0.0, 0.0) and groups.robot_at.value == (0.0, 0.0)
    assert path.time.disabled and path.time.value == 0.0 and path.at.value == (0.0, 0.0)
    assert designer.storyboard.time.value == 0.0 and designer.storyboard.morph.value == 0.0


def test_preview_fix_says_on_the_stage_what_the_fix_changes(designer):
    """A hold at the start draws its ghost line over the path on stage: "Preview fix" showed nothing visible."""
    panel = stagger_fixes_found(designer)
    panel.preview_toggle.value = True
    designer.render_now()
    texts = [" ".join(getattr(n, "text", "").split()) for n in panel.preview_nodes]  # its lines, as one
    chosen = panel.chosen().candidate.describe()
    assert any(t.startswith("preview of the fix: ") and chosen in t for t in texts), texts
    panel.preview_toggle.value = False
    designer.render_now()
    assert not panel.preview_nodes
