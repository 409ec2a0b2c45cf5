"""The run record on disk (issue 13): written block by block, whole after a SIGKILL, the same float64s
as the states the stepper computed, timeline.csv written from it, exports and sweeps (the REST API's
streamed timeline.parquet: tests/app/test_api.py)."""

from __future__ import annotations

import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import pdist

import core
from core.files import run_writer
from core.files.exporters import get_exporter, read_run_folder
from core.results import record
from core.results.run import NoTimeline, Run

ROOT = Path(__file__).resolve().parents[3]
EXPERIMENT = ROOT / "scenarios" / "experiment.json"
TS = 0.1


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def massgame(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "app.cli", *args], capture_output=True, text=True, timeout=300, cwd=cwd
    )


def test_a_killed_run_leaves_a_readable_record_of_its_whole_blocks(tmp_path):
    """SIGKILL from outside in the middle of a run: the blocks written so far read back, whole and exact."""
    script = textwrap.dedent(
        f"""
        import sys, time
        import core, core.results.record
        core.results.record.BLOCK_ROWS = 6 * 5  # five steps of six robots per block
        def on_step(info):
            print(info.k, flush=True)
            if info.k == 23:
                time.sleep(60)  # killed here
        core.simulate(core.load_scenario({str(EXPERIMENT)!r}), duration=10.0, on_step=on_step, record={str(tmp_path)!r})
        """
    )
    child = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        for line in child.stdout:
            if line.strip() == "23":
                break
        # the writer thread writes each full block in the background: let the fourth land, then kill
        blocks = tmp_path / record.TIMELINE_DIR
        deadline = time.monotonic() + 60
        while len(list(blocks.glob("block-*.parquet"))) < 4 and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(child.pid, signal.SIGKILL)
        assert child.wait(timeout=30) == -signal.SIGKILL
    finally:
        if child.poll() is None:
            child.kill()
        child.stdout.close()
    rec = record.Record(tmp_path, 6)
    assert len(rec.block_files()) == 4 and rec.n_steps == 20  # 23 inputs applied: four whole blocks of five
    assert not list((tmp_path / record.TIMELINE_DIR).glob(".*tmp"))
    whole = core.simulate(core.load_scenario(EXPERIMENT), duration=10.0)
    line = rec.timeline()
    for name in ("z", "v", "u", "z_d", "v_d", "u_d"):
        np.testing.assert_array_equal(bits(line[name]), bits(getattr(whole, name)[:20]))
    import pyarrow.dataset as ds

    table = ds.dataset(tmp_path / record.TIMELINE_DIR, format="parquet").to_table()  # as pandas/DuckDB open it
    assert table.num_rows == 20 * 6 and table.column_names == list(record.TIMELINE_COLUMNS)


def test_the_record_holds_the_states_the_stepper_computed_bit_for_bit(tmp_path):
    seen: dict[str, list] = {k: [] for k in ("z", "v", "z_d", "v_d", "u")}

    def on_step(info):
        for k in ("z", "v", "z_d", "v_d"):
            seen[k].append(info.z if k == "z" else getattr(info, k).copy())
        seen["u"].append(info.output.u.copy())

    run = core.simulate(core.load_scenario(EXPERIMENT), duration=4.0, on_step=on_step, record=tmp_path)
    assert run.n_states == 41 and run.u.shape == (40, 6, 2)
    for k in ("z", "v", "z_d", "v_d"):
        np.testing.assert_array_equal(bits(getattr(run, k)), bits(np.array(seen[k])))
    np.testing.assert_array_equal(bits(run.u), bits(np.array(seen["u"][:-1])))  # ZOH, no saturation: u applied
    import pyarrow.parquet as pq

    meta = pq.read_schema(next((tmp_path / record.TIMELINE_DIR).glob("*.parquet"))).metadata
    assert meta[b"massgame.format"] == record.RECORD_FORMAT.encode()
    reopened = Run.from_record(run.scenario, run.swarm, tmp_path, stop=run.stop)  # no aggregates: a second pass
    assert core.summarize(reopened) == core.summarize(run)  # the running aggregates give the same summary


def test_timeline_csv_from_the_record_reads_back_the_same_float64s_in_the_same_order(tmp_path):
    doc = json.loads(EXPERIMENT.read_text())
    doc["groups"][0]["name"] = 'red, "left"'  # a name that needs quoting
    scenario = core.files.scenario_file.scenario_from_data(doc)
    run = core.simulate(scenario, duration=3.0)
    core.write_run(run, tmp_path)
    with open(tmp_path / "timeline.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert ",".join(rows[0]) == run_writer.TIMELINE_HEADER
    k, n = 30, 6
    assert len(rows) == 1 + k * n
    names = [run.swarm.group_names[g] for g in run.swarm.group_of]
    assert [r[1] for r in rows[1:]] == names * k and [int(r[2]) for r in rows[1:]] == list(range(3)) * 2 * k
    numbers = np.array([[float(x) for i, x in enumerate(r) if i not in (1, 2)] for r in rows[1:]]).reshape(k, n, 15)
    expected = [run.z[:-1], run.v[:-1], run.u, run.v[:-1] + TS * run.u, run.z_d[:-1], run.v_d[:-1], run.u_d[:-1]]
    np.testing.assert_array_equal(bits(numbers[:, :, 0]), bits(np.repeat(run.t[:-1, None], n, axis=1)))
    for c, values in enumerate(expected):
        np.testing.assert_array_equal(bits(numbers[:, :, 1 + 2 * c : 3 + 2 * c]), bits(values))
    assert "".join(run_writer.iter_timeline_csv(run, rows_per_chunk=12)) == (tmp_path / "timeline.csv").read_text()


def test_simulate_no_csv_writes_the_record_only_and_the_csv_export_still_gives_timeline_csv(tmp_path):
    both, bare = tmp_path / "both", tmp_path / "bare"
    for out, extra in ((both, ()), (bare, ("--no-csv",))):
        done = massgame("simulate", str(EXPERIMENT), "--duration", "3", "--out", str(out), *extra)
        assert done.returncode == 0, done.stderr
        assert "about" in done.stderr and "MB" in done.stderr  # what it will write, said before the run
    assert (both / "timeline.csv").is_file() and not (bare / "timeline.csv").exists()
    assert (bare / "timeline.parquet").is_dir() and (bare / "summary.json").is_file()
    out = get_exporter("csv").write(read_run_folder(bare), tmp_path / "from-record.csv")
    assert out.read_text() == (both / "timeline.csv").read_text()


def test_simulate_refuses_when_the_disk_has_not_the_room(tmp_path):
    mount = tmp_path / "small"
    mount.mkdir()
    if os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)]).returncode:
        pytest.skip("needs root to mount a 1 MB tmpfs")
    try:
        done = massgame("simulate", str(EXPERIMENT), "--duration", "600", "--out", str(mount / "run"))
        assert done.returncode == 2, done.stderr
        assert "MB free" in done.stderr and "--no-csv" in done.stderr and "Traceback" not in done.stderr
        assert not (mount / "run").exists()
        small = massgame("simulate", str(EXPERIMENT), "--duration", "2", "--out", str(mount / "run"), "--no-csv")
        assert small.returncode == 0, small.stderr  # what fits is written
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def old_timeline_csv(run: Run) -> str:
    """timeline.csv as the version before the record wrote it (repr of every float)."""
    n = run.swarm.n_robots
    lines = [run_writer.TIMELINE_HEADER]
    for k in range(run.n_inputs):
        cmd = run.v[k] + TS * run.u[k]
        for i in range(n):
            values = [run.t[k], *run.z[k, i], *run.v[k, i], *run.u[k, i], *cmd[i], *run.z_d[k, i], *run.v_d[k, i]]
            values += [*run.u_d[k, i]]
            text = [repr(float(x)) for x in values]
            group = run.swarm.group_names[run.swarm.group_of[i]]
            lines.append(",".join([text[0], group, str(run.swarm.index_in_group[i]), *text[1:]]))
    return "\n".join(lines) + "\n"


def test_a_csv_only_run_folder_from_the_previous_version_still_exports(tmp_path):
    run = core.simulate(core.load_scenario(EXPERIMENT), duration=3.0)
    core.write_run(run, tmp_path)
    shutil.rmtree(tmp_path / "timeline.parquet")
    shutil.rmtree(tmp_path / "record")
    (tmp_path / "timeline.csv").write_text(old_timeline_csv(run))
    folder = read_run_folder(tmp_path)
    assert not folder.has_record
    show = json.loads(get_exporter("show").write(folder, tmp_path / "show.json").read_text())
    assert [r["id"] for r in show["robots"]] == [run.swarm.robot_id(i) for i in range(6)]
    np.testing.assert_array_equal(np.array(show["robots"][4]["position"]), run.z[:-1, 4])
    np.testing.assert_array_equal(np.array(show["robots"][4]["velocity_command"]), run.v[:-1, 4] + TS * run.u[:, 4])
    batches = list(folder.robot_batches(values=2 * 30))  # two robots a batch: three passes
    assert [b.robots for b in batches] == [[0, 1], [2, 3], [4, 5]]
    report = get_exporter("report").write(folder, tmp_path / "report.html")
    assert "Conditions" in report.read_text()


def test_sweeps_keep_no_timelines(tmp_path, monkeypatch):
    from core.studies import sweep

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # where temporary records would go
    document = json.loads(EXPERIMENT.read_text())
    document["duration"] = 2.0
    document["settle_time"] = 0.5  # (8)'s window: the last 0.5 s, where the gain has told
    combo = {"c3z": 0.01}  # twice the file's tracking gain: another run than the file's
    row = sweep.run_combination(document, combo)
    assert not list(tmp_path.glob("massgame-run-*"))  # no record was written, not even a temporary one
    varied = {**document, "params": {**document["params"], **combo}}
    run = core.simulate(core.files.scenario_file.scenario_from_data(varied))  # a plain run does write one
    assert len(list(tmp_path.glob("massgame-run-*"))) == 1
    # The row, kept without a record, is this combination's run: its figures recomputed from the positions
    # the plain run recorded. (8)'s figure is the farthest robot from its desired position over the final
    # settle window (the last 0.5 s), far beyond the tolerance so soon after the start.
    scenario = core.files.scenario_file.scenario_from_data(varied)
    z, z_d = run.z, run.z_d
    gap = min(pdist(z_k).min() for z_k in z)
    farthest = np.linalg.norm(z - z_d, axis=2).max(axis=1)  # (S,) the farthest robot of each state
    window = run.t >= run.t[-1] - scenario.settle_time - 1e-9
    worst = farthest[window].max()
    assert row["stop"] == "" and row["min_distance"] == pytest.approx(gap, rel=1e-12)
    assert row["tracking_worst_m"] == pytest.approx(worst, rel=1e-12)
    assert row["holds_7"] is bool(gap >= 2 * document["params"]["robot_radius"])
    assert worst > scenario.tracking_tolerance_m and row["holds_8"] is False and row["all_hold"] is False
    run.close()
    assert not list(tmp_path.glob("massgame-run-*"))
    bare = core.simulate(core.files.scenario_file.scenario_from_data(document), record=False)
    assert bare.min_distance.shape == (21,) and core.summarize(bare)["n_steps"] == 20
    bare_worst = core.summarize(bare)["conditions"]["tracking"]["worst_m"]
    assert bare_worst != pytest.approx(row["tracking_worst_m"], rel=1e-6)  # the file's gain, another run
    with pytest.raises(NoTimeline, match="record=False"):
        bare.z  # noqa: B018


def test_memory_held_while_running_is_a_few_blocks():
    """The writer holds two blocks (one filling, one being written), whatever the duration."""
    swarm = core.model.scenario.Swarm.from_scenario(core.load_scenario(EXPERIMENT))
    with tempfile.TemporaryDirectory() as folder:
        writer = record.RecordWriter(folder, swarm, TS, block_rows=60)
        zeros = np.zeros((6, 2))
        for k in range(1000):
            writer.add_step(k * TS, zeros, zeros, zeros, zeros, zeros, zeros)
        writer.wait()
        assert sum(b.nbytes for b in writer._bufs) == 2 * 10 * 6 * 15 * 8 and writer.n_blocks == 100
        assert len(list((Path(folder) / record.TIMELINE_DIR).glob("*.parquet"))) == 100


def test_a_run_folder_without_a_timeline_names_what_is_missing(tmp_path):
    (tmp_path / "scenario.json").write_text(EXPERIMENT.read_text())
    (tmp_path / "summary.json").write_text("{}")
    with pytest.raises(ValueError, match="no timeline.csv nor timeline.parquet/"):
        read_run_folder(tmp_path)
