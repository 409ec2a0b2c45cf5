"""Issue 24's newcomer trial, second round, in the designer's panels (a real viser server, callbacks driven
from Python as viser runs them): the flags' words are the docs' words; each group keeps its selected
waypoint; a load (an applied pass-through, its undo) keeps the selected group; the Repair tab's "applied"
line and an old plan go stale with the next edit; a hold's two waypoints share one time label; the mix-up
plot's y axis is the one its series use."""

from __future__ import annotations

import copy
import re
from pathlib import Path

from app.designer.panels import passthrough as passthrough_panel
from app.designer.panels.flags import ADVICE, advice
from core.files import scenario_file
from tests.app.designer.test_designer import stagger_fixes_found
from tests.core.studies import crossing_programs as programs

DOCS = Path(__file__).resolve().parents[3] / "docs"


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text)


def test_every_flags_line_is_written_in_the_docs_in_the_same_words():
    checks = words((DOCS / "checks.md").read_text())
    for check, line in ADVICE.items():
        assert f"**{check}**: {words(line)}" in checks, check
    assert words(advice("limit:speed")) in checks


def test_each_group_keeps_its_selected_waypoint(designer):
    session = designer.session
    red, blue = session.document.ids
    for at in ((1.0, 1.0), (2.0, 2.0), (3.0, 3.0)):
        session.edit("append_waypoint", red, at)
    session.edit("append_waypoint", blue, (0.0, 3.0))
    designer.render_now()
    groups, path = designer.groups, designer.path
    groups.group.value = "red"
    path.waypoint.value = path.waypoint.options[2]
    designer.render_now()
    assert designer.local.person.selected_waypoint == 2
    groups.group.value = "blue"
    designer.render_now()
    assert path.waypoint.value == path.waypoint.options[0]  # blue's own (none picked yet)
    path.waypoint.value = path.waypoint.options[1]
    groups.group.value = "red"  # back: red's waypoint 2, not 0
    designer.render_now()
    assert designer.local.person.selected_waypoint == 2
    assert path.waypoint.value == path.waypoint.options[2]
    assert path.at.value == (2.0, 2.0)
    groups.group.value = "blue"
    designer.render_now()
    assert path.waypoint.value == path.waypoint.options[1]
    session.edit("delete_waypoint", red, 3)
    session.edit("delete_waypoint", red, 2)
    groups.group.value = "red"  # clamped to the waypoints red has now
    designer.render_now()
    assert designer.local.person.selected_waypoint == 1 and path.waypoint.value == path.waypoint.options[1]


def test_an_applied_pass_through_and_its_undo_keep_the_selected_group(designer):
    session = designer.session
    session.load_document(scenario_file.to_document(programs.letters(90.0)))
    designer.render_now()
    designer.groups.group.value = "green"
    person = designer.local.person
    panel = designer.passthrough
    panel.plan_button.value = True
    assert panel.wait(120) and panel.plan is not None and panel.plan.changed, panel.plan_status.content
    panel.apply_button.value = True  # a load: every group gets a new id
    designer.render_now()
    assert session.document.group(person.selected_group)["name"] == "green"
    assert designer.groups.group.value == "green"
    designer.edits.press(None, "Undo")
    designer.render_now()
    assert session.document.group(person.selected_group)["name"] == "green"
    assert designer.groups.group.value == "green"


def test_a_pass_through_plan_goes_stale_with_the_next_edit(designer):
    session = designer.session
    session.load_document(scenario_file.to_document(programs.letters(90.0)))
    designer.render_now()
    panel = designer.passthrough
    panel.plan_button.value = True
    assert panel.wait(120) and panel.plan is not None and panel.plan.changed
    designer.render_now()
    report = panel.plan_status.content
    assert "pass through each other in lanes" in report
    session.edit("set_param", "safe_radius", 0.4)  # another edit: the plan was for the program before
    designer.render_now()
    assert panel.plan_status.content.startswith(passthrough_panel.STALE)
    assert panel.plan is None and panel.apply_button.disabled

    panel.plan_button.value = True
    assert panel.wait(120) and panel.plan is not None and panel.plan.changed
    designer.render_now()
    panel.apply_button.value = True
    designer.render_now()
    assert panel.plan_status.content.startswith("applied: ")
    green = session.document.ids[1]
    session.edit("rename_group", green, "lime")
    designer.render_now()
    assert panel.plan_status.content == ""  # no "applied" and no old plan after a later edit


def test_the_repair_tabs_applied_line_and_old_report_go_with_the_next_edit(designer):
    session = designer.session
    panel = stagger_fixes_found(designer)
    assert "verified fix" in panel.status.content
    session.edit("set_param", "safe_radius", 0.4)  # the fixes were for the program before
    designer.render_now()
    assert panel.status.content.startswith(panel.STALE)
    assert panel.report is None and panel.apply.disabled and panel.choice.options == ("(find a fix first)",)

    designer.edits.press(None, "Undo")
    panel.find.value = True
    assert panel.wait(150) and panel.report is not None and panel.report.fixes, panel.status.content
    panel.choice.value = panel.choice.options[0]
    panel.apply.value = True
    designer.render_now()
    assert panel.status.content.startswith("applied: ")
    session.edit("rename_group", session.document.ids[0], "crimson")
    designer.render_now()
    assert panel.status.content == ""


def test_a_holds_two_waypoints_share_one_time_label(designer):
    session = designer.session
    doc = copy.deepcopy(session.document.doc)
    red = doc["groups"][0]
    red["path"] = {
        "interpolation": "timed",
        "waypoints": [{"t": 0.0, "at": red["start"]}, {"t": 10.0, "at": red["start"]}, {"t": 30.0, "at": [0.0, 0.0]}],
    }  # a hold
    session.load_document(doc)
    designer.render_now()
    nodes = designer.stage._path_nodes
    shown = [(n.text, tuple(round(float(c), 3) for c in n.position)) for name, n in nodes.items()
             if name.startswith("/paths/0/t") and n.visible]  # fmt: skip
    assert [text for text, _ in shown] == ["red t = 0.0, 10.0 s", "red t = 30.0 s"], shown
    assert len({at for _, at in shown}) == len(shown)  # no two labels at one place


def test_the_mixup_plot_has_y_numbers_and_room_for_the_top_one(designer):
    designer.render_now()
    for name, plot in designer.plots._plots.items():
        scales = {s.get("scale", "y") for s in plot.series[1:]}
        axes = plot.axes or ({}, {})  # uPlot's default: an x axis and a y axis on scale "y"
        on = {a.get("scale", "x" if i == 0 else "y") for i, a in enumerate(axes)}
        assert scales <= on, (name, scales, on)  # every series' scale has an axis with its numbers
        assert plot.padding is not None and plot.padding[0] > 0, name


def test_a_reloaded_page_undoes_what_the_person_did_before_the_reload(designer):
    """A reload is a new client of viser's: the page that opens after one closed takes over its undo and redo
    (its first Ctrl+Z undid nothing: "nothing of yours to undo")."""
    session = designer.session
    red = session.document.ids[0]
    before = copy.deepcopy(session.document.doc)
    session.edit("rename_group", red, "crimson", client=7)
    session.edit("set_param", "safe_radius", 0.4, client=7)
    other = session.client(8)  # another person's page, open all along: nothing of theirs to undo
    session.forget(7)  # the page closes (a reload)
    session.client(9)  # and opens again
    assert session.undo(9) == "R_safe 0.36 -> 0.4 m"
    assert session.undo(9) == "renamed red to 'crimson'"
    assert session.document.doc == before
    session.redo(9)
    assert session.document.group(red)["name"] == "crimson"
    assert not other.undo
