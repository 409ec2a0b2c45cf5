"""A `massgame simulate` killed (SIGKILL) in the middle of its run: its folder still exports, reports
and reads, from the record's whole blocks alone (issue 13: "outputs up to the stop are written")."""

from __future__ import annotations

import csv
import io
import json
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import core
from core.files.exporters import read_run_folder
from core.results import record
from core.results.words import at_time
from tests.timeline_reader import read_timeline

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENT = ROOT / "scenarios" / "experiment.json"
LONG = 20_000.0
"""s: far longer than the test waits (killed after its first block, some seconds in); 200,000 steps,
the most a scenario file may ask for, so that its scenario.json reads back."""


def massgame(*args: str) -> subprocess.CompletedProcess[str]:
    command = [sys.executable, "-m", "app.cli", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=ROOT)


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> tuple[Path, int]:
    """A run folder of `massgame simulate` killed once a block of its record was on disk (the first is
    written some 2 s in: ``record.FLUSH_SECONDS``); its steps on disk."""
    out = tmp_path_factory.mktemp("killed") / "run"
    out.mkdir()
    (out / "summary.json").write_text("{}")  # an earlier run's outputs in the same folder
    (out / "timeline.csv").write_text("t\n")
    child = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "simulate", str(EXPERIMENT), "--duration", f"{LONG:g}", "--out", str(out)],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while not list((out / record.TIMELINE_DIR).glob("block-*.parquet")):
            assert child.poll() is None, f"the run ended by itself ({child.returncode}) before it could be killed"
            assert time.monotonic() < deadline, "no block of the record within 120 s"
            time.sleep(0.05)
        os.kill(child.pid, signal.SIGKILL)
        assert child.wait(timeout=30) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    steps = record.Record(out, 6).n_steps
    return out, steps


@pytest.fixture(scope="module")
def uninterrupted(killed) -> core.Run:
    """The same scenario run in this process up to the killed run's last state on disk."""
    return core.simulate(core.load_scenario(EXPERIMENT), duration=(killed[1] - 1) * 0.1)


def test_the_killed_folder_has_no_summary_but_whole_blocks(killed):
    out, steps = killed
    assert not (out / "summary.json").exists() and not (out / record.STATES_FILE).exists()
    assert not (out / "timeline.csv").exists()  # the earlier run's are gone: they are not this run's
    assert (out / "scenario.json").is_file() and 0 < steps < LONG / 0.1
    assert json.loads((out / "scenario.json").read_text())["duration"] == LONG  # what was being run


def test_every_export_of_the_killed_folder_is_written_and_says_it_was_cut_short(killed, uninterrupted, tmp_path):
    out, steps = killed
    t_last = (steps - 1) * 0.1
    for fmt, name in (("csv", "t.csv"), ("show", "show.json"), ("robot-csv", "robots.zip"), ("rosbag", "bag")):
        done = massgame("export", str(out), "--format", fmt, "--out", str(tmp_path / name))
        assert done.returncode == 0, (fmt, done.stderr)
        assert "cut short at t = " in done.stderr and "rebuilt from the record" in done.stderr, (fmt, done.stderr)
        assert (tmp_path / name).exists(), fmt
    done = massgame("report", str(out), "--out", str(tmp_path / "report.html"))
    assert done.returncode == 0, done.stderr
    assert f"cut short at {at_time(t_last)}" in (tmp_path / "report.html").read_text()
    assert not (out / "summary.json").exists()  # reading a folder writes nothing into it

    # What is there: every step on disk, the same float64s as an uninterrupted run of those steps.
    line = read_timeline(tmp_path / "t.csv")
    assert line.t.shape == (steps,) and line.t[-1] == pytest.approx(t_last)
    whole = uninterrupted  # states 0 .. steps - 1: the inputs of all but the last
    for got, name in ((line.z, "z"), (line.v, "v"), (line.z_d, "z_d")):
        np.testing.assert_array_equal(got, getattr(whole, name), err_msg=name)
    np.testing.assert_array_equal(line.u[:-1], whole.u)
    show = json.loads((tmp_path / "show.json").read_text())
    assert len(show["robots"]) == 6 and all(len(r["t"]) == steps for r in show["robots"])
    with zipfile.ZipFile(tmp_path / "robots.zip") as zf:
        rows = list(csv.reader(io.StringIO(zf.read("red_0.csv").decode())))
    assert len(rows) == steps + 1
    np.testing.assert_array_equal(np.array(rows[1:], dtype=float)[:, 1:3], whole.z[:, 0])


def test_the_rebuilt_summary_is_that_of_the_run_up_to_its_last_state_on_disk(killed, uninterrupted):
    out, steps = killed
    folder = read_run_folder(out)
    summary = folder.summary
    assert folder.rebuilt and "cut short" in folder.rebuilt
    assert summary["completed"] is False and summary["stop"]["reason"] == "cut short"
    assert summary["t_end"] == pytest.approx((steps - 1) * 0.1) and summary["n_steps"] == steps - 1
    expected = core.summarize(uninterrupted)
    for key in ("mixup", "min_distance"):
        assert summary["conditions"][key] == expected["conditions"][key], key
    assert summary["conditions"]["tracking"]["holds"] is False  # a run cut short cannot show (8)
    assert summary["last_interaction_t"] == expected["last_interaction_t"]


def test_a_cut_short_record_reads_its_measurements_from_the_state_blocks_in_order(tmp_path):
    """Without states.parquet (never finished), the per-state measurements come from the state blocks
    of the timeline blocks on disk, block after block; a state block whose timeline block is missing
    (killed between the two writes) is not read."""
    swarm = core.model.scenario.Swarm.from_scenario(core.load_scenario(EXPERIMENT))
    writer = record.RecordWriter(tmp_path, swarm, 0.1, block_rows=6 * 4)  # four steps a block
    zeros = np.zeros((6, 2))
    for k in range(10):
        measured = (k * 0.1, k, 0.5 + k, 0, 1, 2.0 * k, 0.0, 0.0)  # record.state_columns(2)
        writer.add_step(k * 0.1, zeros + k, zeros, zeros, zeros, zeros, zeros, measured)
    writer.flush()
    writer.wait()
    (tmp_path / record.TIMELINE_DIR / "block-000002.parquet").unlink()  # the last timeline block never landed
    rec = record.Record(tmp_path, 6)
    assert rec.cut_short and rec.n_steps == 8
    states = rec.states()
    assert list(states) == list(record.state_columns(2))
    np.testing.assert_array_equal(states["mixup_robot"], np.arange(8))
    np.testing.assert_array_equal(states["tracking_error"], 2.0 * np.arange(8))
    stop = core.results.run.recorded_stop(rec)
    assert stop.reason == "cut short" and stop.t == pytest.approx(0.7) and "cut short at t = 0.7 s" in stop.message
