"""Liveness."""

from __future__ import annotations

from fastapi import APIRouter, Request

from core.files import scenario_file

router = APIRouter(prefix="/api", tags=["health"])


@router.get("/health")
def health(request: Request) -> dict:
    """Whether the server is up, and whether the designer runs in it."""
    return {"status": "ok", "format": scenario_file.FORMAT, "designer": request.app.state.session is not None}


@router.get("/schema")
def schema() -> dict:
    """The JSON Schema of the scenario file (massgame.scenario/1 and /2)."""
    return scenario_file.json_schema()
