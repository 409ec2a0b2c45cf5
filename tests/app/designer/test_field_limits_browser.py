"""In headless Chromium: no number field clamps what a person types to a hidden maximum.

viser's page clamps a number field's value to its ``max`` without a word (the seventh newcomer's Rows 1000
became 200). Rows and Columns lost their maximum then; this covers the rest: the storyboard's Grid columns
(was 200), both spacings (100 m) and headings (+-360 deg), the Robustness tab's Delay (50) and Runs (40), the
Repair tab's Budget (3600 s) and the RK4 sub-steps (1000). What typed stays typed; a value over a real limit
is refused in the field's words when it is used, and the program on stage is unchanged.
"""

from __future__ import annotations

import pytest

from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import box, chromium, open_designer, tab, type_number
from tests.app.designer.test_newcomer4_browser import notices, record_notices

pytestmark = pytest.mark.browser

TYPED = (
    ("Groups", "Spacing (m)", 150),
    ("Groups", "Heading (deg)", 400),
    ("Storyboard", "Shape spacing (m)", 150),
    ("Storyboard", "Shape heading (deg)", -400),
    ("Storyboard", "Grid columns", 500),
    ("Robustness", "Delay (periods)", 60),
    ("Robustness", "Runs", 100),
    ("Repair", "Budget (s)", 5000),
)
"""(tab, field, a value over the field's old maximum or under its old minimum)."""


def test_typed_numbers_are_not_clamped_and_limits_are_said(tmp_path):
    need_chromium()
    with serving("experiment", data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        before = get_json(state)
        page = open_designer(browser, url)
        record_notices(page)
        for name, label, value in TYPED:
            tab(page, name)
            for folder in ("New formation", "New shape"):
                if name in ("Groups", "Storyboard") and not box(page, label).is_visible():
                    page.get_by_text(folder).first.click()
            type_number(page, label, value)
        page.wait_for_timeout(500)  # the page's own clamp, were there one, comes on blur
        for name, label, value in TYPED:
            tab(page, name)
            assert box(page, label).input_value() == f"{value:g}", (label, box(page, label).input_value())

        tab(page, "Robustness")
        page.get_by_role("button", name="Run robustness").click()
        wait_for(lambda: any("Runs = 100: 1 to 40 here" in n for n in notices(page)), timeout=60)
        tab(page, "Repair")
        page.get_by_role("button", name="Find a fix").click()
        wait_for(lambda: any("Budget (s) = 5,000: at most 3,600 s" in n for n in notices(page)), timeout=60)

        tab(page, "Parameters")
        # viser breaks this label with a <wbr> ("RK4 sub-<wbr>steps"): its input is found by the label's for=
        target = page.evaluate("() => [...document.querySelectorAll('label')]"
                               ".find((l) => l.innerText.startsWith('RK4 sub')).htmlFor")  # fmt: skip
        entry = page.locator(f'[id="{target}"]')
        entry.fill("2000")
        entry.press("Enter")
        entry.blur()
        wait_for(lambda: any("1000" in n or "1,000" in n for n in notices(page)), timeout=60)
        after = get_json(state)
        assert after["revision"] == before["revision"]
        assert after["scenario"] == before["scenario"]
