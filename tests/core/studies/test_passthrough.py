"""The pass-through planner: letter pictures that cross each other in interleaved lanes, built from scratch.

Each crossing is first run as drawn (it breaks (6): the letters meet as walls), then planned and run
again: (6), (7) and (8) hold at 10 Hz (ZOH, Table 1 gains), no violation is flagged, no pair of robots of
different groups ever interacts, and every picture stands where and when the program says, measured here
from the positions alone (``crossing_programs.pictures_on_time``).
"""

from __future__ import annotations

import dataclasses
import json
import re

import numpy as np
import pytest
import scipy.spatial

from core.checks.summary import summarize
from core.files import scenario_file
from core.sim.stepper import simulate
from core.studies import passthrough
from tests.core.studies import crossing_programs as programs


def closest_across_groups(run) -> float:
    """m: the smallest distance between robots of different groups over every state of the run."""
    groups = run.swarm.group_of
    best = np.inf
    for z in run.z:
        tree = scipy.spatial.cKDTree(z)
        for i, j in tree.query_pairs(1.0, output_type="ndarray"):
            if groups[i] != groups[j]:
                best = min(best, float(np.hypot(*(z[i] - z[j]))))
    return best


def violations(summary) -> set[str]:
    """Checks flagged as violations, except the old ratio reading of (8) (issue 22 replaces it; (8) is
    measured here by the absolute reading, ``crossing_programs.settled``)."""
    return {f["check"] for f in summary["flags"] if f["severity"] == "violation" and f["check"] != "(8)"}


@pytest.mark.parametrize("angle", [60.0, 90.0, 120.0, 180.0])
def test_letters_cross_in_lanes_and_keep_their_pictures(angle):
    drawn = programs.letters(angle)
    before = simulate(drawn, record=False)
    assert before.stop is not None and before.stop.condition == "formation", "the letters must break as drawn"

    plan = passthrough.plan(drawn)
    assert len(plan.crossings) == 1 and not plan.shortfalls and not plan.problems and not plan.remaining
    program = plan.scenario
    run = simulate(program)
    try:
        summary = summarize(run)
        assert run.stop is None
        assert summary["conditions"]["mixup"]["holds"] and summary["conditions"]["min_distance"]["holds"]
        assert not violations(summary), summary["flags"]
        cross = run.swarm.group_of
        nv = run.nv_pairs.reshape(-1, 2)
        assert not np.any(cross[nv[:, 0]] != cross[nv[:, 1]]), "a robot met the other group's velocity cone"
        assert closest_across_groups(run) > programs.R_SAFE
        assert programs.settled(program, run) <= programs.TRACKING_TOLERANCE
        for name, key, transit, worst in programs.pictures_on_time(program, run):
            assert worst <= programs.PICTURE_TOLERANCE, f"{name}'s key {key} (transit {transit}) {worst:.3f} m off"
    finally:
        run.close()


def shapes_of(document: dict) -> dict[str, list[dict]]:
    return {g["name"]: g["shapes"] for g in document["groups"]}


def test_the_planner_keeps_every_original_key_verbatim():
    drawn = programs.letters(90.0)
    doc = json.loads(scenario_file.dumps(drawn))
    # Keys as a person writes them: explicit points with digits no rounding keeps, a text, a template.
    doc["groups"][0]["shapes"][1] = {
        "time": 90.0, "morph": 20.0,
        "points": [[0.1 + 0.2 + 0.61 * (i % 8), 1e-7 + 0.6 * (i // 8) - 1.3] for i in range(40)],
    }  # fmt: skip
    doc["groups"][1]["shapes"][1] = {"time": 90.0, "morph": 20.0, "template": {"kind": "circle", "spacing": 0.6}}
    original = scenario_file.scenario_from_data(doc)
    text_before = json.loads(scenario_file.dumps(original))

    plan = passthrough.plan(original)
    assert plan.crossings
    after = json.loads(scenario_file.dumps(plan.scenario))
    assert [g["name"] for g in after["groups"]] == [g["name"] for g in text_before["groups"]]
    for name, keys in shapes_of(text_before).items():
        kept = [k for k in shapes_of(after)[name] if not k.get("transit")]
        assert len(kept) == len(keys)
        for old, new in zip(keys, kept, strict=True):
            assert {k: v for k, v in old.items() if k != "morph"} == {k: v for k, v in new.items() if k != "morph"}
    for g_before, g_after in zip(text_before["groups"], after["groups"], strict=True):
        assert g_after["path"] == g_before["path"] and g_after["graph"] == g_before["graph"]
        assert g_after["start"] == g_before["start"]
    # The planned program reads back as written.
    assert scenario_file.dumps(scenario_file.parse_scenario(scenario_file.dumps(plan.scenario))) == (
        scenario_file.dumps(plan.scenario)
    )


def test_the_planner_says_when_the_next_picture_is_due_too_soon():
    # The second letters are due 40 s after the start: the crossing is clear at about t = 32 s, and a morph
    # out of the lanes needs at least min_morph.
    drawn = programs.letters(90.0, due=34.0, morph=4.0)
    plan = passthrough.plan(drawn)
    assert not plan.crossings and not plan.inserted
    assert plan.scenario is drawn
    backs = [s for s in plan.shortfalls if "back into its picture 1" in s.what]
    assert {s.group for s in backs} == {"red", "green"}
    for s in backs:
        assert 0 < s.short_by <= s.needed and s.needed >= passthrough.Options().min_morph
        assert f"short by {s.short_by:.1f} s" in plan.report()
    # Given as much more time as it was short of, the same program plans.
    later = max(s.short_by for s in backs)
    assert passthrough.plan(programs.letters(90.0, due=34.0 + later + 1.0, morph=4.0)).crossings


def test_the_planner_says_when_the_groups_meet_before_the_lanes_can_be_reached():
    # Legs of 9 m: the letters sense each other (R_sense = 10 m) almost from the start.
    drawn = programs.letters(90.0, leg=9.0, travel=30.0)
    plan = passthrough.plan(drawn)
    ins = [s for s in plan.shortfalls if "into lanes" in s.what]
    assert ins and not plan.crossings
    assert all(s.short_by > 0 for s in ins)


NUMBER = r"(-?[0-9]+(?:\.[0-9]+)?)"


def test_a_shortfalls_numbers_add_up_and_say_what_to_change():
    """It read "needs 15.9 s but has 0.0 s: short by 16.9 s" (the time it had was -1 s, shown as 0): the
    numbers a reader sees add up, and groups that start within R_sense of each other are told so."""
    drawn = programs.letters(90.0, leg=9.0, travel=30.0)
    robots = [np.asarray(g.path.evaluate(0.0)[0]) + np.asarray(g.formation) for g in drawn.groups]
    apart = np.linalg.norm(robots[0][:, None, :] - robots[1][None, :, :], axis=-1).min()
    assert apart < drawn.params.sense_radius  # robots of the two start within R_sense of each other
    plan = passthrough.plan(drawn)
    lines = [line for line in plan.report().splitlines() if "into lanes" in line and "needs" in line]
    assert lines, plan.report()
    for line in lines:
        needed, = map(float, re.findall(rf"needs {NUMBER} s", line))
        short, = map(float, re.findall(rf"short by {NUMBER} s", line))
        has = re.findall(rf"but has {NUMBER} s", line)
        if has:
            assert abs(needed - float(has[0]) - short) < 0.051, line
        else:
            assert "has none" in line and "has 0.0 s" not in line, line
            start, end = map(float, re.findall(rf"t = {NUMBER} s \(", line)[:2])
            before, = map(float, re.findall(rf"{NUMBER} s before it can start", line))
            assert abs(start - end - before) < 0.051 and abs(needed + before - short) < 0.051, line
        assert "R_sense = 10 m" in line and "farther apart than 10 m" in line, line
    # A morph back that is short: needed - had = short by, and a later picture is what makes room.
    plan = passthrough.plan(programs.letters(90.0, due=34.0, morph=4.0))
    for line in (line for line in plan.report().splitlines() if "back into its picture 1" in line):
        needed, has, short = (float(re.search(rf"{w} {NUMBER} s", line).group(1))
                              for w in ("needs", "but has", "short by"))  # fmt: skip
        assert abs(needed - has - short) < 0.051 and f"make picture 1 due {short:.1f} s later" in line, line


def test_three_groups_through_one_point_cross_a_pair_at_a_time():
    drawn = programs.three_through_one_point()
    plan = passthrough.plan(drawn)
    assert plan.waits, "one group must wait"
    assert not plan.problems and not plan.shortfalls and not plan.remaining, plan.report()
    program = plan.scenario
    # The waiting group's path is where it was at every key time from the first picture on, and after.
    for g_old, g_new in zip(drawn.groups, program.groups, strict=True):
        for key in g_old.keys[1:]:
            for t in np.arange(key.time, program.duration, 0.5):
                assert np.array_equal(g_old.path.evaluate(t)[0], g_new.path.evaluate(t)[0])
    run = simulate(program)
    try:
        summary = summarize(run)
        assert run.stop is None and not violations(summary), summary["flags"]
        assert closest_across_groups(run) > programs.R_SAFE
        for name, key, _, worst in programs.pictures_on_time(program, run):
            assert worst <= programs.PICTURE_TOLERANCE, f"{name}'s key {key} {worst:.3f} m off"
    finally:
        run.close()


def test_a_group_that_waits_travels_within_its_robots_max_speed_or_does_not_wait():
    """Sequencing's catch-up stays within ``robot.max_speed``: with room it is made (its peak under the limit),
    with a limit below the speed it needs it is not, and the plan says why."""
    from core.studies import sequencing

    drawn = programs.three_through_one_point()
    free = passthrough.plan(drawn)
    moved = [
        (old, new)
        for old, new in zip(drawn.groups, free.scenario.groups, strict=True)
        if not np.array_equal(old.path.points, new.path.points) or not np.array_equal(old.path.times, new.path.times)
    ]
    assert len(free.waits) == len(moved) == 1, free.report()
    ts = drawn.params.control_period
    needed = sequencing.peak_speed(moved[0][1].path, 0.0, drawn.duration, ts)
    drawn_peak = sequencing.peak_speed(moved[0][0].path, 0.0, drawn.duration, ts)
    assert needed > drawn_peak  # it travels faster to catch up

    def limited(speed: float):
        return dataclasses.replace(drawn, robot=dataclasses.replace(drawn.robot, max_speed=speed))

    roomy = passthrough.plan(limited(1.1 * needed))
    assert roomy.waits and not any("max_speed" in p for p in roomy.problems), roomy.report()
    waited = next(g for g in roomy.scenario.groups if g.name == moved[0][0].name)
    assert sequencing.peak_speed(waited.path, 0.0, drawn.duration, ts) <= 1.1 * needed
    tight = passthrough.plan(limited(0.5 * (needed + drawn_peak)))
    assert not tight.waits, tight.report()
    assert any(f"over its robots' max_speed of {0.5 * (needed + drawn_peak):g} m/s" in p for p in tight.problems), (
        tight.report()
    )
