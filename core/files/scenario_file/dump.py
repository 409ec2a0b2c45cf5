"""Saving: a scenario as its canonical document and JSON text (every parameter spelled out, so load ->
save -> load is the identity), format 1 unless a group has a storyboard; ``migrate`` to format 2."""

from __future__ import annotations

import dataclasses
import json
import os
import re
from typing import Any

import numpy as np

from core.files.atomic import atomic_write_text
from core.files.scenario_file.limits import TOLERANCES
from core.files.scenario_file.schema import FORMAT, FORMAT_2, point_list
from core.model.scenario import Scenario, ShapeKey


def _key_document(key: ShapeKey) -> dict[str, Any]:
    doc: dict[str, Any] = {"time": float(key.time), "morph": float(key.morph)}
    if key.transit:  # written only when set: files without transit keys read and write as before
        doc["transit"] = True
    spec = key.spec or {"points": point_list(key.offsets)}
    kind = next(iter(spec))
    if kind in ("points", "captured"):
        doc[kind] = point_list(np.asarray(spec[kind], dtype=np.float64))
    else:
        doc[kind] = dict(spec[kind])
    return doc


def uses_format_2(scenario: Scenario) -> bool:
    """Whether a scenario needs format 2 (a group has a storyboard)."""
    return any(g.keys for g in scenario.groups)


def migrate(scenario: Scenario) -> Scenario:
    """The same scenario in format 2: each group without a storyboard gets one key, its formation."""
    groups = tuple(
        g
        if g.keys
        else dataclasses.replace(
            g, keys=(ShapeKey(time=0.0, morph=0.0, offsets=g.formation, spec={"points": point_list(g.formation)}),)
        )
        for g in scenario.groups
    )
    return dataclasses.replace(scenario, groups=groups)


def to_document(scenario: Scenario, *, resolve_graphs: bool = False, version: int | None = None) -> dict[str, Any]:
    """The canonical JSON document of a scenario.

    Args:
        scenario: the scenario.
        resolve_graphs: write every graph as its explicit edge list (the scenario as run).
        version: the file format, 1 or 2; default 2 if a group has a storyboard, else 1.
    """
    version2 = uses_format_2(scenario) if version is None else version == 2
    if not version2 and uses_format_2(scenario):
        raise ValueError("this scenario has a storyboard: it can only be written as format 2")
    groups = []
    for g in scenario.groups:
        doc: dict[str, Any] = {"name": g.name}
        if g.color is not None:
            doc["color"] = g.color
        if version2:
            keys = g.keys or migrate(dataclasses.replace(scenario, groups=(g,))).groups[0].keys
            doc["shapes"] = [_key_document(key) for key in keys]
            if not np.array_equal(keys[0].offsets, g.formation):  # the formation edited after the keys were made
                doc["shapes"][0] = {"time": 0.0, "morph": 0.0, "points": point_list(g.formation)}
        else:
            doc["formation"] = point_list(g.formation)
        doc["graph"] = (
            [[int(a), int(b)] for a, b in g.edges] if resolve_graphs or not isinstance(g.graph, str) else g.graph
        )
        doc["start"] = [float(g.start[0]), float(g.start[1])]
        doc["path"] = {
            "interpolation": g.path.interpolation,
            "waypoints": [
                {"t": float(t), "at": [float(p[0]), float(p[1])]}
                for t, p in zip(g.path.times, g.path.points, strict=True)
            ],
        }
        if g.initial_positions is not None:
            doc["initial_positions"] = point_list(g.initial_positions)
        if g.initial_velocities is not None:
            doc["initial_velocities"] = point_list(g.initial_velocities)
        groups.append(doc)
    return {
        "format": FORMAT_2 if version2 else FORMAT,
        "name": scenario.name,
        "description": scenario.description,
        "duration": float(scenario.duration),
        "settle_time": float(scenario.settle_time),
        # Written only when set: unset, they follow R_safe (and a file without them reads in older versions).
        **{name: float(getattr(scenario, name)) for name in TOLERANCES if getattr(scenario, name) is not None},
        "integration": {"method": scenario.integration.method, "substeps": scenario.integration.substeps},
        "params": {f.name: float(getattr(scenario.params, f.name)) for f in dataclasses.fields(scenario.params)},
        "controller": scenario.controller,
        "orca": {
            f.name: int(getattr(scenario.orca, f.name))
            if f.name == "max_neighbors"
            else float(getattr(scenario.orca, f.name))
            for f in dataclasses.fields(scenario.orca)
        },
        "robot": {
            f.name: (None if getattr(scenario.robot, f.name) is None else float(getattr(scenario.robot, f.name)))
            if f.name != "saturate"
            else bool(scenario.robot.saturate)
            for f in dataclasses.fields(scenario.robot)
        },
        # Written only when set: a file without it runs Table 1's gains throughout (and reads in older versions).
        **(
            {}
            if scenario.gain_schedule is None
            else {"gain_schedule": {f.name: float(getattr(scenario.gain_schedule, f.name))
                                    for f in dataclasses.fields(scenario.gain_schedule)}}
        ),
        "groups": groups,
    }


def dumps(scenario: Scenario, *, resolve_graphs: bool = False, version: int | None = None) -> str:
    """The canonical JSON text of a scenario (two-space indent, newline at the end; ``version`` as to_document)."""
    document = to_document(scenario, resolve_graphs=resolve_graphs, version=version)
    return _compact_pairs(json.dumps(document, indent=2)) + "\n"


def _compact_pairs(text: str) -> str:
    """Put short numeric arrays ([x, y] and [a, b]) on one line, for readable files."""
    number = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
    return re.sub(rf"\[\s*({number}),\s*({number})\s*\]", r"[\1, \2]", text)


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Save a scenario in the canonical format, atomically."""
    atomic_write_text(path, dumps(scenario))
