"""Saving is atomic: a process killed in the middle of a save, or a failed write, leaves the previous
version intact and loadable."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from core.files import scenario_file
from tests.helpers import TRIANGLE, document, group

ROOT = Path(__file__).resolve().parents[3]

CHILD = """
import os, sys, time
sys.path.insert(0, {root!r})
from core.files import scenario_file
big = scenario_file.load_scenario({big!r})
moment = {moment!r}


def hold():  # tell the parent where we are, then wait to be killed
    print(moment, flush=True)
    time.sleep(60)


real_fdopen, real_replace = os.fdopen, os.replace


class HalfWriter:
    def __init__(self, f):
        self.f = f

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return self.f.__exit__(*exc)

    def write(self, text):
        self.f.write(text[: len(text) // 2])
        self.f.flush()
        os.fsync(self.f.fileno())
        hold()

    def __getattr__(self, name):
        return getattr(self.f, name)


if moment == "mid-write":
    os.fdopen = lambda *a, **k: HalfWriter(real_fdopen(*a, **k))
elif moment == "before-rename":
    os.replace = lambda src, dst: hold()
else:
    os.replace = lambda src, dst: (real_replace(src, dst), hold())
scenario_file.save_scenario(big, {path!r})
"""


def small():
    return scenario_file.scenario_from_data(document([group("red", TRIANGLE, [0, 0], [3, 3])], name="small"))


def big_doc():
    formation = [[0.5 * (i % 100), 0.5 * (i // 100)] for i in range(20_000)]
    return document([group("crowd", formation, [0, 0], graph="path")], name="big")


@pytest.mark.parametrize("moment", ["mid-write", "before-rename", "after-rename"])
def test_a_save_killed_midway_leaves_a_whole_file(tmp_path, moment):
    # The child saves a 20,000-robot scenario over a small one and stops at a known moment of the
    # write (half the bytes in the temporary file; all of them, not yet renamed; renamed), where it
    # is killed: the test knows the kill interrupted a write, and sees the evidence on disk.
    path = tmp_path / "show.json"
    scenario_file.save_scenario(small(), path)
    old = path.read_text()
    source = tmp_path / "big-source.json"
    source.write_text(json.dumps(big_doc()))
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD.format(root=str(ROOT), big=str(source), path=str(path), moment=moment)],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert child.stdout.readline().strip() == moment
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(10)
    temporary = [p for p in tmp_path.iterdir() if p.name.startswith(".show.json.")]
    new_text = scenario_file.dumps(scenario_file.load_scenario(source))
    if moment == "after-rename":
        assert path.read_text() == new_text and not temporary
    else:
        assert path.read_text() == old  # the previous version, byte for byte
        assert len(temporary) == 1, "the kill must have left the interrupted write behind"
        written = temporary[0].stat().st_size
        assert written == (len(new_text) // 2 if moment == "mid-write" else len(new_text))
    loaded = scenario_file.load_scenario(path)
    assert (loaded.name, sum(g.size for g in loaded.groups)) in (("small", 3), ("big", 20_000))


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
