"""In headless Chromium (issue 24 item 2): an edit typed right after switching groups is never lost.

The newcomer set group2's "Reached at (s)" to 100, picked group1 in the Groups tab, opened the
Storyboard tab and typed 100 there: group1 kept 60. Here three groups with a second shape each; 50
times: pick the next group in the Groups tab, open the Storyboard tab, and as soon as it names the
group, type a new time key by key (as a person types: each key press reaches the server) and press
Enter. After each, the document (read back through the REST state, not the panel) has the new time
on the group the person picked and every other group's time as it was, and the field shows it."""

from __future__ import annotations

import json

import pytest

from app.designer.document import Document
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import box, choose, chromium, open_designer, tab

pytestmark = pytest.mark.browser
NAMES = ("group1", "group2", "group3")
ROUNDS = 50


def program() -> dict:
    """Three groups of four robots, each with a second shape (a circle) reached at 60 s."""
    doc = Document.new()
    for k, name in enumerate(NAMES):
        doc, gid = doc.edit("add_group", None, "line", count=4, spacing=1.0, start=(8.0 * k, 0.0), name=name)
        doc, _ = doc.edit("add_key", gid, {"template": {"kind": "circle", "spacing": 1.0}}, 60.0, 10.0)
    out = dict(doc.doc)
    out["duration"] = 200.0
    return out


def key_times(url: str) -> dict[str, float]:
    groups = get_json(api_url(url, "/designer/state"))["scenario"]["groups"]
    return {g["name"]: g["shapes"][1]["time"] for g in groups}


def test_switching_groups_and_typing_at_once_keeps_every_edit(tmp_path):
    need_chromium()
    (tmp_path / "three.json").write_text(json.dumps(program()))
    with serving(str(tmp_path / "three.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        expected = key_times(url)
        assert expected == dict.fromkeys(NAMES, 60.0)
        for i in range(ROUNDS):
            name = NAMES[(i + 1) % len(NAMES)]
            t = float(30 + i)
            tab(page, "Groups")
            choose(page, "Group", name)
            tab(page, "Storyboard")
            page.get_by_text(f"Storyboard of {name}").first.wait_for(timeout=30_000)
            entry = box(page, "Reached at (s)")
            entry.click()
            entry.press("Control+a")
            entry.press_sequentially(f"{t:g}", delay=60)
            entry.press("Enter")
            expected[name] = t
            try:
                wait_for(lambda: key_times(url) == expected, timeout=30)
            except AssertionError:
                pytest.fail(f"round {i}: typed {t:g} s for {name}; the document has {key_times(url)}")
            try:
                wait_for(lambda entry=entry, t=t: entry.input_value() == f"{t:g}", timeout=30)
            except AssertionError:
                pytest.fail(f"round {i}: typed {t:g} s for {name}; the field shows {entry.input_value()!r}")
        assert key_times(url) == expected
