"""Every command-line argument checked by its argparse type (issue 21 item 5): a bad value exits 2 with one
``error:`` line, no traceback, nothing written, and nothing blocks (a FIFO is never opened)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.app.test_cli import crossing_doc, write

TIMEOUT_S = 60
"""Far more than a refusal takes; a command that blocks (reading a FIFO) or works (a huge sweep) fails."""


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, timeout=TIMEOUT_S)


@pytest.fixture
def places(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    existing = tmp_path / "existing.json"
    existing.write_text("keep me")
    folder = tmp_path / "folder"
    folder.mkdir()
    return {"S": str(write(tmp_path, crossing_doc())), "FIFO": str(fifo), "FILE": str(existing),
            "DIR": str(folder), "OUT": str(tmp_path / "out")}  # fmt: skip


CASES = {
    "duration nan": ("simulate S --duration nan --out OUT", "--duration"),
    "duration 1e308": ("simulate S --duration 1e308 --out OUT", "--duration"),
    "duration over the steps a file allows": ("simulate S --duration 1e6 --out OUT", "200000 steps"),
    "fine 1e8": ("simulate S --fine 100000000 --out OUT", "--fine"),
    "out a FIFO": ("simulate S --out FIFO", "--out"),
    "out an existing file": ("simulate S --out FILE", "--out"),
    "compare out a file": ("compare S --out FILE", "--out"),
    "serve port 99999": ("serve --port 99999", "--port"),
    "repair budget nan": ("repair S --budget nan --out OUT", "--budget"),
    "repair out a folder": ("repair S --out DIR", "--out"),
    "repair fine 1e8": ("repair S --fine 100000000 --out OUT", "--fine"),
    "serve token file a FIFO": ("serve --token-file FIFO --port 0", "--token-file"),
    "sweep count 1e8": ("sweep S --vary c1z=1:2:100000000 --out OUT", "10000"),
    "sweep product": ("sweep S --vary c1z=1:2:1000 --vary c2z=1:2:1000 --out OUT", "1000000 combinations"),
    "sweep duration": ("sweep S --vary c1z=1,2 --duration 1e9 --out OUT", "200000 steps"),
    "robustness duration inf": ("robustness S --runs 2 --duration inf --out OUT", "--duration"),
    "migrate out a FIFO": ("migrate S --out FIFO", "--out"),
}


@pytest.mark.parametrize("case", CASES)
def test_a_bad_argument_exits_2_with_one_line_and_writes_nothing(places, case):
    line, named = CASES[case]
    args = [places.get(word, word) for word in line.split()]
    result = run(*args)
    assert result.returncode == 2, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr and "Warning" not in result.stderr, result.stderr
    errors = [x for x in result.stderr.splitlines() if "error:" in x]
    assert len(errors) == 1 and named in errors[0], result.stderr
    assert not Path(places["OUT"]).exists()
    assert Path(places["FILE"]).read_text() == "keep me"
