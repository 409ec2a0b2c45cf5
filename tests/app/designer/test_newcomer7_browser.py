"""Issue 24's newcomer trial, round 7, in headless Chromium (1400 x 900): mass-game's starting letters are not
covered by the stage's labels, and every key time of the storyboard can be found under the time slider."""

from __future__ import annotations

from pathlib import Path

import pytest

import core
from tests.app.browser import need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    chromium,
    labels_on_screen,
    open_designer,
    robots_on_screen,
    settled_camera,
)

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
ROBOT_PX = 2.0
"""px: counted around each robot's projected centre (a robot drawn at R_safe / 2 is about 3 px across here)."""


def covered(label: dict, robots: list[list[float]]) -> list[int]:
    """The robots whose centre (with ROBOT_PX around it) lies inside a label's screen box."""
    return [i for i, (x, y) in enumerate(robots)
            if label["left"] - ROBOT_PX <= x <= label["right"] + ROBOT_PX
            and label["top"] - ROBOT_PX <= y <= label["bottom"] + ROBOT_PX]  # fmt: skip


def test_the_stage_labels_do_not_cover_mass_games_starting_letters(tmp_path):
    """On a fresh page the group names ("red") and the waypoint labels ("red t=20s") sat on the letters they
    name, on a white box: each label now stands beside its group's robots, none of any group under it at
    t = 0, and near what it names (the name within a label's height of its letter)."""
    need_chromium()
    groups = core.load_scenario(PRESETS / "mass-game.json").groups
    total = sum(g.size for g in groups)
    with serving("mass-game", data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: len(robots_on_screen(page)) == total, timeout=90)
        wait_for(lambda: len(labels_on_screen(page)) >= 2 * len(groups), timeout=60)
        settled_camera(page)
        page.wait_for_timeout(1000)
        robots, labels = robots_on_screen(page), labels_on_screen(page)
        page.screenshot(path=str(tmp_path / "mass-game.png"))
        on_letters = {label["text"]: covered(label, robots) for label in labels}
        assert not any(on_letters.values()), {text: len(i) for text, i in on_letters.items() if i}
        first = 0
        for gi, g in enumerate(groups):
            xs = [p[0] for p in robots[first : first + g.size]]
            ys = [p[1] for p in robots[first : first + g.size]]
            first += g.size
            name = next(label for label in labels if label["name"] == f"/names/{gi}")
            height = name["bottom"] - name["top"]
            dx = max(min(xs) - name["right"], name["left"] - max(xs), 0.0)
            dy = max(min(ys) - name["bottom"], name["top"] - max(ys), 0.0)
            assert max(dx, dy) <= height, f"{g.name}'s name stands {max(dx, dy):.0f} px from its letter"
