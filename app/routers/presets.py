"""The preset scenarios shipped in scenarios/."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from app import resources
from core.files import scenario_file

router = APIRouter(prefix="/api/presets", tags=["presets"])


@router.get("")
def list_presets() -> list[dict]:
    """Every preset: its file name, title, groups, robots and duration."""
    out = []
    for name in resources.preset_names():
        sc = scenario_file.load_scenario(resources.presets_dir() / f"{name}.json")
        out.append(
            {"name": name, "title": sc.name, "groups": len(sc.groups), "robots": sum(g.size for g in sc.groups),
             "duration": sc.duration, "description": sc.description}
        )  # fmt: skip
    return out


@router.get("/{name}")
def get_preset(name: str) -> dict:
    """One preset's scenario document."""
    if name not in resources.preset_names():
        raise HTTPException(404, detail={"error": f"no preset named {name!r}", "presets": resources.preset_names()})
    return scenario_file.to_document(scenario_file.load_scenario(resources.presets_dir() / f"{name}.json"))
