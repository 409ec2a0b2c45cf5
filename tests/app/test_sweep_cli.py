"""``massgame sweep``: results appended as they arrive, reruns that skip what is done, local processes
and a Dask LocalCluster on loopback, and a bad ``--vary`` (the sweep itself: tests/core/studies/test_sweep.py)."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from app.cli import main
from tests.helpers import crossing_file


def rows_of(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_local_sweep_appends_rows_and_a_rerun_skips_them(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["sweep", str(crossing_file(tmp_path)), "--vary", "safe_radius=0.3,0.4", "--vary", "sense_radius=1,10",
            "--out", str(out), "--workers", "2"]  # fmt: skip
    assert main(args) == 0
    rows = rows_of(out / "sweep.csv")
    assert len(rows) == 4 and {(r["safe_radius"], r["sense_radius"]) for r in rows} == {
        ("0.3", "1.0"), ("0.3", "10.0"), ("0.4", "1.0"), ("0.4", "10.0")
    }  # fmt: skip
    assert all(r["max_mixup"] and r["wall_s"] for r in rows)
    assert (out / "sweep.png").stat().st_size > 5_000
    # An interrupted sweep keeps its finished rows; a rerun computes only the missing one.
    text = (out / "sweep.csv").read_text().splitlines()
    (out / "sweep.csv").write_text("\n".join(text[:-1]) + "\n")
    capsys.readouterr()
    assert main(args) == 0
    assert "3 already in" in capsys.readouterr().out
    assert len(rows_of(out / "sweep.csv")) == 4
    assert main(args) == 0 and len(rows_of(out / "sweep.csv")) == 4  # nothing left to do


def test_sweep_on_a_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        out = tmp_path / "dask"
        code = main(["sweep", str(crossing_file(tmp_path)), "--vary", "c3z=0.005,0.01", "--out", str(out),
                     "--dask", cluster.scheduler_address])  # fmt: skip
    assert code == 0
    rows = rows_of(out / "sweep.csv")
    assert sorted(r["c3z"] for r in rows) == ["0.005", "0.01"]


def test_bad_vary_on_the_command_line_exits_2(tmp_path, capsys):
    assert main(["sweep", str(crossing_file(tmp_path)), "--vary", "gain=1,2", "--out", str(tmp_path / "x")]) == 2
    assert "unknown parameter 'gain'" in capsys.readouterr().err


def test_batched_sweep_writes_the_sweep_csv_of_one_run_a_simulation(tmp_path, capsys):
    """``--batch 3`` (two worker processes, and a Dask worker) against ``--batch 1``: the same sweep.csv apart
    from wall_s, and the batch said on stderr."""
    program = crossing_file(tmp_path)

    def sweep_csv(name: str, *extra: str) -> list[dict[str, str]]:
        out = tmp_path / name
        assert main(["sweep", str(program), "--vary", "safe_radius=0.3,0.35,0.4", "--vary", "c3z=0.005,0.02",
                     "--out", str(out), *extra]) == 0  # fmt: skip
        rows = sorted(rows_of(out / "sweep.csv"), key=lambda r: (r["safe_radius"], r["c3z"]))
        return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in rows]

    one = sweep_csv("one", "--batch", "1", "--workers", "1")
    assert "batch: 1 run(s) a simulation (--batch)" in capsys.readouterr().err
    assert len({r["max_mixup"] for r in one}) == 6
    assert sweep_csv("three", "--batch", "3", "--workers", "2") == one
    assert "batch: 3 run(s) a simulation (--batch)" in capsys.readouterr().err
    assert sweep_csv("default", "--workers", "1") == one
    assert "(core.studies.work.default_batch)" in capsys.readouterr().err
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as cluster:
        assert sweep_csv("dask", "--batch", "3", "--dask", cluster.scheduler_address) == one
