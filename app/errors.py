"""Error bodies of the REST API: every error is JSON with a readable message."""

from __future__ import annotations

from fastapi import HTTPException

from app.storage import NameTaken, StorageError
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


STORAGE_STATUS = {"full": 507, "not writable": 503}


def storage_failed(err: StorageError) -> HTTPException:
    """507 when the data folder is full, 503 when it is read-only or not ours to write, else 500."""
    return HTTPException(
        status_code=STORAGE_STATUS.get(err.reason, 500), detail={"error": str(err), "reason": err.reason}
    )


def name_taken(err: NameTaken) -> HTTPException:
    """409 naming the saved scenario whose name differs only in case."""
    return HTTPException(status_code=409, detail={"error": str(err), "existing": err.existing})
