"""`massgame robustness`: the files it writes, the worst run as a run folder, and zero perturbation
giving the same timeline as `massgame simulate`."""

from __future__ import annotations

import csv
import json

from app.cli import main
from core.files.exporters import read_run_folder
from tests.helpers import TRIANGLE, document, group


def _program(tmp_path):
    doc = document(
        [group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [2.0, 0.0], [0.0, 1.6])],
        duration=6.0, params={"sense_radius": 2.0},
    )  # fmt: skip
    path = tmp_path / "program.json"
    path.write_text(json.dumps(doc))
    return path


def test_robustness_writes_shares_figures_and_the_worst_run(tmp_path, capsys):
    program = _program(tmp_path)
    out = tmp_path / "study"
    code = main(["robustness", str(program), "--runs", "4", "--seed", "3", "--sense-pos", "0.01",
                 "--delay", "1", "--out", str(out), "--workers", "1"])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "robustness.json").read_text())
    assert summary["runs"] == 4 and summary["started"] == 4 and summary["seed"] == 3
    assert summary["perturbation"]["sense_position"] == 0.01 and summary["perturbation"]["delay"] == 1
    for label in ("(6)", "(7)", "(8)", "all"):
        share = summary["shares"][label]
        low, high = share["wilson_95"]
        assert share["runs"] == 4 and low <= share["share"] <= high
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert [int(r["run"]) for r in rows] == [0, 1, 2, 3]
    held = sum(r["holds_7"] == "True" for r in rows)
    assert summary["shares"]["(7)"]["held"] == held
    for name in ("margin-max-mixup.png", "margin-min-distance.png", "margin-tracking-worst-m.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    worst = read_run_folder(out / "worst-run")  # what `massgame serve` / export open
    assert worst is not None
    assert json.loads((out / "worst-run" / "perturbation.json").read_text())["run"] == summary["worst_run"]
    worst_row = next(r for r in rows if int(r["run"]) == summary["worst_run"])
    worst_summary = json.loads((out / "worst-run" / "summary.json").read_text())
    assert float(worst_row["max_mixup"]) == max(
        worst_summary["conditions"]["mixup"]["worst"], worst_summary["stop"]["value"] if worst_summary["stop"] else 0
    )
    printed = capsys.readouterr().out
    assert "95 % Wilson" in printed and "worst-run/" in printed


def test_zero_perturbation_worst_run_is_the_simulate_run(tmp_path):
    program = _program(tmp_path)
    assert main(["robustness", str(program), "--runs", "2", "--out", str(tmp_path / "r"), "--workers", "1"]) == 0
    assert main(["simulate", str(program), "--out", str(tmp_path / "s")]) == 0
    for name in ("timeline.csv", "scenario.json"):
        assert (tmp_path / "r" / "worst-run" / name).read_bytes() == (tmp_path / "s" / name).read_bytes()


def test_robustness_refuses_bad_magnitudes(tmp_path, capsys):
    program = _program(tmp_path)
    assert main(["robustness", str(program), "--runs", "2", "--dropout", "1.5", "--out", str(tmp_path / "x")]) == 2
    assert "dropout" in capsys.readouterr().err
    assert main(["robustness", str(program), "--runs", "0", "--out", str(tmp_path / "x")]) == 2


def _rows_without_wall(path):
    rows = list(csv.DictReader(open(path)))
    for r in rows:
        r.pop("wall_s")
    return rows


def test_the_same_seed_gives_the_same_runs_on_dask_batched_as_in_the_pool_one_by_one(tmp_path):
    import pytest

    distributed = pytest.importorskip("dask.distributed")
    program = _program(tmp_path)
    args = ["robustness", str(program), "--runs", "3", "--seed", "5", "--sense-vel", "0.01", "--placement", "0.003"]
    assert main([*args, "--out", str(tmp_path / "pool"), "--workers", "2", "--batch", "1"]) == 0
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as cluster:  # a Dask worker runs a batch of the three runs (core.studies.runner.Batched)
        assert main([*args, "--out", str(tmp_path / "dask"), "--dask", cluster.scheduler_address, "--batch", "3"]) == 0
    pool, dask = _rows_without_wall(tmp_path / "pool" / "runs.csv"), _rows_without_wall(tmp_path / "dask" / "runs.csv")
    assert pool == dask and len(pool) == 3
    assert len({r["max_mixup"] for r in pool}) == 3


def test_a_delay_alone_runs_once(tmp_path, capsys):
    program = _program(tmp_path)
    assert main(["robustness", str(program), "--runs", "5", "--delay", "2", "--out", str(tmp_path / "d"),
                 "--workers", "1"]) == 0  # fmt: skip
    assert json.loads((tmp_path / "d" / "robustness.json").read_text())["runs"] == 1
    assert "every run would be the same run" in capsys.readouterr().err


def _storyboard_program(tmp_path):
    """Format 2: two triangles that pass each other while both morph (a: t 1-4 s, b: t 2-6 s)."""

    def one(name, start, goal, picture, time, morph):
        return {"name": name, "graph": "complete", "start": start,
                "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": goal}]},
                "shapes": [{"time": 0, "morph": 0, "points": TRIANGLE},
                           {"time": time, "morph": morph, "points": picture}]}  # fmt: skip

    doc = {"format": "massgame.scenario/2", "name": "morphing crossing", "duration": 8.0,
           "params": {"sense_radius": 2.0},
           "groups": [one("a", [0.0, 0.0], [2.0, 1.6], [[-0.5, -0.3], [0.5, -0.3], [0.0, 0.55]], 4, 3),
                      one("b", [2.0, 0.0], [0.0, 1.6], [[0.2, -0.35], [0.25, 0.3], [-0.35, 0.0]], 6, 4)]}  # fmt: skip
    path = tmp_path / "storyboard.json"
    path.write_text(json.dumps(doc))
    return path


def test_robustness_of_a_storyboard_program_runs_and_writes_its_outputs(tmp_path):
    """A format-2 program (its pictures change) under sensing noise and a delay of one period: the
    study runs (it was refused before), and the worst run's folder holds the morphing desired path."""
    program = _storyboard_program(tmp_path)
    out = tmp_path / "study"
    code = main(["robustness", str(program), "--runs", "3", "--seed", "2", "--sense-pos", "0.003",
                 "--delay", "1", "--out", str(out), "--workers", "1"])  # fmt: skip
    assert code == 0
    summary = json.loads((out / "robustness.json").read_text())
    assert summary["runs"] == 3 and summary["started"] == 3
    rows = list(csv.DictReader(open(out / "runs.csv")))
    assert len(rows) == 3 and all(r["stop"] == "" for r in rows), [r["stop"] for r in rows]
    assert summary["shares"]["(6)"]["held"] == 3 and summary["shares"]["(7)"]["held"] == 3
    for name in ("margin-max-mixup.png", "margin-min-distance.png", "margin-tracking-worst-m.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    worst = read_run_folder(out / "worst-run")
    assert worst is not None
    assert json.loads((out / "worst-run" / "scenario.json").read_text())["format"] == "massgame.scenario/2"


def test_the_worst_run_written_by_a_worker_is_waited_for_and_its_error_said(tmp_path, capsys):
    """The worst run is simulated again in a worker while the margins are drawn: the command waits for it,
    and a folder it cannot write is a clear error (exit 2), not a traceback, nor a success."""
    program = _program(tmp_path)
    out = tmp_path / "study"
    out.mkdir()
    (out / "worst-run").write_text("in the way")
    code = main(["robustness", str(program), "--runs", "3", "--seed", "3", "--placement", "0.01",
                 "--out", str(out), "--workers", "1"])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err
    assert "worst-run" in err and "File exists" in err, err
    assert not (out / "robustness.json").exists()


def test_the_command_says_how_its_runs_are_batched_on_its_workers(tmp_path, capsys):
    """The default batch is the most runs a simulation (core.studies.work.default_batch); the runner gives every
    worker one (core.studies.runner.make_chunks): the command says the batches that run, not only the cap."""
    program = _program(tmp_path)
    args = ["robustness", str(program), "--runs", "5", "--seed", "1", "--placement", "0.004", "--duration", "2"]
    assert main([*args, "--out", str(tmp_path / "a"), "--workers", "2", "--batch", "8"]) == 0
    assert "batch: 8 run(s) a simulation (--batch); 2 batches of 3 or fewer on 2 worker(s)" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "b"), "--workers", "1", "--batch", "1"]) == 0
    assert "batch: 1 run(s) a simulation (--batch)\n" in capsys.readouterr().err
