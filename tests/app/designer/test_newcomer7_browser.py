"""Issue 24's newcomer trial, round 7, in headless Chromium (1400 x 900): mass-game's starting letters are not
covered by the stage's labels, and every key time of the storyboard can be found under the time slider."""

from __future__ import annotations

import json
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


def close_pictures(tmp_path: Path) -> Path:
    """A program of one group "t" whose storyboard reaches three pictures within 2 % of its 100 s: at 50, 51
    and 52 s (a line of 6 robots, spaced 1, 1.2, 1.4 and 1 m)."""
    doc = json.loads((PRESETS / "experiment.json").read_text())
    doc["format"], doc["name"], doc["duration"] = "massgame.scenario/2", "close", 100.0
    line = lambda spacing: {"kind": "line", "spacing": spacing, "count": 6}  # noqa: E731
    doc["groups"] = [{
        "name": "t", "color": "#d62728", "graph": "delaunay", "start": [0.0, 0.0],
        "shapes": [{"time": 0.0, "morph": 0.0, "template": line(1.0)},
                   {"time": 50.0, "morph": 0.5, "template": line(1.2)},
                   {"time": 51.0, "morph": 0.5, "template": line(1.4)},
                   {"time": 52.0, "morph": 0.5, "template": line(1.0)}],
        "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
    }]  # fmt: skip
    path = tmp_path / "close.json"
    path.write_text(json.dumps(doc))
    return path


PLAYBACK_JS = """() => {
  let e = document.querySelector('.mantine-Slider-root');
  while (e && !e.innerText.includes('Compare with ORCA')) e = e.parentElement;
  return e ? e.innerText : '';
}"""


def findable(text: str, t: float) -> bool:
    """Whether key time ``t`` is written in the Playback folder's text: to 0.1 s, or as a mark's label."""
    return f"{t:.1f}" in text or f"{t:g} s" in text


@pytest.mark.parametrize("program", ["mass-game", "close"])
def test_every_key_time_can_be_found_under_the_time_slider(tmp_path, program):
    """mass-game's slider was labelled 0, 35.7, 170, 240 s: its 220 s picture (too close to 240 s) and 36.1 s
    (too close to 35.7 s) had a mark without a number. Every key time is now written in the Playback folder,
    on mass-game and on three pictures within 2 % of the duration."""
    need_chromium()
    path = PRESETS / "mass-game.json" if program == "mass-game" else close_pictures(tmp_path)
    scenario = core.load_scenario(path)
    keys = sorted({float(k.time) for g in scenario.groups for k in g.keys[1:]})
    assert len(keys) >= 3
    with serving(str(path), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: page.locator(".mantine-Slider-markLabel").count() >= 2, timeout=60)
        page.wait_for_timeout(1000)
        text = page.evaluate(PLAYBACK_JS)
        assert "Play" in text and "Time (s)" in text, text
        lost = [t for t in keys if not findable(text, t)]
        assert not lost, f"key times written nowhere under the slider: {lost}; the folder says: {text!r}"
