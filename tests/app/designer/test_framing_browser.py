"""In headless Chromium (issue 24 item 1): the camera frames the program inside the visible stage,
between the left "Run" panel and the main panel, on a fresh page, after Frame all, after every load
and after a restart that restores the autosave.

"Framed" is measured on the page alone: every robot and waypoint marker the page draws, projected by
the camera the page renders with, lies inside the canvas's part between the panels (read from the
DOM), and the box they make is at least a third of that part's width or height."""

from __future__ import annotations

from pathlib import Path

import pytest

import core
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    choose,
    chromium,
    framing_problem,
    open_designer,
    robots_drawn,
    settled_camera,
    tab,
)

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def robots_in(preset: str) -> int:
    return sum(g.size for g in core.load_scenario(PRESETS / f"{preset}.json").groups)


def framed(page, what: str) -> None:
    settled_camera(page)
    problem = framing_problem(page)
    assert problem is None, f"{what}: {problem}"


def load_preset(page, url: str, name: str) -> None:
    tab(page, "Files")
    choose(page, "Preset", name)
    before = get_json(api_url(url, "/designer/state"))["revision"]
    page.get_by_role("button", name="Load preset").click()
    wait_for(lambda: get_json(api_url(url, "/designer/state"))["revision"] > before, timeout=60)
    wait_for(lambda: robots_drawn(page) == robots_in(name), timeout=60)


def test_the_program_is_framed_between_the_panels(tmp_path):
    need_chromium()
    data = tmp_path / "data"
    with serving("simulation1", data=data) as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        framed(page, "a fresh page on simulation1")

        page.mouse.move(690, 450)  # over the stage
        for _ in range(4):  # zoom far in until the program leaves the view (a loaded page may take fewer steps)
            for _ in range(12):
                page.mouse.wheel(0, -400)
                page.wait_for_timeout(50)
            settled_camera(page)
            if framing_problem(page) is not None:
                break
        assert framing_problem(page) is not None  # the check sees a camera that does not frame
        page.get_by_role("button", name="Frame all").click()
        framed(page, "Frame all")

        for name in ("experiment", "simulation1", "mass-game"):
            load_preset(page, url, name)
            framed(page, f"after loading {name}")

        second = open_designer(browser, url)  # every page frames on its first connection
        framed(second, "a second fresh page on mass-game")

    with serving(data=data) as (_, url), chromium() as browser:  # no scenario: the autosave is restored
        page = open_designer(browser, url)
        wait_for(lambda: robots_drawn(page) == robots_in("mass-game"), timeout=60)
        framed(page, "a fresh page after a restart restoring the autosave (mass-game)")
