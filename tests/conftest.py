"""Suite-wide hooks.

On CI (``CI=true``) the browser, schemathesis and Dask tests must run: a skip there (Chromium or a
package missing) would turn the check into a silent pass, so it is reported as a failure instead.
"""

from __future__ import annotations

import os
import re

import pytest

REQUIRED_ON_CI = re.compile(r"chromium|playwright|browser|schemathesis|dask|distributed", re.IGNORECASE)


def on_ci() -> bool:
    return os.environ.get("CI", "").lower() == "true"


def _required(where: str, keywords, reason: str) -> bool:
    return bool(REQUIRED_ON_CI.search(where) or REQUIRED_ON_CI.search(reason) or "browser" in keywords)


def _reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _fail(report, reason: str) -> None:
    report.outcome = "failed"
    report.longrepr = f"skipped on CI (CI=true), where this test must run: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if on_ci() and report.skipped and not hasattr(report, "wasxfail"):
        reason = _reason(report)
        if _required(item.nodeid, item.keywords, reason):
            _fail(report, reason)


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    report = outcome.get_result()
    if on_ci() and report.skipped:  # a module-level importorskip
        reason = _reason(report)
        if _required(report.nodeid, (), reason):
            _fail(report, reason)
