"""On CI a skipped browser, schemathesis or Dask test is a failure (tests/conftest.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

PROBE = '''
import pytest

def test_needs_the_browser():
    pytest.skip("/usr/bin/chromium is not installed")

def test_sweep_on_dask():
    pytest.importorskip("a_module_that_is_not_there_dask")

def test_an_ordinary_skip():
    pytest.skip("not relevant here")
'''

MODULE_SKIP = '''
import pytest
schemathesis = pytest.importorskip("a_schemathesis_that_is_not_there")

def test_never_collected():
    pass
'''


def run_probe(tmp_path, ci: str):
    (tmp_path / "probe").mkdir(exist_ok=True)
    (tmp_path / "probe" / "test_probe_skips.py").write_text(PROBE)
    (tmp_path / "probe" / "test_probe_fuzz.py").write_text(MODULE_SKIP)
    (tmp_path / "probe" / "conftest.py").write_text((ROOT / "tests" / "conftest.py").read_text())
    env = {**os.environ, "CI": ci}
    return subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-rfs", "-p", "no:cacheprovider", "--continue-on-collection-errors",
         str(tmp_path / "probe")],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120,
    )  # fmt: skip


def test_required_skips_fail_on_ci_and_only_there(tmp_path):
    ci = run_probe(tmp_path, "true")
    assert "2 failed" in ci.stdout and "1 skipped" in ci.stdout and "1 error" in ci.stdout, ci.stdout
    assert "skipped on CI (CI=true)" in ci.stdout
    local = run_probe(tmp_path, "")
    assert local.returncode == 0 and "4 skipped" in local.stdout and "failed" not in local.stdout, local.stdout
