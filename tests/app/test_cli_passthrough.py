"""`massgame pass-through` as a user runs it: plan the lanes for two letters that would meet, check the planned
program (no crossing forecast), simulate it (it holds, every picture on time, measured from the written
timeline's positions by ``crossing_programs.pictures_on_time``)."""

from __future__ import annotations

import json
import types

from core.files import scenario_file
from core.model.scenario import Swarm
from core.results import record
from tests.app.test_cli import massgame
from tests.core.studies import crossing_programs as programs


def test_plan_check_and_simulate_a_pass_through_from_the_command_line(tmp_path):
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(programs.letters(60.0)))
    planned = tmp_path / "planned.json"

    result = massgame("pass-through", str(drawn), "--out", str(planned))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "red and green pass through each other in lanes" in result.stdout
    assert f"wrote {planned}" in result.stdout

    check = massgame("check", str(planned))
    assert check.returncode == 0 and "crossing" not in check.stdout, check.stdout

    out = tmp_path / "run"
    sim = massgame("simulate", str(planned), "--out", str(out), "--no-csv")
    assert sim.returncode == 0, sim.stdout + sim.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"] is None
    assert summary["conditions"]["mixup"]["holds"] and summary["conditions"]["min_distance"]["holds"]
    program = scenario_file.load_scenario(planned)
    swarm = Swarm.from_scenario(program)
    timeline = record.Record(out, swarm.n_robots).timeline()
    run = types.SimpleNamespace(t=timeline["t"], z=timeline["z"], swarm=swarm)
    places = programs.pictures_on_time(program, run)
    assert places and all(worst <= programs.PICTURE_TOLERANCE for *_, worst in places), places


def test_the_command_says_how_much_time_is_missing_and_writes_nothing(tmp_path):
    drawn = tmp_path / "soon.json"
    drawn.write_text(scenario_file.dumps(programs.letters(90.0, due=34.0, morph=4.0)))
    out = tmp_path / "planned.json"
    result = massgame("pass-through", str(drawn), "--out", str(out), "--json")
    assert result.returncode == 1, result.stdout + result.stderr
    doc = json.loads(result.stdout)
    assert doc["written"] is None and not doc["crossings"] and not out.exists()
    assert {s["group"] for s in doc["shortfalls"]} >= {"red", "green"}
    assert all(s["short_by"] > 0 for s in doc["shortfalls"])


def test_a_pair_that_is_not_in_the_program_is_refused(tmp_path):
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(programs.letters(90.0)))
    for pair, said in (("red,blue", "no group named blue"), ("red", "two different group names")):
        result = massgame("pass-through", str(drawn), "--out", str(tmp_path / "x.json"), "--pair", pair)
        assert result.returncode == 2 and said in result.stderr, result.stderr
        assert not (tmp_path / "x.json").exists()


def test_the_planner_options_on_the_command_line_shape_the_plan(tmp_path):
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(programs.letters(60.0)))
    out = tmp_path / "planned.json"
    result = massgame("pass-through", str(drawn), "--out", str(out), "--all", "--json", "--lane-spacing", "1.2",
                      "--along-spacing", "0.7", "--min-morph", "8", "--margin", "2")  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    doc = json.loads(result.stdout)
    (crossing,) = doc["crossings"]
    assert crossing["lane_spacing"] >= 1.2 and crossing["along_spacing"] == 0.7
    assert crossing["clearance"] >= 1.1 * programs.R_SAFE
    assert doc["inserted"] and all(k["morph"] >= 8.0 for k in doc["inserted"])
    default = json.loads(massgame("pass-through", str(drawn), "--out", str(tmp_path / "d.json"), "--json").stdout)
    assert default["crossings"][0]["lane_spacing"] < 1.2 and default["crossings"][0]["along_spacing"] != 0.7
    assert min(k["morph"] for k in default["inserted"]) < 8.0


def test_a_planner_option_out_of_range_is_an_error_naming_it(tmp_path):
    drawn = tmp_path / "letters.json"
    drawn.write_text(scenario_file.dumps(programs.letters(60.0)))
    out = tmp_path / "planned.json"
    for args, said in (
        (["--lane-spacing", "0.6"], "--lane-spacing 0.6: lanes must be more than 2 R_safe = 0.72 m"),
        (["--lane-spacing", "-1"], "argument --lane-spacing: must be more than 0 m"),
        (["--along-spacing", "0"], "argument --along-spacing: must be more than 0 m"),
        (["--min-clearance", "0.9"], "argument --min-clearance: must be more than 1 x R_safe"),
        (["--morph-speed", "nan"], "argument --morph-speed: expected a finite number"),
        (["--min-morph", "1e6"], "argument --min-morph: must be at most 600 s"),
        (["--margin", "-1"], "argument --margin: must be at least 0 s"),
        (["--margin", "soon"], "argument --margin: expected a number"),
        (["--pair", "red,green", "--all"], "argument --all: not allowed with argument --pair"),
    ):
        result = massgame("pass-through", str(drawn), "--out", str(out), *args)
        assert result.returncode == 2 and said in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr and not out.exists()


def test_a_morph_too_short_says_which_morph_speed_would_plan_it(tmp_path):
    from tests.core.studies.test_repair_passthrough import disc_meets_wedge

    drawn = tmp_path / "wedge.json"
    drawn.write_text(scenario_file.dumps(disc_meets_wedge()))
    out = tmp_path / "planned.json"
    result = massgame("pass-through", str(drawn), "--out", str(out))
    assert result.returncode == 1 and "short by" in result.stdout and not out.exists(), result.stdout
    said = "with faster morphs every crossing is planned: try --morph-speed "
    assert said in result.stdout, result.stdout
    speed = result.stdout.split(said)[1].split()[0]
    again = massgame("pass-through", str(drawn), "--out", str(out), "--morph-speed", speed)
    assert again.returncode == 0 and out.exists(), again.stdout + again.stderr
