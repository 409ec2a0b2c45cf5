"""In headless Chromium (issue 15): a two-shape program built from the Storyboard panel and played.

`massgame serve` on one group of six robots in a line; in the Storyboard tab a circle is added as a
second shape, its time and morph set; played at full speed, the run (read back from the REST state,
not from the panel) ends with the group in the circle, not the line."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import cKDTree

from core.geometry import shapes
from tests.app.browser import CHROMIUM, CHROMIUM_ARGS, api_url, get_json, need_chromium, serving, wait_for

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
M = 6


def field(page, label: str):
    """The box around a viser input, found by its label."""
    return page.locator(f"label:text-is(\"{label}\")").locator("xpath=ancestor::div[contains(@class,'Flex-root')][1]")


def choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine select) by its label."""
    field(page, label).locator("input:not([type=hidden])").first.click()
    page.get_by_role("option", name=option, exact=True).click()


def type_number(page, label: str, value: float) -> None:
    box = field(page, label).locator("input").first
    box.fill(f"{value:g}")
    box.press("Enter")
    box.blur()


def spread_from(points: np.ndarray, shape: np.ndarray) -> float:
    """How far the worst robot is from the nearest place of ``shape``, both centred (m)."""
    p = points - points.mean(axis=0)
    return float(cKDTree(shape - shape.mean(axis=0)).query(p)[0].max())


def apart(a: np.ndarray, b: np.ndarray) -> float:
    """The Hausdorff distance of two centred point sets, m."""
    return max(spread_from(a, b), spread_from(b, a))


def test_build_a_two_shape_program_in_the_panel_and_play_it(tmp_path):
    need_chromium()
    from playwright.sync_api import sync_playwright

    program = json.loads((PRESETS / "experiment.json").read_text())
    program["name"], program["duration"] = "line to circle", 25.0
    program["groups"] = [{
        "name": "dancers", "color": "#d62728", "formation": shapes.template("line", M, 1.0).round(6).tolist(),
        "graph": "delaunay", "start": [0.0, 0.0],
        "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
    }]  # fmt: skip
    (tmp_path / "line.json").write_text(json.dumps(program))
    line, circle = shapes.template("line", M, 1.0), shapes.template("circle", M, 1.0)
    assert apart(line, circle) > 1.0  # the two pictures are far apart: the check below can tell them

    with serving(str(tmp_path / "line.json"), data=tmp_path / "data") as (_, url):
        state = f"{api_url(url)}/designer/state"
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
            page.get_by_role("tab", name="Storyboard").click()
            page.get_by_text("Storyboard of").first.wait_for(timeout=30_000)

            choose(page, "Made from", "circle")
            type_number(page, "New shape at (s)", 8.0)
            type_number(page, "New shape's morph (s)", 4.0)
            page.get_by_role("button", name="Add shape").click()
            wait_for(lambda: len(get_json(state)["scenario"]["groups"][0].get("shapes", [])) == 2, timeout=30)
            doc = get_json(state)["scenario"]
            assert doc["format"] == "massgame.scenario/2"
            assert doc["groups"][0]["shapes"][1] == {
                "time": 8.0, "morph": 4.0, "template": {"kind": "circle", "spacing": 1.0, "heading": 0.0}
            }  # fmt: skip

            # The new shape is selected: set its time, then its morph.
            type_number(page, "Reached at (s)", 10.0)
            wait_for(lambda: get_json(state)["scenario"]["groups"][0]["shapes"][1]["time"] == 10.0, timeout=30)
            type_number(page, "Morph (s)", 6.0)
            wait_for(lambda: get_json(state)["scenario"]["groups"][0]["shapes"][1]["morph"] == 6.0, timeout=30)
            assert "circle 1 m" in page.inner_text("body")  # the table of shapes shows it

            if keep := os.environ.get("MASSGAME_STORYBOARD_SHOT"):  # docs/storyboard-designer.png
                page.get_by_text("Show assignment lines", exact=True).click()
                page.get_by_role("button", name="Frame all").click()
                page.wait_for_timeout(6000)
                page.screenshot(path=keep)
            choose(page, "Speed", "max")
            page.get_by_role("button", name="Play").click()
            wait_for(lambda: get_json(state)["player"]["status"] == "finished", timeout=120)
            end = get_json(state)
            browser.close()
    assert end["player"]["t"] == pytest.approx(25.0)
    assert not [f for f in end["player"]["flags"] if f["severity"] == "violation"], end["player"]["flags"]
    final = np.array(end["player"]["positions"])
    assert final.shape == (M, 2)
    assert spread_from(final, circle) < 0.01  # the circle, every robot on its place (they started in the line)
    assert apart(final, line) > 1.0
