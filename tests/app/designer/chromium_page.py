"""The designer in headless Chromium, read as a person sees it: fields by their label, the stage between
the panels, the program's place on the screen (projected by the page's own three.js camera).

Used by the issue-24 browser tests (framing, the lost edit, text guidance). Nothing here knows the
server's code: the stage's edges are read from the DOM (the left dock region, the main panel), the
robots and waypoint markers from the page's scene state (``window.__viserSceneTree``), and their
screen places from the camera the page renders with (``window.__viserMutable.camera``).
"""

from __future__ import annotations

import contextlib
import time

from tests.app.browser import CHROMIUM, CHROMIUM_ARGS, wait_for

VIEWPORT = {"width": 1400, "height": 900}


@contextlib.contextmanager
def chromium():
    """A headless Chromium (system's), closed afterwards."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
        try:
            yield browser
        finally:
            browser.close()


def open_designer(browser, url: str):
    """A fresh page (own context: no state shared with other pages) on the designer, once its panels are built."""
    context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
    context.set_default_timeout(180_000)  # a loaded 2-core machine with software WebGL stalls pages for a minute
    page = context.new_page()
    page.goto(url)
    page.wait_for_selector("canvas", timeout=90_000)
    wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=90)
    return page


def field(page, label: str):
    """The box around a viser input, found by its label."""
    return page.locator(f'label:text-is("{label}")').locator("xpath=ancestor::div[contains(@class,'Flex-root')][1]")


def box(page, label: str):
    return field(page, label).locator("input:not([type=hidden])").first


def choose(page, label: str, option: str) -> None:
    """Pick an option of a viser dropdown (a Mantine select) by its label."""
    box(page, label).click()
    page.get_by_role("option", name=option, exact=True).click()


def type_number(page, label: str, value: float) -> None:
    entry = box(page, label)
    entry.fill(f"{value:g}")
    entry.press("Enter")
    entry.blur()


def tab(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()


def type_text_picture(page, group: str, text: str) -> None:
    """Pick ``group`` in the Groups tab, open its storyboard and type ``text`` as its picture's text (Enter)."""
    tab(page, "Groups")
    choose(page, "Group", group)
    tab(page, "Storyboard")
    page.get_by_text(f"Storyboard of {group}").first.wait_for(timeout=60_000)
    choose(page, "Made from", "text")
    entry = box(page, "Text")
    entry.fill(text)
    entry.press("Enter")


# -- the stage and the program on it --------------------------------------------------------------

STAGE_JS = """() => {
  const canvas = document.querySelector('canvas').getBoundingClientRect();
  const dock = document.querySelector('[data-dock-region=left]');
  let left = canvas.left;
  if (dock) { const r = dock.getBoundingClientRect(); if (r.width > 0) left = Math.max(left, r.right); }
  let right = canvas.right;
  const title = [...document.querySelectorAll('*')].find(
      (e) => e.childElementCount === 0 && e.textContent.trim() === 'massgame designer');
  const panel = title && title.closest('.mantine-Paper-root');
  if (panel) right = Math.min(right, panel.getBoundingClientRect().left);
  return {left, right, top: canvas.top, bottom: canvas.bottom};
}"""

PROGRAM_JS = """() => {
  const mutable = window.__viserMutable, tree = window.__viserSceneTree.getState();
  const camera = mutable.camera;
  const V3 = camera.position.constructor;
  camera.updateMatrixWorld();
  const canvas = document.querySelector('canvas').getBoundingClientRect();
  const out = [];
  for (const name of ['/robots', '/paths/waypoints']) {
    const node = tree[name], obj = mutable.nodeRefFromName[name];
    if (!node || !obj) continue;
    obj.updateMatrixWorld(true);
    const a = node.message.props.batched_positions;
    const n = a.length / 3;
    for (let i = 0; i < n; i++) {
      const p = new V3(a[3 * i], a[3 * i + 1], a[3 * i + 2]).applyMatrix4(obj.matrixWorld).project(camera);
      out.push([canvas.left + (p.x + 1) / 2 * canvas.width, canvas.top + (1 - p.y) / 2 * canvas.height]);
    }
  }
  return {points: out, camera: camera.matrixWorld.elements.slice(), count: out.length};
}"""


def stage(page) -> dict:
    """The visible stage (px): the canvas between the left dock region and the main panel."""
    return page.evaluate(STAGE_JS)


def program_on_screen(page) -> dict:
    """Every robot (as drawn at the frame shown) and waypoint marker, projected by the page's camera to page px."""
    return page.evaluate(PROGRAM_JS)


def robots_drawn(page) -> int:
    return page.evaluate(
        "() => { const n = window.__viserSceneTree.getState()['/robots']; "
        "return n ? n.message.props.batched_positions.length / 3 : 0; }"
    )


def settled_camera(page, timeout: float = 60.0, still: float = 1.5) -> None:
    """Wait until the page's camera has not moved for ``still`` seconds (a framing can be animated)."""
    deadline = time.monotonic() + timeout
    last, since = None, time.monotonic()
    while time.monotonic() < deadline:
        now = page.evaluate("() => window.__viserMutable.camera.matrixWorld.elements.map((x) => +x.toFixed(4))")
        if now != last:
            last, since = now, time.monotonic()
        elif time.monotonic() - since >= still:
            return
        page.wait_for_timeout(200)
    raise AssertionError("the camera kept moving")


def framing_problem(page) -> str | None:
    """Why the program is not framed in the stage (None: it is). The program's screen box must lie inside
    the stage and be at least a third of the stage's width or of its height."""
    area, seen = stage(page), program_on_screen(page)
    if not seen["points"]:
        return "no robots or waypoints drawn"
    xs = [p[0] for p in seen["points"]]
    ys = [p[1] for p in seen["points"]]
    box_ = (min(xs), max(xs), min(ys), max(ys))
    where = f"program box x {box_[0]:.0f}..{box_[1]:.0f}, y {box_[2]:.0f}..{box_[3]:.0f} px; " + (
        f"stage x {area['left']:.0f}..{area['right']:.0f}, y {area['top']:.0f}..{area['bottom']:.0f} px"
    )
    if box_[0] < area["left"] or box_[1] > area["right"] or box_[2] < area["top"] or box_[3] > area["bottom"]:
        return "outside the stage: " + where
    width, height = box_[1] - box_[0], box_[3] - box_[2]
    if width < (area["right"] - area["left"]) / 3 and height < (area["bottom"] - area["top"]) / 3:
        return "too small (under a third of the stage both ways): " + where
    return None


LABELS_JS = """() => {
  const mutable = window.__viserMutable, tree = window.__viserSceneTree.getState();
  const camera = mutable.camera;
  const V3 = camera.position.constructor;
  camera.updateMatrixWorld();
  const canvas = document.querySelector('canvas').getBoundingClientRect();
  const ctx = document.createElement('canvas').getContext('2d');
  // viser's label font (client/src/label/GlyphAtlas.ts) at its screen size: 12 px x font_screen_scale
  const stack = '-apple-system, BlinkMacSystemFont, "Segoe UI", "Roboto", "Helvetica Neue", Arial, sans-serif';
  const out = [];
  for (const [name, node] of Object.entries(tree)) {
    const message = node && node.message;
    if (!message || message.type !== 'LabelMessage' || !node.effectiveVisibility) continue;
    const props = message.props;
    if (props.font_size_mode !== 'screen') continue;
    const parentName = name.split('/').slice(0, -1).join('/') || '';
    const parent = mutable.nodeRefFromName[parentName] || mutable.nodeRefFromName[''];
    const pose = mutable.nodePoseData[name];
    const p = new V3(...((pose && pose.position) || [0, 0, 0]));
    if (parent) { parent.updateMatrixWorld(true); p.applyMatrix4(parent.matrixWorld); }
    const s = p.clone().project(camera);
    if (s.z > 1) continue;  // behind the camera
    const x = canvas.left + (s.x + 1) / 2 * canvas.width, y = canvas.top + (1 - s.y) / 2 * canvas.height;
    const px = 12 * props.font_screen_scale;
    ctx.font = `${px}px ${stack}`;
    const probe = ctx.measureText('M');
    const line = (probe.fontBoundingBoxAscent || 0.8 * px) + (probe.fontBoundingBoxDescent || 0.2 * px);
    const lines = props.text.split('\\n');
    const width = Math.max(...lines.map((l) => ctx.measureText(l).width)) + 0.2 * line;
    const height = line * lines.length + 0.2 * line;
    const [vertical, horizontal] = props.anchor.split('-');
    const left = horizontal === 'left' ? x : horizontal === 'right' ? x - width : x - width / 2;
    const top = vertical === 'top' ? y : vertical === 'bottom' ? y - height : y - height / 2;
    out.push({name, text: props.text, left, top, right: left + width, bottom: top + height});
  }
  return out;
}"""

ROBOTS_JS = """() => {
  const mutable = window.__viserMutable, tree = window.__viserSceneTree.getState();
  const camera = mutable.camera, node = tree['/robots'], obj = mutable.nodeRefFromName['/robots'];
  if (!node || !obj) return [];
  const V3 = camera.position.constructor;
  camera.updateMatrixWorld();
  obj.updateMatrixWorld(true);
  const canvas = document.querySelector('canvas').getBoundingClientRect();
  const a = node.message.props.batched_positions, out = [];
  for (let i = 0; i < a.length / 3; i++) {
    const p = new V3(a[3 * i], a[3 * i + 1], a[3 * i + 2]).applyMatrix4(obj.matrixWorld).project(camera);
    out.push([canvas.left + (p.x + 1) / 2 * canvas.width, canvas.top + (1 - p.y) / 2 * canvas.height]);
  }
  return out;
}"""


def labels_on_screen(page) -> list[dict]:
    """Every visible stage label's screen box (page px: left, top, right, bottom; its name and text), as
    viser lays it out: anchored at its projected position, 12 px x its scale in viser's font stack, measured by
    the page's own text engine, with viser's background padding (0.2 of a line)."""
    return page.evaluate(LABELS_JS)


def robots_on_screen(page) -> list[list[float]]:
    """Every robot's centre as drawn at the frame shown, projected by the page's camera to page px."""
    return page.evaluate(ROBOTS_JS)
