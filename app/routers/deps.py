"""Shared dependencies of the routers."""

from __future__ import annotations

from typing import Annotated, Any

import anyio
from fastapi import Depends, HTTPException, Request

from app import parsing
from app.parsing import ParsePool, ParseRefused
from app.runs import RunStore
from app.settings import Settings
from app.storage import ScenarioStore
from core.errors import ScenarioError
from core.model.scenario import Scenario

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


HELD_BODIES = 8
"""Bodies of the largest size (``max_body_bytes``) that may be held at once, being received or
waiting for their parse: the bodies of all requests in progress stay within HELD_BODIES x
max_body_bytes (160 MiB by default), a body that would go over is answered 429. Without it, 40
clients each sending a 20 MiB body while two parse at a time held 3.6 GB."""

BODY_SECONDS = 30.0
"""A body must have arrived this many seconds after its headers (408 otherwise), so that slow
senders cannot hold the budget above (20 MiB takes milliseconds on loopback)."""


def _busy_bodies(budget: int) -> HTTPException:
    return HTTPException(
        429,
        detail={"error": f"busy: the request bodies in progress hold {budget} bytes, the limit; retry in a moment"},
        headers={"Retry-After": "1"},
    )


async def _receive(request: Request, settings: Settings, reserve) -> bytearray:
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > settings.max_body_bytes:
            raise HTTPException(413, detail={"error": f"body is over the limit of {settings.max_body_bytes} bytes"})
        reserve(len(chunk))
    return body


async def _read(request: Request, settings: Settings, task) -> Any:
    """``task(body, "request body")`` run on the request body by the server's ParsePool (a worker process
    that is killed when the client goes): 413 when too large or too slow to read, 429 when the bodies in
    progress hold their budget or every reader is busy, 408 when it comes too slowly, 422 with places when
    invalid (the limits of ``core.files.scenario_file`` on robots, groups, graph edges and waypoints included)."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > settings.max_body_bytes:
        raise HTTPException(
            413, detail={"error": f"body of {declared} bytes is over the limit of {settings.max_body_bytes}"}
        )
    state, budget = request.app.state, HELD_BODIES * settings.max_body_bytes
    held = 0

    def reserve(n: int) -> None:  # in the event loop, no await inside: no race
        nonlocal held
        if getattr(state, "held_body_bytes", 0) + n > budget:
            raise _busy_bodies(budget)
        state.held_body_bytes = getattr(state, "held_body_bytes", 0) + n
        held += n

    try:
        try:
            with anyio.fail_after(BODY_SECONDS):
                body = await _receive(request, settings, reserve)
        except TimeoutError:
            raise HTTPException(
                408, detail={"error": f"the body did not arrive within {BODY_SECONDS:g} s of the request's headers"}
            ) from None
        pool: ParsePool = state.parse_pool
        try:
            return await pool.call(task, bytes(body), "request body", gone=request.is_disconnected)
        except ScenarioError as err:
            from app.errors import invalid_scenario

            raise invalid_scenario(err) from None
        except ParseRefused as err:
            detail = {"error": err.message, **({"limit": err.limit} if err.limit else {})}
            retry = {"Retry-After": "1"} if err.status == 429 else None
            raise HTTPException(err.status, detail=detail, headers=retry) from None
        except RuntimeError as err:
            raise HTTPException(500, detail={"error": f"reading the scenario failed: {err}"}) from None
    finally:
        state.held_body_bytes -= held


async def scenario_body(request: Request, settings: SettingsDep) -> Scenario:
    """The request body read as a scenario (see ``_read`` for the answers when it cannot be)."""
    return await _read(request, settings, parsing.parse)


async def checked_body(request: Request, settings: SettingsDep) -> dict[str, Any]:
    """The request body read as a scenario and given the static checks, in the same worker:
    ``{"ok": ..., "flags": [...]}``."""
    return await _read(request, settings, parsing.parse_and_check)


ScenarioDep = Annotated[Scenario, Depends(scenario_body)]
CheckedDep = Annotated[dict[str, Any], Depends(checked_body)]
