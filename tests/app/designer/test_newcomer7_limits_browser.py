"""In headless Chromium (issue 24's newcomer trial, round 7): a formation too large for the designer.

The newcomer typed Rows 1000 and Columns 1000 and pressed Add group: the page clamped both fields to their
maximum (200) without a word, and a 40,000-robot group was made; the stage later went white. The fields
have no maximum now, so the page sends what was typed, and the designer refuses it in the fields' words.

Their crossing then stopped at a barrier with A3 and A6 listed: three red notifications stacked over the robots.
A run's loud flags (A3, A6, a barrier stop) now raise one notification that names them all.
"""

from __future__ import annotations

import json
import re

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


MOST_AT_ONCE_JS = """() => {
  window.__most = 0;
  const count = () => [...document.querySelectorAll('.mantine-Notification-root')]
    .filter((n) => n.innerText.includes('ringed in red')).length;
  new MutationObserver(() => { window.__most = Math.max(window.__most, count()); })
    .observe(document.body, {childList: true, subtree: true, characterData: true});
}"""
"""Keep in ``window.__most`` the most flag notifications ("... ringed in red") on the page at once."""


def test_a_stop_with_several_loud_flags_raises_one_notification_naming_them_all(tmp_path):
    """The newcomer's crossing stopped at a barrier with A3 and A6: three red notifications stacked over the
    robots. The flags' notification is one, naming each loud check listed."""
    from tests.core.studies.test_repair_contacts import letters

    need_chromium()
    (tmp_path / "hi-ok.json").write_text(json.dumps(letters()))
    with serving(str(tmp_path / "hi-ok.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        page.evaluate(MOST_AT_ONCE_JS)
        page.get_by_role("button", name="Play").click()
        page.get_by_role("button", name=re.compile(r"^barrier · ")).first.wait_for(timeout=120_000)
        notice = page.locator(".mantine-Notification-root", has_text="ringed in red")
        wait_for(lambda: notice.count() == 1 and "barrier" in notice.first.inner_text(), timeout=60)
        page.wait_for_timeout(1500)  # the checks' last word
        listed = {c for c in ("A3", "A6", "barrier")
                  if page.get_by_role("button", name=re.compile(rf"^{c} · ")).count()}  # fmt: skip
        assert len(listed) >= 2, listed  # the case: several loud flags at once
        text = notice.first.inner_text()
        assert all(f"{c}:" in text for c in listed), (listed, text)
        assert page.evaluate("() => window.__most") == 1
