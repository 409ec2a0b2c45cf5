"""Scenarios saved by name in the data folder."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Response

from app.errors import name_taken, storage_failed
from app.routers.deps import SCENARIO_BODY, ScenarioDep, StoreDep
from app.storage import BadName, NameTaken, StorageError
from core.errors import ScenarioError
from core.files import scenario_file

router = APIRouter(prefix="/api/scenarios", tags=["scenarios"])


def _path_or_422(store, name: str):
    try:
        return store.path(name)
    except BadName as err:
        raise HTTPException(422, detail={"error": str(err)}) from None


@router.get("")
def list_scenarios(store: StoreDep) -> dict:
    """The names of the saved scenarios."""
    return {"scenarios": store.names()}


@router.get("/{name}")
def get_scenario(name: str, store: StoreDep) -> dict:
    """A saved scenario's document."""
    path = _path_or_422(store, name)
    if not path.exists():
        raise HTTPException(404, detail={"error": f"no saved scenario named {name!r}"})
    try:
        return scenario_file.to_document(scenario_file.load_scenario(path))
    except ScenarioError as err:
        raise HTTPException(500, detail={"error": f"the saved file is invalid: {err}"}) from None


@router.put("/{name}", openapi_extra=SCENARIO_BODY)
def put_scenario(name: str, scenario: ScenarioDep, store: StoreDep) -> dict:
    """Save a scenario under a name (atomically; an invalid body, a full or read-only folder change nothing)."""
    _path_or_422(store, name)
    try:
        store.save(name, scenario)
    except NameTaken as err:
        raise name_taken(err) from None
    except StorageError as err:
        raise storage_failed(err) from None
    return {"name": name, "saved": True}


@router.delete("/{name}", status_code=204)
def delete_scenario(name: str, store: StoreDep) -> Response:
    """Delete a saved scenario."""
    _path_or_422(store, name)
    try:
        deleted = store.delete(name)
    except StorageError as err:
        raise storage_failed(err) from None
    if not deleted:
        raise HTTPException(404, detail={"error": f"no saved scenario named {name!r}"})
    return Response(status_code=204)
