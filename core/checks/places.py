"""Warnings about the pictures as drawn, before any run: a text picture with too few robots to read as
letters (``check_text_counts``), and a picture of one group over another group's place at the same time
(``check_picture_overlaps``). Both are warnings: the run may still hold, but the audience will not read
the letters, and two groups whose desired positions come inside R_safe keep a collision term active at
the picture, so it cannot stand there (and at 1 m spacing two groups' letters overlapped into a barrier stop).
"""

from __future__ import annotations

import numpy as np
import scipy.spatial

from core.checks.flag import Flag
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Scenario, Swarm
from core.results.words import at_time

LEGIBLE_SHARE = 0.8
"""A text picture is warned when its group has fewer robots than this share of ``robots_to_read``: the
points are then more than about 1.4 spacings apart along the strokes and the letters break into dots."""
LISTED_OVERLAPS = 20
"""Overlap warnings at most (one per picture and other group); the rest are counted in the last one."""


def check_text_counts(scenario: Scenario) -> list[Flag]:
    """A text picture whose group has too few robots to read (``core.geometry.shapes.robots_to_read``)."""
    flags: list[Flag] = []
    texts = [(g, k, key) for g in scenario.groups for k, key in enumerate(g.keys) if "text" in key.spec]
    if not texts:
        return flags
    from core.geometry import shapes  # matplotlib: only for programs with a text picture

    for g, k, key in texts:
        spec = key.spec["text"]
        try:
            needed = shapes.robots_to_read(spec["text"], spacing=float(spec["spacing"]), height=spec.get("height"))
        except ValueError:  # a text the shape maker refuses is refused where the file is read
            continue
        if g.size >= LEGIBLE_SHARE * needed:
            continue
        flags.append(
            Flag(
                "text",
                key.time,
                key.time,
                tuple(f"{g.name}/{j}" for j in range(g.size)),
                f"group {g.name!r} shows the text {spec['text']!r} at {at_time(key.time)} (shape {k}) with {g.size} "
                f"robots; it needs about {needed} to read at spacing {float(spec['spacing']):g} m (its strokes' "
                f"length divided by the spacing): give the group about {needed} robots",
                float(needed),
                severity="warning",
            )
        )
    return flags


def check_picture_overlaps(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A picture of one group whose desired positions come within R_safe of another group's desired
    positions at the time the picture is reached (before the end: ``check_end_positions`` has the end).

    Returns:
        One warning per picture and other group (at most LISTED_OVERLAPS): the time, both groups, the
        closest pair and its distance, m.
    """
    if len(scenario.groups) < 2:
        return []
    r_safe = scenario.params.safe_radius
    times = sorted({key.time for g in scenario.groups for key in g.keys[1:] if 0 < key.time < scenario.duration})
    if not times:
        return []
    desired = DesiredTrajectory(scenario, swarm)
    found: list[tuple[float, int, int, int, int, float]] = []  # t, group, other group, robot, robot, distance
    for t in times:
        owners = {gi for gi, g in enumerate(scenario.groups) for key in g.keys[1:] if key.time == t}
        z = desired(t)[0]
        pairs = scipy.spatial.cKDTree(z).query_pairs(r_safe, output_type="ndarray")
        if not len(pairs):
            continue
        ga, gb = swarm.group_of[pairs[:, 0]], swarm.group_of[pairs[:, 1]]
        pairs, ga, gb = pairs[ga != gb], ga[ga != gb], gb[ga != gb]
        length = np.linalg.norm(z[pairs[:, 0]] - z[pairs[:, 1]], axis=1)
        for a, b in {(int(min(x, y)), int(max(x, y))) for x, y in zip(ga, gb, strict=True)}:
            if a not in owners and b not in owners:
                continue
            mine = ((ga == a) & (gb == b)) | ((ga == b) & (gb == a))
            worst = int(np.flatnonzero(mine)[np.argmin(length[mine])])
            i, j = (int(r) for r in pairs[worst])
            owner = a if a in owners else b
            found.append((t, owner, b if owner == a else a, i, j, float(length[worst])))
    flags = []
    for t, owner, other, i, j, gap in found[:LISTED_OVERLAPS]:
        mine, theirs = scenario.groups[owner].name, scenario.groups[other].name
        flags.append(
            Flag(
                "overlap",
                t,
                t,
                (swarm.robot_id(i), swarm.robot_id(j)),
                f"the picture of group {mine!r} at {at_time(t)} overlaps the place of group {theirs!r} then: "
                f"{swarm.robot_id(i)} and {swarm.robot_id(j)} are to stand {gap:.3g} m apart, not farther than "
                f"R_safe = {r_safe:g} m, so the collision terms push them off their places (the picture cannot "
                "stand; closer than 2r it stops at a barrier): move one picture, or give them other times",
                gap,
                severity="warning",
            )
        )
    if len(found) > LISTED_OVERLAPS:
        last = flags[-1]
        more = f" ({len(found) - LISTED_OVERLAPS} more overlaps of pictures are not listed)"
        flags[-1] = Flag(last.check, last.t_start, last.t_end, last.robots, last.detail + more, last.value,
                         severity="warning")  # fmt: skip
    return flags
