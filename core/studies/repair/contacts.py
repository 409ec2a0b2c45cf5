"""Groups that already touch where the program puts them: robots of two groups inside R_safe, or closer than
R_sense, at the start (t = 0) or at a picture's time, where no change of the search (a stagger, a staging
hold, the control rate, the radii' small steps) moves them apart. A repair that found nothing says these
first (``core.studies.repair.explain.advice``), with the groups, the time, the distance and the field to change.

The fields are named as the designer shows them (``FIELDS``; ``tests/app/designer/test_newcomer6_words.py``
checks every one is a label of ``app.designer.labels`` or a field the designer shows), with the file's place
for the command line's users.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.spatial

from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.words import at_time

FIELDS = {
    "start": "Start x, y (m)",
    "spacing": "Spacing (m)",
    "shape_spacing": "Shape spacing (m)",
    "reached": "Reached at (s)",
    "waypoint": "Waypoint x, y (m)",
    "sense": "R_sense (m)",
}
"""The designer's fields a contact's words name, by what they change."""
SHOWN = 3
"""Contacts said at most (the closest kinds first); the rest are counted."""
SENSE_WINDOW = 5.0
"""s: a pair closer than R_sense is said when something breaks within this long after that moment."""


def contacts(scenario: Scenario) -> list[dict[str, Any]]:
    """Per pair of groups whose robots are inside R_safe (``kind`` "safe") or closer than R_sense ("sense") of
    each other at t = 0 or at one of their pictures' times: the first such moment (inside R_safe before
    closer than R_sense), the closest two robots then and their distance (m).

    Returns:
        ``{"kind", "groups", "t", "picture", "robots", "distance", "pairs", "bound"}`` per pair of groups,
        "safe" ones first, then by time; ``picture`` is None at the start, else (group, key index).
    """
    swarm = Swarm.from_scenario(scenario)
    if len(scenario.groups) < 2 or swarm.n_robots < 2:
        return []
    p = scenario.params
    moments: list[tuple[float, tuple[str, int] | None]] = [(0.0, None)]
    for g in scenario.groups:
        moments += [(float(k.time), (g.name, i)) for i, k in enumerate(g.keys) if i > 0 and k.time > 0]
    moments.sort(key=lambda m: m[0])
    desired = DesiredTrajectory(scenario, swarm)
    starts = swarm.group_start
    found: dict[tuple[int, int], dict[str, Any]] = {}
    for t, picture in moments:
        z = initial_state(scenario)[0] if t == 0 else desired(t)[0]
        # per pair of groups the closest two robots (one nearest-neighbour query a robot) and how many pairs are
        # within the bound (a tree count): O(G^2 N log N) a moment, never every pair within R_sense
        trees = [scipy.spatial.cKDTree(z[starts[i] : starts[i + 1]]) for i in range(len(scenario.groups))]
        for a in range(len(trees)):
            for b in range(a + 1, len(trees)):
                if not trees[a].n or not trees[b].n:
                    continue
                gap, near = trees[a].query(z[starts[b] : starts[b + 1]], k=1)
                j = int(np.argmin(gap))
                kind = "safe" if gap[j] < p.safe_radius else "sense" if gap[j] < p.sense_radius else None
                was = found.get((a, b))
                if kind is None or (was is not None and (was["kind"] == "safe" or kind == "sense")):
                    continue
                bound = p.safe_radius if kind == "safe" else p.sense_radius
                robots = sorted((swarm.robot_id(int(starts[a] + near[j])), swarm.robot_id(int(starts[b] + j))))
                found[(a, b)] = {
                    "kind": kind,
                    "groups": [swarm.group_names[a], swarm.group_names[b]],
                    "t": t,
                    "picture": list(picture) if picture is not None else None,
                    "robots": robots,
                    "distance": float(gap[j]),
                    "pairs": int(trees[a].count_neighbors(trees[b], np.nextafter(bound, 0.0))),
                    "bound": float(bound),
                }
    return sorted(found.values(), key=lambda c: (c["kind"] != "safe", c["t"], c["distance"]))


def contact_text(c: dict[str, Any]) -> str:
    """One contact in words: who, when, how close, and the fields that part them."""
    a, b = c["groups"]
    at = at_time(c["t"])
    many = f" ({c['pairs']} pairs of their robots)" if c["pairs"] > 1 else ""
    close = f"{' and '.join(c['robots'])} are {c['distance']:.2f} m apart at {at}{many}"
    if c["picture"] is None:
        who = f"{a} and {b} start"
        move = (f"move one group's start away from the other ({FIELDS['start']}, Groups tab; start in "
                f"the file) or make its picture smaller ({FIELDS['spacing']} when you make it, "
                f"{FIELDS['shape_spacing']} for a shape, Storyboard tab)")  # fmt: skip
    else:
        name, key = c["picture"]
        who = f"{a} and {b}, when {name}'s picture {key} is due ({at}), are"
        move = (f"place that picture away from the other group ({FIELDS['waypoint']} of {name}'s path then, Path "
                f"tab), make it smaller ({FIELDS['shape_spacing']}, Storyboard tab) or due at another time "
                f"({FIELDS['reached']})")  # fmt: skip
    if c["kind"] == "safe":
        return (f"{who} overlapping: {close}, inside R_safe = {c['bound']:g} m, so the barrier holds them from "
                f"then on and no stagger or retiming parts them: {move}")  # fmt: skip
    return (f"{who} closer than R_sense = {c['bound']:g} m: {close}, so they sense each other from then on: "
            f"{move}, by more than {c['bound'] - c['distance']:.1f} m, or lower {FIELDS['sense']} (Parameters tab; "
            "the file's params.sense_radius)")  # fmt: skip


def contacts_advice(found: list[dict[str, Any]], broke: list[dict[str, Any]]) -> list[str]:
    """The contacts as "what to try" lines, at most ``SHOWN`` (the others counted): every pair inside R_safe,
    and a pair closer than R_sense when a failure (``broke``: what broke in the runs,
    ``core.studies.repair.explain.what_broke``) involves one of its groups within ``SENSE_WINDOW`` s of that
    moment (the paper's own simulation1 starts all its groups within R_sense and holds: alone it is no cause).
    """

    def matters(c: dict[str, Any]) -> bool:
        if c["kind"] == "safe":
            return True
        return any(b["t"] is not None and c["t"] - 1e-9 <= b["t"] <= c["t"] + SENSE_WINDOW
                   and any(r.rsplit("/", 1)[0] in c["groups"] for r in b["robots"]) for b in broke)  # fmt: skip

    found = [c for c in found if matters(c)]
    out = [contact_text(c) for c in found[:SHOWN]]
    if len(found) > SHOWN:
        out.append(f"and {len(found) - SHOWN} more pair(s) of groups as close (summary's 'contacts')")
    return out
