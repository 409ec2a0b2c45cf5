"""What ``massgame check`` says of a scenario's ``gain_schedule`` block before any run.

The schedule (``core.control.schedule``) is argued safe (``docs/theory.md``, "Beyond the paper") under two
conditions that a program can break; each gives a warning here, from the motion predicted without
interaction (``core.geometry.crossings.predict``) under the arrival gains, which robots far from every other
group follow (an upper bound of their speed: the blend starts at Table 1's gains and rises over ``blend_s``).

1. **A3**: while robots of two groups interact, their targets must be at rest. With the arrival gains the
   robots track their paths closely, so a crossing while a path (or a morph) moves happens at the path's
   speed: outside Theorem 1 and the schedule's argument (``mass-game`` with the block stops at a barrier).
2. **R_sense long enough**: a robot falls back to Table 1's gains over ``DROP_FRACTION * blend_s`` once it
   senses another group within R_sense. Two groups closing at speed w cover R_sense - R_safe in
   (R_sense - R_safe) / w; when that is shorter than the fall, they come within R_safe on the arrival gains
   (``stadium-showcase`` with the block: R_sense = 1.5 m, a fall of 1 s, a barrier stop).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from core.checks.flag import Flag
from core.control.schedule import DROP_FRACTION
from core.geometry import crossings
from core.model.scenario import Scenario

CHECK = "schedule"
"""The flags' ``check``."""
AT_REST = 1e-6
"""m/s: a desired path (or morph) slower than this is at rest for A3."""
MAX_GROUPS = 100
"""groups: above this many the schedule is not checked (a warning says so): every pair of groups that
meets is compared in Python (the crossing forecast's limit when this was written)."""


def arrival_scenario(scenario: Scenario) -> Scenario:
    """The scenario with Table 1's tracking gains replaced by the schedule's arrival gains."""
    s = scenario.gain_schedule
    params = dataclasses.replace(scenario.params, c3z=s.arrival_c3z, c3v=s.arrival_c3v)
    return dataclasses.replace(scenario, params=params, gain_schedule=None)


def schedule_flags(scenario: Scenario, *, max_groups: int = MAX_GROUPS) -> list[Flag]:
    """Warnings when the ``gain_schedule`` block meets a crossing that breaks A3, or an R_sense too short
    for its fall back to Table 1's gains (module docstring). None without the block, for the ORCA baseline
    (no tracking gains) or for one group; one warning saying so when the prediction is too large.

    Args:
        scenario: the program.
        max_groups: above this many groups the pairs are not compared (a warning says so).
    """
    schedule = scenario.gain_schedule
    if schedule is None or scenario.controller != "crossing" or len(scenario.groups) < 2:
        return []
    if len(scenario.groups) > max_groups:
        return [Flag(CHECK, 0.0, 0.0, (), f"the gain schedule was not checked: {len(scenario.groups)} groups, over "
                     f"the limit of {max_groups}", severity="warning")]  # fmt: skip
    arrival = arrival_scenario(scenario)
    try:
        prediction = crossings.predict(arrival)
    except ValueError as err:
        return [Flag(CHECK, 0.0, 0.0, (), f"the gain schedule was not checked: {err}", severity="warning")]
    p = scenario.params
    fall = DROP_FRACTION * schedule.blend_s
    margin = p.sense_radius - p.safe_radius
    speeds = [np.linalg.norm(crossings.desired_series(g.path, prediction.t)[1], axis=1) for g in scenario.groups]
    morphs = prediction.formation.morphs
    flags: list[Flag] = []
    worst_closing: tuple[float, crossings.Meeting] | None = None
    for meeting in crossings.meetings(arrival, prediction):
        c = meeting.contact
        a, b = meeting.groups
        names = scenario.groups[a].name, scenario.groups[b].name
        ids = tuple(prediction.swarm.robot_ids(list(c.pair)))  # a meeting has its closest pair
        # Closing speed from first sensing to the closest approach (the groups' references, m/s).
        k0, k1 = np.searchsorted(prediction.t, [c.t_sense - 1e-9, c.t_closest + 1e-9])
        rel = prediction.velocity[a, k0 : max(k1, k0 + 1)] - prediction.velocity[b, k0 : max(k1, k0 + 1)]
        closing = float(np.linalg.norm(rel, axis=1).max()) if len(rel) else 0.0
        if closing * fall > margin and (worst_closing is None or closing > worst_closing[0]):
            worst_closing = (closing, meeting)
        if not c.interacts:
            continue
        i0, i1 = np.searchsorted(prediction.t, [c.t_interact - 1e-9, c.t_last_interact + 1e-9])
        path_speed = max(float(speeds[g][i0 : max(i1, i0 + 1)].max()) for g in (a, b))
        morphing = [m for m in morphs if m.group in (a, b) and m.t_start < c.t_last_interact and m.t_end > c.t_interact]
        if path_speed <= AT_REST and not morphing:
            continue
        what = f"their desired paths move at up to {path_speed:.3g} m/s" if path_speed > AT_REST else \
            f"{scenario.groups[morphing[0].group].name}'s formation morphs"  # fmt: skip
        flags.append(Flag(
            CHECK, float(c.t_interact), float(c.t_last_interact), ids,
            f"A3 with the gain schedule: {names[0]} and {names[1]} interact from t = {c.t_interact:.1f} s while "
            f"{what}; the arrival gains make the robots track their paths closely, so they meet at the paths' "
            "speed, outside Theorem 1 and the schedule's argument: keep the targets at rest while groups "
            "interact, or remove the gain_schedule block",
            path_speed, severity="warning",
        ))  # fmt: skip
    if worst_closing is not None:
        closing, meeting = worst_closing
        a, b = meeting.groups
        c = meeting.contact
        flags.append(Flag(
            CHECK, float(c.t_sense), float(c.t_closest), tuple(prediction.swarm.robot_ids(list(c.pair))),
            f"R_sense = {p.sense_radius:g} m is short for the gain schedule: {scenario.groups[a].name} and "
            f"{scenario.groups[b].name} close at up to {closing:.3g} m/s on the arrival gains (from t = "
            f"{c.t_sense:.1f} s) and cover the {margin:.3g} m from R_sense to R_safe in {margin / closing:.2g} s, "
            f"less than the {fall:.2g} s the robots take to fall back to Table 1's gains (blend_s / "
            f"{1 / DROP_FRACTION:g}): a blend_s under {margin / closing / DROP_FRACTION:.2g} s, a longer R_sense "
            f"(over {p.safe_radius + closing * fall:.3g} m) or weaker arrival gains",
            closing, severity="warning",
        ))  # fmt: skip
    return flags
