"""In headless Chromium (issue 24's newcomer trial, round 7): the selected group's path is drawn thick in its
own colour. It was drawn near white ("pale grey: it reads as disabled") once the selection had moved: the
curve's nodes are reused and recoloured, and colours given per vertex drew white on the page."""

from __future__ import annotations

import io

import pytest

from tests.app.browser import need_chromium, serving, wait_for
from tests.app.designer.chromium_page import choose, chromium, open_designer, robots_drawn, settled_camera, tab

pytestmark = pytest.mark.browser

ALONG_JS = """(f) => {
  const mutable = window.__viserMutable, tree = window.__viserSceneTree.getState();
  const node = tree['/selection/curve'], obj = mutable.nodeRefFromName['/selection/curve'];
  if (!node || !obj) return null;
  const all = node.message.props.points, camera = mutable.camera, V3 = camera.position.constructor;
  let a = all.slice(0, 6);  // the longest segment (a hold's segment has no length, and a gizmo stands at its ends)
  for (let i = 0; i + 6 <= all.length; i += 6) {
    const s = all.slice(i, i + 6);
    if (Math.hypot(s[3] - s[0], s[4] - s[1]) > Math.hypot(a[3] - a[0], a[4] - a[1])) a = s;
  }
  camera.updateMatrixWorld(); obj.updateMatrixWorld(true);
  const p = new V3(a[0] + f * (a[3] - a[0]), a[1] + f * (a[4] - a[1]), a[2] + f * (a[5] - a[2]))
    .applyMatrix4(obj.matrixWorld).project(camera);
  const c = document.querySelector('canvas').getBoundingClientRect();
  return [c.left + (p.x + 1) / 2 * c.width, c.top + (1 - p.y) / 2 * c.height];
}"""
"""The page px of the point a fraction ``f`` along the selected path's longest segment."""


def drawn_colour(page, at: tuple[float, float]) -> tuple[int, int, int]:
    """The most coloured pixel (the largest channel spread) within 3 px of ``at`` on a screenshot."""
    from PIL import Image

    image = Image.open(io.BytesIO(page.screenshot())).convert("RGB")
    x0, y0 = round(at[0]), round(at[1])
    pixels = [image.getpixel((x, y)) for x in range(x0 - 3, x0 + 4) for y in range(y0 - 3, y0 + 4)]
    return max(pixels, key=lambda rgb: max(rgb) - min(rgb))


def test_the_selected_groups_path_is_drawn_in_its_colour_after_another_group_is_picked(tmp_path):
    need_chromium()
    with serving("mass-game", data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: robots_drawn(page) >= 160, timeout=90)
        tab(page, "Groups")
        choose(page, "Group", "blue")  # blue: (67, 99, 216); its path crosses orange's halfway
        wait_for(lambda: page.evaluate(
            "() => { const n = window.__viserSceneTree.getState()['/selection/curve'];"
            " return n ? Array.from(n.message.props.colors).slice(0, 3).join(',') : ''; }") == "67,99,216",
            timeout=30)  # fmt: skip
        page.get_by_role("button", name="Pause").click()
        settled_camera(page)
        page.wait_for_timeout(500)
        r, g, b = drawn_colour(page, page.evaluate(ALONG_JS, 0.3))  # clear of the gizmos and of orange's path
        assert b - r > 80 and b - g > 60, f"the selected path is drawn ({r}, {g}, {b}), not blue (67, 99, 216)"
