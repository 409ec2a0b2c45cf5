"""Shared dependencies of the routers."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.concurrency import run_in_threadpool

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
        return await run_in_threadpool(scenario_file.parse_scenario, bytes(body), "request body")
    except ScenarioError as err:
        from app.errors import invalid_scenario

        raise invalid_scenario(err) from None


ScenarioDep = Annotated[Scenario, Depends(scenario_body)]
