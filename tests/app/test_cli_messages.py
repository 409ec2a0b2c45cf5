"""What the command line says when a person gets something wrong, and what its exit codes tell a script
(issue 24 item 6): a missing run folder, a misspelt preset or file, an unknown option, ``--strict``, and the
disk estimate against what a run writes. Run as a user runs it (a real subprocess, real files)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from app.cli.common import EXIT_STRICT
from scenarios import make_mass_game
from tests.app.test_cli import crossing_doc, massgame, write


def no_traceback(result: subprocess.CompletedProcess[str]) -> None:
    assert "Traceback" not in result.stderr, result.stderr


@pytest.mark.parametrize("command", ["report", "export"])
def test_a_run_folder_that_is_not_there_is_said_so(tmp_path, command):
    extra = ["--format", "show"] if command == "export" else []
    result = massgame(command, str(tmp_path / "nonexist"), *extra)
    no_traceback(result)
    assert result.returncode == 2
    assert f"{tmp_path / 'nonexist'}: no such folder" in result.stderr, result.stderr
    a_file = write(tmp_path, "{}", "plain.json")
    result = massgame(command, str(a_file), *extra)
    assert result.returncode == 2 and f"{a_file}: not a folder" in result.stderr, result.stderr


SCENARIO_COMMANDS = {
    "check": [],
    "simulate": ["--out", "OUT"],
    "compare": ["--out", "OUT"],
    "sweep": ["--vary", "c1z=1,2", "--out", "OUT"],
    "robustness": ["--runs", "2", "--out", "OUT"],
    "repair": ["--out", "OUT.json"],
    "pass-through": ["--out", "OUT.json"],
    "migrate": ["--out", "OUT.json"],
    "serve": ["--port", "0"],
}


@pytest.mark.parametrize("command", SCENARIO_COMMANDS)
def test_a_misspelt_preset_names_the_close_one_for_every_command_taking_a_scenario(tmp_path, command):
    extra = [str(tmp_path / a) if a.startswith("OUT") else a for a in SCENARIO_COMMANDS[command]]
    result = massgame(command, "simulaton1", *extra)
    no_traceback(result)
    assert result.returncode == 2, (result.returncode, result.stderr)
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "did you mean simulation1" in errors[0], result.stderr
    assert not any(p.name.startswith("OUT") for p in tmp_path.iterdir())


def test_a_misspelt_file_names_the_close_file_beside_it_and_a_far_name_lists_the_presets(tmp_path):
    write(tmp_path, crossing_doc(), "crossing.json")
    result = massgame("check", str(tmp_path / "crosing.json"))
    assert result.returncode == 2 and f"did you mean {tmp_path / 'crossing.json'}?" in result.stderr, result.stderr
    far = massgame("check", str(tmp_path / "zzzzzzzz"))
    assert far.returncode == 2 and "presets: experiment, fig2-crossing" in far.stderr, far.stderr
    no_traceback(far)


@pytest.mark.parametrize(
    ("line", "said"),
    [
        ("simulate S --ouput x", "unrecognized option --ouput (did you mean --out?)"),
        ("simulate S --ou x", "unrecognized option --ou (did you mean --out?)"),  # no abbreviations
        ("simulate S --out OUT --duratoin 3", "unrecognized option --duratoin (did you mean --duration?)"),
        ("sweep S --vary c1z=1,2 --out OUT --worker 2", "unrecognized option --worker (did you mean --workers?)"),
        ("check S --strikt", "unrecognized option --strikt (did you mean --strict?)"),
        ("simulat S --out OUT", "unknown command 'simulat'; did you mean simulate?"),
    ],
)
def test_an_unknown_option_is_named_with_the_close_one_before_a_missing_one(tmp_path, line, said):
    places = {"S": str(write(tmp_path, crossing_doc())), "OUT": str(tmp_path / "out")}
    result = massgame(*[places.get(word, word) for word in line.split()])
    no_traceback(result)
    assert result.returncode == 2
    errors = [x for x in result.stderr.splitlines() if "error:" in x]
    assert len(errors) == 1 and said in errors[0], result.stderr
    assert "usage: massgame" in result.stderr and not (tmp_path / "out").exists()


def test_strict_gives_its_own_exit_code_when_a_condition_fails_and_zero_when_all_hold(tmp_path):
    short = write(tmp_path, crossing_doc(duration=5.0), "short.json")  # too short to settle: (8) fails
    plain = massgame("simulate", str(short), "--out", str(tmp_path / "a"), "--no-csv")
    assert plain.returncode == 0 and "VIOLATED" in plain.stdout, plain.stdout
    strict = massgame("simulate", str(short), "--out", str(tmp_path / "b"), "--no-csv", "--strict")
    no_traceback(strict)
    assert strict.returncode == EXIT_STRICT == 4
    assert "--strict" in strict.stderr and "(8) violated" in strict.stderr, strict.stderr
    assert (tmp_path / "b" / "summary.json").exists()  # the run is written all the same
    held = massgame("simulate", "experiment", "--out", str(tmp_path / "c"), "--no-csv", "--strict")  # all hold
    assert held.returncode == 0 and "VIOLATED" not in held.stdout, (held.stdout, held.stderr)


def test_check_strict_fails_on_warnings_too(tmp_path):
    plain, strict = massgame("check", "mass-game"), massgame("check", "mass-game", "--strict")
    assert plain.returncode == 0 and "WARNING" in plain.stdout
    assert strict.returncode == EXIT_STRICT and "warnings: graph" in strict.stderr, strict.stderr
    assert massgame("check", "simulation1", "--strict").returncode == 0


def test_check_warns_of_a_gain_schedule_block_whose_crossings_break_a3(tmp_path):
    doc = make_mass_game.drawn_doc()  # its letters walk through each other (the preset crosses in lanes)
    doc["gain_schedule"] = {"arrival_c3z": 0.05, "arrival_c3v": 0.6, "blend_s": 10.0}
    result = massgame("check", str(write(tmp_path, doc, "mass-game-scheduled.json")))
    no_traceback(result)
    lines = [line for line in result.stdout.splitlines() if "schedule:" in line]
    assert result.returncode == 0 and len(lines) == 2, result.stdout
    assert all(line.lstrip().startswith("WARNING") and "A3 with the gain schedule" in line for line in lines), lines
    assert "schedule:" not in massgame("check", str(write(tmp_path, make_mass_game.drawn_doc(), "drawn.json"))).stdout


def du_bytes(folder: Path) -> int:
    return int(subprocess.run(["du", "-sb", str(folder)], capture_output=True, text=True, check=True).stdout.split()[0])


@pytest.mark.parametrize(("preset", "csv"), [("experiment", True), ("fig2-crossing", True), ("experiment", False)])
def test_the_disk_estimate_is_close_to_what_simulate_writes(tmp_path, preset, csv):
    out = tmp_path / "run"
    result = massgame("simulate", preset, "--out", str(out), *([] if csv else ["--no-csv"]))
    assert result.returncode == 0, result.stderr
    estimate = float(re.search(r"about ([0-9.]+) MB", result.stderr).group(1)) * 1e6
    ratio = estimate / du_bytes(out)
    assert 0.7 <= ratio <= 1.5, (preset, csv, estimate, du_bytes(out), ratio)


def test_robustness_and_sweep_strict_exit_4_when_their_runs_fail(tmp_path):
    short = str(write(tmp_path, crossing_doc(duration=5.0), "short.json"))  # no run of it settles: (8) fails
    study = ["robustness", short, "--runs", "2", "--placement", "0.01", "--workers", "1", "--out"]
    assert massgame(*study, str(tmp_path / "r1")).returncode == 0
    strict = massgame(*study, str(tmp_path / "r2"), "--strict")
    assert strict.returncode == EXIT_STRICT and "2 of 2 runs do not keep" in strict.stderr, strict.stderr
    sweep = ["sweep", short, "--vary", "c1z=1,2", "--workers", "1", "--out"]
    assert massgame(*sweep, str(tmp_path / "s1")).returncode == 0
    strict = massgame(*sweep, str(tmp_path / "s2"), "--strict")
    assert strict.returncode == EXIT_STRICT and "none of the 2 combinations" in strict.stderr, strict.stderr
