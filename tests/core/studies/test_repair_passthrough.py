"""massgame repair's pass-through lever: letters that meet are repaired by lanes, tried first, with every original
key kept, and the fix is confirmed by a fresh run (pictures at their places on time, measured independently)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from core.files import scenario_file
from core.sim.stepper import simulate
from core.studies import repair
from tests.app.test_cli import massgame
from tests.core.studies import crossing_programs as programs


def letters(angle: float):
    # The old reading of (8) (1 % of the peak since z^d last changed) needs the run to go on ~170 s after the
    # last picture; repair judges (8) as the summary does.
    drawn = programs.letters(angle)
    return dataclasses.replace(drawn, duration=90.0 + 170.0)


def test_the_pass_through_is_tried_first_and_keeps_every_key():
    drawn = letters(60.0)
    singles = repair.single_candidates(drawn, ["red", "green"], 20.0)
    assert singles[0].levers == ("pass-through",)
    fixed = singles[0].apply(drawn)
    before = json.loads(scenario_file.dumps(drawn))
    after = json.loads(scenario_file.dumps(fixed))
    for old, new in zip(before["groups"], after["groups"], strict=True):
        kept = [k for k in new["shapes"] if not k.get("transit")]
        assert [k["time"] for k in kept] == [k["time"] for k in old["shapes"]]
        assert [{x: v for x, v in k.items() if x not in ("time", "morph")} for k in kept] == [
            {x: v for x, v in k.items() if x not in ("time", "morph")} for k in old["shapes"]
        ]
        assert new["path"] == old["path"]


def test_repair_writes_a_pass_through_that_a_fresh_simulate_confirms(tmp_path):
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(letters(60.0)))
    fixed = tmp_path / "fixed.json"
    result = massgame("repair", str(drawn), "--out", str(fixed), "--budget", "240", "--keep", "1", "--workers", "2")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "pass-through: 1 crossing(s) in interleaved lanes" in result.stdout
    out = tmp_path / "run"
    sim = massgame("simulate", str(fixed), "--out", str(out), "--no-csv")
    assert sim.returncode == 0, sim.stdout + sim.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"] is None
    assert not [f for f in summary["flags"] if f["severity"] == "violation"], summary["flags"]
    program = scenario_file.load_scenario(fixed)
    run = simulate(program)
    try:
        for name, key, transit, worst in programs.pictures_on_time(program, run):
            assert worst <= programs.PICTURE_TOLERANCE, f"{name}'s key {key} (transit {transit}) {worst:.3f} m off"
    finally:
        run.close()


def _promised(scenario, g: int) -> list[float]:
    """Every control period of group g's pictures: each key time through its hold (key 1 on), s."""
    group, ts = scenario.groups[g], scenario.params.control_period
    times: list[float] = []
    for k in range(1, len(group.keys)):
        end = group.keys[k + 1].start if k + 1 < len(group.keys) else scenario.duration
        times += np.arange(group.keys[k].time, end + 0.5 * ts, ts).tolist()
    return times


@pytest.mark.parametrize("interpolation", ["smooth", "step"])
def test_no_lever_moves_an_original_key_on_a_storyboard(interpolation):
    drawn = dataclasses.replace(programs.letters(60.0, interpolation=interpolation), duration=150.0)
    refused: list[str] = []
    singles = repair.single_candidates(
        drawn, ["red", "green"], 20.0, levers=("stagger", "staged", "rate"), refused=refused
    )
    waits = [c for c in singles if set(c.levers) & {"stagger", "staged"}]
    assert waits, "no stagger or staging hold proposed"
    before = json.loads(scenario_file.dumps(drawn))
    pairs = [p for p in repair.pair_candidates(drawn, singles, float("inf")) if "rate" not in p.levers]
    for candidate in waits + pairs[:20]:
        changed = candidate.apply(drawn)
        assert changed.duration == drawn.duration, candidate.describe()
        after = json.loads(scenario_file.dumps(changed))
        for g, (old, new) in enumerate(zip(before["groups"], after["groups"], strict=True)):
            assert new["shapes"] == old["shapes"], candidate.describe()  # time, morph and points, verbatim
            for t in _promised(drawn, g):
                np.testing.assert_allclose(
                    changed.groups[g].path.evaluate(t)[0], drawn.groups[g].path.evaluate(t)[0], atol=1e-9,
                    err_msg=f"{candidate.describe()}: {old['name']} at t = {t:g} s",
                )  # fmt: skip
    # A wait as long as the time to the next picture cannot be caught up: not proposed, and the report says why.
    assert any("a wait of 90 s at t = 0.0 s not tried: its next picture is due at t = 90.0 s" in line
               for line in refused), refused


def disc_meets_wedge() -> object:
    """A disc and a long wedge of 40 robots head-on (their paths 0.4 m apart across), on timed paths: the wedge is
    far from any lane block, so at the default morph speed its morph into lanes does not fit before they meet."""
    groups = []
    for name, first, heading, across in (("disc", "disc", 0.0, 0.4), ("wedge", "wedge", 180.0, 0.0)):
        u = np.array(programs.unit(heading))
        side = across * np.array([-u[1], u[0]])
        start, goal = (-22.0 * u + side).tolist(), (22.0 * u + side).tolist()
        groups.append({
            "name": name, "graph": "delaunay", "start": start,
            "shapes": [{"time": 0.0, "morph": 0.0, "template": {"kind": first, "spacing": 0.6, "count": 40}},
                       {"time": 100.0, "morph": 20.0, "template": {"kind": "circle", "spacing": 0.6}}],
            "path": {"interpolation": "timed", "waypoints": [{"t": 0.0, "at": start}, {"t": 55.0, "at": goal}]},
        })  # fmt: skip
    doc = {"format": "massgame.scenario/2", "name": "disc meets wedge", "duration": 270.0, "settle_time": 20.0}
    return scenario_file.scenario_from_data({**doc, "groups": groups})


def test_the_pass_through_lever_tries_faster_morphs_when_the_default_ones_are_short():
    from core.studies import passthrough

    drawn = disc_meets_wedge()
    default = passthrough.plan(drawn)
    assert default.shortfalls and not default.crossings, default.report()  # the default plan is short
    singles = repair.single_candidates(drawn, ["disc", "wedge"], 27.0)
    assert singles[0].levers == ("pass-through",), [c.describe() for c in singles[:3]]
    (change,) = singles[0].changes
    assert change.fraction in passthrough.FASTER_MORPHS and "as fast as the default" in change.describe()
    fixed = singles[0].apply(drawn)
    before, after = json.loads(scenario_file.dumps(drawn)), json.loads(scenario_file.dumps(fixed))
    for old, new in zip(before["groups"], after["groups"], strict=True):
        assert [k for k in new["shapes"] if not k.get("transit")] == old["shapes"]
        assert any(k.get("transit") for k in new["shapes"]) and new["path"] == old["path"]
    run = simulate(fixed)
    try:
        assert run.stop is None
        for name, key, transit, worst in programs.pictures_on_time(fixed, run):
            assert worst <= programs.PICTURE_TOLERANCE, f"{name}'s key {key} (transit {transit}) {worst:.3f} m off"
    finally:
        run.close()
