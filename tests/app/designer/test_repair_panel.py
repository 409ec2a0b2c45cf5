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


def _first_listing_while_searching(designer, timeout: float = 150.0):
    """Start a stagger-and-rate Find a fix on ``_failing_crossing`` and wait for its fix list to fill while the
    search still runs (its rate candidates, Ts 0.01 s the longest, go on after the stagger fixes are verified).
    Returns the panel and what the tab showed then, or None for the latter if the list filled only at the end."""
    import time

    designer.session.load_document(_failing_crossing())
    designer.render_now()
    panel = designer.repair
    panel.search_options = {"levers": ("stagger", "rate"), "stagger_grid": (5.0, 20.0), "keep": 2}
    panel.find.value = True
    deadline = time.monotonic() + timeout
    while panel._worker.busy and time.monotonic() < deadline:
        options = panel.choice.options
        if options != (NO_FIX,):
            # show_fixes sets the list, then enables Apply: the tab as a person sees it is after both
            settled = time.monotonic() + 1.0
            while panel.apply.disabled and time.monotonic() < settled:
                time.sleep(0.005)
            return panel, (options, panel.status.content, panel.apply.disabled, panel._worker.busy)
        time.sleep(0.01)
    return panel, None


def test_the_repair_tab_lists_each_fix_as_it_is_verified_while_the_search_goes_on(designer):
    """Issue 25: a person sees a fix as soon as the search has verified it, not at the search's end; the list
    then is the start of the finished search's list (the same fixes, cheapest first)."""
    panel, seen = _first_listing_while_searching(designer)
    assert seen is not None, "the fix list filled only when the search ended"
    options, status, apply_disabled, busy = seen
    assert busy and not apply_disabled  # listed, and can be applied, while the search runs
    assert panel.report is None and panel.chosen() is not None
    assert panel.wait(150) and panel.report is not None
    final = [panel.label(i, t) for i, t in enumerate(panel.report.fixes, 1)]
    assert set(o.split(". ", 1)[1] for o in options) <= set(f.split(". ", 1)[1] for f in final)
    assert "fixes so far are listed" in status or "fix(es) so far" in status


def test_applying_a_fix_while_the_search_goes_on_stops_it(designer):
    import time

    panel, seen = _first_listing_while_searching(designer)
    assert seen is not None, "the fix list filled only when the search ended"
    session = designer.session
    revision = session.revision
    panel.choice.value = panel.choice.options[0]
    clicked = time.monotonic()
    panel.apply.value = True
    assert session.revision == revision + 1 and session.document.scenario.duration > 250.0  # applied, one edit
    assert panel.wait(20) and time.monotonic() - clicked < 10.0  # the search stopped, its runs not waited for
    assert "applied" in panel.status.content and "the search stopped" in panel.status.content
    assert panel.report is None and panel.choice.options == (NO_FIX,) and panel.apply.disabled
