"""Issue 24 item 7: no traceback and no ERROR line in `massgame serve`'s output while a person edits in
the designer, nor when the server is stopped with Ctrl-C while the page is still open.

A real `massgame serve` (its own process group, stdout and stderr captured apart); headless Chromium adds
a group, adds a shape in the Storyboard tab, undoes, loads a preset, uploads a file that is not a
scenario, plays a few seconds; then Ctrl-C goes to the whole group, as a terminal sends it."""

from __future__ import annotations

import os
import re
import signal
import subprocess

import pytest

from tests.app.browser import (
    api_url,
    get_json,
    massgame_command,
    need_chromium,
    server_environment,
    token_known,
    wait_for,
)
from tests.app.designer.chromium_page import choose, chromium, open_designer, tab

pytestmark = pytest.mark.browser
BAD_LINE = re.compile(
    r"Traceback|^\s*ERROR|\bERROR:|Exception in|Task exception|^\w*(Error|Exception|KeyboardInterrupt)\b", re.MULTILINE
)
"""A traceback, a logged error, an exception's own last line (one printed without its traceback too)."""


def test_editing_then_ctrl_c_prints_no_traceback_and_no_error(tmp_path):
    need_chromium()
    out_log, err_log = open(tmp_path / "stdout.log", "w+"), open(tmp_path / "stderr.log", "w+")  # noqa: SIM115
    proc = subprocess.Popen(
        [*massgame_command(), "serve", "scenarios/experiment.json", "--port", "0", "--data", str(tmp_path / "data")],
        stdout=out_log, stderr=err_log, text=True, env=server_environment(), start_new_session=True,
    )  # fmt: skip
    try:
        url = None

        def printed_url() -> bool:
            nonlocal url
            out_log.seek(0)
            found = re.search(r"open (http://\S+/designer/\S*)", out_log.read())
            url = found.group(1) if found else None
            return url is not None or proc.poll() is not None

        wait_for(printed_url, timeout=90)
        assert url is not None, (out_log.read(), err_log.read())
        bad = tmp_path / "not-a-scenario.json"
        bad.write_text('{"groups": 3}')
        with chromium() as browser, token_known(url):
            state = api_url(url, "/designer/state")
            page = open_designer(browser, url)
            tab(page, "Groups")
            page.get_by_text("New formation").click()
            page.get_by_role("button", name="Add group").click()
            wait_for(lambda: len(get_json(state)["scenario"]["groups"]) == 3, timeout=60)
            tab(page, "Storyboard")
            page.get_by_role("button", name="Add shape").click()
            wait_for(lambda: len(get_json(state)["scenario"]["groups"][-1].get("shapes", [])) == 2, timeout=60)
            page.get_by_role("button", name="Undo").first.click()
            wait_for(lambda: "shapes" not in get_json(state)["scenario"]["groups"][-1], timeout=60)
            tab(page, "Files")
            choose(page, "Preset", "simulation1")
            page.get_by_role("button", name="Load preset").click()
            page.wait_for_timeout(3000)
            page.locator("input[type=file]").first.set_input_files(str(bad))
            page.get_by_text("not-a-scenario.json not loaded").first.wait_for(timeout=60_000)
            page.get_by_role("button", name="Play").click()
            page.wait_for_timeout(3000)
            tab(page, "Repair")
            page.get_by_role("button", name="Find a fix").click()
            # the search's first run (the program as it is) goes in a worker process
            page.get_by_text(re.compile("simulating the program|candidates|nothing to repair")).first.wait_for(
                timeout=60_000
            )
            page.wait_for_timeout(1000)
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C with the page still connected
            code = proc.wait(60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    out_log.seek(0)
    err_log.seek(0)
    out, err = out_log.read(), err_log.read()
    if os.environ.get("MASSGAME_SERVE_LOG"):
        open(os.environ["MASSGAME_SERVE_LOG"], "w").write(out + "\n=====stderr\n" + err)
    assert code in (0, 130), (code, out[-3000:], err[-3000:])
    for name, text in (("stdout", out), ("stderr", err)):
        found = BAD_LINE.search(text)
        assert found is None, f"{name}:\n{text[max(found.start() - 1500, 0) : found.start() + 3000]}"
    assert "massgame designer stopped" in out + err
