"""Run a piece of loading in a child process under an address-space limit, so that a cost that is
not bounded fails the test (MemoryError, bad_alloc, a kill) instead of swapping the machine."""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
ADDRESS_SPACE = 2 * 1024**3
"""The child's RLIMIT_AS, bytes: numpy, scipy and FastAPI need a few hundred MB; a regression asks for GBs."""


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


def run_limited(args: list[str], *, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    """``python ARGS`` from the repository root under the address-space limit."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    return subprocess.run(
        [sys.executable, *args],
        cwd=ROOT,
        env=env,
        preexec_fn=_limit,
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


# The child: one scenario body through the three ways in (core, REST /api/check, `massgame check`).
DRIVER = r"""
import contextlib, io, json, sys, tempfile
from pathlib import Path

body = Path(sys.argv[1]).read_bytes()
out = {}
from core.checks import static
from core.files import scenario_file
from core.errors import ScenarioError
try:
    scenario = scenario_file.parse_scenario(body, "body")
    out["core"] = {"loaded": True, "flags": [f.as_dict() for f in static.static_checks(scenario)]}
    del scenario
except ScenarioError as err:
    out["core"] = {"loaded": False, "error": str(err)}

from fastapi.testclient import TestClient
from app.main import build_app
from app.settings import Settings
with tempfile.TemporaryDirectory() as tmp:
    client = TestClient(build_app(Settings(data_dir=Path(tmp))))
    response = client.post(
        "/api/check", content=body, headers={"Host": "127.0.0.1", "Content-Type": "application/json"}
    )
    out["rest"] = {"status": response.status_code, "type": response.headers.get("content-type"), "text": response.text}

from app import cli
stdout, stderr = io.StringIO(), io.StringIO()
with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
    try:
        code = cli.main(["check", sys.argv[1]])
    except SystemExit as exit:
        code = exit.code
out["cli"] = {"code": code, "stdout": stdout.getvalue(), "stderr": stderr.getvalue()}
print("RESULT " + json.dumps(out))
"""


def load_three_ways(tmp_path: Path, doc: dict[str, Any], *, timeout: float = 90.0) -> dict[str, Any]:
    """The document through core, REST and the CLI in one child under the limit; their outcomes."""
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(doc))
    result = run_limited(["-c", DRIVER, str(path)], timeout=timeout)
    lines = [line for line in result.stdout.splitlines() if line.startswith("RESULT ")]
    assert result.returncode == 0 and lines, (
        f"the child failed (exit {result.returncode}) under RLIMIT_AS = {ADDRESS_SPACE} bytes:\n{result.stderr[-3000:]}"
    )
    return json.loads(lines[-1].removeprefix("RESULT "))
