"""In headless Chromium (issue 24 items 5 and 6): the Repair tab says in plain words why nothing was found,
and the Files tab's downloads and notices behave as a newcomer expects.

Item 5: a program no lever can fix (two groups' end pictures overlap) served by a real ``massgame serve``;
the person presses "Find a fix" with a short budget: the report on the page says what broke, when and where,
in the candidates that came closest, what to try, and has a line for every lever the tab names.

Item 6: "Save as hi-ok" names the downloaded scenario hi-ok.json; a Parquet download of the run is there and
reads back with as many rows as timeline.csv; a refused upload's notification closes by itself while the
panel keeps the problems."""

from __future__ import annotations

import csv
import io
import json

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

from app.designer.panels.files import UPLOAD_NOTICE_S
from core.studies import repair
from tests.app.browser import need_chromium, serving, wait_for
from tests.app.designer.chromium_page import box, chromium, open_designer, tab, type_number
from tests.core.studies.test_repair import impossible_document

pytestmark = pytest.mark.browser


def test_nothing_found_says_why_where_when_and_what_to_try(tmp_path):
    need_chromium()
    (tmp_path / "impossible.json").write_text(json.dumps(impossible_document()))
    with serving(str(tmp_path / "impossible.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Repair")
        intro = page.get_by_text("After a failing run: tries").first
        intro.wait_for(timeout=60_000)
        for words in repair.LEVER_WORDS.values():
            assert words in intro.inner_text(), words
        type_number(page, "Budget (s)", 40)
        page.get_by_role("button", name="Find a fix").click()
        page.get_by_text("nothing found within the budget").first.wait_for(timeout=240_000)
        report = page.get_by_text("nothing found within the budget").first.inner_text()
        lines = [line.strip() for line in report.splitlines()]
        why = next((line for line in lines if line.startswith("why: the program as it is:")), None)
        assert why is not None and "broke" in why and "near x = " in why and "t = " in why, report
        assert "the closest candidates, and what still broke in them:" in lines, report
        assert "what to try:" in lines and "move the end pictures apart" in report, report
        for lever in repair.LEVERS:  # every lever the tab names: simulated, or not tried and why
            assert any(line.startswith(f"{lever}: ") for line in lines), (lever, report)


def test_save_as_names_the_download_parquet_is_there_and_a_bad_upload_notice_closes(tmp_path):
    need_chromium()
    (tmp_path / "impossible.json").write_text(json.dumps(impossible_document()))
    bad = tmp_path / "not-a-scenario.json"
    bad.write_text('{"groups": 3}')
    with serving(str(tmp_path / "impossible.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Files")
        entry = box(page, "Save as")
        entry.fill("hi-ok")
        entry.press("Enter")
        page.get_by_role("button", name="Save on server").click()
        page.get_by_text("saved as 'hi-ok'").first.wait_for(timeout=60_000)
        with page.expect_download(timeout=60_000) as got:
            page.get_by_role("button", name="Download scenario").click()
        assert got.value.suggested_filename == "hi-ok.json"
        assert json.loads(open(got.value.path()).read())["name"] == "hi-ok"

        page.locator("input[type=file]").first.set_input_files(str(bad))
        notice = page.locator("[class*=Notification-title]", has_text="not-a-scenario.json not loaded")
        notice.first.wait_for(timeout=60_000)
        wait_for(lambda: notice.count() == 0, timeout=UPLOAD_NOTICE_S + 30)  # it closed by itself
        assert page.get_by_text("not-a-scenario.json not loaded").first.is_visible()  # the panel keeps it

        page.get_by_role("button", name="Play").click()

        def download(name: str) -> bytes | None:
            try:
                with page.expect_download(timeout=8_000) as got:
                    page.get_by_role("button", name=f"Download {name}").click()
            except PlaywrightTimeout:  # the run is not finished yet: "No finished run yet"
                return None
            return open(got.value.path(), "rb").read()

        parquet: list[bytes] = []
        wait_for(lambda: bool(parquet.append(download("timeline.parquet")) or parquet[-1]), timeout=300)
        import pyarrow.parquet as pq

        table = pq.read_table(io.BytesIO(parquet[-1]))
        with page.expect_download(timeout=60_000) as got:
            page.get_by_role("button", name="Download timeline.csv").click()
        rows = [r for r in csv.reader(open(got.value.path())) if r and not r[0].startswith("#")]
        assert table.num_rows == len(rows) - 1 > 0  # the header
        assert "t" in table.column_names
