"""The gain schedule's warnings (core/checks/schedule.py): when a ``gain_schedule`` block meets crossings
that break A3 and an R_sense too short for the fall back to Table 1's gains, on the presets whose runs
with the block show both: mass-game as drawn (its letters walking through each other, before the pass-through
planner gives them lanes: scenarios/make_mass_game.py) and stadium-showcase."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

import core
from core.checks import schedule
from core.model.params import GainSchedule
from core.model.scenario import Scenario
from scenarios import make_mass_game

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
BLOCK = {"arrival_c3z": 0.05, "arrival_c3v": 0.6, "blend_s": 10.0}


def plain(preset: str) -> Scenario:
    return core.load_scenario(PRESETS / f"{preset}.json")


def with_block(preset: str, **block) -> Scenario:
    return dataclasses.replace(plain(preset), gain_schedule=GainSchedule(**{**BLOCK, **block}))


def test_a_crossing_while_the_paths_move_is_warned_with_the_block_only():
    drawn = make_mass_game.drawn()
    flags = schedule.schedule_flags(dataclasses.replace(drawn, gain_schedule=GainSchedule(**BLOCK)))
    assert [f.check for f in flags] == ["schedule", "schedule"] and all(f.severity == "warning" for f in flags)
    assert all("A3 with the gain schedule" in f.detail for f in flags), flags
    assert "red and green interact from t = 40" in flags[0].detail and "blue and orange" in flags[1].detail
    assert flags[0].robots == ("red/25", "green/24") and flags[0].t_start == pytest.approx(40.7, abs=0.2)
    assert flags[0].value > schedule.AT_REST  # the paths' speed while they interact, m/s
    assert schedule.schedule_flags(drawn) == []
    # The preset itself crosses in lanes, out of each other's R_sense: nothing to warn with the block.
    assert schedule.schedule_flags(with_block("mass-game")) == []


def test_an_r_sense_too_short_for_the_fall_is_warned_with_what_would_do():
    (flag,) = schedule.schedule_flags(with_block("stadium-showcase"))
    assert "R_sense = 1.5 m is short for the gain schedule" in flag.detail, flag.detail
    closing = flag.value
    assert f"close at up to {closing:.3g} m/s" in flag.detail
    assert (1.5 - 0.36) / closing < 1.0  # the cover time the warning is about is below the 1 s fall
    # A fall short enough for that closing speed (blend_s / 10 under the cover time) is not warned.
    assert schedule.schedule_flags(with_block("stadium-showcase", blend_s=0.9 * 10 * (1.5 - 0.36) / closing)) == []


@pytest.mark.parametrize("preset", ["experiment", "simulation1"])
def test_the_papers_programs_with_the_block_give_no_schedule_warning(preset):
    assert schedule.schedule_flags(with_block(preset)) == []


def test_not_for_the_orca_baseline_nor_over_the_group_limit():
    scheduled = with_block("mass-game")
    assert schedule.schedule_flags(dataclasses.replace(scheduled, controller="orca")) == []
    (flag,) = schedule.schedule_flags(scheduled, max_groups=3)
    assert "not checked: 4 groups, over the limit of 3" in flag.detail and flag.severity == "warning"
