"""Neighbour search: the short cuts of the controller step give the answers of the plain searches, to the last bit."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from core.control.controller import CrossingController, interactions
from core.control.terms import collision_velocity
from core.geometry.neighbors import NEAREST_SAMPLE, Pairs, cross_group_pairs_within, nearest_pair, pairs_within
from core.model.scenario import Swarm
from tests.helpers import group, scenario


class CountingTree(scipy.spatial.cKDTree):
    """A k-d tree that counts the robots its nearest-neighbour searches start from."""

    queries = 0

    def query(self, x, *args, **kwargs):
        self.queries += len(np.atleast_2d(x))
        return super().query(x, *args, **kwargs)


def searched(z: np.ndarray) -> tuple[float, int, int]:
    """The definition: a k = 2 search from every robot; the first robot at the smallest distance, and
    its nearest other robot."""
    dist, idx = scipy.spatial.cKDTree(z).query(z, k=2)
    a = int(np.argmin(dist[:, 1]))
    b = int(idx[a, 1])
    return float(dist[a, 1]), min(a, b), max(a, b)


def _grids(spacing: float, side: int, shift: float) -> np.ndarray:
    """Two square grids, the second offset by half a cell: many pairs at exactly the same distance."""
    xs, ys = np.meshgrid(np.arange(side) * spacing, np.arange(side) * spacing)
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)
    return np.concatenate([grid, grid + [shift + spacing / 2, spacing / 2]])


def _both(z: np.ndarray, radius: float) -> tuple[tuple[float, int, int], tuple[float, int, int], int]:
    tree = CountingTree(z)
    fast = nearest_pair(z, tree, within=pairs_within(z, radius, tree), radius=radius)
    searched_from = tree.queries
    return fast, searched(z), searched_from


def test_nearest_pair_from_tied_grid_pairs_is_the_search_answer_without_a_search():
    # 0.5 m grids half a cell apart: hundreds of pairs at 0.5 / sqrt(2) m, as in bench/step.py.
    fast, searched_answer, searches = _both(_grids(0.5, 20, 0.0), 0.36)
    assert fast == searched_answer
    assert searches == 0


@pytest.mark.parametrize(
    "z",
    [
        np.array([[0.0, 0.0], [0.3, 0.0], [-0.3, 0.0]]),  # robot 0 equally near two others: the search decides
        np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [2.0, 0.0]]),  # coincident robots
        np.array([[0.0, 0.0], [0.36, 0.0], [5.0, 5.0]]),  # the closest pair exactly on the radius
        np.array([[0.0, 0.0], [2.0, 0.0]]),  # no pair within the radius
    ],
)
def test_nearest_pair_where_the_search_decides(z):
    fast, searched_answer, searches = _both(z, 0.36)
    assert fast == searched_answer
    assert 1 <= searches <= len(z) + 1  # from the robot in question (and a sample bounding the distance)


@pytest.mark.parametrize("shift", [0.0, 0.013])
def test_nearest_pair_with_no_pair_within_reach_searches_from_a_sample_not_from_every_robot(shift):
    # 1,250 robots, no pair within 0.3 m: a sample bounds the closest distance, the pairs within it are listed.
    z = _grids(0.8, 25, shift)
    tree = CountingTree(z)
    assert nearest_pair(z, tree, within=pairs_within(z, 0.3, tree), radius=0.3) == searched(z)
    assert tree.queries <= NEAREST_SAMPLE + 2


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 100_000),
    n=st.integers(2, 300),
    spread=st.sampled_from([0.5, 3.0, 20.0]),
    lattice=st.sampled_from([0.0, 0.05, 0.25]),
    radius=st.sampled_from([0.1, 0.36, 1.5]),
)
def test_nearest_pair_from_the_pairs_within_a_radius_is_the_search_answer(seed, n, spread, lattice, radius):
    rng = np.random.default_rng(seed)
    z = rng.uniform(-spread, spread, size=(n, 2))
    if lattice:  # snapped to a lattice: exact ties between distances
        z = np.round(z / lattice) * lattice
    fast, searched_answer, _ = _both(z, radius)
    assert fast == searched_answer


def test_select_by_mask_and_by_index_agree():
    rng = np.random.default_rng(3)
    z = rng.uniform(-3, 3, size=(200, 2))
    pairs = pairs_within(z, 1.0)
    mask = pairs.dist < 0.5
    by_mask, by_index = pairs.select(mask), pairs.select(np.flatnonzero(mask))
    for got, want in (
        (by_mask, by_index),
        (by_mask, Pairs(pairs.i[mask], pairs.j[mask], pairs.d[mask], pairs.dist[mask])),
    ):
        for a, b in zip((got.i, got.j, got.d, got.dist), (want.i, want.j, want.d, want.dist), strict=True):
            assert np.array_equal(a, b)


@pytest.mark.parametrize("n_per_group, groups", [(20, 2), (150, 2), (90, 3)])
def test_receding_pairs_dropped_keep_every_active_pair_and_the_force_bit_for_bit(n_per_group, groups):
    # Both paths of interactions(): all pairs at once (small swarms) and the k-d trees (> 128 robots).
    rng = np.random.default_rng(n_per_group * groups)
    side = int(np.ceil(np.sqrt(n_per_group)))
    xs, ys = np.meshgrid(np.arange(side) * 0.6, np.arange(side) * 0.6)
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)[:n_per_group].tolist()
    shifts = [(0.0, 0.0), (0.3, 0.3), (0.3, 0.0)][:groups]  # cross-group pairs 0.3 m apart and more
    sc = scenario(
        [group(f"g{g}", grid, start=shifts[g], graph="path") for g in range(groups)], params={"sense_radius": 1.5}
    )
    swarm = Swarm.from_scenario(sc)
    z = swarm.sigma + np.repeat(shifts, n_per_group, axis=0) + rng.uniform(-0.01, 0.01, size=(swarm.n_robots, 2))
    v = rng.normal(scale=0.3, size=z.shape)
    p = sc.params

    found = interactions(z, v, swarm, p)
    every = cross_group_pairs_within(z, swarm.group_start, p.sense_radius)
    every = every.select(every.dist < p.sense_radius)
    full = collision_velocity.cone(every.d, every.dist, v[every.i] - v[every.j], safe_radius=p.safe_radius)
    assert len(found.sensed) < len(every)  # receding pairs were dropped
    assert found.cone.active.sum() > 0
    want = every.select(full.active).as_array()
    got = found.sensed.select(found.cone.active).as_array()
    assert np.array_equal(got[np.lexsort(got.T[::-1])], want[np.lexsort(want.T[::-1])])
    kw = {"sense_radius": p.sense_radius, "robot_radius": p.robot_radius, "c2v": p.c2v}
    if swarm.n_robots > 128:  # same order as the full search: the same sums, to the last bit
        assert np.array_equal(got, want)
        assert np.array_equal(
            collision_velocity.force(swarm.n_robots, found.sensed, found.cone, **kw),
            collision_velocity.force(swarm.n_robots, every, full, **kw),
        )
    out = CrossingController(p, swarm)(z, v, z, np.zeros_like(v), np.zeros_like(v))
    assert np.array_equal(out.nv_active_pairs, got)


@pytest.mark.parametrize("sizes", [[(3, 3), (2, 4), (5, 1)], [(4, 4, 4), (6, 3, 3)]])
def test_a_small_swarm_lists_its_pairs_without_a_tree_each_swarm_its_own_groups(sizes):
    # Swarms of the same size whose robots are grouped differently: each one's sensed pairs join
    # robots of different groups of its own (what is computed once per swarm must be its own), every
    # approaching one of them within R_sense, by a plain double loop; no k-d tree was built.
    rng = np.random.default_rng(len(sizes))
    for split in sizes:
        groups = [group(f"g{g}", [[0.7 * k, 0.0] for k in range(m)], start=(0.0, 0.8 * g)) for g, m in enumerate(split)]
        sc = scenario(groups, params={"sense_radius": 4.0})
        swarm = Swarm.from_scenario(sc)
        z = swarm.sigma + np.repeat([(0.0, 0.8 * g) for g in range(len(split))], split, axis=0)
        v = rng.normal(scale=0.3, size=z.shape)
        found = interactions(z, v, swarm, sc.params)
        assert found.tree is None
        want = [
            (i, j)
            for i in range(swarm.n_robots)
            for j in range(i + 1, swarm.n_robots)
            if swarm.group_of[i] != swarm.group_of[j]
            and np.hypot(*(z[j] - z[i])) < sc.params.sense_radius
            and np.dot(z[j] - z[i], v[i] - v[j]) > 0.0
        ]
        assert found.sensed.as_array().tolist() == [list(p) for p in want]
        np.testing.assert_array_equal(found.cone.rel_vel, v[found.sensed.i] - v[found.sensed.j])
