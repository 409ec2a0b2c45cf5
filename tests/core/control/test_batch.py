"""The batch's pair search (core/control/batch.py): every run's controller output at one state, with its pairs
found for the whole batch at once, equals the run's own controller at that state to the last bit: the input and
each term of it, N^z and the active cone's pairs in the run's own order, the closest pair.

The runs are simulation1's 48 robots (four groups of 12) with the sweep's radii: R_sense of 1 and 2 m leave a
spread swarm to its own k-d trees alone (the batch reproduces their order), 5 and 10 m list every pair."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.control.batch import BatchController
from core.control.controller import CrossingController
from core.control.law import Plan
from core.files import scenario_file
from core.model.scenario import Swarm

SENSE = (1.0, 2.0, 5.0, 10.0)
SAFE = (0.3, 0.4, 0.5)


def program():
    return scenario_file.load_scenario("scenarios/simulation1.json")


def controllers(sc, swarm):
    params = [dataclasses.replace(sc.params, sense_radius=s, safe_radius=r) for s in SENSE for r in SAFE]
    return [CrossingController(p, swarm, sc.robot) for p in params]


def packed(rng, n: int, spacing: float, jitter: float, *, exact: bool = False, rows: int = 4) -> np.ndarray:
    """n robots on a lattice of the spacing (each moved by up to ``jitter``), in a random order (the
    groups mixed): every pair farther apart than spacing - 2 jitter. ``exact``: the lattice itself, whose
    equal distances tie the closest pair."""
    across = int(np.ceil(n / rows))  # four rows: a long swarm, so R_sense of 1 m leaves it spread
    lattice = np.stack(np.meshgrid(np.arange(across), np.arange(rows)), axis=-1).reshape(-1, 2)
    cells = lattice[rng.permutation(len(lattice))[:n]]
    z = 3.0 + spacing * cells.astype(np.float64)
    return z if exact else z + rng.uniform(-jitter, jitter, z.shape)


def assert_each_equals_alone(members, swarm, z, v, keep_pair_order=True):
    """Every member's output at (z, v) from the batch against its own controller (the plan sigma = z: no
    mix-up, so no formation barrier; the collision terms and the searches are what differ). Without
    ``keep_pair_order`` (no record), N^z may come in another order: the same pairs."""
    n, k = swarm.n_robots, len(members)
    rng = np.random.default_rng(7)
    z_d, v_d, u_d = (rng.normal(size=(n, 2)) for _ in range(3))
    batch = BatchController(swarm, members, keep_pair_order=keep_pair_order)
    zb, vb = np.tile(z, (k, 1)), np.tile(v, (k, 1))
    plan = Plan(0.0, np.tile(z_d, (k, 1)), np.tile(v_d, (k, 1)), np.tile(u_d, (k, 1)), zb.copy())
    result = batch.control(0, zb, vb, plan)
    assert not result.failed
    for m, controller in enumerate(members):
        alone = controller.control(z, v, Plan(0.0, z_d, v_d, u_d, z.copy()))
        out = result.outputs[m]
        label = f"R_sense {controller.params.sense_radius}, R_safe {controller.params.safe_radius}"
        np.testing.assert_array_equal(out.u, alone.u, err_msg=label)
        for term in alone.terms:  # each term too: a last bit a larger term would round away
            np.testing.assert_array_equal(out.terms[term], alone.terms[term], err_msg=f"{label}: {term}")
        if keep_pair_order:
            np.testing.assert_array_equal(out.nz_pairs, alone.nz_pairs, err_msg=label)
        else:
            assert sorted(map(tuple, out.nz_pairs.tolist())) == sorted(map(tuple, alone.nz_pairs.tolist())), label
        np.testing.assert_array_equal(out.nv_active_pairs, alone.nv_active_pairs, err_msg=label)
        assert out.nearest == alone.nearest, label
        np.testing.assert_array_equal(out.saturated, alone.saturated, err_msg=label)


@pytest.mark.parametrize("keep_pair_order", [True, False])
@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("spacing", [0.3, 0.42, 0.6, 0.9])
def test_each_run_of_a_batch_finds_and_sums_its_pairs_as_alone(seed, spacing, keep_pair_order):
    """Packed (many robots with three pairs or more in N^z on one side, whose order changes the sums: up to
    eight in N^z at a spacing of 0.3 m) and looser swarms."""
    sc = program()
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(seed)
    z = packed(rng, swarm.n_robots, spacing, min(0.08, (spacing - 0.25) / 2))  # every pair beyond 2r
    v = rng.normal(scale=0.3, size=z.shape)
    members = controllers(sc, swarm)
    extent = float(np.ptp(z, axis=0).max())
    assert any(c.params.sense_radius < 0.5 * extent for c in members)  # some runs are spread
    assert_each_equals_alone(members, swarm, z, v, keep_pair_order)


@pytest.mark.parametrize("keep_pair_order", [True, False])
def test_ties_and_pairs_on_a_radius_equal_alone(keep_pair_order):
    """Lattices (every closest distance tied; pairs exactly R_safe = 0.5 m, R_sense = 1 or 2 m apart)."""
    sc = program()
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(3)
    members = controllers(sc, swarm)
    for spacing, rows in ((0.5, 4), (1.0, 4), (0.75, 4), (0.5, 7), (1.0, 7), (0.75, 7)):
        z = packed(rng, swarm.n_robots, spacing, 0.0, exact=True, rows=rows)
        v = rng.normal(scale=0.3, size=z.shape)
        assert_each_equals_alone(members, swarm, z, v, keep_pair_order)


def clusters(rng, n: int) -> np.ndarray:
    """Twelve clusters 1.5 m apart, each one robot of every group: a centre and three robots 0.45 m from it
    (0.78 m from each other), so that the centre has exactly three pairs in N^z at R_safe = 0.5 m, all as i
    (the centre the lowest index of its cluster) or all as j (the highest), and the cluster none else."""
    z = np.zeros((n, 2))
    per_group = n // 4
    for c in range(per_group):
        members = [c + g * per_group for g in range(4)]
        centre = members[0] if c % 2 == 0 else members[-1]
        centre_at = np.array([1.5 * c, 0.0])
        z[centre] = centre_at
        turn = rng.uniform(0.0, 2 * np.pi)
        others = [m for m in members if m != centre]
        for q, m in enumerate(others):
            angle = turn + 2 * np.pi * q / 3 + rng.uniform(-0.1, 0.1)
            z[m] = centre_at + rng.uniform(0.4, 0.48) * np.array([np.cos(angle), np.sin(angle)])
    return z


@pytest.mark.parametrize("keep_pair_order", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_a_robot_with_three_pairs_on_one_side_sums_them_as_alone(seed, keep_pair_order):
    """Three pairs of a robot summed in another order than its tree lists them may differ in the last bit."""
    sc = program()
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(100 + seed)
    z = clusters(rng, swarm.n_robots)
    v = rng.normal(scale=0.3, size=z.shape)
    assert_each_equals_alone(controllers(sc, swarm), swarm, z, v, keep_pair_order)
