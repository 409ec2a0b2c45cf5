"""In headless Chromium: a refused upload lists its problems by group name without viser's own
"File uploaded successfully." toast, and a run that cannot start raises the red banner and a
notification (issue 14, points 4 and 5)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.app.browser import CHROMIUM, CHROMIUM_ARGS, need_chromium, serving, wait_for

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def test_refused_upload_and_a_run_that_cannot_start(tmp_path):
    need_chromium()
    from playwright.sync_api import sync_playwright

    doc = json.loads((PRESETS / "experiment.json").read_text())
    blue = doc["groups"][1]["name"]
    broken = json.loads(json.dumps(doc))
    broken["groups"][1]["graph"] = [[0, 1], [1, 9]]  # robot 9 does not exist
    broken["groups"][0]["graph"] = [[0, 7]]  # nor robot 7
    (tmp_path / "broken.json").write_text(json.dumps(broken))
    overlap = json.loads(json.dumps(doc))
    overlap["groups"][0]["formation"][1] = list(overlap["groups"][0]["formation"][0])  # A1 at t = 0
    (tmp_path / "overlap.json").write_text(json.dumps(overlap))

    with serving("scenarios/experiment.json", data=tmp_path / "data") as (_, url):
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
            # Playback, the flags and the plots are in sight without scrolling (a 1400 x 900 window).
            for text in ("Play", "No flags.", "mix-up index (m)", "minimum distance (m)", "tracking error (m)"):
                box = page.get_by_text(text, exact=True).first.bounding_box()
                assert box is not None and 0 <= box["y"] and box["y"] + box["height"] <= 900, (text, box)
            page.screenshot(path=str(tmp_path / "layout.png"))
            if keep := __import__("os").environ.get("MASSGAME_LAYOUT_SHOT"):
                page.screenshot(path=keep)

            page.get_by_role("tab", name="Files").click()
            upload = page.locator("input[type=file]")

            upload.set_input_files(str(tmp_path / "broken.json"))
            page.get_by_text("broken.json not loaded").first.wait_for(timeout=30_000)
            page.wait_for_timeout(500)
            text = page.inner_text("body")
            assert "File uploaded successfully." not in text
            assert f"group '{blue}', graph edge 1" in text, text
            assert f"group '{doc['groups'][0]['name']}', graph edge 0" in text, text
            assert "groups[" not in text

            upload.set_input_files(str(tmp_path / "overlap.json"))
            page.get_by_text("overlap.json", exact=False).first.wait_for(timeout=30_000)
            page.get_by_role("button", name="Play").click()
            page.get_by_text("The run cannot start", exact=True).wait_for(timeout=30_000)
            wait_for(lambda: "Cannot start: cannot simulate: A1" in page.inner_text("body"), timeout=20)  # the banner
            browser.close()
