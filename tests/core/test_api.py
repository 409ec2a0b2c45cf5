"""The Python API a notebook or the designer uses: load, simulate with a callback, read the arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial.distance import pdist

import core

EXPERIMENT = Path(__file__).resolve().parents[2] / "scenarios" / "experiment.json"


def test_load_simulate_with_callback_and_read_arrays(tmp_path):
    scenario = core.load_scenario(EXPERIMENT)
    seen: list = []  # (k, z, measurement) of every state, as the callback saw them
    run = core.simulate(
        scenario, duration=5.0, on_step=lambda info: seen.append((info.k, info.z.copy(), info.measurement))
    )
    assert run.completed and run.n_states == 51 and len(seen) == 51
    n = sum(g.size for g in scenario.groups)
    assert run.z.shape == (51, n, 2) and run.u.shape == (50, n, 2)
    assert run.mixup_per_group.shape == (51, len(scenario.groups))
    # The callback saw every state as the run recorded it, and its measurements are those of that
    # state: recomputed here from the recorded positions (distances, eq. (8)'s error, and the mix-up
    # entries of condition (6) from each group's graph edges and formation offsets).
    assert [k for k, _, _ in seen] == list(range(51))
    z, z_d = run.z, run.z_d
    np.testing.assert_array_equal(np.stack([z_k for _, z_k, _ in seen]), z)
    measured = [m for _, _, m in seen]
    np.testing.assert_allclose([m.min_distance for m in measured], [pdist(z_k).min() for z_k in z], rtol=1e-12)
    error = np.sqrt(((z - z_d) ** 2).sum(axis=(1, 2)))
    np.testing.assert_allclose([m.tracking_error for m in measured], error, rtol=1e-12)
    mixup = np.zeros((51, len(scenario.groups)))
    first = 0
    for g, group in enumerate(scenario.groups):
        shifted = z[:, first : first + group.size] - group.formation  # z_ij - sigma_ij, (S, m, 2)
        entry = np.zeros_like(shifted)
        for a, b in group.edges:
            entry[:, a] += shifted[:, a] - shifted[:, b]
            entry[:, b] += shifted[:, b] - shifted[:, a]
        mixup[:, g] = np.abs(entry).max(axis=(1, 2))
        first += group.size
    np.testing.assert_allclose(np.stack([m.mixup_per_group for m in measured]), mixup, rtol=1e-9, atol=1e-15)
    np.testing.assert_array_equal(run.mixup_per_group, np.stack([m.mixup_per_group for m in measured]))
    assert core.summarize(run)["n_steps"] == 50
    core.write_run(run, tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "record", "scenario.json", "summary.json", "timeline.csv", "timeline.parquet",
    ]  # fmt: skip
