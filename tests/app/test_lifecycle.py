"""Issue 21, finding 4: a clean process life for `massgame serve`.

`kill -TERM` killed the server at once (exit -15, "massgame designer stopped" never printed) and left
the forkserver, the resource tracker and the run workers (about 290 MB) with PPID 1 for good; SIGKILL
left the same; Ctrl-C printed two KeyboardInterrupt tracebacks from the workers. Here a real server
with a run going is stopped by Ctrl-C (SIGINT to its whole process group, as a terminal sends it),
SIGTERM and SIGKILL: within 10 s no process of its tree is left (read from /proc), the data folder is
whole, and a new server on it starts. A designer study (the Robustness tab, clicked in headless
Chromium) is going too: its workers are the server's pool's (``app.studies``), and end with it.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from core.files import scenario_file
from tests.app.browser import (
    CHROMIUM,
    CHROMIUM_ARGS,
    api_url,
    get_json,
    massgame_command,
    need_chromium,
    request_json,
    server_environment,
    serving,
    token_known,
    wait_for,
)
from tests.proc import descendants, still_there

LONG_RUN = json.loads(Path("scenarios/fig2-crossing.json").read_text())
LONG_RUN.update(duration=60.0, integration={"method": "rk4", "substeps": 20})  # a minute or more of computing


def wait_gone(tree: dict[int, int], seconds: float) -> dict[int, str]:
    deadline = time.monotonic() + seconds
    while (left := still_there(tree)) and time.monotonic() < deadline:
        time.sleep(0.2)
    return left


def start_server(data: Path, scenario: str = "scenarios/experiment.json") -> tuple[subprocess.Popen, str]:
    """`massgame serve` in a process group of its own (so that Ctrl-C can be sent to the group, as a
    terminal does); its URL."""
    log = open(data.parent / f"serve-{time.monotonic_ns()}.log", "w+")  # noqa: SIM115 - read after it ends
    proc = subprocess.Popen(
        [*massgame_command(), "serve", scenario, "--port", "0", "--data", str(data)],
        stdout=log, stderr=subprocess.STDOUT, text=True, env=server_environment(), start_new_session=True,
    )  # fmt: skip
    proc.log = log  # type: ignore[attr-defined]
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        log.seek(0)
        for line in log.read().splitlines():
            if line.startswith("open http://"):
                return proc, line.split()[1]
        if proc.poll() is not None:
            break
        time.sleep(0.2)
    proc.kill()
    log.seek(0)
    pytest.fail("massgame serve printed no URL:\n" + log.read())


def start_robustness_study(url: str):
    """Open the designer in headless Chromium and click Run robustness (its runs: a minute or more each);
    the Playwright objects, to stop after the server."""
    from playwright.sync_api import sync_playwright

    pw = sync_playwright().start()
    browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
    page = browser.new_context(viewport={"width": 1400, "height": 900}).new_page()
    page.goto(url)
    page.wait_for_selector("canvas", timeout=60_000)
    wait_for(lambda: page.get_by_role("button", name="Play").count() > 0, timeout=60)  # the panel is built
    page.get_by_role("tab", name="Robustness").click(timeout=60_000)
    page.get_by_role("button", name="Run robustness").click(timeout=60_000)
    wait_for(lambda: page.get_by_text("running 0 of").count() > 0, timeout=30)
    return pw, browser


@pytest.mark.browser
@pytest.mark.parametrize("stop", ["SIGINT", "SIGTERM", "SIGKILL"])
def test_a_stopped_server_leaves_no_process_and_a_whole_data_folder(tmp_path, stop):
    need_chromium()
    data = tmp_path / "data"
    data.mkdir()
    program = tmp_path / "long.json"
    program.write_text(json.dumps(LONG_RUN))
    proc, url = start_server(data, str(program))
    pw = browser = None
    try:
        before_study = descendants(proc.pid)
        pw, browser = start_robustness_study(url)
        wait_for(lambda: len(descendants(proc.pid)) > len(before_study), timeout=60)  # its workers run
        with token_known(url):
            status, saved = request_json("PUT", api_url(url, "/scenarios/kept"), LONG_RUN)
            assert status == 200, saved
            status, job = request_json("POST", api_url(url, "/runs"), LONG_RUN)
            assert status == 202, job
            deadline = time.monotonic() + 60
            while get_json(api_url(url, f"/runs/{job['run_id']}"))["step"] < 5 and time.monotonic() < deadline:
                time.sleep(0.2)  # the run is under way in its worker
        tree = descendants(proc.pid)
        assert len(tree) >= 3, tree  # the forkserver, the resource tracker, workers
        start = time.monotonic()
        if stop == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: the terminal sends it to every process of the group
        else:
            proc.send_signal(getattr(signal, stop))
        code = proc.wait(30)
        took = time.monotonic() - start
        left = wait_gone(tree, 10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
        if browser is not None:
            browser.close()
        if pw is not None:
            pw.stop()
    proc.log.seek(0)
    output = proc.log.read()
    assert not left, f"{len(left)} process(es) of the server's tree left 10 s after it ended: {left}"
    if stop != "SIGKILL":
        assert code == 0 and took < 10.0, (code, took, output)
        assert output.rstrip().endswith("massgame designer stopped"), output
        assert "Traceback" not in output and "KeyboardInterrupt" not in output, output
    # The data folder is whole: the saved scenario and the autosave read back, no temporary file is left.
    assert scenario_file.load_scenario(data / "scenarios" / "kept.json").name == LONG_RUN["name"]
    assert scenario_file.load_scenario(data / "autosave.json").name == LONG_RUN["name"]
    assert not [p.name for p in data.rglob("*.tmp")]
    with serving(data=data) as (_, again):
        assert get_json(api_url(again, "/scenarios"))["scenarios"] == ["kept"]
        assert get_json(api_url(again, "/designer/state"))["scenario"]["groups"]  # the autosave, restored
