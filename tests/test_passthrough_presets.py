"""The pass-through presets: what scenarios/make_pass_through.py (and scenarios/make_mass_game.py, for
mass-game) says they are, checked against the planner and a
fresh run. The files are the planner's output for the drawn programs (planned again here from scratch); the
drawn programs are forecast to break and the planned ones are not; every drawn key is in the file verbatim;
a 10 Hz run keeps every robot of one group more than R_safe from the other groups' robots and every picture
at its absolute place zbar^d(t) + P_k[j] from t_k through its hold, measured from positions alone
(``tests.core.studies.crossing_programs.pictures_on_time``, independent of the core's picture check)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.checks import forecast
from core.files import scenario_file
from core.sim.stepper import simulate
from scenarios import make_mass_game
from scenarios import make_pass_through as presets
from tests.core.studies import crossing_programs as programs
from tests.core.studies.test_passthrough import closest_across_groups

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
NAMES = sorted([*presets.DRAWN, "mass-game"])


def drawn(name: str):
    return make_mass_game.drawn() if name == "mass-game" else presets.drawn(name)


def planned(name: str):
    return make_mass_game.planned() if name == "mass-game" else presets.planned(name)


@pytest.mark.parametrize("name", NAMES)
def test_the_preset_is_the_planners_output_for_the_drawn_program(name):
    plan = planned(name)
    assert plan.crossings and not plan.shortfalls and not plan.problems and not plan.remaining, plan.report()
    assert scenario_file.dumps(plan.scenario) == (SCENARIOS / f"{name}.json").read_text()


@pytest.mark.parametrize("name", NAMES)
def test_drawn_it_is_forecast_to_break_planned_it_is_not(name):
    drawn_program = drawn(name)
    warned = forecast.crossing_flags(drawn_program)
    assert warned and all("(6) is expected to break" in f.detail for f in warned), f"{name}: {warned}"
    assert not forecast.crossing_flags(scenario_file.load_scenario(SCENARIOS / f"{name}.json"))


@pytest.mark.parametrize("name", NAMES)
def test_every_drawn_key_is_in_the_preset_verbatim(name):
    drawn_doc = json.loads(scenario_file.dumps(drawn(name)))
    planned_doc = json.loads((SCENARIOS / f"{name}.json").read_text())
    assert [g["name"] for g in planned_doc["groups"]] == [g["name"] for g in drawn_doc["groups"]]
    for old, new in zip(drawn_doc["groups"], planned_doc["groups"], strict=True):
        kept = [k for k in new["shapes"] if not k.get("transit")]
        assert len(kept) == len(old["shapes"])
        for a, b in zip(old["shapes"], kept, strict=True):
            assert {k: v for k, v in a.items() if k != "morph"} == {k: v for k, v in b.items() if k != "morph"}
            assert b["morph"] <= a["morph"]  # a morph may start later (out of the lanes), never earlier
    assert any(k.get("transit") for g in planned_doc["groups"] for k in g["shapes"])


@pytest.mark.parametrize("name", NAMES)
def test_a_run_crosses_in_lanes_and_every_picture_stands_at_its_place(name):
    program = scenario_file.load_scenario(SCENARIOS / f"{name}.json")
    run = simulate(program)
    try:
        assert run.stop is None
        assert closest_across_groups(run) > programs.R_SAFE
        cross = run.swarm.group_of
        nv = run.nv_pairs.reshape(-1, 2)
        assert not np.any(cross[nv[:, 0]] != cross[nv[:, 1]]), "a robot met another group's velocity cone"
        places = programs.pictures_on_time(program, run)
        assert places
        for group, key, transit, worst in places:
            assert worst <= programs.PICTURE_TOLERANCE, f"{group}'s key {key} (transit {transit}) {worst:.3f} m off"
        assert programs.settled(program, run) <= programs.TRACKING_TOLERANCE
    finally:
        run.close()


def test_repair_of_the_drawn_mass_game_writes_the_preset(tmp_path):
    """`massgame repair` on mass-game as drawn (G A M E walking through each other) finds the pass-through first and
    writes the preset's groups: its lever is the planner the preset was made with."""
    from tests.app.test_cli import massgame

    drawn_file, fixed = tmp_path / "drawn.json", tmp_path / "fixed.json"
    drawn_file.write_text(scenario_file.dumps(drawn("mass-game")))
    options = ("--budget", "240", "--keep", "1", "--workers", "2")
    result = massgame("repair", str(drawn_file), "--out", str(fixed), *options)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1. [cost 0.002] pass-through: 2 crossing(s) in interleaved lanes" in result.stdout, result.stdout
    preset = json.loads((SCENARIOS / "mass-game.json").read_text())
    assert json.loads(fixed.read_text())["groups"] == preset["groups"]
