"""The crossing forecast: which pairs of groups will meet without lanes, before any run.

The rule. Predict every group's motion as if no group interacted with another (``core.geometry.crossings``:
each group's robots follow the tracking loop at their slots, exactly what the controller does while no
collision term acts). A pair of groups is warned when, in that motion, a robot of one comes inside R_safe
of a robot of the other: their pictures meet without lanes, and (6) is expected to break. A pair that
never comes inside R_safe is not warned; if also no relative velocity points into a velocity cone, no
collision term ever acts, the run is the prediction, and the crossing cannot break (6).

Measured on generated crossings against full runs: ``bench/lanes.py --study forecast`` prints the
confusion table.
"""

from __future__ import annotations

import numpy as np

from core.checks.static import Flag
from core.geometry import crossings
from core.model.scenario import Scenario


def picture_name(scenario: Scenario, group: int, key: int) -> str:
    """What a person calls a group's picture: a text's letters, a template's kind, else "picture k"."""
    g = scenario.groups[group]
    if not g.keys:
        return "formation"
    k = g.keys[key]
    if k.transit:
        return "lanes"
    spec = k.spec or {}
    if "text" in spec:
        return str(spec["text"].get("text", f"picture {key}"))
    if "template" in spec:
        return str(spec["template"].get("kind", f"picture {key}"))
    return f"picture {key}"


def crossing_flags(scenario: Scenario) -> list[Flag]:
    """One warning per meeting of two groups whose predicted robots come inside R_safe of each other.

    Skipped (no flags) for the ORCA baseline, whose motion this does not predict, and when the prediction
    would be larger than ``core.geometry.crossings.MAX_PREDICTION_SAMPLES`` (a warning says so).
    """
    if scenario.controller != "crossing" or len(scenario.groups) < 2:
        return []
    try:
        prediction = crossings.predict(scenario)
    except ValueError as err:
        return [Flag("crossing", 0.0, 0.0, (), f"the crossing forecast was not made: {err}", severity="warning")]
    p = scenario.params
    flags = []
    for m in crossings.meetings(scenario, prediction):
        c = m.contact
        if not np.isfinite(c.t_inside):
            continue
        a, b = m.groups
        names = scenario.groups[a].name, scenario.groups[b].name
        ka, kb = crossings.key_at(scenario, a, c.t_inside), crossings.key_at(scenario, b, c.t_inside)
        ids = tuple(prediction.swarm.robot_ids(list(c.pair)))
        flags.append(
            Flag(
                "crossing",
                float(c.t_inside),
                float(c.t_last_interact),
                ids,
                f"{names[0]}'s {picture_name(scenario, a, ka)} meets {names[1]}'s {picture_name(scenario, b, kb)} "
                f"around t = {c.t_inside:.0f} s without lanes: (6) is expected to break (moving as if alone, "
                f"{' and '.join(ids)} come {c.closest:.3g} m apart at t = {c.t_closest:.1f} s, inside R_safe = "
                f"{p.safe_radius:g} m); a pass-through (`massgame repair`, the Repair tab) puts them in lanes",
                float(c.closest),
                severity="warning",
            )
        )
    return flags
