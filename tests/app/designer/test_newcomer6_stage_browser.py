"""Issue 24's newcomer trial, round 6, in headless Chromium (1400 x 900): the camera follows an edit that puts
part of the program off the visible stage (and keeps still for one that does not), mass-game's letters are
framed large enough to read on a fresh page."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

import core
from core.geometry import shapes
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    box,
    choose,
    chromium,
    field,
    framing_problem,
    open_designer,
    program_on_screen,
    robots_drawn,
    settled_camera,
    tab,
    type_number,
    type_text_picture,
)

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def one_line(tmp_path: Path) -> Path:
    """A program of one group "t": a line of 6 robots, 1 m apart, standing at the origin for 60 s."""
    doc = json.loads((PRESETS / "experiment.json").read_text())
    doc["format"], doc["name"], doc["duration"] = "massgame.scenario/2", "t", 60.0
    doc["groups"] = [{
        "name": "t", "color": "#d62728", "graph": "delaunay", "start": [0.0, 0.0],
        "shapes": [{"time": 0.0, "morph": 0.0, "template": {"kind": "line", "spacing": 1.0, "count": 6}}],
        "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
    }]  # fmt: skip
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    return path


def camera(page) -> list[float]:
    return page.evaluate("() => window.__viserMutable.camera.matrixWorld.elements.map((x) => +x.toFixed(3))")


def edited(url: str, before: int) -> None:
    wait_for(lambda: get_json(api_url(url, "/designer/state"))["revision"] > before, timeout=60)


def test_the_camera_follows_an_edit_that_leaves_the_stage_and_keeps_still_for_one_that_does_not(tmp_path):
    """A group moved to x = 30 was off the stage until Frame all; a picture bigger than the program ran under
    the panel: the camera frames again when an edit puts part of the program outside the stage, not otherwise."""
    need_chromium()
    state = lambda: get_json(api_url(url, "/designer/state"))  # noqa: E731
    with serving(str(one_line(tmp_path)), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: robots_drawn(page) == 6, timeout=60)
        settled_camera(page)
        assert framing_problem(page) is None

        # an edit inside the view: the camera keeps still
        still = camera(page)
        tab(page, "Groups")
        before = state()["revision"]
        entry = field(page, "Start x, y (m)").locator("input:not([type=hidden])").nth(1)
        entry.fill("0.3")  # 0.3 m north: well inside the framed stage
        entry.press("Enter")
        edited(url, before)
        wait_for(lambda: state()["scenario"]["groups"][0]["start"][1] == 0.3, timeout=60)
        page.wait_for_timeout(1500)
        settled_camera(page)
        assert camera(page) == still, "the camera moved for an edit that left the program inside the stage"

        # the group's start far away: framed again
        before = state()["revision"]
        entry = box(page, "Start x, y (m)")
        entry.fill("30")
        entry.press("Enter")
        edited(url, before)
        wait_for(lambda: state()["scenario"]["groups"][0]["start"][0] == 30.0, timeout=60)
        page.wait_for_timeout(1500)
        settled_camera(page)
        problem = framing_problem(page)
        assert problem is None, f"after moving the group's start to x = 30: {problem}"

        # Use N robots, then a text picture far bigger than the line: its robots stay on the stage
        spacing = 10.0
        needed = shapes.robots_to_read("T", spacing=spacing)
        type_text_picture(page, "t", "T")
        type_number(page, "Shape spacing (m)", spacing)
        page.get_by_role("button", name=f"Use {needed} robots").click()
        wait_for(lambda: state()["scenario"]["groups"][0]["shapes"][0]["template"]["count"] == needed, 60)
        type_number(page, "New shape at (s)", 20)
        before = state()["revision"]
        page.get_by_role("button", name="Add shape").click()
        wait_for(lambda: len(state()["scenario"]["groups"][0]["shapes"]) == 2, timeout=60)
        page.get_by_role("button", name="Play").click()
        wait_for(lambda: state()["player"]["t"] >= 25.0, timeout=180)
        page.get_by_role("button", name="Pause").click()
        type_number(page, "Time (s)", 25)
        page.wait_for_timeout(1500)
        settled_camera(page)
        problem = framing_problem(page)
        assert problem is None, f"at 25 s, the {needed} robots in a T of {spacing:g} m spacing: {problem}"


def test_mass_games_letters_are_framed_large_enough_to_read_on_a_fresh_page(tmp_path):
    """mass-game's letters were a few px wide on a fresh page (red's G 31 x 20 px at 1400 x 900, squashed by a
    low camera and shrunk by the empty corners of the program's box): the whole program is framed from high
    above, its points filling the stage, so each starting letter is at least 30 px both ways."""
    need_chromium()
    groups = core.load_scenario(PRESETS / "mass-game.json").groups
    with serving("mass-game", data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: program_on_screen(page)["count"] >= sum(g.size for g in groups), timeout=90)
        settled_camera(page)
        assert framing_problem(page) is None
        points, first, sizes = program_on_screen(page)["points"], 0, {}
        for g in groups:
            xs, ys = [p[0] for p in points[first : first + g.size]], [p[1] for p in points[first : first + g.size]]
            first += g.size
            sizes[g.name] = (round(max(xs) - min(xs)), round(max(ys) - min(ys)))
        assert all(min(size) >= 30 for size in sizes.values()), f"the letters' width x height, px: {sizes}"


def playback_top(page) -> float:
    """px: where the Playback folder's title stands on the page."""
    return page.get_by_text("Playback", exact=True).first.bounding_box()["y"]


def run_panel(page) -> str:
    """The left-docked Run panel's text (the Flags list, then the plots)."""
    return page.locator("[data-dock-region=left]").inner_text()


def notices(page, title: str) -> int:
    return page.locator(".mantine-Notification-root", has_text=title).count()


def test_the_banner_is_one_line_and_a_flags_notice_goes_when_its_flag_does(tmp_path):
    """A red banner pushed the Playback panel ~170 px down, and an "A6: the crossing is not finished"
    notification stayed on screen while the Flags panel said "No flags": the banner is one line, and a flag's
    notification goes once the checks come back without that flag."""
    from tests.app.designer.test_newcomer_browser import newcomer

    need_chromium()
    scenario = newcomer(tmp_path)
    program = json.loads(scenario.read_text())
    program["groups"][1]["path"]["waypoints"][-1]["at"] = [0.0, 0.2]  # blue ends on red's line: a static A6
    program["groups"][0]["shapes"].pop()  # red stays a line (no graph warning)
    scenario.write_text(json.dumps(program))
    title = "A6: the crossing is not finished by the end"
    with serving(str(scenario), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = lambda: get_json(api_url(url, "/designer/state"))  # noqa: E731
        page = open_designer(browser, url)
        page.locator(".mantine-Notification-root", has_text=title).first.wait_for(timeout=60_000)
        wait_for(lambda: "A6" in run_panel(page), timeout=60)
        with_banner = playback_top(page)

        tab(page, "Groups")
        choose(page, "Group", "blue")
        tab(page, "Path")
        choose(page, "Waypoint", "2: t = 8.0 s")
        x = field(page, "Waypoint x, y (m)").locator("input:not([type=hidden])").first

        def end_at(value: float) -> None:
            before = state()["revision"]
            x.fill(f"{value:g}")
            x.press("Enter")
            edited(url, before)
            wait_for(lambda: state()["scenario"]["groups"][1]["path"]["waypoints"][-1]["at"][0] == value, 60)

        end_at(8.0)  # blue ends 5.5 m clear of red: no A6
        wait_for(lambda: "A6" not in run_panel(page) and "Checking" not in run_panel(page), timeout=60)
        page.wait_for_timeout(1000)
        without = playback_top(page)
        assert with_banner - without <= 40, f"the banner pushes Playback {with_banner - without:.0f} px down"

        end_at(0.0)  # A6 again: a fresh notice (8 s on screen unless its flag goes)
        page.locator(".mantine-Notification-root", has_text=title).first.wait_for(timeout=60_000)
        end_at(8.0)
        wait_for(lambda: "A6" not in run_panel(page) and "Checking" not in run_panel(page), timeout=60)
        listed_at = time.monotonic()
        wait_for(lambda: notices(page, title) == 0, timeout=20)
        gone = time.monotonic() - listed_at
        assert gone < 3.0, f"the A6 notice stayed {gone:.1f} s after the Flags panel stopped listing A6"
