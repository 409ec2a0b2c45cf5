"""The perceived law (core/control/perception.py ``perceived_law``) against its form before it was written in
fewer calls (2b3d7e1: each column summed by its own ``bincount``, each observer's collision forces scattered
onto it and a dummy partner whose row is dropped, every robot's D^sc masked whether or not one brakes): the
same input, terms, brakes and broadcast D^sc to the last bit, on random perceptions with robots whose
perceived mix-up is at eps or whose perceived pair is at 2r, with and without a morph's sigmadot."""

from __future__ import annotations

import numpy as np
import pytest

from core.control import law
from core.control.batch import ordered_pairs
from core.control.law import Plan
from core.control.perception import Perceived, perceived_law
from core.control.terms import collision_position, collision_velocity, tracking
from core.geometry.neighbors import Pairs
from core.model.scenario import Swarm, initial_state
from tests.helpers import TRIANGLE, group, scenario


def _sum_onto(index, values, n):
    out = np.empty((n, 2))
    out[:, 0] = np.bincount(index, weights=values[:, 0], minlength=n)
    out[:, 1] = np.bincount(index, weights=values[:, 1], minlength=n)
    return out


def _alone(pairs, n):
    return Pairs(pairs.i, np.full(len(pairs), n, np.int64), pairs.d, pairs.dist)


def _spread(h, n):
    return _sum_onto(h.observer, h.own.take(h.observer, axis=0) - h.received.take(h.neighbour, axis=0), n)


def reference_input(snapshot, params):
    s, p = snapshot, params
    n = s.z.shape[0]
    plan = s.plan
    c3z = p.c3z if plan.c3z is None else plan.c3z
    c3v = p.c3v if plan.c3v is None else plan.c3v
    # Unordered pairs land on both robots; an observer's pairs on the observer alone (the partner
    # replaced by a dummy robot N whose row is dropped): the term modules serve both unchanged.
    m, near, sensed = (n + 1, _alone(s.near, n), _alone(s.sensed, n)) if s.observed else (n, s.near, s.sensed)
    terms = {
        "formation": -p.c1z * _spread(s.heard, n) - p.c1v * s.mix_rate,
        "collision_position": collision_position.force(
            m, near, safe_radius=p.safe_radius, robot_radius=p.robot_radius, c2z=p.c2z
        )[:n],
        "collision_velocity": collision_velocity.force(
            m, sensed, s.cone, sense_radius=p.sense_radius, robot_radius=p.robot_radius, c2v=p.c2v
        )[:n],
        "tracking": -tracking.grad_z(s.z, plan.z_d, c3z=c3z) - tracking.grad_v(s.v, plan.v_d, c3v=c3v) + plan.u_d,
    }
    u = terms["formation"] + terms["collision_position"] + terms["collision_velocity"] + terms["tracking"]
    return u, terms


def reference_law(z, v, plan, obs, tgt, on_edge, z_hat, v_hat, group_of, p, laplacian, last_dsc, received):
    n = z.shape[0]
    sigma, sigma_dot = plan.sigma, plan.sigma_dot
    d = z_hat - z.take(obs, axis=0)  # z_j - z_i as i sees it
    dist = np.hypot(d[:, 0], d[:, 1])
    rel_vel = v.take(obs, axis=0) - v_hat  # v_i - v_j as i sees it

    # Formation: i's own mix-up from its view of its neighbours against sigma(t) (the choreography
    # now, whatever the delay); D^sc received k periods old.
    e_obs, e_tgt = obs[on_edge], tgt[on_edge]
    own = z - sigma
    mix = _sum_onto(e_obs, own.take(e_obs, axis=0) - (z_hat[on_edge] - sigma.take(e_tgt, axis=0)), n)
    if sigma_dot is None:
        mix_rate = _sum_onto(e_obs, v.take(e_obs, axis=0) - v_hat[on_edge], n)
    else:  # L(v - sigmadot), as i sees it
        own_v = v - sigma_dot
        mix_rate = _sum_onto(e_obs, own_v.take(e_obs, axis=0) - (v_hat[on_edge] - sigma_dot.take(e_tgt, axis=0)), n)
    brake_formation = law.over_eps(mix, p.epsilon)
    d_sc = law.d_sc(mix, p.epsilon, blocked=brake_formation)
    sent = np.where(brake_formation[:, None], last_dsc, d_sc)
    heard = law.Heard(e_obs, e_tgt, d_sc, received(sent))

    # Collisions, from i's view of every robot (any group for N^z, other groups for N^v).
    touching = dist <= p.collision_distance
    brake_collision = np.bincount(obs[touching], minlength=n) > 0
    clear = ~touching
    near = np.flatnonzero(clear & (dist < p.safe_radius))
    cross = group_of.take(obs) != group_of.take(tgt)
    approaching = d[:, 0] * rel_vel[:, 0] + d[:, 1] * rel_vel[:, 1] > 0.0
    sensed = np.flatnonzero(clear & cross & approaching & (dist < p.sense_radius))
    senses_other_group = np.bincount(obs[cross & (dist < p.sense_radius)], minlength=n) > 0
    s_d, s_dist, s_rel = np.take(d, sensed, axis=0), dist[sensed], np.take(rel_vel, sensed, axis=0)
    snapshot = law.Snapshot(
        z, v, plan, mix, mix_rate, laplacian,
        near=Pairs(obs[near], tgt[near], np.take(d, near, axis=0), dist[near]),
        sensed=Pairs(obs[sensed], tgt[sensed], s_d, s_dist),
        cone=collision_velocity.cone(s_d, s_dist, s_rel, safe_radius=p.safe_radius),
        heard=heard, observed=True,
    )  # fmt: skip
    u, terms = reference_input(snapshot, p)
    return Perceived(u, terms, brake_formation, brake_collision, sent, senses_other_group)


def perception(seed: int, *, morph: bool, barriers: bool):
    """Three runs' worth of robots (two groups of three each), each robot's view of every other with noise;
    ``barriers``: noise and crowding that put some robots' perceived mix-up at eps and some pairs at 2r."""
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [1.2, 0.0], [3.0, 1.6])])
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(seed)
    n = swarm.n_robots
    z = initial_state(sc)[0] + rng.normal(0.0, 0.05 if barriers else 0.01, (n, 2))
    if barriers:
        z[4] = z[1] + [0.2, 0.0]  # a pair nearer than 2r = 0.24, whatever the noise
    v = rng.normal(0.0, 0.2, (n, 2))
    obs, tgt = ordered_pairs(n)
    a, b = swarm.edges[:, 0], swarm.edges[:, 1]
    keys = np.unique(np.concatenate([a * n + b, b * n + a]))
    on_edge = np.isin(obs * n + tgt, keys)
    noise = 0.15 if barriers else 0.005
    z_hat = z.take(tgt, axis=0) + rng.normal(0.0, noise, (obs.size, 2))
    v_hat = v.take(tgt, axis=0) + rng.normal(0.0, 0.01, (obs.size, 2))
    z_d, v_d, u_d = (rng.normal(size=(n, 2)) for _ in range(3))
    plan = Plan(0.0, z_d, v_d, u_d, swarm.sigma.copy(), rng.normal(0.0, 0.1, (n, 2)) if morph else None)
    last_dsc = rng.normal(size=(n, 2))
    old = rng.normal(size=(n, 2))
    return (z, v, plan, obs, tgt, on_edge, z_hat, v_hat, swarm.group_of, sc.params, swarm.laplacian, last_dsc,
            lambda sent: old), swarm  # fmt: skip


def assert_same(one: Perceived, other: Perceived) -> None:
    for name in ("u", "brake_formation", "brake_collision", "sent", "senses_other_group"):
        assert getattr(one, name).tobytes() == getattr(other, name).tobytes(), name
    assert one.terms.keys() == other.terms.keys()
    for key in one.terms:
        assert one.terms[key].tobytes() == other.terms[key].tobytes(), key


@pytest.mark.parametrize("morph", [False, True])
@pytest.mark.parametrize("barriers", [False, True])
def test_the_perceived_law_is_its_former_self_to_the_bit(morph, barriers):
    braked = []
    for seed in range(12):
        args, swarm = perception(seed, morph=morph, barriers=barriers)
        new, old = perceived_law(*args), reference_law(*args)
        assert_same(new, old)
        group_of = swarm.group_of
        cross = group_of.take(args[3]) != group_of.take(args[4])
        assert_same(perceived_law(*args, cross=cross), old)
        braked.append((bool(new.brake_formation.any()), bool(new.brake_collision.any())))
    if barriers:  # the cases the fast paths skip did happen, and gave the former numbers
        assert any(f for f, _ in braked) and any(c for _, c in braked), braked
    else:
        assert not any(f or c for f, c in braked), braked
