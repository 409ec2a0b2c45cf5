"""End to end, as a designer uses it: `massgame serve` on the paper's experiment, in headless Chromium."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

from core.export import TIMELINE_HEADER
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

            # A click on the ground appends a waypoint to the selected group's path.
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
    duration, ts = before["scenario"]["duration"], before["scenario"]["params"]["control_period"]
    steps = round(duration / ts)  # 200 s at Ts = 0.1 s since the preset runs until (8) holds
    assert len(body) == steps * 6  # 6 robots
    assert all(len(r) == 17 for r in body)
    assert [r[1] for r in body[:6]] == ["red"] * 3 + ["blue"] * 3
    assert float(body[-1][0]) == pytest.approx(duration - ts)


def test_two_browsers_editing_at_once_see_one_consistent_scenario(tmp_path):
    """Two real Chromium pages add groups at the same time; the server keeps every edit, with unique
    names, and both pages end up showing the same groups."""
    need_chromium()
    from playwright.sync_api import sync_playwright

    with serving("scenarios/experiment.json", data=tmp_path / "data") as (proc, url):
        api = api_url(url)
        before = len(get_json(f"{api}/designer/state")["scenario"]["groups"])
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            pages = []
            for _ in range(2):
                page = browser.new_context(viewport={"width": 1300, "height": 900}).new_page()
                page.goto(url)
                page.wait_for_selector("canvas", timeout=60_000)
                wait_for(lambda page=page: page.get_by_role("button", name="Play").count() > 0, timeout=60)
                page.get_by_text("New formation").click()
                pages.append(page)
            for _ in range(3):  # interleaved clicks from both pages
                for page in pages:
                    page.get_by_role("button", name="Add group").click(no_wait_after=True)
            state = wait_for(lambda: (s := get_json(f"{api}/designer/state"))["revision"] >= 6 and s, timeout=30)
            names = [g["name"] for g in state["scenario"]["groups"]]
            assert len(names) == before + 6 and len(set(names)) == len(names)
            for page in pages:  # both pages show the newest group in their group picker
                wait_for(lambda page=page: page.get_by_text(names[-1]).count() > 0, timeout=30)
            browser.close()


ROBOTS_ON_SCREEN = """() => {
  const m = window.__viserMutable, cam = m.camera, obj = m.nodeRefFromName['/robots'];
  let pos = window.__viserSceneTree.getState()['/robots'].message.props.batched_positions;
  if (!(pos instanceof Float32Array)) pos = new Float32Array(pos.buffer, pos.byteOffset, pos.byteLength / 4);
  obj.updateMatrixWorld(); cam.updateMatrixWorld();
  const W = obj.matrixWorld.elements, V = cam.matrixWorldInverse.elements, P = cam.projectionMatrix.elements;
  const mul = (M, v) => [0, 1, 2, 3].map(r => M[r] * v[0] + M[4 + r] * v[1] + M[8 + r] * v[2] + M[12 + r] * v[3]);
  const xs = [], ys = [];
  for (let i = 0; i < pos.length; i += 3) {
    const c = mul(P, mul(V, mul(W, [pos[i], pos[i + 1], pos[i + 2], 1])));
    xs.push(c[0] / c[3]); ys.push(c[1] / c[3]);
  }
  return [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys), pos.length / 3];
}"""


def test_a_load_frames_the_program_and_ctrl_z_undoes_it(tmp_path):
    """From the stadium (1,024 robots) to the experiment (6): the camera frames the new program,
    so its robots' bounding box (projected with the page's own camera) covers a real share of the
    canvas; then Ctrl+Z undoes the load."""
    need_chromium()
    from playwright.sync_api import sync_playwright

    with serving("scenarios/stadium-showcase.json", data=tmp_path / "data") as (proc, url):
        api = api_url(url)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            page = browser.new_context(viewport={"width": 1300, "height": 850}).new_page()
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
            page.get_by_role("tab", name="Files").click()
            page.wait_for_timeout(1000)
            choose(page, "Preset", "experiment")  # the page opened on the stadium
            page.get_by_role("button", name="Load preset").click()
            wait_for(lambda: len(get_json(f"{api}/designer/state")["scenario"]["groups"]) == 2, timeout=60)
            box = wait_for(lambda: (b := page.evaluate(ROBOTS_ON_SCREEN))[4] == 6 and b, timeout=60)
            page.wait_for_timeout(1500)  # the camera move is animated
            x0, x1, y0, y1, _ = page.evaluate(ROBOTS_ON_SCREEN)
            share = max(x1 - x0, y1 - y0) / 2  # normalised device coordinates span 2
            assert -1 <= x0 < x1 <= 1 and -1 <= y0 < y1 <= 1, box  # every robot on screen
            assert share > 0.2, (share, box)  # not an 80-pixel patch
            print("robots' share of the canvas after the load:", round(share, 3))
            page.evaluate("document.activeElement && document.activeElement.blur()")  # keys to the page
            page.keyboard.press("Control+z")
            wait_for(lambda: len(get_json(f"{api}/designer/state")["scenario"]["groups"]) == 8, timeout=30)
            browser.close()
