"""The Python API a notebook or the designer uses: load, simulate with a callback, read the arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import core

EXPERIMENT = Path(__file__).resolve().parents[2] / "scenarios" / "experiment.json"


def test_load_simulate_with_callback_and_read_arrays(tmp_path):
    scenario = core.load_scenario(EXPERIMENT)
    seen: list[float] = []
    run = core.simulate(scenario, duration=5.0, on_step=lambda info: seen.append(info.measurement.min_distance))
    assert run.completed and run.n_states == 51 and len(seen) == 51
    np.testing.assert_array_equal(np.array(seen), run.min_distance)
    n = sum(g.size for g in scenario.groups)
    assert run.z.shape == (51, n, 2) and run.u.shape == (50, n, 2)
    assert run.mixup_per_group.shape == (51, len(scenario.groups))
    assert core.summarize(run)["n_steps"] == 50
    core.write_run(run, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "record", "scenario.json", "summary.json", "timeline.csv", "timeline.parquet",
    ]
