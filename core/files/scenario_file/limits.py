"""The limits of loading, in one place, and what a decoded document asks to build, counted against them.

Each limit is checked before its cost is paid: the file's size before it is read, the counts below on
the decoded JSON before anything is validated or built. The storyboard's own limits are
``core.geometry.storyboard``'s: MAX_KEYS, MAX_KEY_POINTS, MAX_ASSIGNMENT_ROBOTS, MAX_ASSIGNMENT_ENTRIES.
"""

from __future__ import annotations

from typing import Any

from core.errors import Problem
from core.geometry import storyboard
from core.model import graphs

MAX_FILE_BYTES = 20 * 1024 * 1024
"""Scenario files larger than this are refused before parsing (at most this + 1 bytes are read)."""
MAX_ROBOTS = 50_000
"""Robots in one scenario, all groups together."""
MAX_EDGES = 200_000
"""Graph edges in one scenario, explicit and generated, all groups together (``complete`` on m
robots makes m(m-1)/2: 632 robots at most; ``delaunay`` at most 3m - 6; ``path`` m - 1; ``ring`` m)."""
MAX_STEPS = 200_000
"""Control steps of one run (duration / control period): 5.5 hours at 10 Hz."""
MAX_GROUPS = 5_000
"""Groups in one scenario (each costs its own graph, path and checks)."""
MAX_WAYPOINTS = 10_000
"""Waypoints of one path."""
MAX_ALL_WAYPOINTS = 100_000
"""Waypoints of all paths together."""
MAX_TEXT_CHARS = 200
"""Characters of one text shape."""


def cost_problems(data: dict[str, Any]) -> list[Problem]:
    """What a decoded document asks to build, counted from its lists alone (robots, graph edges
    explicit and generated, waypoints) against the limits, before anything is validated or built.

    A malformed part is skipped here: validation then reports it with its place.
    """
    groups = data.get("groups")
    if not isinstance(groups, list):
        return []
    if len(groups) > MAX_GROUPS:
        return [Problem("groups", f"{len(groups)} groups, over the limit of {MAX_GROUPS}")]
    problems: list[Problem] = []
    robots = edges = waypoint_count = key_points = 0
    for gi, g in enumerate(groups):
        if not isinstance(g, dict):
            continue
        here = f"groups[{gi}]"
        m = len(g["formation"]) if isinstance(g.get("formation"), list) else 0
        if isinstance(g.get("shapes"), list):
            m, points, problem = _shape_costs(g["shapes"], here)
            key_points += points
            if problem is not None:
                problems.append(problem)
        robots += m
        graph = g.get("graph", "delaunay")
        if isinstance(graph, list):
            e, what = len(graph), f"{len(graph)} explicit edges"
        elif isinstance(graph, str) and graph in graphs.GRAPH_KINDS:
            e = graphs.edge_count(graph, m)
            what = f"graph {graph!r} on {m} robots makes {'up to ' if graph == 'delaunay' else ''}{e} edges"
        else:
            e = 0
        if e > MAX_EDGES:
            problems.append(Problem(f"{here}.graph", f"{what}, over the limit of {MAX_EDGES} graph edges per scenario"))
        edges += e
        path = g.get("path")
        waypoints = path.get("waypoints") if isinstance(path, dict) else None
        waypoint_count += len(waypoints) if isinstance(waypoints, list) else 0
        if isinstance(waypoints, list) and len(waypoints) > MAX_WAYPOINTS:
            problems.append(
                Problem(
                    f"{here}.path.waypoints",
                    f"{len(waypoints)} waypoints, over the limit of {MAX_WAYPOINTS}",
                )
            )
        for key in ("initial_positions", "initial_velocities"):
            values = g.get(key)
            if isinstance(values, list) and len(values) > MAX_ROBOTS:
                message = f"{len(values)} entries, over the limit of {MAX_ROBOTS} robots"
                problems.append(Problem(f"{here}.{key}", message))
    if robots > MAX_ROBOTS:
        message = f"{robots} robots in all, over the limit of {MAX_ROBOTS}"
        problems.insert(0, Problem("groups", message))
    if key_points > storyboard.MAX_KEY_POINTS:
        message = f"the shapes have {key_points} points in all, over the limit of {storyboard.MAX_KEY_POINTS}"
        problems.append(Problem("groups", message))
    if waypoint_count > MAX_ALL_WAYPOINTS and not any(p.place.endswith(".waypoints") for p in problems):
        message = f"{waypoint_count} waypoints in all paths, over the limit of {MAX_ALL_WAYPOINTS} per scenario"
        problems.append(Problem("groups", message))
    if edges > MAX_EDGES and not any(p.place.endswith(".graph") for p in problems):
        problems.append(
            Problem(
                "groups",
                f"the graphs make {edges} edges in all (explicit and generated), "
                f"over the limit of {MAX_EDGES} graph edges per scenario",
            )
        )
    return problems


def _shape_count(shape: Any) -> int:
    """Points a decoded key declares (explicit points, or a text's or template's count; 0 if unknown)."""
    if not isinstance(shape, dict):
        return 0
    for kind in ("points", "captured"):
        if isinstance(shape.get(kind), list):
            return len(shape[kind])
    for kind in ("template", "text"):
        spec = shape.get(kind)
        if isinstance(spec, dict):
            count = spec.get("count")
            if isinstance(count, int) and not isinstance(count, bool):
                return count
            rows, cols = spec.get("rows"), spec.get("cols")
            if all(isinstance(x, int) and not isinstance(x, bool) for x in (rows, cols)):
                return int(rows) * int(cols)
    return 0


def _shape_costs(shapes: list[Any], here: str) -> tuple[int, int, Problem | None]:
    """(robots, key points, a problem) of a decoded group's storyboard, counted before validation."""
    if len(shapes) > storyboard.MAX_KEYS:
        return (
            0,
            0,
            Problem(f"{here}.shapes", f"{len(shapes)} shapes, over the limit of {storyboard.MAX_KEYS} per group"),
        )
    counts = [_shape_count(s) for s in shapes]
    m = counts[0] if counts else 0
    # A later key without a count is made with the group's m points.
    points = sum(c if c else m for c in counts)
    if any(c > MAX_ROBOTS for c in counts):
        k = next(i for i, c in enumerate(counts) if c > MAX_ROBOTS)
        return m, points, Problem(f"{here}.shapes[{k}]", f"{counts[k]} points, over the limit of {MAX_ROBOTS} robots")
    return min(m, MAX_ROBOTS + 1), points, None
