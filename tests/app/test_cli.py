"""The massgame command line, run as a user runs it (a real subprocess, real files)."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.files.run_writer import TIMELINE_HEADER
from tests.helpers import TRIANGLE, document, group

MASSGAME = shutil.which("massgame") or ""


def massgame(*args: str) -> subprocess.CompletedProcess[str]:
    cmd = [MASSGAME] if MASSGAME else [sys.executable, "-m", "app.cli"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=300)


def write(tmp_path: Path, doc, name="s.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc) if not isinstance(doc, str) else doc)
    return path


def crossing_doc(duration=40.0):
    return document(
        [group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=duration
    )


def test_check_clean_scenario_exits_0(tmp_path):
    result = massgame("check", str(write(tmp_path, crossing_doc())))
    assert result.returncode == 0, result.stderr
    assert "all clear" in result.stdout


def test_check_reports_a4_and_exits_1(tmp_path):
    doc = document([group("red", [[0, 0], [0.3, 0], [0, 1]], [0, 0])])
    result = massgame("check", str(write(tmp_path, doc)))
    assert result.returncode == 1
    assert "A4" in result.stdout and "red/0" in result.stdout and "red/1" in result.stdout


@pytest.mark.parametrize(
    "text, expected",
    [
        ('{"format": "massgame.scenario/1", "name": ', "malformed JSON"),
        (json.dumps({**crossing_doc(), "extra": 1}), "extra: unknown key"),
        (json.dumps({k: v for k, v in crossing_doc().items() if k != "duration"}), "duration: missing required key"),
        (json.dumps(crossing_doc()).replace('"duration": 40.0', '"duration": Infinity'), "duration: expected a finite"),
    ],
)
def test_bad_input_exits_2_with_a_placed_message_and_no_traceback(tmp_path, text, expected):
    path = write(tmp_path, text)
    for cmd in (["check", str(path)], ["simulate", str(path), "--out", str(tmp_path / "out")]):
        result = massgame(*cmd)
        assert result.returncode == 2, (cmd, result.stdout, result.stderr)
        assert expected in result.stderr
        assert "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()  # nothing written for an invalid file


def test_disconnected_graph_exits_2(tmp_path):
    doc = document([group("red", [[0, 0], [1, 0], [2, 0], [3, 0]], [0, 0], graph=[[0, 1], [2, 3]])])
    result = massgame("check", str(write(tmp_path, doc)))
    assert result.returncode == 2 and "groups[0].graph: the communication graph is disconnected" in result.stderr


def test_missing_file_exits_2(tmp_path):
    result = massgame("check", str(tmp_path / "nope.json"))
    assert result.returncode == 2 and "cannot read" in result.stderr and "Traceback" not in result.stderr


def test_overlapping_robots_check_exits_1_and_simulate_refuses_with_the_same_message(tmp_path):
    doc = document([group("red", TRIANGLE, [0, 0]), group("blue", TRIANGLE, [0.1, 0.0])])
    path = write(tmp_path, doc)
    check = massgame("check", str(path))
    sim = massgame("simulate", str(path), "--out", str(tmp_path / "out"))
    assert check.returncode == 1 and sim.returncode == 1
    message = "pair(s) of robots overlap at t = 0"
    assert message in check.stdout and message in sim.stderr
    assert "Traceback" not in sim.stderr and not (tmp_path / "out").exists()


def read_timeline(path: Path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        rows = list(reader)
    return header, rows


def test_simulate_writes_the_three_outputs_and_the_timeline_recomputes(tmp_path):
    out = tmp_path / "run"
    result = massgame("simulate", str(write(tmp_path, crossing_doc(duration=20.0))), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "(6) mix-up index" in result.stdout and "(7) min distance" in result.stdout
    header, rows = read_timeline(out / "timeline.csv")
    assert ",".join(header) == TIMELINE_HEADER
    assert len(rows) == 200 * 6  # K = 200 steps, 6 robots
    assert [r[1] for r in rows[:6]] == ["red"] * 3 + ["blue"] * 3 and [r[2] for r in rows[:6]] == ["0", "1", "2"] * 2
    numbers = np.array([[float(x) for i, x in enumerate(r) if i not in (1, 2)] for r in rows]).reshape(200, 6, 15)
    t, z, v, u, cmd = numbers[:, 0, 0], numbers[..., 1:3], numbers[..., 3:5], numbers[..., 5:7], numbers[..., 7:9]
    np.testing.assert_allclose(t, np.arange(200) * 0.1, atol=1e-12)
    # Full precision: the next state follows exactly from the written one under the zero-order hold.
    np.testing.assert_allclose(z[1:], z[:-1] + 0.1 * v[:-1] + 0.005 * u[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v[1:], v[:-1] + 0.1 * u[:-1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(cmd, v + 0.1 * u, rtol=0, atol=1e-15)

    summary = json.loads((out / "summary.json").read_text())
    assert summary["completed"] and summary["stop"] is None
    assert set(summary["conditions"]) == {"mixup", "min_distance", "tracking"}
    assert summary["conditions"]["mixup"]["holds"] is True
    assert all(set(f) >= {"check", "t_start", "t_end", "robots", "detail"} for f in summary["flags"])
    assert any(f["check"] == "A6" for f in summary["flags"])  # 20 s is too short to finish

    ran = json.loads((out / "scenario.json").read_text())
    assert ran["groups"][0]["graph"] == [[0, 1], [0, 2], [1, 2]]  # graphs resolved


def test_simulate_duration_and_fine_options(tmp_path):
    out = tmp_path / "run"
    result = massgame(
        "simulate", str(write(tmp_path, crossing_doc())), "--out", str(out), "--duration", "3", "--fine", "4"
    )
    assert result.returncode == 0, result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["integration"] == {"method": "rk4", "substeps": 4} and summary["n_steps"] == 30
    assert massgame("simulate", str(write(tmp_path, crossing_doc())), "--out", str(out), "--fine", "0").returncode == 2


def test_a_barrier_stop_exits_3_and_keeps_the_run_up_to_it(tmp_path):
    doc = document(
        [
            group("a", [[0.0, 0.0]], [0.0, 0.0], initial_velocities=[[6.0, 0.0]]),
            group("b", [[0.0, 0.0]], [1.0, 0.0], initial_velocities=[[-6.0, 0.0]]),
        ],
        duration=5.0,
    )
    out = tmp_path / "run"
    result = massgame("simulate", str(write(tmp_path, doc)), "--out", str(out))
    assert result.returncode == 3
    assert "stopped at t = " in result.stderr and "a/0" in result.stderr and "b/0" in result.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop"]["condition"] == "collision" and summary["stop"]["robots"] == ["a/0", "b/0"]
    assert any(f["check"] == "barrier" for f in summary["flags"])
    header, rows = read_timeline(out / "timeline.csv")
    assert ",".join(header) == TIMELINE_HEADER  # written, without the command that crossed the barrier
    assert len(rows) == summary["n_steps"] * 2


def test_schema_command_prints_the_json_schema():
    result = massgame("schema")
    assert result.returncode == 0
    schema = json.loads(result.stdout)
    assert schema["$id"] == "massgame.scenario"
    assert set(schema["discriminator"]["mapping"]) == {"massgame.scenario/1", "massgame.scenario/2"}
    one = massgame("schema", "--version", "1")
    assert one.returncode == 0 and json.loads(one.stdout)["$id"] == "massgame.scenario/1"


def test_migrate_writes_format_2_that_loads_as_the_same_scenario(tmp_path):
    out = tmp_path / "v2.json"
    result = massgame("migrate", "fig2-crossing", "--out", str(out))
    assert result.returncode == 0, result.stderr
    doc = json.loads(out.read_text())
    assert doc["format"] == "massgame.scenario/2" and all("formation" not in g for g in doc["groups"])
    original = json.loads((Path(__file__).resolve().parents[2] / "scenarios" / "fig2-crossing.json").read_text())
    for g, was in zip(doc["groups"], original["groups"], strict=True):
        assert g["shapes"] == [{"time": 0.0, "morph": 0.0, "points": was["formation"]}]
    checked = massgame("check", str(out))
    assert checked.returncode == 0, checked.stdout + checked.stderr
    bad = massgame("migrate", str(write(tmp_path, {"format": "massgame.scenario/2"})), "--out", str(out))
    assert bad.returncode == 2 and "name: missing required key" in bad.stderr


def test_compare_writes_both_runs_and_a_table(tmp_path):
    out = tmp_path / "cmp"
    result = massgame("compare", str(write(tmp_path, crossing_doc(duration=60.0))), "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "crossing controller vs ORCA" in result.stdout and "max mix-up index" in result.stdout
    for run in ("crossing", "orca"):
        assert (out / run / "timeline.csv").read_text().splitlines()[0] == TIMELINE_HEADER
        assert json.loads((out / run / "summary.json").read_text())["controller"] == run
    table = json.loads((out / "comparison.json").read_text())
    assert table["crossing"]["max_mixup"] < table["orca"]["max_mixup"]
    rows = list(csv.reader(open(out / "comparison.csv")))
    assert rows[0] == ["metric", "crossing", "orca"] and rows[1][0] == "max_mixup"


def test_simulate_with_the_orca_controller(tmp_path):
    out = tmp_path / "orca"
    result = massgame(
        "simulate", str(write(tmp_path, crossing_doc(duration=10.0))), "--out", str(out), "--controller", "orca"
    )
    assert result.returncode == 0, result.stderr
    assert "ORCA baseline" in result.stdout
    assert json.loads((out / "summary.json").read_text())["controller"] == "orca"


def test_export_and_report_commands(tmp_path):
    out = tmp_path / "run"
    assert massgame("simulate", str(write(tmp_path, crossing_doc(duration=5.0))), "--out", str(out)).returncode == 0
    for fmt, name in (("rosbag", "rosbag"), ("show", "show.json"), ("robot-csv", "robot-csv.zip")):
        result = massgame("export", str(out), "--format", fmt)
        assert result.returncode == 0, result.stderr
        assert (out / name).exists()
    assert (out / "rosbag" / "metadata.yaml").exists() and list((out / "rosbag").glob("*.mcap"))
    report = massgame("report", str(out), "--out", str(tmp_path / "r.html"))
    assert report.returncode == 0 and (tmp_path / "r.html").read_text().count("data:image/png") == 4
    missing = massgame("export", str(tmp_path / "nowhere"), "--format", "show")
    assert missing.returncode == 2 and "no such folder" in missing.stderr and "Traceback" not in missing.stderr


def test_simulate_runs_a_format_2_file_with_the_same_timeline_columns(tmp_path):
    ring = [[1.2 * math.cos(2 * math.pi * k / 4), 1.2 * math.sin(2 * math.pi * k / 4)] for k in range(4)]
    doc = {
        "format": "massgame.scenario/2",
        "name": "morph",
        "duration": 6.0,
        "groups": [
            {
                "name": "a",
                "shapes": [
                    {"time": 0, "morph": 0, "points": [[-1.2, 0.0], [-0.4, 0.0], [0.4, 0.0], [1.2, 0.0]]},
                    {"time": 5, "morph": 4, "points": ring},
                ],
                "graph": "path",
                "start": [0.0, 0.0],
                "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
            }
        ],
    }
    out = tmp_path / "run"
    result = massgame("simulate", str(write(tmp_path, doc)), "--out", str(out))
    assert result.returncode == 0, result.stderr
    header, rows = read_timeline(out / "timeline.csv")
    assert ",".join(header) == TIMELINE_HEADER and len(rows) == 60 * 4
    assert json.loads((out / "scenario.json").read_text())["format"] == "massgame.scenario/2"
    xd = header.index("xd")
    # At t = 3 s (halfway through the morph [1, 5] s, s = 1/2) robot a/1, sent from (-0.4, 0) to a
    # slot at x = 0 ((0, 1.2) or (0, -1.2): the two middle robots take the two), is at x = -0.2.
    t, group, robot = header.index("t"), header.index("group"), header.index("robot")
    row = next(r for r in rows if float(r[t]) == pytest.approx(3.0) and (r[group], r[robot]) == ("a", "1"))
    assert float(row[xd]) == pytest.approx(-0.2, abs=1e-9)


def repair_crossing_doc(end_blue=(0.0, 4.0), duration=250.0):
    """Two 2 x 2 swarms (0.5 m) crossing at the same time: at 10 Hz the collision barrier is stepped past."""
    square = [[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]]
    return document(
        [group("red", square, [-4, 0], [4, 0]), group("blue", square, [0, -4], list(end_blue))], duration=duration
    )


def test_repair_writes_a_verified_stagger_and_its_json(tmp_path):
    path = write(tmp_path, repair_crossing_doc())
    out = tmp_path / "fixed.json"
    result = massgame("repair", str(path), "--out", str(out), "--lever", "stagger", "--keep", "1", "--workers", "2",
                      "--budget", "120", "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["format"] == "massgame.repair/1" and report["needed"] and report["written"] == str(out)
    best = report["fixes"][0]
    assert best["levers"] == ["stagger"] and best["status"] == "fix"
    assert best["margins"]["min_distance"] >= best["margins"]["collision_distance"]
    assert "stagger" in result.stderr and "[1/" in result.stderr  # progress, one line per verified candidate
    check = massgame("simulate", str(out), "--out", str(tmp_path / "run"), "--no-csv")
    assert check.returncode == 0, check.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["stop"] is None and not summary["flags"]
    assert all(summary["conditions"][k]["holds"] for k in ("mixup", "min_distance", "tracking"))


def test_repair_batch_1_and_batched_write_the_same_fix_and_report(tmp_path):
    path = write(tmp_path, repair_crossing_doc())

    def repaired(batch: str) -> tuple[dict, str, str]:
        out = tmp_path / f"fixed-{batch}.json"
        result = massgame("repair", str(path), "--out", str(out), "--lever", "stagger", "--keep", "2", "--workers",
                          "2", "--budget", "300", "--json", "--batch", batch)  # fmt: skip
        assert result.returncode == 0, result.stderr
        assert f"--batch {batch}" in result.stderr
        report = json.loads(result.stdout)
        for t in report["fixes"]:
            t.pop("wall_s")
        return report, out.read_text(), result.stderr

    one, fixed_one, _ = repaired("1")
    many, fixed_many, _ = repaired("4")
    assert one["batch"] == [1] and many["batch"] == [4]
    assert fixed_many == fixed_one and many["fixes"] == one["fixes"] and len(one["fixes"]) == 2
    assert (many["tried"], many["untried"], many["skipped"]) == (one["tried"], one["untried"], one["skipped"])


def test_repair_of_an_impossible_program_exits_1_and_says_what_was_tried(tmp_path):
    path = write(tmp_path, repair_crossing_doc(end_blue=(4.1, 0.0), duration=60.0))
    out = tmp_path / "fixed.json"
    result = massgame("repair", str(path), "--out", str(out), "--lever", "rate", "--workers", "2", "--budget", "60")
    assert result.returncode == 1, result.stdout + result.stderr
    assert "nothing found" in result.stdout and "rate: 3 simulated" in result.stdout
    assert "Ts 0.05 s: fails, Ts 0.02 s: fails, Ts 0.01 s: fails" in result.stdout
    assert "control rate alone: Ts 0.05 s fails, Ts 0.02 s fails, Ts 0.01 s fails; none holds" in result.stdout
    assert not out.exists()


def test_repair_with_a_bad_param_exits_2(tmp_path):
    path = write(tmp_path, repair_crossing_doc())
    result = massgame("repair", str(path), "--out", str(tmp_path / "f.json"), "--param", "R_safe=0.6:0.3")
    assert result.returncode == 2 and "--param 'R_safe=0.6:0.3'" in result.stderr and "Traceback" not in result.stderr


def test_repair_ranked_by_robustness_gives_the_fix_its_share_in_the_json(tmp_path):
    path = write(tmp_path, repair_crossing_doc())
    out = tmp_path / "fixed.json"
    result = massgame("repair", str(path), "--out", str(out), "--lever", "stagger", "--keep", "1", "--workers", "2",
                      "--budget", "120", "--robustness", "2", "--placement", "0.005", "--seed", "3",
                      "--rank", "robustness", "--json")  # fmt: skip
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    assert report["rank"] == "robustness" and report["written"] == str(out)
    assert report["robustness"] == {"perturbation": {"placement": 0.005, "sense_position": 0.0, "sense_velocity": 0.0,
                                                     "actuation": 0.0, "delay": 0, "dropout": 0.0},
                                    "runs": 2, "seed": 3, "studied": 1}  # fmt: skip
    facts = report["fixes"][0]["robustness"]
    assert facts["runs"] == 2 and facts["started"] + facts["could_not_start"] == 2
    assert 0 <= facts["held"] <= facts["started"] and "robustness: all of (6)-(8) held in" in result.stderr


def test_repair_robustness_options_need_each_other(tmp_path):
    path = write(tmp_path, repair_crossing_doc())
    out = str(tmp_path / "f.json")
    for args, said in (
        (("--rank", "robustness"), "--rank robustness needs --robustness N"),
        (("--robustness", "4"), "--robustness needs a perturbation"),
        (("--robustness", "0", "--placement", "0.01"), "argument --robustness: must be at least 1, got 0"),
        (("--robustness", "4", "--placement", "-1"), "argument --placement: must be at least 0, got -1"),
    ):
        result = massgame("repair", str(path), "--out", out, *args)
        assert result.returncode == 2 and said in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_an_option_shared_by_several_commands_is_checked_by_one_type(tmp_path):
    """--duration (simulate, compare, sweep, robustness) and the perturbations (robustness, repair) come from
    one parent parser each: the same bad value gets argparse's same one-line message from every command."""
    path = str(write(tmp_path, crossing_doc()))
    out = str(tmp_path / "o")
    for command in (["simulate"], ["compare"], ["sweep", "--vary", "c1z=1,2"], ["robustness", "--runs", "2"]):
        result = massgame(command[0], path, *command[1:], "--out", out, "--duration", "-3")
        assert result.returncode == 2 and "argument --duration: must be more than 0 s, got -3" in result.stderr, (
            command, result.stderr)  # fmt: skip
        assert "Traceback" not in result.stderr
    for command in (["robustness", "--runs", "2"], ["repair", "--robustness", "2"]):
        result = massgame(command[0], path, *command[1:], "--out", out, "--dropout", "1.5")
        assert result.returncode == 2 and "argument --dropout: must be at most 1, got 1.5" in result.stderr


def test_the_cli_names_the_repair_levers_and_ranks_of_the_repair_package():
    from app.cli import studies
    from core.studies import repair

    assert studies.LEVERS == repair.LEVERS and studies.RANKS == repair.RANKS
