"""The batch's pair search at the edges of its pre-filter (core/control/batch_search.py): each run's sets and
closest pair from ``BatchSearch.interactions`` equal the run's own search (``core.control.controller.interactions``)
to the last bit.

A run that lists every pair alone takes its closest pair as the first of the least L = np.hypot(x, y); the batch
computes L only for the pairs within 1e-12 of the least x^2 + y^2 (``Closest``). The states here put two pairs
within an ulp of each other where x^2 + y^2 and L order them differently, at 0.5 m and where x^2 + y^2 is
subnormal (``TINY_SQ``)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.control.batch_search import BatchSearch
from core.control.controller import interactions
from core.control.run_params import RunParams
from core.files import scenario_file
from core.geometry.neighbors import Pairs
from core.model.scenario import Swarm

SENSE = (1.0, 2.0, 5.0, 10.0)


def program():
    return scenario_file.load_scenario("scenarios/simulation1.json")


def disordered_pair(rng, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Two vectors of about ``length`` (the first at 0-45 degrees, the second at 90-135) whose x^2 + y^2 and
    np.hypot order differently (the first pair's least by one, the second's by the other); where x^2 + y^2 is
    subnormal, with the two x^2 + y^2 more than 1e-12 apart (beyond the window of ``Closest``)."""
    for _ in range(200):
        a = rng.uniform(0.0, np.pi / 4, 4096)
        b = rng.uniform(np.pi / 2, 3 * np.pi / 4, 4096)
        scale = length * rng.uniform(1.0, 1.0 + 1e-13, 4096)
        da = np.stack([scale * np.cos(a), scale * np.sin(a)], axis=1)
        db = np.stack([length * np.cos(b), length * np.sin(b)], axis=1)
        sq_a, sq_b = da[:, 0] * da[:, 0] + da[:, 1] * da[:, 1], db[:, 0] * db[:, 0] + db[:, 1] * db[:, 1]
        h_a, h_b = np.hypot(da[:, 0], da[:, 1]), np.hypot(db[:, 0], db[:, 1])
        # pair (0, 1) comes before (0, 2): argmin takes the first on a tie
        by_sq = np.where(sq_a <= sq_b, 0, 1)
        by_l = np.where(h_a <= h_b, 0, 1)
        apart = np.abs(sq_a - sq_b) > 1e-12 * np.minimum(sq_a, sq_b) if length < 1e-150 else True
        hit = np.flatnonzero((by_sq != by_l) & apart)
        if hit.size:
            return da[hit[0]], db[hit[0]]
    raise AssertionError(f"no pair of vectors of {length} ordered differently by x^2 + y^2 and np.hypot")


def state(rng, length: float):
    """simulation1's 48 robots: robot 0 at the origin, robots 1 and 2 about ``length`` from it (the two
    closest pairs, ordered differently by x^2 + y^2 and L), the others on a 1 m lattice 2 m away."""
    sc = program()
    n = sum(g.size for g in sc.groups)
    da, db = disordered_pair(rng, length)
    lattice = np.stack(np.meshgrid(np.arange(9.0), np.arange(5.0)), axis=-1).reshape(-1, 2)[: n - 3]
    z = np.concatenate([[[0.0, 0.0]], [da], [-db], 2.0 + lattice])
    v = rng.normal(size=(n, 2))
    return sc, z, v


def run_pairs(pairs: Pairs, a: int, n: int) -> Pairs:
    keep = np.flatnonzero(pairs.i // n == a)
    return Pairs(pairs.i[keep] - a * n, pairs.j[keep] - a * n, pairs.d[keep], pairs.dist[keep])


def assert_sets_equal(got: Pairs, alone: Pairs, label: str, ordered: bool) -> None:
    def rows(p: Pairs):
        out = [(i, j, *d, x) for i, j, d, x in zip(p.i.tolist(), p.j.tolist(), p.d.tolist(), p.dist.tolist(),
                                                    strict=True)]  # fmt: skip
        return out if ordered else sorted(out)

    assert rows(got) == rows(alone), label


@pytest.mark.parametrize("keep_pair_order", [True, False])
@pytest.mark.parametrize("length", [0.5, 1e-161])
@pytest.mark.parametrize("seed", range(4))
def test_the_closest_pair_of_two_an_ulp_apart_is_the_runs_own(seed, length, keep_pair_order):
    rng = np.random.default_rng(seed)
    sc, z, v = state(rng, length)
    swarm = Swarm.from_scenario(sc)
    n = swarm.n_robots
    params = [dataclasses.replace(sc.params, sense_radius=s, safe_radius=r) for s in SENSE for r in (0.3, 0.5)]
    k = len(params)
    found = BatchSearch(swarm, keep_pair_order=keep_pair_order).interactions(
        np.tile(z, (k, 1)), np.tile(v, (k, 1)), RunParams(params, n), params
    )
    for a, p in enumerate(params):
        alone = interactions(z, v, swarm, p)
        label = f"R_sense {p.sense_radius}, R_safe {p.safe_radius}"
        assert found.nearest[a] == alone.nearest, label
        assert_sets_equal(run_pairs(found.near, a, n), alone.near, label, keep_pair_order)
        assert_sets_equal(run_pairs(found.sensed, a, n), alone.sensed, label, True)
    if length == 0.5:  # the every-pair runs' closest pair is the one L says, not x^2 + y^2
        every = [a for a, p in enumerate(params) if not found.spread[a]]
        assert every and all(found.nearest[a][1:] == found.nearest[every[0]][1:] for a in every)
