"""The crossing forecast: pictures that meet without lanes are warned before any run, planned lanes are not."""

from __future__ import annotations

import re

from core.checks import forecast
from core.sim.stepper import simulate
from core.studies import passthrough
from tests.core.studies import crossing_programs as programs
from tests.helpers import group, scenario


def test_letters_that_meet_are_warned_and_the_run_breaks():
    sc = programs.letters(120.0)
    (flag,) = forecast.crossing_flags(sc)
    assert flag.check == "crossing" and flag.severity == "warning"
    assert flag.detail.startswith("red's M meets green's A around t = ")
    assert "without lanes: (6) is expected to break" in flag.detail
    assert flag.value < programs.R_SAFE and len(flag.robots) == 2
    run = simulate(sc, record=False)
    assert run.stop is not None and run.stop.condition == "formation"
    assert abs(flag.t_start - run.stop.t) < 5.0  # "around t": where the pictures meet


def test_the_forecast_writes_its_estimate_as_every_time_is_written():
    """ "around t = 28 s" was the one time of the page without its tenth: the estimate is "around t = 28.0 s"
    (the moment the pictures come within R_safe, to 0.1 s), as flags and the command line write a time."""
    (flag,) = forecast.crossing_flags(programs.letters(120.0))
    said = re.search(r"around (t = \S+ s) without lanes", flag.detail)
    assert said and re.fullmatch(r"t = \d+\.\d s", said.group(1)), flag.detail


def test_a_planned_pass_through_is_not_warned():
    plan = passthrough.plan(programs.letters(120.0))
    assert plan.crossings
    assert forecast.crossing_flags(plan.scenario) == []


def test_groups_that_pass_apart_are_not_warned():
    square = [[-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5], [0.5, 0.5]]
    sc = scenario(
        # Head-on on parallel lines 3 m apart: within R_sense of each other, never inside R_safe.
        [group("red", square, [-10, 0], [10, 0], graph="ring"), group("blue", square, [10, 3], [-10, 3], graph="ring")],
        duration=60.0,
    )
    assert forecast.crossing_flags(sc) == []


def test_a_program_of_many_groups_is_not_forecast_and_says_so():
    """The forecast compares every pair of groups: over MAX_FORECAST_GROUPS it is not made (a warning),
    so ``massgame check`` of 2,000 small groups ends (it ran for minutes before)."""
    from core.checks import forecast as fc
    from core.files import scenario_file

    n = fc.MAX_FORECAST_GROUPS + 1
    groups = [{"name": f"g{k}", "formation": [[0.0, 0.0], [0.3, 0.0]], "graph": "path", "start": [3.0 * k, 0.0],
               "path": {"waypoints": [{"t": 0, "at": [3.0 * k, 0.0]}]}} for k in range(n)]  # fmt: skip
    scenario = scenario_file.scenario_from_data({"format": "massgame.scenario/1", "name": "many", "duration": 10.0,
                                                 "groups": groups})  # fmt: skip
    (flag,) = fc.crossing_flags(scenario)
    assert flag.severity == "warning" and f"{n} groups, over the limit of {fc.MAX_FORECAST_GROUPS}" in flag.detail
