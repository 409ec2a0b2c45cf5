"""The problems of a document beyond what the cost counts find: pydantic's errors placed in the file, and
the rules between fields (times that increase, graphs that connect, storyboard timing and assignment
limits, a zero-length morph that jumps the mix-up index)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
import pydantic

from core.errors import Problem
from core.files.scenario_file.limits import MAX_STEPS
from core.files.scenario_file.schema import ScenarioModel, ScenarioModel2
from core.geometry import storyboard
from core.model import graphs
from core.model.scenario import Scenario


def _place(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith(("function-", "literal[", "list[")):
            continue  # pydantic's names for validator and union branches, not places in the file
        else:
            out += ("." if out else "") + str(part)
    return out


def _message(error: dict[str, Any]) -> str:
    kind = error["type"]
    if kind == "missing":
        return "missing required key"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "finite_number":
        return "expected a finite number (NaN and infinity are not allowed)"
    msg = str(error["msg"])
    return msg.removeprefix("Value error, ")


def problems_from(err: pydantic.ValidationError) -> list[Problem]:
    problems = []
    for e in err.errors():
        problems.append(Problem(_place(tuple(e["loc"])), _message(e)))
    return problems


def semantic_problems(
    model: ScenarioModel, formations: list[npt.NDArray[np.float64]]
) -> tuple[list[Problem], list[npt.NDArray[np.int64]]]:
    """The problems beyond the schema's, and every group's resolved edges (built once, here).

    Args:
        model: the validated file model (either format).
        formations: every group's starting offsets S_0, (m, 2) (format 1: its ``formation``).
    """
    problems: list[Problem] = []
    resolved: list[npt.NDArray[np.int64]] = []
    bad_groups: set[int] = set()
    steps = model.duration / model.params.control_period
    if steps > MAX_STEPS:
        problems.append(
            Problem("duration", f"{model.duration:g} s is {steps:.0f} control steps, over the limit of {MAX_STEPS}")
        )
    seen: dict[str, int] = {}
    for gi, g in enumerate(model.groups):
        here = f"groups[{gi}]"
        if g.name in seen:
            problems.append(Problem(f"{here}.name", f"duplicate group name {g.name!r} (also groups[{seen[g.name]}])"))
        seen.setdefault(g.name, gi)
        m = len(formations[gi])
        bad_edge = False
        if isinstance(g.graph, list):
            for k, (a, b) in enumerate(g.graph):
                if not (0 <= a < m and 0 <= b < m):
                    problems.append(Problem(f"{here}.graph[{k}]", f"robot index out of range 0..{m - 1}: [{a}, {b}]"))
                    bad_edge = True
                elif a == b:
                    problems.append(
                        Problem(f"{here}.graph[{k}]", f"an edge must join two different robots: [{a}, {b}]")
                    )
                    bad_edge = True
        if bad_edge:
            bad_groups.add(gi)
            resolved.append(np.zeros((0, 2), dtype=np.int64))
        else:
            edges = (
                graphs.build_edges(g.graph, formations[gi])
                if isinstance(g.graph, str)
                else graphs.normalize_edges(g.graph)
            )
            resolved.append(edges)
        for key in ("initial_positions", "initial_velocities"):
            values = getattr(g, key)
            if values is not None and len(values) != m:
                problems.append(Problem(f"{here}.{key}", f"expected {m} entries (one per robot), got {len(values)}"))
        times = [w.t for w in g.path.waypoints]
        for k in range(1, len(times)):
            if times[k] <= times[k - 1]:
                problems.append(
                    Problem(
                        f"{here}.path.waypoints[{k}].t", f"times must increase: {times[k]:g} after {times[k - 1]:g}"
                    )
                )
    # Connectivity, all groups in one pass (a group with a bad edge is reported for that alone).
    counts = graphs.parts_per_group([len(f) for f in formations], resolved)
    for gi, parts in enumerate(counts):
        if parts > 1 and gi not in bad_groups:
            message = f"the communication graph is disconnected ({parts} parts); it must be connected"
            problems.append(Problem(f"groups[{gi}].graph", message))
    return problems, resolved


def storyboard_problems(model: ScenarioModel2, shapes: list[list[np.ndarray]]) -> list[Problem]:
    """The keys' times in order, each morph starting after the previous key, the assignment's limits."""
    problems: list[Problem] = []
    entries = 0
    for gi, g in enumerate(model.groups):
        first = g.shapes[0]
        if first.time != 0:
            problems.append(
                Problem(
                    f"groups[{gi}].shapes[0].time", f"the first shape is the start: time must be 0, got {first.time:g}"
                )
            )
        if first.morph != 0:
            problems.append(
                Problem(
                    f"groups[{gi}].shapes[0].morph",
                    f"the first shape is the start: morph must be 0, got {first.morph:g}",
                )
            )
        for k in range(1, len(g.shapes)):
            key, before = g.shapes[k], g.shapes[k - 1]
            here = f"groups[{gi}].shapes[{k}]"
            if key.time <= before.time:
                problems.append(Problem(f"{here}.time", f"times must increase: {key.time:g} after {before.time:g}"))
            elif key.time - key.morph < before.time:
                problems.append(
                    Problem(
                        f"{here}.morph",
                        f"the morph of {key.morph:g} s would start at {key.time - key.morph:g} s, before the "
                        f"previous shape is reached at {before.time:g} s",
                    )
                )
        m = shapes[gi][0].shape[0]
        if len(g.shapes) > 1:
            if m > storyboard.MAX_ASSIGNMENT_ROBOTS:
                problems.append(
                    Problem(
                        f"groups[{gi}].shapes",
                        f"a group of {m} robots cannot morph: the assignment is limited to "
                        f"{storyboard.MAX_ASSIGNMENT_ROBOTS} robots per group (its cost matrix is m^2)",
                    )
                )
            entries += m * m * (len(g.shapes) - 1)
    if entries > storyboard.MAX_ASSIGNMENT_ENTRIES:
        problems.append(
            Problem(
                "groups",
                f"the morphs need {entries} assignment cost entries in all (m^2 per morph), over the limit of "
                f"{storyboard.MAX_ASSIGNMENT_ENTRIES}",
            )
        )
    return problems


def jump_problems(scenario: Scenario) -> list[Problem]:
    """A zero-length morph whose jump of the mix-up index reaches eps, placed (``core.geometry.storyboard.jumps``)."""
    return [
        Problem(
            f"groups[{jump.group}].shapes[{jump.key}].morph",
            f"a zero-length morph jumps the formation mix-up index by {jump.value:.4g} m, not below "
            f"eps = {scenario.params.epsilon:g} m (condition (6)); give it a duration",
        )
        for jump in storyboard.jumps(scenario)
    ]
