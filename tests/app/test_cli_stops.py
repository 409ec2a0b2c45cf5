"""Issue 21, finding 4 (the commands): Ctrl-C or SIGTERM stop a long command the same way, what is
finished is kept, the exit code is 130 (Ctrl-C) or 143 (SIGTERM), one line says so, no traceback,
no process of its tree is left.

Before: `simulate` interrupted by Ctrl-C printed a KeyboardInterrupt traceback and wrote no summary;
SIGTERM killed it at once (exit -15), nothing written but the record's blocks.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.app.browser import massgame_command, server_environment
from tests.proc import descendants, still_there

LONG = json.loads(Path("scenarios/fig2-crossing.json").read_text())
LONG.update(duration=60.0, integration={"method": "rk4", "substeps": 20})  # a minute or more of computing
CODES = {"SIGINT": 130, "SIGTERM": 143}


def stopped(args: list[str], stop: str, ready, timeout: float = 120.0) -> tuple[subprocess.CompletedProcess, dict]:
    """Run `massgame ARGS` in a process group of its own, send it ``stop`` once ``ready(pid)`` (SIGINT to the
    whole group, as a terminal's Ctrl-C); (the finished process, the processes of its tree still there 10 s
    after it ended)."""
    proc = subprocess.Popen(
        [*massgame_command(), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env=server_environment(), start_new_session=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + timeout
        while not ready(proc.pid) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert proc.poll() is None, proc.communicate()
        tree = descendants(proc.pid)
        if stop == "SIGINT":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    deadline = time.monotonic() + 10
    while still_there(tree) and time.monotonic() < deadline:
        time.sleep(0.2)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err), still_there(tree)


@pytest.mark.parametrize("stop", CODES)
def test_simulate_stopped_writes_the_run_so_far(tmp_path, stop):
    scenario, out = tmp_path / "long.json", tmp_path / "out"
    scenario.write_text(json.dumps(LONG))
    done, left = stopped(["simulate", str(scenario), "--out", str(out), "--no-csv"], stop,
                         ready=lambda pid: (out / "scenario.json").exists() and time.sleep(2) is None)  # fmt: skip
    assert done.returncode == CODES[stop], (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr, done.stderr
    name = "Ctrl-C" if stop == "SIGINT" else "SIGTERM"
    assert f"stopped by {name} at t = " in done.stderr and "the run so far is written" in done.stderr, done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"]["reason"] == "cancelled" and 0 < summary["t_end"] < LONG["duration"], summary["stop"]
    assert (out / "timeline.parquet").is_dir()
    assert not left, left


STUDIES = {
    "sweep": lambda s, out: ["sweep", s, "--vary", "c1z=1,2,3", "--out", out, "--workers", "2"],
    "robustness": lambda s, out: ["robustness", s, "--runs", "3", "--placement", "0.001", "--out", out,
                                  "--workers", "2"],  # fmt: skip
    "repair": lambda s, out: ["repair", s, "--out", f"{out}/fixed.json", "--workers", "2", "--budget", "300"],
}


@pytest.mark.parametrize(
    ("command", "stop"), [("sweep", "SIGINT"), ("sweep", "SIGTERM"), ("robustness", "SIGTERM"), ("repair", "SIGINT")]
)
def test_a_study_stopped_kills_its_workers_and_says_what_it_kept(tmp_path, command, stop):
    """Before: SIGTERM killed the command at once (exit -15, nothing said); repair printed a traceback."""
    scenario, out = tmp_path / "long.json", tmp_path / "out"
    scenario.write_text(json.dumps(LONG))
    out.mkdir()
    done, left = stopped(STUDIES[command](str(scenario), str(out)), stop,  # once its workers run (a minute a run)
                         ready=lambda pid: len(descendants(pid)) >= 2 and time.sleep(2) is None)  # fmt: skip
    assert done.returncode == CODES[stop], (done.returncode, done.stderr[-2000:])
    assert "Traceback" not in done.stderr and "KeyboardInterrupt" not in done.stderr, done.stderr
    name = "Ctrl-C" if stop == "SIGINT" else "SIGTERM"
    assert f"stopped by {name}" in done.stderr, done.stderr[-2000:]
    assert not left, left
