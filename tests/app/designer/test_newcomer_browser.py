"""In headless Chromium (issue 24's newcomer trial, the second round): what still got in a newcomer's way.

- The Flags panel says in plain words what each listed flag means (what broke, what to do), the words
  ``docs/checks.md`` gives, not only in a button's hover hint.
- A casual click on the ground adds nothing until the person picks "add waypoint".
- The Storyboard tab's pictures table appears when a run ends, without re-selecting a group.
- The same red notification (A6) is not stacked once per edit: at most one is on screen.
- "Frame group" shows the selected group's robots big, inside the visible stage.

The program (``newcomer``): red, a line of 6 whose second shape is a circle at 4 m (a graph warning: the
picture stretches the path graph's edges), and blue, a line 12 m away that moves 3 m at 8 s; 14 s long, so
blue has not arrived when the run ends ((8) is violated) and red is still near blue (A6).
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from types import SimpleNamespace

import pytest

import core
from app.designer.panels.flags import ADVICE, a3_advice, graph_advice
from core.geometry import shapes
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import (
    choose,
    chromium,
    open_designer,
    program_on_screen,
    settled_camera,
    stage,
    tab,
    type_number,
)

pytestmark = pytest.mark.browser
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def newcomer(tmp_path: Path, **changes) -> Path:
    program = json.loads((PRESETS / "experiment.json").read_text())
    line = shapes.template("line", 6, 1.0).round(6).tolist()
    program.update(name="newcomer", duration=14.0, format="massgame.scenario/2")
    program["groups"] = [
        {"name": "red", "color": "#d62728", "graph": "path", "start": [0.0, 0.0],
         "shapes": [{"time": 0.0, "morph": 0.0, "points": line},
                    {"time": 10.0, "morph": 6.0, "template": {"kind": "circle", "spacing": 4.0}}],
         "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]}},
        {"name": "blue", "color": "#1f77b4", "graph": "path", "start": [0.0, 12.0],
         "shapes": [{"time": 0.0, "morph": 0.0, "points": line}],
         "path": {"interpolation": "step", "waypoints": [
             {"t": 0.0, "at": [0.0, 12.0]}, {"t": 5.0, "at": [0.0, 12.0]}, {"t": 8.0, "at": [3.0, 12.0]}]}},
    ]  # fmt: skip
    program.update(changes)
    path = tmp_path / "newcomer.json"
    path.write_text(json.dumps(program))
    return path


def words(text: str) -> str:
    return re.sub(r"\s+", " ", text).strip()


def test_the_flags_panel_says_what_each_flag_means(tmp_path):
    need_chromium()
    with serving(str(newcomer(tmp_path)), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        page.get_by_role("button", name=re.compile(r"^graph · ")).first.wait_for(timeout=60_000)  # a static warning
        body = words(page.inner_text("body"))
        graph = [SimpleNamespace(**f) for f in get_json(state)["player"]["flags"] if f["check"] == "graph"]
        assert words(graph_advice(graph)) in body, body[:2000]  # a stretch warning: what it means for red
        choose(page, "Speed", "max")
        page.get_by_role("button", name="Play").click()
        wait_for(lambda: get_json(state)["player"]["status"] == "finished", timeout=180)
        page.get_by_role("button", name=re.compile(r"^\(8\) · ")).first.wait_for(timeout=60_000)
        shown = get_json(state)
        flags = shown["player"]["flags"]
        listed = {f["check"] for f in flags}
        assert {"graph", "(8)"} <= listed, listed
        body = words(page.inner_text("body"))
        for check in listed:  # every flag listed has its line, as docs/checks.md words it
            line = ADVICE[check]
            if check == "A3":  # its words say whose robots met: one group's own, or two groups'
                line = a3_advice([SimpleNamespace(robots=f["robots"]) for f in flags if f["check"] == "A3"],
                                 shown["scenario"]["params"]["safe_radius"])  # fmt: skip
            if check == "graph":  # a stretch warning's words name the program's groups and its longest stretch
                line = graph_advice([SimpleNamespace(**f) for f in flags if f["check"] == "graph"])
            assert words(line) in body, (check, body[:3000])


def test_the_pictures_table_comes_with_the_end_of_the_run(tmp_path):
    need_chromium()
    with serving(str(newcomer(tmp_path)), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        tab(page, "Storyboard")  # opened before the run: the table must come by itself when the run ends
        page.get_by_text("Storyboard of red").first.wait_for(timeout=60_000)
        assert "each stands when every robot is within" not in page.inner_text("body")
        choose(page, "Speed", "max")
        page.get_by_role("button", name="Play").click()
        wait_for(lambda: get_json(state)["player"]["status"] == "finished", timeout=180)
        page.wait_for_timeout(3000)  # a refresh or two of the panels
        text = page.inner_text("body")  # without re-selecting a group (the table came only then)
        assert "each stands when every robot is within" in text and "on time" in text, text[-1500:]


def test_a_click_on_the_ground_adds_nothing_until_add_waypoint_is_picked(tmp_path):
    need_chromium()
    with serving(str(newcomer(tmp_path)), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        settled_camera(page)
        before = get_json(state)
        area = stage(page)
        at = ((area["left"] + area["right"]) / 2, (area["top"] + area["bottom"]) / 2 + 60)
        page.mouse.click(*at)  # a casual click on the stage
        page.wait_for_timeout(4000)
        after = get_json(state)
        assert after["revision"] == before["revision"], "a click with the default click mode edited the program"
        assert after["scenario"] == before["scenario"]

        tab(page, "Groups")
        choose(page, "Click on ground", "add waypoint")
        page.wait_for_timeout(1000)
        page.mouse.click(*at)
        wait_for(lambda: len(get_json(state)["scenario"]["groups"][0]["path"]["waypoints"]) == 2, timeout=60)


def notices(page, title: str) -> int:
    return page.locator(".mantine-Notification-root", has_text=title).count()


def test_the_same_flag_notification_is_not_stacked_while_editing(tmp_path):
    """blue ends 0.2 m above red's middle robots: a static A6 (the crossing cannot finish), announced again
    after every edit (the checks come back a moment later); five quick edits leave one notice, not five."""
    need_chromium()
    scenario = newcomer(tmp_path)
    program = json.loads(scenario.read_text())
    program["groups"][1]["path"]["waypoints"][-1]["at"] = [0.0, 0.2]
    program["groups"][0]["shapes"].pop()  # red stays a line
    scenario.write_text(json.dumps(program))
    with serving(str(scenario), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        title = "A6: the crossing is not finished by the end"
        page.locator(".mantine-Notification-root", has_text=title).first.wait_for(timeout=60_000)
        tab(page, "Parameters")
        seen = 1
        for duration in (15, 16, 17, 18, 19):
            before = get_json(state)["revision"]
            type_number(page, "Duration (s)", duration)
            wait_for(lambda before=before: get_json(state)["revision"] > before, timeout=60)
            page.wait_for_timeout(700)  # the checks come back, the notice with them
            seen = max(seen, notices(page, title))
        assert seen == 1, f"{seen} notices of the same A6 on screen at once"
        assert notices(page, title) == 1  # still one: replaced by each edit's checks, not gone


def test_frame_group_shows_the_selected_groups_robots_big(tmp_path):
    """mass-game's default framing fits the whole program (its paths too), so a group's 40 robots are a
    few px wide; "Frame group" frames the selected group's robots inside the stage, at least a third of it."""
    need_chromium()
    sizes = [g.size for g in core.load_scenario(PRESETS / "mass-game.json").groups]
    with serving("mass-game", data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: program_on_screen(page)["count"] >= sum(sizes), timeout=90)
        settled_camera(page)
        tab(page, "Groups")
        choose(page, "Group", "blue")
        first, count = sum(sizes[:2]), sizes[2]

        def blue_box() -> tuple[float, float, float, float]:
            points = program_on_screen(page)["points"][first : first + count]
            xs, ys = [p[0] for p in points], [p[1] for p in points]
            return min(xs), max(xs), min(ys), max(ys)

        area = stage(page)
        width, height = area["right"] - area["left"], area["bottom"] - area["top"]
        x0, x1, y0, y1 = blue_box()
        assert x1 - x0 < width / 3 and y1 - y0 < height / 3  # framed with the whole program: small
        assert page.get_by_role("button", name="Frame group").count() == 1
        page.get_by_role("button", name="Frame group").click()
        page.wait_for_timeout(1000)
        settled_camera(page)
        x0, x1, y0, y1 = blue_box()
        where = f"blue x {x0:.0f}..{x1:.0f}, y {y0:.0f}..{y1:.0f} px; stage {area}"
        assert area["left"] <= x0 and x1 <= area["right"] and area["top"] <= y0 and y1 <= area["bottom"], where
        assert x1 - x0 >= width / 3 or y1 - y0 >= height / 3, where


def test_the_first_ctrl_z_after_a_reload_undoes_the_last_edit(tmp_path):
    """A reload is a new viser client: its first Ctrl+Z said "nothing of yours to undo" and changed nothing."""
    need_chromium()
    with serving(str(newcomer(tmp_path)), data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        page = open_designer(browser, url)
        tab(page, "Parameters")
        type_number(page, "Duration (s)", 20)
        wait_for(lambda: get_json(state)["scenario"]["duration"] == 20.0, timeout=60)
        page.reload()
        page.wait_for_selector("canvas", timeout=90_000)
        wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=90)
        page.wait_for_timeout(2000)
        before = get_json(state)["revision"]
        page.keyboard.press("Control+z")
        wait_for(lambda: get_json(state)["revision"] > before, timeout=30)
        assert get_json(state)["scenario"]["duration"] == 14.0
