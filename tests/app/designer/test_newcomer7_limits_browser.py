"""In headless Chromium (issue 24's newcomer trial, round 7): a formation too large for the designer.

The newcomer typed Rows 1000 and Columns 1000 and pressed Add group: the page clamped both fields to their
maximum (200) without a word, and a 40,000-robot group was made; the stage later went white. The fields
have no maximum now, so the page sends what was typed, and the designer refuses it in the fields' words.
"""

from __future__ import annotations

import pytest

from tests.app.browser import api_url, get_json, need_chromium, serving, wait_for
from tests.app.designer.chromium_page import box, chromium, open_designer, tab, type_number
from tests.app.designer.test_newcomer4_browser import notices, record_notices

pytestmark = pytest.mark.browser


def test_rows_and_columns_over_the_limit_are_refused_not_clamped(tmp_path):
    need_chromium()
    with serving("experiment", data=tmp_path / "data") as (_, url), chromium() as browser:
        state = api_url(url, "/designer/state")
        before = get_json(state)
        page = open_designer(browser, url)
        tab(page, "Groups")
        page.get_by_text("New formation").first.click()  # the folder opens
        record_notices(page)
        type_number(page, "Rows", 1000)
        type_number(page, "Columns", 1000)
        page.wait_for_timeout(500)
        assert box(page, "Rows").input_value() == "1000"  # not clamped by the page
        page.get_by_role("button", name="Add group").click()
        refused = "Rows x Columns = 1,000 x 1,000 = 1,000,000 robots"
        wait_for(lambda: any(refused in n for n in notices(page)), timeout=60)
        after = get_json(state)
        assert len(after["scenario"]["groups"]) == len(before["scenario"]["groups"])
        assert after["revision"] == before["revision"]
