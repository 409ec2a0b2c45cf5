"""Crossing programs for the pass-through tests, built from scratch, and a picture check independent of the core's.

``letters`` draws two 40-robot letter pictures whose smooth paths cross at an angle, each turning into a
second letter once past the other; ``three_through_one_point`` sends three lettered groups through the
same point at the same time. ``pictures_on_time`` measures, from the run's positions alone, how far the
worst robot of every picture is from its absolute place zbar^d(t) + P_k[j] at t_k and through its hold.
"""

from __future__ import annotations

import math

import numpy as np

from core.files import scenario_file
from core.geometry import storyboard
from core.model.scenario import Scenario

R_SAFE = 0.36  # Table 1
PICTURE_TOLERANCE = 0.25 * R_SAFE
"""m: issue 22's default: every robot of a picture within this of its place."""
TRACKING_TOLERANCE = 0.1 * R_SAFE
"""m: issue 22's (8): every robot within this of its desired position over the final settle window."""


def unit(deg: float) -> list[float]:
    return [math.cos(math.radians(deg)), math.sin(math.radians(deg))]


def lettered(name, first, second, start, goal, *, travel, due, interpolation="smooth", morph=20.0) -> dict:
    waypoints = (
        [{"t": 0.0, "at": list(goal)}]
        if interpolation == "step"
        else [{"t": 0.0, "at": list(start)}, {"t": travel, "at": list(goal)}]
    )
    return {
        "name": name,
        "shapes": [
            {"time": 0.0, "morph": 0.0, "text": {"text": first, "spacing": 0.6, "count": 40}},
            {"time": due, "morph": morph, "text": {"text": second, "spacing": 0.6, "count": 40}},
        ],
        "graph": "delaunay",
        "start": list(start),
        "path": {"interpolation": interpolation, "waypoints": waypoints},
    }


def letters(angle: float, *, leg: float = 25.0, travel: float = 60.0, due: float = 90.0, morph: float = 20.0,
            interpolation: str = "smooth") -> Scenario:  # fmt: skip
    """Red (M, then S) along +x and green (A, then W) at ``angle`` degrees, both through the origin at the same
    time (``travel`` s for 2 ``leg`` m); their second letters are due at ``due`` s."""
    groups = []
    for name, first, second, heading in (("red", "M", "S", 0.0), ("green", "A", "W", angle)):
        u = np.array(unit(heading))
        groups.append(lettered(name, first, second, (-leg * u).tolist(), (leg * u).tolist(), travel=travel, due=due,
                               interpolation=interpolation, morph=morph))  # fmt: skip
    return scenario_file.scenario_from_data(
        {
            "format": "massgame.scenario/2",
            "name": f"letters at {angle:g} degrees",
            "duration": due + 30.0,
            "settle_time": 20.0,
            "groups": groups,
        }  # fmt: skip
    )


def three_through_one_point(*, leg: float = 25.0, travel: float = 60.0, due: float = 150.0) -> Scenario:
    """Red, green and blue (M, A, S, then circles) 120 degrees apart, all through the origin at t = travel / 2."""
    groups = []
    for name, letter, heading in (("red", "M", 0.0), ("green", "A", 120.0), ("blue", "S", 240.0)):
        u = np.array(unit(heading))
        g = lettered(name, letter, "O", (-leg * u).tolist(), (leg * u).tolist(), travel=travel, due=due)
        g["shapes"][1] = {"time": due, "morph": 20.0, "template": {"kind": "circle", "spacing": 0.6}}
        groups.append(g)
    return scenario_file.scenario_from_data(
        {
            "format": "massgame.scenario/2",
            "name": "three through one point",
            "duration": due + 30.0,
            "settle_time": 20.0,
            "groups": groups,
        }  # fmt: skip
    )


def pictures_on_time(scenario: Scenario, run) -> list[tuple[str, int, bool, float]]:
    """(group, key, transit, worst distance m) of every key after the first: the largest distance of a robot
    from its place zbar^d(t) + P_k[j], over t_k and every state of its hold (to the next morph's start)."""
    found = []
    starts = run.swarm.group_start
    for gi, g in enumerate(scenario.groups):
        places = storyboard.composed_offsets(g)
        rows = slice(int(starts[gi]), int(starts[gi + 1]))
        for k in range(1, len(g.keys)):
            end = g.keys[k + 1].start if k + 1 < len(g.keys) else float(run.t[-1])
            states = np.flatnonzero((run.t >= g.keys[k].time - 1e-9) & (run.t <= end + 1e-9))
            assert states.size, f"{g.name} key {k}: no state in its hold"
            worst = max(
                float(np.hypot(*(run.z[s, rows] - (g.path.evaluate(float(run.t[s]))[0] + places[k])).T).max())
                for s in states
            )
            found.append((g.name, k, g.keys[k].transit, worst))
    return found


def settled(scenario: Scenario, run) -> float:
    """m: the worst robot's distance from its desired position over the final settle window (issue 22's (8))."""
    window = run.t >= run.t[-1] - scenario.settle_time - 1e-9
    return float(np.hypot(*(run.z[window] - run.z_d[window]).reshape(-1, 2).T).max())
