"""Scenario builders shared by the tests (real scenario documents, validated like a file)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from core.files import scenario_file
from core.model.scenario import Scenario


def group(
    name: str, formation, start, goal=None, *, graph: Any = "complete", interpolation="step", waypoints=None, **extra
):
    if waypoints is None:
        waypoints = [{"t": 0.0, "at": list(goal if goal is not None else start)}]
    doc = {
        "name": name,
        "formation": [list(map(float, p)) for p in formation],
        "graph": graph,
        "start": list(map(float, start)),
        "path": {"interpolation": interpolation, "waypoints": waypoints},
    }
    doc.update(extra)
    return doc


def document(groups, *, duration=10.0, params=None, name="test", **extra) -> dict[str, Any]:
    doc: dict[str, Any] = {"format": "massgame.scenario/1", "name": name, "duration": duration, "groups": groups}
    if params:
        doc["params"] = params
    doc.update(extra)
    return doc


def scenario(groups, **kwargs) -> Scenario:
    return scenario_file.scenario_from_data(document(groups, **kwargs))


TRIANGLE = [[-0.3, -0.2], [0.3, -0.2], [0.0, 0.35]]


def crossing_file(folder: Path, duration: float = 40.0) -> Path:
    """Two triangles trading places, written as ``folder/s.json``."""
    doc = document([group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=duration)
    path = folder / "s.json"
    path.write_text(json.dumps(doc))
    return path


def random_state(rng: np.random.Generator, n: int, spread: float = 3.0, min_gap: float = 0.3):
    """n positions at least min_gap apart (rejection sampling), and random velocities."""
    points: list[np.ndarray] = []
    while len(points) < n:
        p = rng.uniform(-spread, spread, size=2)
        if all(np.linalg.norm(p - q) > min_gap for q in points):
            points.append(p)
    return np.array(points), rng.normal(scale=0.3, size=(n, 2))
