"""Shared dependencies of the routers."""

from __future__ import annotations

from typing import Annotated

import anyio.to_thread
from fastapi import Depends, HTTPException, Request

from app.runs import RunStore
from app.settings import Settings
from app.storage import ScenarioStore
from core import scenario_file
from core.errors import ScenarioError
from core.model import Scenario

SCENARIO_BODY = {
    "requestBody": {
        "required": True,
        "content": {
            "application/json": {
                "schema": {
                    "type": "object",
                    "description": "a massgame.scenario/1 document; its schema: GET /api/schema",
                }
            }
        },
    }
}


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def get_store(request: Request) -> ScenarioStore:
    return request.app.state.store


def get_runs(request: Request) -> RunStore:
    return request.app.state.runs


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[ScenarioStore, Depends(get_store)]
RunsDep = Annotated[RunStore, Depends(get_runs)]


PARSE_THREADS = 2
"""Request bodies parsed at once; more wait their turn. A body at MAX_FILE_BYTES takes about 1 s
and 300 MB while it is decoded, so this bounds the memory of parsing, not only its threads."""


def _parse_limiter(request: Request) -> anyio.CapacityLimiter:
    limiter = getattr(request.app.state, "parse_limiter", None)
    if limiter is None:  # made in the event loop, on the first body (no await in between: no race)
        limiter = request.app.state.parse_limiter = anyio.CapacityLimiter(PARSE_THREADS)
    return limiter


async def scenario_body(request: Request, settings: SettingsDep) -> Scenario:
    """The request body parsed as a scenario: 413 when too large, 422 with places when invalid
    (the limits of ``core.scenario_file`` on robots, groups, graph edges and waypoints included)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > settings.max_body_bytes:
        raise HTTPException(
            413, detail={"error": f"body of {declared} bytes is over the limit of {settings.max_body_bytes}"}
        )
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > settings.max_body_bytes:
            raise HTTPException(413, detail={"error": f"body is over the limit of {settings.max_body_bytes} bytes"})
    try:  # off the event loop: a large (bounded) document takes up to a second or two to parse
        return await anyio.to_thread.run_sync(
            scenario_file.parse_scenario, bytes(body), "request body", limiter=_parse_limiter(request)
        )
    except ScenarioError as err:
        from app.errors import invalid_scenario

        raise invalid_scenario(err) from None


ScenarioDep = Annotated[Scenario, Depends(scenario_body)]
