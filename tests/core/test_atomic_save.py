"""Saving is atomic: a process killed in the middle of a save, or a failed write, leaves the previous
version intact and loadable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from core import scenario_file
from tests.helpers import TRIANGLE, document, group

ROOT = Path(__file__).resolve().parents[2]

CHILD = """
import sys
sys.path.insert(0, {root!r})
from core import scenario_file
big = scenario_file.load_scenario({big!r})
print("ready", flush=True)
while True:
    scenario_file.save_scenario(big, {path!r})
"""


def small():
    return scenario_file.scenario_from_data(document([group("red", TRIANGLE, [0, 0], [3, 3])], name="small"))


def big_doc():
    formation = [[0.5 * (i % 100), 0.5 * (i // 100)] for i in range(20_000)]
    return document([group("crowd", formation, [0, 0], graph="path")], name="big")


@pytest.mark.parametrize("delay", [0.05, 0.2, 0.5])
def test_a_save_killed_midway_leaves_a_whole_file(tmp_path, delay):
    path = tmp_path / "show.json"
    scenario_file.save_scenario(small(), path)
    source = tmp_path / "big-source.json"
    source.write_text(json.dumps(big_doc()))
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD.format(root=str(ROOT), big=str(source), path=str(path))],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert child.stdout.readline().strip() == "ready"
    time.sleep(delay)
    child.send_signal(signal.SIGKILL)
    child.wait(10)
    loaded = scenario_file.load_scenario(path)  # whole: the old version or a complete new one
    assert loaded.name in ("small", "big")
    assert sum(g.size for g in loaded.groups) in (3, 20_000)


def test_a_failed_write_keeps_the_previous_version(tmp_path, monkeypatch):
    path = tmp_path / "show.json"
    scenario_file.save_scenario(small(), path)
    before = path.read_text()

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", disk_full)
    with pytest.raises(OSError, match="No space"):
        scenario_file.save_scenario(scenario_file.scenario_from_data(big_doc()), path)
    assert path.read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == ["show.json"]  # the temporary file is gone
