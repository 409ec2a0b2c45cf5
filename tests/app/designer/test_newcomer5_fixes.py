"""Issue 24's newcomer trial, round 5, in the designer's panels (a real viser server, callbacks driven from
Python as viser runs them): the pass-through's refusal says what to change, its box forgets a replaced
program, undo says what a person did, refusals name the fields people see."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from app.designer import labels
from app.designer.session import EditRefused
from core.files import scenario_file
from tests.app.designer.test_designer import stagger_fixes_found
from tests.core.studies import crossing_programs as programs

DOCS = Path(__file__).resolve().parents[3] / "docs"


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text).replace("\\", "")


def planned(designer, scenario) -> str:
    designer.session.load_document(scenario_file.to_document(scenario))
    designer.render_now()
    panel = designer.passthrough
    panel.plan_button.value = True  # a click
    assert panel.wait(120)
    designer.render_now()
    return words(panel.plan_status.content)


def test_a_pass_through_refused_for_groups_that_start_too_close_names_the_fields_to_change(designer):
    """The refusal gave numbers that did not add up and no hint: it names R_sense's field with its value and
    the fields that move the groups apart or make them meet later."""
    said = planned(designer, programs.letters(90.0, leg=9.0, travel=30.0))
    assert "into lanes needs" in said and "has 0.0 s" not in said, said
    assert "R_sense (m)** (Parameters tab, now 10)" in said, said
    assert "farther apart than 10 m" in said and "**Start x, y (m)**" in said, said
    assert "**Waypoint time (s)**" in said, said


def test_the_pass_through_box_forgets_its_plan_after_a_load_new_program_or_an_undo_past_it(designer):
    """After loading another preset the box still showed the plan for groups that no longer existed."""
    session, panel = designer.session, designer.passthrough
    said = planned(designer, programs.letters(90.0))
    assert "red and green pass through each other" in said, said
    red = session.document.id_named("red")
    session.edit("move_waypoint", red, 1, (1.0, 1.0))  # an ordinary edit: the report stays, marked stale
    designer.render_now()
    assert panel.plan_status.content.startswith("*The program changed since this plan")
    assert "red and green pass through" in words(panel.plan_status.content)
    for replace in ("load", "new", "undo"):
        planned(designer, programs.letters(90.0))
        assert "red and green pass through" in words(panel.plan_status.content)
        if replace == "load":
            session.load_document(scenario_file.to_document(programs.three_through_one_point()))
        elif replace == "new":
            designer.edits.press(None, "New program")
        else:
            designer.edits.press(None, "Undo")  # the plan's program was the load just undone
        designer.render_now()
        assert "pass through" not in panel.plan_status.content, (replace, panel.plan_status.content)


def test_undo_and_redo_say_what_the_person_did_in_the_designers_words(designer):
    """Undoing Apply fix and New program both said "Undid: loaded 'untitled'"; Save as "Undid: set setting",
    a Ts change "Undid: set param"."""
    session, edits = designer.session, designer.edits
    designer.params.numbers["control_period"].value = 0.05  # as the page sends it
    assert edits.press(None, "Undo") == "Undid: control period (Ts) 0.1 -> 0.05 s"
    assert edits.press(None, "Redo") == "Redid: control period (Ts) 0.1 -> 0.05 s"
    old = session.document.doc["duration"]
    designer.params.duration.value = old + 10.0
    assert edits.press(None, "Undo") == f"Undid: Duration {old:g} -> {old + 10:g} s"
    session.edit("set_setting", "name", "hi-ok")  # what Save on server does with a new name
    assert edits.press(None, "Undo") == "Undid: named the program 'hi-ok' (Save as)"
    edits.press(None, "New program")
    assert edits.press(None, "Undo") == "Undid: New program"
    assert edits.press(None, "Redo") == "Redid: New program"

    panel = stagger_fixes_found(designer)
    chosen = panel.chosen()
    number = panel.report.fixes.index(chosen) + 1
    panel.apply.value = True
    said = edits.press(None, "Undo")
    assert said == f"Undid: applied fix {number} ({chosen.candidate.describe()})", said
    assert edits.press(None, "Redo") == f"Redid: applied fix {number} ({chosen.candidate.describe()})"
    red = session.document.ids[0]
    name = session.document.group(red)["name"]
    session.edit("set_waypoint_time", red, 1, 33.0)
    assert edits.press(None, "Undo").startswith(f"Undid: waypoint 1 of {name}: time ")
    assert "set " not in edits.press(None, "Redo")


REFUSALS = [
    (("set_param", "control_period", 0.0), "Ts, control period (s) must be greater than 0"),
    (("set_param", "sense_radius", -1.0), "R_sense (m) must be greater than 0"),
    (("set_setting", "duration", 0.0), "Duration (s) must be greater than 0"),
    (("set_setting", "settle_time", -1.0), "Settle time for A6 (s) must be greater than or equal to 0"),
    (("set_setting", "integration.substeps", 0), "RK4 sub-steps must be greater than or equal to 1"),
    (("rename_group", "red", ""), "group 'red': Name must not be empty"),
    (("recolor_group", "red", "zz"), "group 'red': Colour must be a colour like #1f77b4"),
    (("set_start", "red", (float("inf"), 0.0)), "group 'red': Start x, y (m) must be two finite numbers"),
    (("move_waypoint", "red", 0, (float("nan"), 0.0)), "group 'red', waypoint 0: Waypoint x, y (m) must be two"),
]


@pytest.mark.parametrize(("edit", "expected"), REFUSALS, ids=[e[0] + "-" + str(e[1]) for e, _ in REFUSALS])
def test_a_refusal_names_the_field_by_its_label(designer, edit, expected):
    """Refusals named schema paths ("params, control_period: Input should be greater than 0")."""
    session = designer.session
    op, *args = edit
    if op in ("set_param", "set_setting"):
        call = (op, *args)
    else:
        call = (op, session.document.id_named(args[0]), *args[1:])
    before = session.revision
    with pytest.raises(EditRefused) as refused:
        session.edit(*call)
    said = str(refused.value)
    assert said.startswith(expected), said
    assert "Input should" not in said and "params," not in said and "String should" not in said, said
    assert session.revision == before


def test_every_label_the_refusals_and_undo_name_is_a_field_the_designer_shows(designer):
    shown = set()
    for panel in (designer.params, designer.groups, designer.path, designer.storyboard, designer.files):
        handles = list(vars(panel).values()) + list(getattr(panel, "numbers", {}).values())
        shown |= {h.label for h in handles if isinstance(getattr(h, "label", None), str)}
    named = {label for _, label, _ in labels.PARAMS} | set(labels.SETTINGS.values()) | set(labels.GROUP_FIELDS.values())
    assert named <= shown, sorted(named - shown)


def test_an_a3_flag_of_one_groups_robots_says_they_are_within_r_safe_of_their_own_group(designer):
    """The A3 line said "robots of two groups meet while a path still moves them" under a flag that listed only
    group1's robots from t = 0.2 s, the groups 12 m apart: A3 counts every robot within R_safe (N^z, its own
    group's too), and group1's robots stood 0.3 m apart. The line says what was measured."""
    from app.designer.document import Document
    from app.designer.panels.flags import A3_OWN

    doc = Document.new()
    doc, g1 = doc.edit("add_group", None, "grid", rows=3, cols=4, spacing=0.3, start=(0.0, 0.0), name="group1")
    doc, _ = doc.edit("add_group", None, "grid", rows=3, cols=4, spacing=1.0, start=(12.0, 0.0), name="group2")
    doc, _ = doc.edit("append_waypoint", g1, (5.0, 0.0))
    program = dict(doc.doc, duration=8.0, settle_time=2.0)
    session = designer.session
    session.load_document(program)
    session.player.set_speed(float("inf"))
    session.player.play()
    assert session.player.wait(120)
    designer.render_now()
    a3 = [f for f in session.player.flags if f.check == "A3"]
    assert a3 and all({r.split("/")[0] for r in f.robots} == {"group1"} for f in a3), a3
    frames = session.player.frames  # from the positions: no robot of group2 within R_safe of group1's robots
    n1 = 12
    apart = min(np.linalg.norm(f.z[:n1, None, :] - f.z[None, n1:, :], axis=-1).min() for f in frames)
    own = min(np.linalg.norm(f.z[:n1, None, :] - f.z[None, :n1, :], axis=-1)[np.triu_indices(n1, 1)].min()
              for f in frames)  # fmt: skip
    params = session.document.scenario.params
    assert apart > params.safe_radius and own < params.safe_radius, (apart, own)
    said = words(designer.flags.summary.content)
    line = re.search(r"\*\*A3\*\*: ([^\n]*?)(?= - \*\*|$)", said)
    assert line is not None, said
    assert "two groups" not in line.group(1), line.group(1)
    assert line.group(1).startswith("Robots of group1 are inside R_safe = 0.36 m of robots of their own group")
    assert words(A3_OWN.format(groups="group1", safe=0.36)) in words((DOCS / "checks.md").read_text())


def test_a_barrier_stop_has_one_time_in_its_flag_its_sentence_and_the_lines_it_explains(make_designer):
    """On four-swarms-centre the barrier said "t = 18.1 s" and the A6 and (8) lines "stopped at t = 18.0 s" for the
    same stop (the stop's own state, and the last state kept before it)."""
    import core
    from tests.app.designer.conftest import PRESETS

    designer = make_designer(core.load_scenario(PRESETS / "four-swarms-centre.json"))
    session = designer.session
    session.player.set_speed(float("inf"))
    session.player.play()
    assert session.player.wait(300)
    designer.render_now()
    stop = session.player.run.stop
    assert stop is not None and stop.reason == "barrier", stop
    when = f"t = {stop.t:.1f} s"  # the stop's sentence (Playback's status) says this time
    assert when in stop.message, stop.message
    labels = [b.label for b in designer.flags._buttons if b.label.startswith("barrier")]
    assert labels and when in labels[0], labels
    said = words(designer.flags.summary.content)
    for check in ("A6", "(8)"):
        line = re.search(rf"\*\*{re.escape(check)}\*\*: ([^\n]*?)(?= - \*\*|$)", said)
        assert line is not None and f"stopped at {when}" in line.group(1), (check, said)


def test_use_n_robots_frames_the_program_as_add_group_does(designer):
    """ "Use 29 robots" made a group that overflowed the stage: the camera frames the program again."""
    from core.geometry import shapes

    session, panel = designer.session, designer.storyboard
    person = session.client(None)
    asked = person.frame_asked
    panel.kind.value = "text"
    panel.spacing.value = 1.0
    panel.text.value = "HI"
    assert panel.use_count.visible
    panel.use_count.value = True  # a click
    assert session.document.scenario.groups[0].size == shapes.robots_to_read("HI", spacing=1.0)
    assert person.frame_asked == asked + 1


def test_after_new_program_the_plots_span_the_new_programs_time_not_the_last_runs(designer):
    session = designer.session
    session.player.set_speed(float("inf"))
    session.player.play()
    assert session.player.wait(180)
    designer.render_now()
    ran = session.document.scenario.duration
    assert designer.plots._plots["tracking"].data[0][-1] == pytest.approx(ran)
    designer.edits.press(None, "New program")
    designer.render_now()
    empty = session.document.scenario.duration
    assert empty != ran
    for name in ("mixup", "distance", "tracking"):
        t = designer.plots._plots[name].data[0]
        assert t[0] == 0.0 and t[-1] == empty, (name, t)
