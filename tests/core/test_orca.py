"""The ORCA baseline (RVO2 through pyrvo) on the same choreography as the crossing controller."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import core
from core import compare, run_checks
from core.errors import ScenarioError
from core.orca import preferred_velocity
from tests.helpers import TRIANGLE, document, group

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def test_on_the_experiment_orca_mixes_the_formation_more_than_the_crossing_controller():
    """The paper's Experiment 2: RVO avoided collisions but its mix-up exceeded eps, ~5x the proposed one."""
    scenario = core.load_scenario(SCENARIOS / "experiment.json")
    crossing, orca, table = compare.compare(scenario)
    p = scenario.params
    ratio = table["mixup_ratio_orca_to_crossing"]
    flags = run_checks.dynamic_checks(orca)
    collisions = [f for f in flags if f.check == "(7)"]
    # ORCA avoids overlap at these settings, or the overlap is reported as a collision flag.
    assert orca.min_distance.min() >= p.collision_distance - run_checks.COLLISION_TOLERANCE or collisions
    assert orca.mixup.max() > p.epsilon, f"ORCA max mix-up {orca.mixup.max():.4g} m"
    assert ratio >= 2.0, f"measured ratio ORCA / crossing max mix-up = {ratio:.2f} (the paper saw about 5)"
    assert any(f.check == "(6)" for f in flags)  # the mix-up above eps is flagged
    assert orca.completed and crossing.completed


def test_orca_timeline_positions_follow_its_velocity_commands(tmp_path):
    scenario = dataclasses.replace(core.load_scenario(SCENARIOS / "experiment.json"), controller="orca")
    run = core.simulate(scenario, duration=20.0)
    core.write_run(run, tmp_path)
    lines = (tmp_path / "timeline.csv").read_text().splitlines()
    assert lines[0] == core.export.TIMELINE_HEADER
    rows = np.array([[float(x) for i, x in enumerate(line.split(",")) if i not in (1, 2)] for line in lines[1:]])
    rows = rows.reshape(200, 6, 15)
    z, v, u, cmd = rows[..., 1:3], rows[..., 3:5], rows[..., 5:7], rows[..., 7:9]
    ts = scenario.params.control_period
    np.testing.assert_allclose(z[1:], z[:-1] + ts * cmd[:-1], atol=1e-6)  # RVO2 moves at the new velocity
    np.testing.assert_allclose(cmd, v + ts * u, atol=1e-12)  # u is the implied acceleration
    assert np.abs(v).max() > 0.1
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["controller"] == "orca"


def test_preferred_velocity_is_the_papers_clipped_feedback():
    z = np.array([[0.0, 0.0], [1.0, 1.0]])
    z_d = np.array([[0.1, 0.0], [5.0, 1.0]])
    pref = preferred_velocity(z, z_d, np.zeros((2, 2)), kp=1.0, max_speed=0.5)
    np.testing.assert_allclose(pref, [[0.1, 0.0], [0.5, 0.0]])


@pytest.mark.parametrize(
    "orca, place",
    [
        ({"time_horizon": 0.0}, "orca.time_horizon"),
        ({"neighbor_dist": -1.0}, "orca.neighbor_dist"),
        ({"max_neighbors": 0}, "orca.max_neighbors"),
        ({"max_speed": 0}, "orca.max_speed"),
        ({"radius": 0.1}, "orca.radius"),
    ],
)
def test_bad_orca_parameters_are_rejected_with_their_place(orca, place):
    doc = document([group("a", TRIANGLE, [0, 0])], controller="orca", orca=orca)
    with pytest.raises(ScenarioError) as info:
        core.parse_scenario(json.dumps(doc))
    assert [p.place for p in info.value.problems] == [place], info.value


def test_negative_robot_radius_is_rejected():
    doc = document([group("a", TRIANGLE, [0, 0])], controller="orca", params={"robot_radius": -0.12})
    with pytest.raises(ScenarioError, match="params.robot_radius"):
        core.parse_scenario(json.dumps(doc))
