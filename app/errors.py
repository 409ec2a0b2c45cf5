"""Error bodies of the REST API: every error is JSON with a readable message."""

from __future__ import annotations

from fastapi import HTTPException

from core.errors import ScenarioError


def invalid_scenario(err: ScenarioError) -> HTTPException:
    """422 with every problem and its place."""
    return HTTPException(
        status_code=422,
        detail={
            "error": "invalid scenario",
            "problems": [{"place": p.place, "message": p.message} for p in err.problems],
        },
    )
