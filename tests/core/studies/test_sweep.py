"""Tuning sweeps: parsing, the product, results appended as they arrive, reruns that skip what is done,
local processes and a Dask LocalCluster on loopback."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from core.studies import sweep
from tests.helpers import TRIANGLE, document, group


def test_parse_vary_ranges_and_lists():
    assert sweep.parse_vary("safe_radius=0.30:0.50:5") == ("safe_radius", [0.3, 0.35, 0.4, 0.45, 0.5])
    assert sweep.parse_vary("sense_radius=1,2,5,10") == ("sense_radius", [1.0, 2.0, 5.0, 10.0])
    assert sweep.parse_vary("c2v=0.001:0.001:1") == ("c2v", [0.001])


@pytest.mark.parametrize(
    "text, message",
    [("radius=1,2", "unknown parameter"), ("safe_radius", "expected NAME="), ("safe_radius=a,b", "could not convert"),
     ("safe_radius=1:2:0", "count must be"), ("safe_radius=-1,1", "positive")],
)  # fmt: skip
def test_parse_vary_errors_name_the_problem(text, message):
    with pytest.raises(sweep.SweepError, match=message):
        sweep.parse_vary(text)


def test_combinations_are_the_cartesian_product():
    combos = sweep.combinations([("safe_radius", [0.3, 0.4]), ("sense_radius", [1.0, 2.0, 5.0])])
    assert len(combos) == 6 and {"safe_radius": 0.4, "sense_radius": 5.0} in combos
    with pytest.raises(sweep.SweepError, match="twice"):
        sweep.combinations([("c1z", [1.0]), ("c1z", [2.0])])


def scenario_file(tmp_path: Path) -> Path:
    doc = document([group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=40.0)
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    return path


def rows_of(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_local_sweep_appends_rows_and_a_rerun_skips_them(tmp_path, capsys):
    out = tmp_path / "sweep"
    args = ["sweep", str(scenario_file(tmp_path)), "--vary", "safe_radius=0.3,0.4", "--vary", "sense_radius=1,10",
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


def test_a_sweep_result_matches_a_direct_run(tmp_path):
    import core

    path = scenario_file(tmp_path)
    doc = json.loads(path.read_text())
    row = sweep.run_combination(core.files.scenario_file.to_document(core.load_scenario(path)), {"safe_radius": 0.4})
    direct = core.simulate(core.files.scenario_file.scenario_from_data({**doc, "params": {"safe_radius": 0.4}}))
    assert row["max_mixup"] == pytest.approx(float(direct.mixup.max()))
    assert row["min_distance"] == pytest.approx(float(direct.min_distance.min()))


def test_sweep_on_a_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        out = tmp_path / "dask"
        code = main(["sweep", str(scenario_file(tmp_path)), "--vary", "c3z=0.005,0.01", "--out", str(out),
                     "--dask", cluster.scheduler_address])  # fmt: skip
    assert code == 0
    rows = rows_of(out / "sweep.csv")
    assert sorted(r["c3z"] for r in rows) == ["0.005", "0.01"]


def test_bad_vary_on_the_command_line_exits_2(tmp_path, capsys):
    assert main(["sweep", str(scenario_file(tmp_path)), "--vary", "gain=1,2", "--out", str(tmp_path / "x")]) == 2
    assert "unknown parameter 'gain'" in capsys.readouterr().err


def test_sweep_png_writes_readable_text_on_dark_cells(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image

    cmap = matplotlib.colormaps[sweep.HEAT_MAP]
    for end in (0.0, 1.0):  # dark red (fails), dark green (holds)
        shade = cmap(end)
        assert sweep.text_color(shade) == "white" and sweep.contrast(shade, (1, 1, 1)) >= 4.5
    assert sweep.text_color(cmap(0.5)) == "black"  # the yellow middle
    rows = [
        {"a": 1.0, "b": 1.0, "all_hold": "False", "max_mixup": 0.123},
        {"a": 2.0, "b": 1.0, "all_hold": "True", "max_mixup": 0.045},
    ]
    image = matplotlib.image.imread(sweep.plot(rows, ["a", "b"], tmp_path / "sweep.png"))[..., :3]
    for end in (0.0, 1.0):
        cell = np.all(np.abs(image - np.array(cmap(end)[:3])) < 0.02, axis=2)
        ys, xs = np.nonzero(cell)
        inside = image[ys.min() : ys.max() + 1, xs.min() : xs.max() + 1]
        assert inside.min(axis=2).max() > 0.9, f"no light text in the cell of {end}"
