"""In headless Chromium (issue 23): the Repair tab's "Plan pass-through" on two letters that would meet, as a
person uses it. `massgame serve` on the drawn program; Plan pass-through, the report and the lane ghosts on the
page's stage (its scene tree), Apply pass-through (the program, read back from the REST state, gains the lane
keys), Undo (one press takes the whole pass-through back)."""

from __future__ import annotations

import pytest

from core.files import scenario_file
from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import chromium, open_designer, tab
from tests.core.studies import crossing_programs as programs

pytestmark = pytest.mark.browser

PREVIEW_JS = r"""() => {
  const tree = window.__viserSceneTree.getState();
  // the ghosts themselves (/passthrough-preview/<group>/<key>...), not the empty frames viser makes for their parents
  return Object.keys(tree).filter((name) => /^\/passthrough-preview\/[^/]+\/./.test(name)).map((name) => {
    const props = (tree[name].message || {}).props || {};
    return [name, props.text || null];
  });
}"""


def transit_keys(doc: dict) -> list[tuple[str, float]]:
    return [(g["name"], k["time"]) for g in doc["groups"] for k in g.get("shapes", []) if k.get("transit")]


def test_plan_preview_apply_and_undo_a_pass_through_in_the_browser(tmp_path):
    need_chromium()
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(programs.letters(90.0)))
    with serving(str(drawn), data=tmp_path / "data") as (_, url):
        state = f"{api_url(url)}/designer/state"
        with chromium() as browser:
            page = open_designer(browser, url)
            tab(page, "Repair")
            page.get_by_role("button", name="Plan pass-through").click()
            page.get_by_text("pass through each other in lanes").first.wait_for(timeout=180_000)
            assert not transit_keys(get_json(state)["scenario"])  # planned, not applied
            wait_for(lambda: len(page.evaluate(PREVIEW_JS)) >= 4, timeout=60)  # a cloud and a label per group
            labels = sorted(text for _, text in page.evaluate(PREVIEW_JS) if text)
            assert len(labels) == 2 and all(" lanes t = " in text for text in labels), labels
            assert {text.split()[0] for text in labels} == {"red", "green"}

            page.get_by_role("button", name="Apply pass-through").click()
            wait_for(lambda: len(transit_keys(get_json(state)["scenario"])) == 2, timeout=60)
            applied = get_json(state)["scenario"]
            wait_for(lambda: not page.evaluate(PREVIEW_JS), timeout=60)  # the ghosts go with the plan
            for name, time in transit_keys(applied):
                assert any(text.startswith(f"{name} lanes t = {time:g} s") for text in labels), (name, time, labels)

            page.get_by_role("button", name="Undo").click()
            wait_for(lambda: not transit_keys(get_json(state)["scenario"]), timeout=60)
            after = get_json(state)["scenario"]
    assert [len(g["shapes"]) for g in after["groups"]] == [2, 2]  # the drawn program again, in one Undo
    assert [len(g["shapes"]) for g in applied["groups"]] == [3, 3]
