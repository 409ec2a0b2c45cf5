"""The batch's pair search (core/control/batch.py): every run's controller output at one state, with its pairs
found for the whole batch at once, equals the run's own controller at that state to the last bit: the input,
N^z and the active cone's pairs in the run's own order, the closest pair.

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


def packed(rng, n: int, spacing: float, jitter: float, *, exact: bool = False) -> np.ndarray:
    """n robots on a square lattice of the spacing (each moved by up to ``jitter``), in a random order (the
    groups mixed): every pair farther apart than spacing - 2 jitter. ``exact``: the lattice itself, whose
    equal distances tie the closest pair."""
    side = int(np.ceil(np.sqrt(n)))
    lattice = np.stack(np.meshgrid(np.arange(side), np.arange(side)), axis=-1).reshape(-1, 2)
    cells = lattice[rng.permutation(side**2)[:n]]
    z = 3.0 + spacing * cells.astype(np.float64)
    return z if exact else z + rng.uniform(-jitter, jitter, z.shape)


def assert_each_equals_alone(members, swarm, z, v):
    """Every member's output at (z, v) from the batch against its own controller (the plan sigma = z: no
    mix-up, so no formation barrier; the collision terms and the searches are what differ)."""
    n, k = swarm.n_robots, len(members)
    rng = np.random.default_rng(7)
    z_d, v_d, u_d = (rng.normal(size=(n, 2)) for _ in range(3))
    batch = BatchController(swarm, members)
    zb, vb = np.tile(z, (k, 1)), np.tile(v, (k, 1))
    plan = Plan(0.0, np.tile(z_d, (k, 1)), np.tile(v_d, (k, 1)), np.tile(u_d, (k, 1)), zb.copy())
    result = batch.control(0, zb, vb, plan)
    assert not result.failed
    for m, controller in enumerate(members):
        alone = controller.control(z, v, Plan(0.0, z_d, v_d, u_d, z.copy()))
        out = result.outputs[m]
        label = f"R_sense {controller.params.sense_radius}, R_safe {controller.params.safe_radius}"
        np.testing.assert_array_equal(out.u, alone.u, err_msg=label)
        np.testing.assert_array_equal(out.nz_pairs, alone.nz_pairs, err_msg=label)
        np.testing.assert_array_equal(out.nv_active_pairs, alone.nv_active_pairs, err_msg=label)
        assert out.nearest == alone.nearest, label
        np.testing.assert_array_equal(out.saturated, alone.saturated, err_msg=label)


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("spacing", [0.42, 0.6, 0.9])
def test_each_run_of_a_batch_finds_and_sums_its_pairs_as_alone(seed, spacing):
    """Packed (many robots with three pairs or more in N^z, whose order changes the sums) and looser swarms."""
    sc = program()
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(seed)
    z = packed(rng, swarm.n_robots, spacing, 0.08)
    v = rng.normal(scale=0.3, size=z.shape)
    members = controllers(sc, swarm)
    extent = float(np.ptp(z, axis=0).max())
    assert any(c.params.sense_radius < 0.5 * extent for c in members)  # some runs are spread
    assert_each_equals_alone(members, swarm, z, v)


def test_ties_and_pairs_on_a_radius_equal_alone():
    """Lattices (every closest distance tied; pairs exactly R_safe = 0.5 m, R_sense = 1 or 2 m apart)."""
    sc = program()
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(3)
    members = controllers(sc, swarm)
    for spacing in (0.5, 1.0, 0.25 * 3):
        z = packed(rng, swarm.n_robots, spacing, 0.0, exact=True)
        v = rng.normal(scale=0.3, size=z.shape)
        assert_each_equals_alone(members, swarm, z, v)
