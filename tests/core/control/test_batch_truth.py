"""A perceiving batch's true-state sets (core/control/batch_truth.py): every run's closest pair, N^z, the active
pairs of N^v and the pairs at a collision barrier equal what the run alone gets from
``core.control.controller.true_state`` (``interactions``), to the last bit and in its order, on states with
ties, contacts, robots inside R_safe and approaching or receding pairs; and no answer for a spread run."""

from __future__ import annotations

import numpy as np
import pytest

from core.control import controller
from core.control.batch_truth import TruthSearch
from core.model.scenario import Swarm
from tests.helpers import TRIANGLE, group, scenario


def program(sense_radius: float = 10.0):
    return scenario([group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [1.0, 0.0], [3.0, 1.6])],
                    duration=8.0, params={"sense_radius": sense_radius})  # fmt: skip


def states(rng, k: int, n: int, two_r: float = 0.24, safe: float = 0.36) -> tuple[np.ndarray, np.ndarray]:
    """k runs' states, robots within a metre (pairs inside R_safe and at 2r): run 1 with an exact tie of its
    closest pair, run 2 with a pair at 2r and one at R_safe exactly, run 3 with two robots at the same velocity."""
    z = rng.uniform(0.0, 1.0, (k, n, 2))
    v = rng.normal(0.0, 0.1, (k, n, 2))
    z[1] = [[0.0, 0.0], [0.25, 0.0], [0.5, 0.0], [0.0, 3.0], [1.0, 3.0], [2.0, 3.0]]  # 0-1 and 1-2 tie
    z[2] = [[0.0, 0.0], [two_r, 0.0], [0.0, safe], [0.5, 0.5], [1.0, 0.0], [1.0, 1.0]]
    v[3, 4] = v[3, 1]
    return z.reshape(-1, 2), v.reshape(-1, 2)


def alone_sets(z, v, swarm, params):
    found = controller.interactions(z, v, swarm, params)
    active = found.sensed.select(found.cone.active)
    return found, found.near.as_array(), active.as_array()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_runs_sets_equal_the_run_alone(seed):
    sc = program()
    swarm = Swarm.from_scenario(sc)
    n, k = swarm.n_robots, 6
    z, v = states(np.random.default_rng(seed), k, n, sc.params.collision_distance, sc.params.safe_radius)
    truth = TruthSearch(swarm.group_of).find(z, v, sc.params)
    assert truth is not None
    reach = max(sc.params.safe_radius, sc.params.collision_distance)
    seen_active = 0
    for a in range(k):
        rows = slice(a * n, (a + 1) * n)
        found, near, active = alone_sets(z[rows], v[rows], swarm, sc.params)
        assert tuple(truth.nearest[a].tolist()) == found.nearest, a
        for pairs, alone in ((truth.nz_pairs, near), (truth.nv_pairs, active)):  # run by run, each in its order
            np.testing.assert_array_equal(pairs[pairs[:, 0] // n == a] - a * n, alone.reshape(-1, 2))
        assert (np.diff(truth.nz_pairs[:, 0] // n) >= 0).all() and (np.diff(truth.nv_pairs[:, 0] // n) >= 0).all()
        own = truth.pairs_of(a, reach)
        for name in ("i", "j", "d", "dist"):
            np.testing.assert_array_equal(getattr(own, name), getattr(found.pairs, name), err_msg=name)
        seen_active += len(active)
    assert seen_active, "the states must have active pairs in the cone"
    assert truth.nearest[1, 1:].tolist() == [0, 1]  # the tie: the first pair listed
    assert truth.nearest[2, 0] == sc.params.collision_distance


def test_a_spread_run_is_left_to_the_batch_search():
    """R_sense under half a run's extent: the run alone searches k-d trees, so no sets are given."""
    sc = program(sense_radius=1.0)
    swarm = Swarm.from_scenario(sc)
    n = swarm.n_robots
    rng = np.random.default_rng(3)
    z, v = rng.uniform(0.0, 1.0, (3 * n, 2)), rng.normal(0.0, 0.1, (3 * n, 2))
    search = TruthSearch(swarm.group_of)
    assert search.find(z, v, sc.params) is not None  # every run within a metre: not spread
    z[n + 2] = [2.2, 0.5]  # run 1 spans 2.2 m > 2 R_sense; its pairs are farther than 2 R_sense, not its extent
    assert search.find(z, v, sc.params) is None
    z[n + 2] = [1.9, 1.9]  # the pairs farther than 2 R_sense (2.2 m along the diagonal), the extent under it
    assert np.hypot(*(z[n + 2] - z[n : 2 * n].min(axis=0))) > 2.0
    assert search.find(z, v, sc.params) is not None
