"""Tuning sweeps: parsing, the product, one combination's row against a direct run, the heat map's
text (``massgame sweep`` itself, with its processes, reruns and Dask: tests/app/test_sweep_cli.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.studies import sweep
from tests.helpers import crossing_file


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


def test_a_sweep_result_matches_a_direct_run(tmp_path):
    import core

    path = crossing_file(tmp_path)
    doc = json.loads(path.read_text())
    row = sweep.run_combination(core.files.scenario_file.to_document(core.load_scenario(path)), {"safe_radius": 0.4})
    direct = core.simulate(core.files.scenario_file.scenario_from_data({**doc, "params": {"safe_radius": 0.4}}))
    assert row["max_mixup"] == pytest.approx(float(direct.mixup.max()))
    assert row["min_distance"] == pytest.approx(float(direct.min_distance.min()))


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


def without_wall(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in rows]


def test_a_batched_sweep_gives_the_rows_of_one_run_a_simulation(tmp_path):
    """``TASK.batch``: the combinations stepped as one swarm (each with its own radii, gains and control period:
    those that share a batch batched, the others alone), a refused one refused; the rows of ``run_combination``
    to the last digit apart from ``wall_s``."""
    from core.files import scenario_file
    from core.studies.runner import InlineRunner

    document = scenario_file.to_document(scenario_file.load_scenario("scenarios/simulation1.json"))
    document["duration"] = 30.0
    combos = sweep.combinations([("safe_radius", [0.3, 0.4, 0.5]), ("sense_radius", [1.0, 10.0])])
    combos += [{"safe_radius": 0.35, "sense_radius": 2.0, "c1z": 0.05}, {"safe_radius": 0.4, "control_period": 0.05},
               {"safe_radius": 0.4, "control_period": 0.05, "c3v": 0.4}, {"safe_radius": 0.4, "robot_radius": 1.5}]
    alone = [sweep.run_combination(document, c) for c in combos]
    assert "refused" in alone[-1]["stop"] and len({r["max_mixup"] for r in alone}) > 5
    assert without_wall(sweep.TASK.batch(document, combos)) == without_wall(alone)
    with InlineRunner() as runner:
        rows = list(runner.results(sweep.TASK, document, combos, batch=4))
    assert without_wall(rows) == without_wall(alone)
