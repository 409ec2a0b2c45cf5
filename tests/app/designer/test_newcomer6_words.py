"""Issue 24's newcomer trial, round 6, in the designer's panels (a real viser server, callbacks driven from
Python as viser runs them): Find a fix on letters that start overlapping says so first, by the fields people
see; a barrier stop's cause and the A3 flag count the same robots and say which; one way to write a time;
the preview of a fix says what changes in the stage's own words."""

from __future__ import annotations

import re

import viser

from app.designer import labels
from app.designer.panels.flags import flag_label
from core.checks.static import Flag
from core.results.words import at_time, seconds
from core.studies.repair.contacts import FIELDS
from tests.app.designer.test_designer import stagger_fixes_found
from tests.core.studies.test_repair_contacts import letters


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text).replace("\\", "")


def shown_labels(designer) -> set[str]:
    shown = set()
    for panel in (designer.params, designer.groups, designer.path, designer.storyboard, designer.files):
        handles = list(vars(panel).values()) + list(getattr(panel, "numbers", {}).values())
        shown |= {h.label for h in handles if isinstance(getattr(h, "label", None), str)}
    return shown


def test_find_a_fix_on_letters_that_start_overlapping_says_so_first_by_the_fields_people_see(designer):
    """149 candidates, "nothing found", and no word that group1 and group2 start inside R_safe of each other."""
    assert set(FIELDS.values()) <= shown_labels(designer), sorted(set(FIELDS.values()) - shown_labels(designer))
    assert FIELDS["start"] == labels.GROUP_FIELDS["start"] and FIELDS["reached"] == labels.GROUP_FIELDS["shapes.time"]
    designer.session.load_document(letters())
    designer.render_now()
    panel = designer.repair
    panel.search_options = {"levers": ("stagger",), "stagger_grid": (10.0,)}
    panel.find.value = True  # a click
    assert panel.wait(150) and panel.report is not None and not panel.report.fixes, panel.status.content
    said = words(panel.status.content)
    tips = said.split("what to try: - ", 1)[1]
    assert tips.startswith("group1 and group2 start overlapping: group1/6 and group2/4 are 0.34 m apart at "
                           "t = 0.0 s, inside R_safe = 0.36 m"), tips  # fmt: skip
    assert "(Start x, y (m), Groups tab" in tips.split(" - ")[0], tips


def played_letters(designer):
    """The designer's session after the overlapping letters (``letters``) were played to their stop, drawn."""
    session = designer.session
    session.load_document(letters())
    session.player.set_speed(float("inf"))
    session.player.play()
    assert session.player.wait(120)
    designer.render_now()
    return session


def test_the_barrier_stops_cause_and_the_a3_flag_count_the_same_robots_and_say_which(designer):
    """The status line said "group1/4 ... and 25 more" (29: the robots flagged at A3's start) and the A3 flag
    "group1/4, group1/5, group1/6 +30" (33: every robot of its interval). Both count the robots flagged at its
    start, the ones the stage rings when the flag is clicked, and say so."""
    session = played_letters(designer)
    flags = session.player.flags
    barrier = next(f for f in flags if f.check == "barrier")
    cause = re.search(r"Cause: A3 from (t = [\d.]+ s): (\d+) robots? at (t = [\d.]+ s) \(([^)]*)\)", barrier.detail)
    assert cause is not None, barrier.detail
    a3 = next(f for f in flags if f.check == "A3" and at_time(f.t_start) == cause.group(1)
              and cause.group(4).startswith(", ".join(f.ringed[:3])))  # fmt: skip
    assert set(a3.first_robots) < set(a3.robots), "the program's A3 flag gathers robots after its start"
    label = next(b.label for b in designer.flags._buttons if b.label == flag_label(a3))
    n = int(cause.group(2))
    assert n == len(a3.ringed) < len(a3.robots), (n, a3)
    assert f"{n} robots at {cause.group(3)}: {', '.join(a3.ringed[:3])}" in label, (label, barrier.detail)
    assert cause.group(4).startswith(", ".join(a3.ringed[:3])), (label, cause.group(4))
    status = words(designer.playback.status.content)
    assert f"{n} robots at {cause.group(3)}" in status, status


def test_a_stop_time_is_written_one_way_in_the_flags_the_status_and_the_lines(designer):
    """ "t = 7 s" (the barrier's sentence), "t = 6.9 s" (the (8) flag), "t = 7.0 s" (the A6 and (8) lines): one
    helper writes every time, to 0.1 s, with its tenth."""
    session = played_letters(designer)
    stop = session.player.run.stop
    assert stop is not None and stop.reason == "barrier", stop
    when = f"t = {stop.t:.1f} s"
    texts = [words(designer.playback.status.content), words(designer.flags.summary.content)]
    texts += [b.label for b in designer.flags._buttons] + [f.detail for f in session.player.flags]
    times = {m for t in texts for m in re.findall(r"t = [\d.]+(?:\.\.[\d.]+)? s", t)}
    assert times and all(re.fullmatch(r"t = \d+\.\d(?:\.\.\d+\.\d)? s", t) for t in times), sorted(times)
    assert when in texts[0] and when in next(b.label for b in designer.flags._buttons if b.label.startswith("barrier"))
    assert flag_label(Flag("(8)", 6.9, 6.9, ("a/0",), "")) == "(8) · t = 6.9 s · a/0"
    assert flag_label(Flag("A6", 0.0, 7.0, ("a/0",), "")) == "A6 · t = 0.0..7.0 s · a/0"


def test_a_preview_label_says_what_the_fix_changes_in_the_stages_own_words(designer):
    """ "fix: red t=5s" sat over red's start where the stage's label said "red t=0s", and "fix: red t=0s" over
    "blue t=0s": each preview label now names the stage's own time at its place and what the fix makes of it."""
    panel = stagger_fixes_found(designer)
    panel.preview_toggle.value = True
    designer.render_now()
    tried = panel.chosen()
    change = tried.candidate.changes[0]
    said = [h for h in panel.preview_nodes if isinstance(h, viser.LabelHandle) and "preview of the fix" not in h.text]
    assert said and not any(h.text.startswith("fix:") for h in said), [h.text for h in said]
    stage = [h.text for name, h in designer.stage._path_nodes.items()
             if re.fullmatch(r"/paths/\d+/t\d+", name) and h.visible and h.text.startswith(change.group + " ")]
    own = {text.split(" ", 1)[1] for text in stage}  # the stage's "t = 0.0 s" of the group's places
    for h in said:
        assert h.text.startswith(f"{change.group}: t = "), h.text
        if " -> " in h.text:  # a place the stage labels: its own time first
            assert h.text.split(": ", 1)[1].split(" -> ", 1)[0] in own, (h.text, stage)
    assert any(seconds(change.amount) in h.text for h in said), [h.text for h in said]
