"""In headless Chromium (issue 24's newcomer trial, round 4): what still got in a newcomer's way.

- A number field is edited key by key (viser's page sends the field's value on every key press): typing
  "85" over 95 in "Reached at (s)" sent "8", whose refusal ("the morph ... would start at -2 s") was shown
  while the person was still typing. A refusal of a value the person is still typing waits for their pause
  and is dropped when the next key press brings a value that is kept.
"""

from __future__ import annotations

import json

import pytest

from app.designer.document import Document
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    box,
    choose,
    chromium,
    open_designer,
    program_on_screen,
    robots_drawn,
    settled_camera,
    stage,
    tab,
    type_number,
)

pytestmark = pytest.mark.browser

NOTICES_JS = """() => {
  window.__notices = [];
  const seen = new WeakSet();
  const look = () => document.querySelectorAll('.mantine-Notification-root').forEach((n) => {
    if (!seen.has(n)) { seen.add(n); window.__notices.push(n.innerText); }
  });
  new MutationObserver(look).observe(document.body, {childList: true, subtree: true});
  look();
}"""
"""Record the text of every notification the page shows from now on (in ``window.__notices``)."""


def record_notices(page) -> None:
    page.evaluate(NOTICES_JS)


def notices(page) -> list[str]:
    return page.evaluate("() => window.__notices.slice()")


def one_group(tmp_path, **changes) -> str:
    """One group of four, its second shape (a circle) reached at 95 s after a 10 s morph; 200 s long."""
    doc = Document.new()
    doc, gid = doc.edit("add_group", None, "line", count=4, spacing=1.0, start=(0.0, 0.0), name="group1")
    doc, _ = doc.edit("add_key", gid, {"template": {"kind": "circle", "spacing": 1.0}}, 95.0, 10.0)
    out = dict(doc.doc)
    out.update({"duration": 200.0, **changes})
    path = tmp_path / "one.json"
    path.write_text(json.dumps(out))
    return str(path)


def key_time(url: str) -> float:
    return get_json(api_url(url, "/designer/state"))["scenario"]["groups"][0]["shapes"][1]["time"]


def test_typing_a_number_shows_no_refusal_of_the_half_typed_value(tmp_path):
    need_chromium()
    with serving(one_group(tmp_path), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Storyboard")
        page.get_by_text("Storyboard of group1").first.wait_for(timeout=60_000)
        record_notices(page)
        entry = box(page, "Reached at (s)")
        wait_for(lambda: entry.input_value() == "95", timeout=30)
        entry.click()
        entry.press("Control+a")
        entry.press_sequentially("8")  # "8": its morph would start at -2 s, refused
        page.wait_for_timeout(1200)  # a person's next key press, well within a pause
        entry.press_sequentially("5")  # "85": kept
        entry.press("Enter")
        wait_for(lambda: key_time(url) == 85.0, timeout=60)
        page.wait_for_timeout(5000)  # longer than the pause after which a refusal is said
        said = [n for n in notices(page) if "Edit refused" in n]
        assert not said, said
        assert entry.input_value() == "85"

        entry.click()  # a value that stays refused is still said, once the person has paused
        entry.press("Control+a")
        entry.press_sequentially("8")
        entry.press("Enter")
        wait_for(lambda: any("Edit refused" in n and "-2 s" in n for n in notices(page)), timeout=30)
        wait_for(lambda: entry.input_value() == "85", timeout=30)  # the field shows the kept value again
        assert key_time(url) == 85.0


def test_a_download_with_no_finished_run_says_what_is_needed(tmp_path):
    """After an edit the run is gone: the run's downloads did nothing a newcomer saw. The Files tab says over
    them that they need a finished run, each says so when pressed (naming its file), and the line says
    where they come from once a run has ended."""
    need_chromium()
    with serving(one_group(tmp_path, duration=100.0), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        tab(page, "Storyboard")
        entry = box(page, "Reached at (s)")
        wait_for(lambda: entry.input_value() == "95", timeout=30)
        before = get_json(state)["revision"]
        type_number(page, "Reached at (s)", 90)  # an edit: no run of this program has finished
        wait_for(lambda: get_json(state)["revision"] > before, timeout=60)
        tab(page, "Files")
        need = page.get_by_text("Play the program to the end first (speed")
        need.first.wait_for(timeout=30_000)  # over the downloads, before any is pressed
        record_notices(page)
        for label in ("Download summary.json", "Download timeline.csv", "Download report.html"):
            page.get_by_role("button", name=label).click()
            filename = label.removeprefix("Download ")
            try:
                wait_for(lambda filename=filename: any(
                    n.startswith("Play the program to the end first") and filename in n for n in notices(page)),
                    timeout=30)  # fmt: skip
            except AssertionError:
                pytest.fail(f"{label} with no finished run: notices {notices(page)}")
            page.evaluate("() => { window.__notices = []; }")
        choose(page, "Speed", "max")
        page.get_by_role("button", name="Play").click()
        wait_for(lambda: get_json(state)["player"]["status"] == "finished", timeout=180)
        page.get_by_text("from the run that ended at t = 100.0 s").first.wait_for(timeout=30_000)
        assert need.count() == 0


def test_a_new_group_is_framed_into_the_visible_stage(tmp_path):
    """Add group placed the new group clear of the others, half under the main panel until Frame all."""
    need_chromium()
    with serving("experiment", data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        # the panels can be built before the robots are drawn: count them once all of the program's are
        before = sum(len(g["formation"]) for g in get_json(state)["scenario"]["groups"])
        wait_for(lambda: robots_drawn(page) == before, timeout=60)
        settled_camera(page)
        tab(page, "Groups")
        page.get_by_text("New formation").first.click()  # the folder opens
        page.get_by_role("button", name="Add group").click()
        wait_for(lambda: len(get_json(state)["scenario"]["groups"]) == 3, timeout=60)
        wait_for(lambda: robots_drawn(page) - before == 12, timeout=60)  # the default grid: 3 x 4
        page.wait_for_timeout(1000)
        settled_camera(page)
        area = stage(page)
        points = program_on_screen(page)["points"][before : before + 12]  # the robots first, the new group last
        xs, ys = [p[0] for p in points], [p[1] for p in points]
        where = f"new group x {min(xs):.0f}..{max(xs):.0f}, y {min(ys):.0f}..{max(ys):.0f} px; stage {area}"
        assert area["left"] <= min(xs) and max(xs) <= area["right"], where
        assert area["top"] <= min(ys) and max(ys) <= area["bottom"], where


def close_keys(tmp_path) -> str:
    """One group whose shapes are reached 5 s apart (20, 25, 30, 35 s) and later at 100 s, of a 200 s program."""
    doc = Document.new()
    doc, gid = doc.edit("add_group", None, "line", count=4, spacing=1.0, start=(0.0, 0.0), name="group1")
    for t, kind in ((20.0, "circle"), (25.0, "line"), (30.0, "circle"), (35.0, "line"), (100.0, "circle")):
        doc, _ = doc.edit("add_key", gid, {"template": {"kind": kind, "spacing": 1.0}}, t, 4.0)
    out = dict(doc.doc)
    out["duration"] = 200.0
    path = tmp_path / "close.json"
    path.write_text(json.dumps(out))
    return str(path)


LABELS_JS = """() => [...document.querySelectorAll('.mantine-Slider-markLabel')]
  .filter((e) => e.innerText.trim()).map((e) => { const r = e.getBoundingClientRect();
    return [e.innerText.trim(), r.left, r.right]; })"""


def test_the_time_sliders_labels_do_not_overlap_and_undo_says_what_it_undid_once(tmp_path):
    """Key times 5 s apart printed their labels over each other; Undo's notices said "undid load" and
    "redid restore", one stacked under the other."""
    need_chromium()
    with serving(close_keys(tmp_path), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        wait_for(lambda: len(page.evaluate(LABELS_JS)) >= 2, timeout=60)
        labels = sorted(page.evaluate(LABELS_JS), key=lambda x: x[1])
        for (a, _l0, r0), (b, l1, _r1) in zip(labels, labels[1:], strict=False):
            assert r0 <= l1, f"the slider's labels {a!r} and {b!r} overlap: {labels}"
        assert any(text.startswith("100") for text, _, _ in labels), labels  # a lone key keeps its number

        tab(page, "Files")
        choose(page, "Preset", "experiment")
        before = get_json(state)["revision"]
        page.get_by_role("button", name="Load preset").click()
        wait_for(lambda: get_json(state)["revision"] > before, timeout=60)
        record_notices(page)
        for button in ("Undo", "Redo", "Undo"):
            before = get_json(state)["revision"]
            page.get_by_role("button", name=button, exact=True).click()
            wait_for(lambda before=before: get_json(state)["revision"] > before, timeout=60)
        page.wait_for_timeout(1500)
        said = [n for n in notices(page) if n.startswith(("Undo", "Redo"))]
        assert "Undid: loaded 'Experiment" in said[0] and "Redid: loaded 'Experiment" in said[1], said
        assert "Undid: loaded 'Experiment" in said[2], said  # the redone load, not "restore"
        shown = page.locator(".mantine-Notification-root", has_text="loaded 'Experiment")
        assert shown.count() == 1, [shown.nth(i).inner_text() for i in range(shown.count())]


def group_name(url: str) -> str:
    return get_json(api_url(url, "/designer/state"))["scenario"]["groups"][0]["name"]


def test_a_name_typed_key_by_key_is_one_edit_to_undo(tmp_path):
    """viser's page sends a text field's value per key press: renaming group1 to "rouge" made five edits
    ("r", "ro", ...), and taking the rename back took five Undos. The key presses of one value are one edit;
    after a pause, the next value typed is an edit of its own."""
    need_chromium()
    with serving(one_group(tmp_path), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Groups")
        name = box(page, "Name")
        wait_for(lambda: name.input_value() == "group1", timeout=60)
        name.click()
        name.press("Control+a")
        name.press_sequentially("rouge", delay=250)  # a person's typing: each key press an edit of its own
        wait_for(lambda: group_name(url) == "rouge", timeout=60)
        page.wait_for_timeout(4000)  # a pause: the next value is a new edit
        name.click()
        name.press("Control+a")
        name.press_sequentially("red", delay=250)
        wait_for(lambda: group_name(url) == "red", timeout=60)
        page.get_by_role("button", name="Undo", exact=True).first.click()
        wait_for(lambda: group_name(url) == "rouge", timeout=60)  # the second value, whole
        page.get_by_role("button", name="Undo", exact=True).first.click()
        wait_for(lambda: group_name(url) == "group1", timeout=60)  # the first, whole
        page.get_by_role("button", name="Redo", exact=True).first.click()
        wait_for(lambda: group_name(url) == "rouge", timeout=60)
