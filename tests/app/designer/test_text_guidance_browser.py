"""In headless Chromium (issue 24 item 4): a text picture says how many robots it needs and offers them; a
picture over another group's place is warned; the stage's legend says what each mark is.

The newcomer's program: "HI" and "OK" groups, 6 robots for HI, the letters 2 m apart. In the Storyboard tab
the person picks "text", types HI: the tab says how many robots HI needs to read (``robots_to_read``, not a
number written here) and offers a button "Use N robots"; pressed, the group (read back through the REST
state) has N robots. The Flags panel lists the text and overlap warnings before any run."""

from __future__ import annotations

import json

import pytest

from core.geometry import shapes
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import box, chromium, open_designer, type_text_picture
from tests.core.checks.test_places import hi_ok

pytestmark = pytest.mark.browser


def test_a_text_picture_offers_the_robots_it_needs_and_overlaps_are_warned(tmp_path):
    need_chromium()
    doc = hi_ok(6, shapes.robots_to_read("OK", spacing=1.0), 2.0)
    doc["groups"][0]["shapes"].pop()  # hi: only its start; the person adds HI
    (tmp_path / "hi-ok.json").write_text(json.dumps(doc))
    doc["groups"][0]["shapes"].append({"time": 30.0, "morph": 10.0, "text": {"text": "HI", "spacing": 1.0}})
    needed = shapes.robots_to_read("HI", spacing=1.0)
    with serving(str(tmp_path / "hi-ok.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        type_text_picture(page, "hi", "HI")
        page.get_by_text(f"needs about {needed} robots").first.wait_for(timeout=60_000)
        assert "hi has 6" in page.inner_text("body")
        page.get_by_role("button", name=f"Use {needed} robots").click()
        wait_for(lambda: get_json(state)["scenario"]["groups"][0]["shapes"][0]["template"]["count"] == needed, 60)
        page.get_by_text(f"hi has {needed}.").first.wait_for(timeout=60_000)
        assert page.get_by_role("button", name=f"Use {needed} robots").count() == 0 or not page.get_by_role(
            "button", name=f"Use {needed} robots").is_visible()  # fmt: skip
        type_at = box(page, "New shape at (s)")
        type_at.fill("30")
        type_at.press("Enter")
        page.get_by_role("button", name="Add shape").click()
        wait_for(lambda: len(get_json(state)["scenario"]["groups"][0]["shapes"]) == 2, 60)
        assert get_json(state)["scenario"]["groups"][0]["shapes"][1]["text"] == {"text": "HI", "spacing": 1.0}
        body = page.inner_text("body")
        assert "pale hollow diamond" in body and "next picture" in body  # the legend
        # the letters now overlap the other group's place at 30 s: the Flags panel says so before any run
        page.get_by_role("button", name="overlap · t = 30.0 s").first.wait_for(timeout=60_000)
        assert page.get_by_role("button", name="text · t = 30.0 s").count() == 0  # HI has its robots now
