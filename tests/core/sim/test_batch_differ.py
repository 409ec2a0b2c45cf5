"""A batch of runs that differ (core/sim/batch.py): each run with its own parameters (gains, radii, eps, limits),
its own plan (waypoint times staggered, storyboard), its own graphs and its own duration gives every run the
numbers it gets alone (``simulate``), to the last bit: every recorded state, the stop and the summary."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.checks.summary import summarize
from core.files import scenario_file
from core.model.params import RobotLimits
from core.sim.batch import Member, batchable, share_key, simulate_batch
from core.sim.stepper import simulate
from tests.core.sim.test_batch import RECORDED, assert_same_run
from tests.helpers import TRIANGLE, group, scenario

PRESETS = {"experiment": 50.0, "simulation1": 30.0, "morph-breaks-a4": 40.0, "fig2-crossing": 30.0}


def preset(name: str, duration: float):
    return dataclasses.replace(scenario_file.load_scenario(f"scenarios/{name}.json"), duration=duration)


def staggered(sc, step: float):
    """Group g waits at its start until (g + 1) step s, then its waypoints, all later by that (its own plan);
    a storyboard's pictures later by step s."""
    groups = []
    for gi, g in enumerate(sc.groups):
        wait = step * (gi + 1)
        times = np.concatenate([[0.0], g.path.times + wait])
        points = np.concatenate([g.start[None, :], g.path.points])
        keys = g.keys[:1] + tuple(dataclasses.replace(k, time=k.time + step) for k in g.keys[1:])
        path = dataclasses.replace(g.path, times=times, points=points)
        groups.append(dataclasses.replace(g, path=path, keys=keys))
    return dataclasses.replace(sc, groups=tuple(groups))


def chained(sc):
    """Every group's graph a chain 0-1-2-... (its own Laplacian)."""
    groups = []
    for g in sc.groups:
        edges = np.array([[a, a + 1] for a in range(g.size - 1)], np.int64).reshape(-1, 2)
        groups.append(dataclasses.replace(g, graph=edges.tolist(), edges=edges))
    return dataclasses.replace(sc, groups=tuple(groups))


def variants(sc):
    p = sc.params
    return [
        sc,
        dataclasses.replace(sc, params=dataclasses.replace(p, safe_radius=p.safe_radius * 1.25, c1z=p.c1z * 3.0,
                                                           c2z=p.c2z * 7.0)),  # fmt: skip
        dataclasses.replace(sc, params=dataclasses.replace(p, sense_radius=1.3, epsilon=p.epsilon * 0.8, c2v=p.c2v * 5,
                                                           c3z=p.c3z * 2.0, c3v=p.c3v * 0.5)),  # fmt: skip
        staggered(sc, 3.0),
        dataclasses.replace(staggered(sc, 1.7), duration=sc.duration * 0.6,
                            params=dataclasses.replace(p, c1v=p.c1v * 1.5, robot_radius=p.robot_radius * 0.9)),
        dataclasses.replace(sc, robot=RobotLimits(max_speed=0.25, max_accel=0.08, saturate=True)),
        chained(dataclasses.replace(sc, params=dataclasses.replace(p, epsilon=p.epsilon * 1.3))),
        dataclasses.replace(sc, params=dataclasses.replace(p, epsilon=p.epsilon * 0.2)),  # may stop at (6)
    ]  # fmt: skip


@pytest.mark.parametrize("name", list(PRESETS))
def test_runs_that_differ_each_equal_alone(name):
    runs = variants(preset(name, PRESETS[name]))
    assert all(batchable(sc) for sc in runs) and len({share_key(sc) for sc in runs}) == 1
    alone = [simulate(sc) for sc in runs]
    batched = simulate_batch([Member(sc) for sc in runs], record=True)
    assert len({len(r.t) for r in alone}) >= 2  # durations (or stops) differ
    for one, other in zip(alone, batched, strict=True):
        assert_same_run(one, other, RECORDED)
        assert summarize(one) == summarize(other)


def test_runs_that_differ_without_a_timeline_equal_alone():
    """A sweep's runs (record=False): the summary and the per-state measurements."""
    runs = variants(preset("experiment", 40.0))[1:]
    alone = [simulate(sc, record=False) for sc in runs]
    batched = simulate_batch([Member(sc) for sc in runs])
    for one, other in zip(alone, batched, strict=True):
        assert_same_run(one, other, RECORDED[:6])
        assert summarize(one) == summarize(other)


def test_share_key_says_what_can_share_a_batch():
    sc = preset("experiment", 10.0)
    p = sc.params
    assert share_key(sc) == share_key(dataclasses.replace(sc, params=dataclasses.replace(p, safe_radius=0.5)))
    assert share_key(sc) == share_key(staggered(sc, 2.0)) == share_key(dataclasses.replace(sc, duration=3.0))
    assert share_key(sc) != share_key(dataclasses.replace(sc, params=dataclasses.replace(p, control_period=0.05)))
    other = scenario([group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6])], duration=4.0)
    assert share_key(other) is not None and share_key(other) != share_key(sc)
    rk4 = dataclasses.replace(sc, integration=dataclasses.replace(sc.integration, method="rk4"))
    assert share_key(rk4) is None and not batchable(rk4)
    with pytest.raises(ValueError, match="cannot share a batch"):
        simulate_batch([Member(sc), Member(other)])


def test_perceiving_runs_with_different_parameters_are_refused_with_a_message():
    from core.control.perception import Perturbation
    from core.studies import robustness

    sc = preset("experiment", 5.0)
    perturbation = Perturbation(placement=0.01, sense_position=0.005)
    one = Member(*robustness.prepared(sc, perturbation, 11, 0))
    wider = dataclasses.replace(sc, params=dataclasses.replace(sc.params, safe_radius=0.45))
    other = Member(*robustness.prepared(wider, perturbation, 11, 1))
    with pytest.raises(ValueError, match="perceiving runs of a batch must share their parameters"):
        simulate_batch([one, other])
