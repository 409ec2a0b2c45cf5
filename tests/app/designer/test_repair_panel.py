"""Issue 24 items 5 and 6 in the designer's panels (a real viser server, callbacks driven from Python):
the Repair tab names only levers the search has; an applied fix takes the old fix list with it; "Save as
NAME" names the program NAME; the tracking plot's legend says metres."""

from __future__ import annotations

import json

from app.designer.panels.repair import NO_FIX, intro_text
from core.studies import repair
from tests.app.designer.test_designer import _failing_crossing, stagger_fixes_found


def test_the_repair_tab_names_every_lever_the_search_has_and_no_other():
    text = intro_text()
    for lever, words in repair.LEVER_WORDS.items():
        assert words in text, lever
    assert set(repair.LEVER_WORDS) == set(repair.LEVERS)


def test_an_applied_fix_clears_the_old_fix_list(designer):
    session = designer.session
    panel = stagger_fixes_found(designer)
    panel.choice.value = panel.choice.options[0]
    panel.apply.value = True
    assert session.document.scenario.duration > 250.0  # applied
    # the fixes were found for the program before: none of them is offered for the program now
    assert panel.choice.options == (NO_FIX,) and panel.choice.value == NO_FIX
    assert panel.apply.disabled and panel.preview_toggle.disabled and panel.report is None
    assert "applied" in panel.status.content


def test_save_as_names_the_program(designer, tmp_path):
    session = designer.session
    assert session.document.scenario.name != "hi-ok"
    files = designer.files
    files.save_name.value = "hi-ok"
    files.save.value = True  # a click
    assert session.document.scenario.name == "hi-ok"  # its downloads and its report's title
    saved = json.loads(designer.store.path("hi-ok").read_text())
    assert saved["name"] == "hi-ok"
    designer.edits.press(None, "Undo")  # one edit
    assert session.document.scenario.name != "hi-ok"


def test_the_tracking_plot_legend_is_in_metres(designer):
    designer.render_now()
    plot = designer.plots._plots["tracking"]
    labels = [s.get("label") for s in plot.series]
    assert "||z - z^d|| (m)" in labels and not any("^2" in (x or "") for x in labels), labels


def test_find_a_fix_batched_finds_what_one_run_a_simulation_finds(designer):
    """Find a fix on the server's study workers, its candidates in batches (the default) and one run a simulation:
    the same candidates tried, the same verdicts, the same fix list; the status says how they were verified."""
    session = designer.session
    session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    seen = {}
    for batch in (1, None):
        panel.search_options = {"levers": ("stagger", "params"), "stagger_grid": (0.5, 5.0), "keep": 2,
                                "batch": batch}  # fmt: skip
        panel.find.value = True
        assert panel.wait(300)
        report = panel.report
        assert report is not None and report.fixes, panel.status.content
        tried = [(t.candidate, t.verdict.status, t.verdict.modes) for t in report.tried]
        seen[batch] = (tried, panel.choice.options, report.skipped, report.largest_batch, panel.status.content)
    (tried_1, fixes_1, skipped_1, largest_1, status_1), (tried_n, fixes_n, skipped_n, largest_n, status_n) = (
        seen[1], seen[None])  # fmt: skip
    assert tried_n == tried_1 and fixes_n == fixes_1 and skipped_n == skipped_1
    assert largest_1 == 1 and "Each candidate was checked by a simulation of its own" in status_1
    assert largest_n > 1 and f"simulated up to {largest_n} at a time, side by side in one run" in status_n, status_n
