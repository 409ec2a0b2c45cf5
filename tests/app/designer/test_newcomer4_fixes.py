"""Issue 24's newcomer trial, round 4, in the designer's panels (a real viser server, callbacks driven from
Python as viser runs them)."""

from __future__ import annotations

import copy
import re
from pathlib import Path

from app.designer.document import Document
from app.designer.panels.flags import EARLY_STOP
from tests.app.designer.test_designer import _failing_crossing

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
