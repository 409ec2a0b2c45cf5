"""End to end, as a designer uses it: `massgame serve` on the paper's experiment, in headless Chromium."""

from __future__ import annotations

import csv
import io
import json
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from core.files.run_writer import TIMELINE_HEADER
from tests.app.browser import CHROMIUM, CHROMIUM_ARGS, api_url, get_json, need_chromium, serving, wait_for

pytestmark = pytest.mark.browser


def choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine select) by its label."""
    field = page.locator(f"label:text-is('{label}')").locator("xpath=ancestor::div[contains(@class,'Flex-root')][1]")
    field.locator("input:not([type=hidden])").first.click()
    page.get_by_role("option", name=option, exact=True).click()


def test_designer_edit_play_pause_download(tmp_path):
    need_chromium()
    from playwright.sync_api import sync_playwright

    with serving("scenarios/experiment.json", data=tmp_path / "data") as (proc, url):
        api = api_url(url)
        before = get_json(f"{api}/designer/state")
        waypoints_before = before["scenario"]["groups"][0]["path"]["waypoints"]
        start_positions = np.array(
            [np.add(g["start"], p) for g in before["scenario"]["groups"] for p in g["formation"]]
        )
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            context = browser.new_context(viewport={"width": 1400, "height": 900}, accept_downloads=True)
            page = context.new_page()
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
            page.wait_for_timeout(2000)

            # With "add waypoint" picked, a click on the ground appends a waypoint to the selected group's path.
            choose(page, "Click on ground", "add waypoint")
            page.mouse.click(450, 650)
            after = wait_for(
                lambda: (s := get_json(f"{api}/designer/state"))["revision"] > before["revision"] and s, timeout=20
            )
            waypoints_after = after["scenario"]["groups"][0]["path"]["waypoints"]
            assert len(waypoints_after) == len(waypoints_before) + 1
            assert waypoints_after[-1]["t"] > waypoints_after[-2]["t"]

            # Play, let it run, pause: the robots moved on the server.
            page.get_by_role("button", name="Play").click()
            wait_for(lambda: get_json(f"{api}/designer/state")["player"]["t"] >= 2.0, timeout=60)
            page.get_by_role("button", name="Pause").click()
            paused = wait_for(
                lambda: (s := get_json(f"{api}/designer/state"))["player"]["status"] == "paused" and s, timeout=20
            )
            moved = np.linalg.norm(np.array(paused["player"]["positions"]) - start_positions, axis=1)
            assert moved.max() > 0.01, moved
            page.wait_for_timeout(1000)
            page.screenshot(path=str(tmp_path / "designer.png"))
            if keep := __import__("os").environ.get("MASSGAME_SCREENSHOT"):
                page.screenshot(path=keep)
            assert (tmp_path / "designer.png").stat().st_size > 10_000

            # Run to the end as fast as it goes, then download the timeline from the Files tab.
            choose(page, "Speed", "max")
            page.get_by_role("button", name="Play").click()
            wait_for(lambda: get_json(f"{api}/designer/state")["player"]["status"] == "finished", timeout=120)
            page.get_by_role("tab", name="Files").click()
            with page.expect_download(timeout=30_000) as download:
                page.get_by_role("button", name="Download timeline.csv").click()
            text = open(download.value.path()).read()
            browser.close()

    rows = list(csv.reader(io.StringIO(text)))
    assert ",".join(rows[0]) == TIMELINE_HEADER
    body = rows[1:]
    preset = json.loads(Path("scenarios/experiment.json").read_text())
    steps = round(preset["duration"] / preset["params"]["control_period"])
    assert len(body) == steps * 6  # every control step of the preset, 6 robots
    assert all(len(r) == 17 for r in body)
    assert [r[1] for r in body[:6]] == ["red"] * 3 + ["blue"] * 3
    assert float(body[-1][0]) == pytest.approx((steps - 1) * preset["params"]["control_period"])


def test_two_browsers_editing_at_once_see_one_consistent_scenario(tmp_path):
    """Two real Chromium browsers, each driven from its own thread, add groups at the same moment;
    the server keeps every edit, with unique names, and both pages end up showing the same groups.
    The clicks' time spans are recorded: the test fails unless the two browsers' clicks overlap."""
    need_chromium()
    from playwright.sync_api import sync_playwright

    clicks_each = 3
    with serving("scenarios/experiment.json", data=tmp_path / "data") as (proc, url):
        api = api_url(url)
        before = len(get_json(f"{api}/designer/state")["scenario"]["groups"])
        ready = threading.Barrier(2, timeout=120)
        added = threading.Event()
        spans: dict[int, tuple[float, float]] = {}
        shown: dict[int, bool] = {}
        errors: list[BaseException] = []
        expected: dict[str, list[str]] = {}

        def designer(who: int) -> None:
            try:
                with sync_playwright() as pw:  # one Playwright, one browser per thread (sync API rule)
                    browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
                    page = browser.new_context(viewport={"width": 1300, "height": 900}).new_page()
                    page.goto(url)
                    page.wait_for_selector("canvas", timeout=60_000)
                    wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
                    page.get_by_text("New formation").click(no_wait_after=True)
                    button = page.get_by_role("button", name="Add group")
                    button.wait_for(timeout=30_000)
                    ready.wait()  # both browsers start clicking at the same moment
                    first = time.monotonic()
                    for _ in range(clicks_each):
                        button.click(no_wait_after=True)
                    spans[who] = (first, time.monotonic())
                    added.wait(60)
                    names = expected.get("names", [])
                    shown[who] = bool(names) and wait_for(lambda: page.get_by_text(names[-1]).count() > 0, timeout=30)
                    browser.close()
            except BaseException as err:  # noqa: BLE001  (re-raised in the main thread)
                errors.append(err)
                ready.abort()
                added.set()

        threads = [threading.Thread(target=designer, args=(who,), daemon=True) for who in (0, 1)]
        for thread in threads:
            thread.start()
        try:
            state = wait_for(
                lambda: errors or ((s := get_json(f"{api}/designer/state"))["revision"] >= 2 * clicks_each
                                   and len(s["scenario"]["groups"]) >= before + 2 * clicks_each and s),
                timeout=180,
            )  # fmt: skip
            assert not errors, errors
            expected["names"] = [g["name"] for g in state["scenario"]["groups"]]
        finally:
            added.set()
            for thread in threads:
                thread.join(120)
        assert not errors, errors
        names = expected["names"]
        assert len(names) == before + 2 * clicks_each and len(set(names)) == len(names), names
        (a0, a1), (b0, b1) = spans[0], spans[1]
        assert max(a0, b0) < min(a1, b1), f"the two browsers' clicks did not overlap: {spans}"
        assert shown == {0: True, 1: True}  # both pages show the newest group
