"""In headless Chromium (issue 24's newcomer trial, round 5): what a newcomer saw on the stage and the panels.

- Preview fix: the fix's labels printed over each other at the start waypoint (a label per waypoint there and
  one more for the start), and the "preview of the fix: ..." line ran under the main panel. Each label's box on
  the screen is measured here from the page itself (``chromium_page.labels_on_screen``: its place through its
  parent's world matrix, viser's +z-up turn included, projected by the page's camera; its text measured by the
  page's canvas in the labels' font, 12 px x its scale; its anchor).
"""

from __future__ import annotations

import json

import pytest

from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    chromium,
    field,
    labels_on_screen,
    open_designer,
    settled_camera,
    stage,
    tab,
)
from tests.app.designer.test_designer import _failing_crossing

pytestmark = pytest.mark.browser

def overlap(a: dict, b: dict) -> bool:
    return a["left"] < b["right"] and b["left"] < a["right"] and a["top"] < b["bottom"] and b["top"] < a["bottom"]


def test_preview_fix_labels_do_not_print_over_each_other_and_stay_inside_the_stage(tmp_path):
    need_chromium()
    (tmp_path / "crossing.json").write_text(json.dumps(_failing_crossing()))
    with serving(str(tmp_path / "crossing.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Repair")
        page.get_by_role("button", name="Find a fix").click()
        page.get_by_text("verified fix").first.wait_for(timeout=400_000)
        field(page, "Preview fix").locator("input").first.check()
        wait_for(lambda: any(b["text"].startswith("preview of the fix")
                             for b in labels_on_screen(page)), timeout=60)  # fmt: skip
        page.wait_for_timeout(1000)
        settled_camera(page)
        boxes = labels_on_screen(page)
        preview = [b for b in boxes if b["name"].startswith("/repair-preview")]
        stage_labels = [b for b in boxes if b["name"].startswith("/paths/")]
        assert len(preview) >= 2, boxes  # the line and at least one time label
        for i, a in enumerate(preview):
            for b in preview[i + 1 :] + stage_labels:
                assert not overlap(a, b), f"{a['text']!r} prints over {b['text']!r}: {a} {b}"
        area = stage(page)
        line = next(b for b in preview if b["text"].startswith("preview of the fix"))
        assert area["left"] <= line["left"] and line["right"] <= area["right"], (line, area)
        assert area["top"] <= line["top"] and line["bottom"] <= area["bottom"], (line, area)
        assert get_json(api_url(url, "/designer/state"))["revision"] >= 0


SLIDER_LABELS_JS = """() => [...document.querySelectorAll('.mantine-Slider-markLabel')]
  .filter((e) => e.innerText.trim()).map((e) => { const r = e.getBoundingClientRect();
    return [e.innerText.trim(), r.left, r.right]; })"""


def test_the_time_sliders_labels_show_its_ends_on_mass_game_and_never_overlap(tmp_path):
    """On mass-game the slider labelled neither 0 nor the end time (240 s); its labels were spaced for a wider
    track and longer characters than the page draws, so key times that fit went unlabelled."""
    need_chromium()
    with serving("mass-game", data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        duration = get_json(api_url(url, "/designer/state"))["scenario"]["duration"]
        wait_for(lambda: len(page.evaluate(SLIDER_LABELS_JS)) >= 2, timeout=90)
        page.wait_for_timeout(1000)
        labels = sorted(page.evaluate(SLIDER_LABELS_JS), key=lambda x: x[1])
        texts = [text for text, _, _ in labels]
        assert texts[0] == "0 s" and texts[-1] == f"{duration:g} s", labels
        for (a, _l0, r0), (b, l1, _r1) in zip(labels, labels[1:], strict=False):
            assert r0 <= l1, f"the slider's labels {a!r} and {b!r} overlap: {labels}"
        assert len(texts) >= 4, labels  # both ends and two key times (35.7 s, 170 s) fit on the track


def test_use_n_robots_frames_the_bigger_group_inside_the_stage(tmp_path):
    """ "Use 29 robots" (the text picture's offer) made a line of 29 robots that ran off the stage."""
    from core.geometry import shapes
    from tests.app.designer.chromium_page import framing_problem, type_text_picture
    from tests.core.checks.test_places import hi_ok

    need_chromium()
    doc = hi_ok(6, 6, 2.0)  # two small groups: the program framed is a few metres wide
    doc["groups"][0]["shapes"].pop()  # hi: only its start; the person adds HI
    (tmp_path / "hi-ok.json").write_text(json.dumps(doc))
    needed = shapes.robots_to_read("HI", spacing=1.0)
    with serving(str(tmp_path / "hi-ok.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        type_text_picture(page, "hi", "HI")
        page.get_by_role("button", name=f"Use {needed} robots").click()
        wait_for(lambda: get_json(state)["scenario"]["groups"][0]["shapes"][0]["template"]["count"] == needed, 60)
        wait_for(lambda: len(page.evaluate(
            "() => window.__viserSceneTree.getState()['/robots'].message.props.batched_positions")) >= 3 * needed,
            timeout=60)  # fmt: skip
        page.wait_for_timeout(1500)
        settled_camera(page)
        problem = framing_problem(page)
        assert problem is None, problem
