"""The ORCA baseline (RVO2 through pyrvo) on the same choreography as the crossing controller."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial

import core
from core.checks import dynamic
from core.control.orca import preferred_velocity
from core.control.terms import formation
from core.errors import ScenarioError
from core.studies import compare
from tests.helpers import TRIANGLE, document, group

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


def test_on_the_experiment_orca_avoids_collisions_but_mixes_the_formation_about_five_times_more():
    """The paper's Experiment 2 (Sec. 5.1.2, Fig. 9): RVO avoided collisions, but its mix-up index
    exceeded eps = 0.1 and was about five times the proposed method's.

    At the experiment preset's ORCA setting (max_speed 0.1 m/s, the pace of the crossing controller,
    whose robots peak at 0.08 m/s on this preset; neighbor_dist = R_sense = 10 m; time_horizon 5 s;
    K_p = I as the paper states). Measured from positions, not from the run's own records.
    """
    scenario = core.load_scenario(SCENARIOS / "experiment.json")
    assert (scenario.orca.kp, scenario.orca.max_speed, scenario.orca.time_horizon) == (1.0, 0.1, 5.0)
    assert scenario.orca.neighbor_dist == scenario.params.sense_radius
    crossing, orca, table = compare.compare(scenario)
    p = scenario.params
    assert orca.completed and crossing.completed

    def max_mixup(run):
        return max(float(np.abs(formation.mixup(run.swarm.laplacian, z, run.swarm.sigma)).max()) for z in run.z)

    def min_distance(run):
        return min(float(scipy.spatial.distance.pdist(z).min()) for z in run.z)

    orca_mix, crossing_mix = max_mixup(orca), max_mixup(crossing)
    assert orca_mix > p.epsilon, f"ORCA max mix-up {orca_mix:.4g} m is not above eps"
    assert crossing_mix < p.epsilon
    assert orca_mix / crossing_mix >= 4.0, f"ratio ORCA / crossing max mix-up = {orca_mix / crossing_mix:.2f}"
    assert min_distance(orca) >= p.collision_distance, f"ORCA collides: {min_distance(orca):.9g} m < 2r"
    # What the comparison table and the flags report agrees with the recomputed figures.
    assert abs(table["mixup_ratio_orca_to_crossing"] - orca_mix / crossing_mix) < 1e-9
    flags = dynamic.dynamic_checks(orca)
    assert not [f for f in flags if f.check == "(7)"]
    assert [f for f in flags if f.check == "(6)"]


def test_orca_timeline_positions_follow_its_velocity_commands(tmp_path):
    scenario = dataclasses.replace(core.load_scenario(SCENARIOS / "experiment.json"), controller="orca")
    run = core.simulate(scenario, duration=20.0)
    core.write_run(run, tmp_path)
    lines = (tmp_path / "timeline.csv").read_text().splitlines()
    assert lines[0] == core.files.run_writer.TIMELINE_HEADER
    rows = np.array([[float(x) for i, x in enumerate(line.split(",")) if i not in (1, 2)] for line in lines[1:]])
    rows = rows.reshape(200, 6, 15)
    z, v, u, cmd = rows[..., 1:3], rows[..., 3:5], rows[..., 5:7], rows[..., 7:9]
    ts = scenario.params.control_period
    np.testing.assert_allclose(z[1:], z[:-1] + ts * cmd[:-1], atol=1e-6)  # RVO2 moves at the new velocity
    np.testing.assert_allclose(cmd, v + ts * u, atol=1e-12)  # u is the implied acceleration
    assert np.abs(v).max() > 0.05  # it moved (max_speed 0.1 m/s)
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
