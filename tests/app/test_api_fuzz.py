"""The REST API fuzzed from its own OpenAPI schema (schemathesis), a bounded number of examples per
operation: no 500s, and every error is a 4xx with a JSON body."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest

schemathesis = pytest.importorskip("schemathesis")
from hypothesis import HealthCheck, settings  # noqa: E402

from app.main import build_app  # noqa: E402
from app.settings import Settings  # noqa: E402

DATA = Path(tempfile.mkdtemp(prefix="massgame-fuzz-"))
APP = build_app(Settings(data_dir=DATA, api_max_robot_steps=20_000, allowed_hosts=("testserver", "localhost")))
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_api_never_fails_with_a_server_error(case):
    response = case.call()
    assert response.status_code < 500, (case.method, case.path, response.status_code, response.text[:300])
    if response.status_code >= 400:
        body = response.json()
        assert isinstance(body, dict) and body.get("error"), response.text[:300]
