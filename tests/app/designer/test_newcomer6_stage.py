"""Issue 24's newcomer trial, round 6, in the designer's panels (a real viser server, callbacks driven from
Python as viser runs them): "Add waypoint" in the Path tab, undoable like a ground click; the presets' graph
stretch warnings say what they mean for the program."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import core
from app.designer.panels.flags import ADVICE, graph_advice
from app.designer.panels.path import next_waypoint
from core.checks.flag import Flag

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
DOCS = Path(__file__).resolve().parents[3] / "docs"


def test_add_waypoint_appends_the_paths_last_step_once_more_and_undo_takes_it_back(designer):
    """Only a ground click added a waypoint: the Path tab's button appends one after the last (on a path of
    one waypoint a walk east; then as far and as long as the last step), selects it, and Undo removes it."""
    session, panel = designer.session, designer.path
    gid = session.document.ids[0]
    designer.person(None).select(group=gid)
    designer.render_now()
    waypoints = lambda: session.document.group(gid)["path"]["waypoints"]  # noqa: E731
    before = [dict(w) for w in waypoints()]
    assert len(before) == 1
    panel.add.value = True  # a click
    first = waypoints()[-1]
    assert len(waypoints()) == 2 and first["t"] > before[0]["t"]
    assert first["at"][0] > before[0]["at"][0] and first["at"][1] == before[0]["at"][1]
    designer.render_now()
    middle = [dict(w) for w in waypoints()]
    revision = session.revision
    panel.add.value = True
    after = waypoints()
    assert session.revision == revision + 1
    assert len(after) == 3 and after[:-1] == middle
    (x0, y0), (x1, y1) = middle[0]["at"], middle[1]["at"]
    assert after[-1]["at"] == pytest.approx([2 * x1 - x0, 2 * y1 - y0])
    assert after[-1]["t"] == pytest.approx(2 * middle[1]["t"] - middle[0]["t"])
    assert session.client(None).waypoint == 2
    designer.render_now()
    assert panel.waypoint.value.startswith("2: ")  # the panel shows the new waypoint
    session.undo(None)
    assert waypoints() == middle
    session.undo(None)
    assert waypoints() == before


def test_next_waypoint_after_a_hold_or_a_lone_waypoint_walks_on_east():
    """A step that stays put (a hold) has no direction to go on in: the next waypoint is a walk east, at the
    designer's smooth pace, after the last waypoint's time."""
    hold = [{"t": 0.0, "at": [1.0, 2.0]}, {"t": 10.0, "at": [1.0, 2.0]}]
    at, t = next_waypoint(hold, (1.0, 2.0))
    assert at[1] == 2.0 and at[0] > 1.0 and t > 10.0
    at, t = next_waypoint([{"t": 5.0, "at": [0.0, 0.0]}], (0.0, 0.0))
    assert at[0] > 0.0 and at[1] == 0.0 and t > 5.0
    assert next_waypoint([], (3.0, 4.0)) == ((3.0, 4.0), 0.0)


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text).replace("\\", "")


@pytest.mark.parametrize("preset", ["mass-game", "three-through-one-point"])
def test_a_presets_graph_stretch_warning_says_it_is_expected_and_harmless_to_the_run(make_designer, preset):
    """mass-game showed "graph: 8" and three-through-one-point "graph: 3" before any edit, with a line telling
    the person to pick another graph: a newcomer could not tell whether the presets were broken. The warnings
    are right (each group's graph is fixed for the program, and letters morph into circles); the line says so,
    with the program's groups and its longest stretch, and the preset's description says it is expected."""
    scenario = core.load_scenario(PRESETS / f"{preset}.json")
    designer = make_designer(scenario)
    designer.render_now()
    graph = [f for f in designer.session.player.flags if f.check == "graph"]
    assert graph and all(f.severity == "warning" for f in graph)
    said = words(designer.flags.summary.content)
    assert "pick a connected graph" not in said, said  # not the advice for a broken graph
    assert "A warning, not a fault of this run" in said and "Expected where a group morphs" in said, said
    worst = max(graph, key=lambda f: f.value)
    assert f"up to {worst.value:.3g} x" in said, said
    named = {r.rsplit("/", 1)[0] for f in graph for r in f.robots}
    assert all(name in said.split("(")[0] for name in named), said
    assert words(graph_advice(graph)) in words((DOCS / "checks.md").read_text()) or preset != "mass-game"
    description = scenario.description
    assert "stretch" in description and "expected" in description, description


def test_a_disconnected_graph_keeps_the_advice_to_pick_a_connected_one():
    broken = Flag("graph", 0.0, 0.0, ("red/0", "red/1"), "group 'red': the communication graph has 2 separate parts")
    assert graph_advice([broken]) == ADVICE["graph"]
