"""The one control law (core/control/law.py): both kinds of snapshot, and tracking gains per robot."""

from __future__ import annotations

import dataclasses

import numpy as np

from core.control import law
from core.control.controller import CrossingController
from core.control.law import Plan
from core.control.terms import collision_velocity
from core.geometry.neighbors import Pairs
from core.model.scenario import Swarm
from tests.helpers import TRIANGLE, group, random_state, scenario


def two_groups():
    return scenario(
        [group("a", TRIANGLE, [0.0, 0.0], graph="path"), group("b", TRIANGLE, [1.0, 0.0])],
        params={"sense_radius": 2.0, "epsilon": 100.0},
    )


def test_tracking_gains_can_be_given_per_robot():
    """c3z, c3v of eq. (55) as (N, 1) arrays: each robot's tracking term uses its own gains; the other
    terms, and the robots at the scenario's gains, are unchanged to the last bit."""
    rng = np.random.default_rng(3)
    sc = two_groups()
    p = sc.params
    swarm = Swarm.from_scenario(sc)
    z, v = random_state(rng, swarm.n_robots, spread=1.0, min_gap=0.27)
    z_d, v_d, u_d = z + rng.normal(size=z.shape), rng.normal(size=z.shape), rng.normal(size=z.shape)
    controller = CrossingController(p, swarm)
    plan = Plan(0.0, z_d, v_d, u_d, swarm.sigma)
    base = controller.control(z, v, plan)
    c3z, c3v = np.full((swarm.n_robots, 1), p.c3z), np.full((swarm.n_robots, 1), p.c3v)
    same = controller.control(z, v, dataclasses.replace(plan, c3z=c3z, c3v=c3v))
    np.testing.assert_array_equal(same.u, base.u)
    c3z[4], c3v[4] = 0.5, 2.0
    out = controller.control(z, v, dataclasses.replace(plan, c3z=c3z, c3v=c3v))
    tracking = -0.5 * (z[4] - z_d[4]) - 2.0 * (v[4] - v_d[4]) + u_d[4]
    np.testing.assert_allclose(out.terms["tracking"][4], tracking, rtol=1e-15, atol=0)
    others = np.arange(swarm.n_robots) != 4
    np.testing.assert_array_equal(out.u[others], base.u[others])
    for name in ("formation", "collision_position", "collision_velocity"):
        np.testing.assert_array_equal(out.terms[name], base.terms[name])


def test_an_observed_pair_pushes_its_observer_alone_and_an_unordered_pair_both_robots():
    """One pair inside R_safe and approaching: as the true state (i < j) its forces on the two robots are
    equal and opposite; as robot 0's observation of robot 1, only robot 0 is pushed, by the same force."""
    sc = scenario([group("a", [[0.0, 0.0]], [0.0, 0.0]), group("b", [[0.0, 0.0]], [0.3, 0.0])],
                  params={"sense_radius": 2.0})  # fmt: skip
    p = sc.params
    swarm = Swarm.from_scenario(sc)
    z = np.array([[0.0, 0.0], [0.3, 0.05]])
    v = np.array([[0.2, 0.0], [-0.1, 0.0]])
    d = z[1:] - z[:1]
    pair = Pairs(np.array([0]), np.array([1]), d, np.hypot(d[:, 0], d[:, 1]))
    cone = collision_velocity.cone(pair.d, pair.dist, v[:1] - v[1:], safe_radius=p.safe_radius)
    assert cone.active.all()
    zero = np.zeros_like(z)
    plan = Plan(0.0, z, zero, zero, swarm.sigma)
    true = law.Snapshot(z, v, plan, zero, zero, swarm.laplacian, pair, pair, cone)
    u_true, terms_true = law.crossing_input(true, p)
    heard = law.Heard(np.zeros(0, np.int64), np.zeros(0, np.int64), zero, zero)
    seen = dataclasses.replace(true, heard=heard, observed=True)
    u_seen, terms_seen = law.crossing_input(seen, p)
    for name in ("collision_position", "collision_velocity"):
        assert np.abs(terms_true[name][0]).max() > 0
        np.testing.assert_array_equal(terms_true[name][1], -terms_true[name][0])
        np.testing.assert_array_equal(terms_seen[name][0], terms_true[name][0])
        np.testing.assert_array_equal(terms_seen[name][1], [0.0, 0.0])
    np.testing.assert_array_equal(u_seen[1], terms_seen["tracking"][1])
