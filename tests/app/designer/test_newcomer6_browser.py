"""In headless Chromium (issue 24's newcomer trial, round 6): what the page shows of a barrier stop and of a
search that found nothing, on the newcomer's letters that start overlapping ("HI" and "OK" side by side,
group1/6 and group2/4 0.342 m apart, inside R_safe).

- The status line's cause of the stop and the A3 flag's button count the same robots and say which (the
  robots flagged at the flag's start, at its time), and every time on the page has its tenth.
- "Find a fix" with a short budget finds nothing and its "what to try" says first that the groups start
  overlapping, with the robots, the distance, the time and the field to change."""

from __future__ import annotations

import json
import re

import pytest

from tests.app.browser import need_chromium, serving, wait_for
from tests.app.designer.chromium_page import chromium, open_designer, tab, type_number
from tests.core.studies.test_repair_contacts import letters

pytestmark = pytest.mark.browser


def test_the_stop_and_the_a3_flag_count_the_same_robots_and_every_time_has_its_tenth(tmp_path):
    need_chromium()
    (tmp_path / "hi-ok.json").write_text(json.dumps(letters()))
    with serving(str(tmp_path / "hi-ok.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)
        page.get_by_role("button", name="Play").click()
        page.get_by_role("button", name=re.compile(r"^barrier · ")).first.wait_for(timeout=120_000)
        wait_for(lambda: "Cause: A3 from" in page.inner_text("body"), timeout=60)
        body = page.inner_text("body")
        cause = re.search(r"Cause: A3 from (t = [\d.]+ s): (\d+) robots at (t = [\d.]+ s) \(([^)]*)\)", body)
        assert cause is not None, body
        n, when, robots = int(cause.group(2)), cause.group(3), cause.group(4).split(", ")
        start = re.escape(cause.group(1)[: -len(" s")])  # "t = 0.1": the flag's span starts there
        button = page.get_by_role("button", name=re.compile(rf"^A3 · {start}(\.\.| s)")).first
        label = button.inner_text()
        assert f"{n} robots at {when}: {', '.join(robots[:3])}" in label, (label, cause.group(0))
        times = set(re.findall(r"t = [\d.]+(?:\.\.[\d.]+)? s", body))
        assert times and all(re.fullmatch(r"t = \d+\.\d(?:\.\.\d+\.\d)? s", t) for t in times), sorted(times)


def test_find_a_fix_that_finds_nothing_says_first_that_the_groups_start_overlapping(tmp_path):
    need_chromium()
    (tmp_path / "hi-ok.json").write_text(json.dumps(letters()))
    with serving(str(tmp_path / "hi-ok.json"), data=tmp_path / "data") as (_, url), chromium() as browser:
        page = open_designer(browser, url)
        tab(page, "Repair")
        type_number(page, "Budget (s)", 20)
        page.get_by_role("button", name="Find a fix").click()
        page.get_by_text("nothing found within the budget").first.wait_for(timeout=240_000)
        report = page.get_by_text("nothing found within the budget").first.inner_text()
        lines = [line.strip() for line in report.splitlines()]
        first = lines[lines.index("what to try:") + 1]
        assert first.startswith("- group1 and group2 start overlapping: group1/6 and group2/4 are 0.34 m apart at "
                                "t = 0.0 s, inside R_safe = 0.36 m"), first  # fmt: skip
        assert "Start x, y (m), Groups tab" in first, first
