"""Each cost term's analytic gradient against central finite differences, and the invariants."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.control.terms import collision_position, collision_velocity, formation, tracking
from core.geometry.neighbors import Pairs, pairs_within
from core.model import graphs
from core.model.params import Params
from tests.helpers import random_state

P = Params()


def central_difference(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(x)
    for idx in np.ndindex(x.shape):
        xp, xm = x.copy(), x.copy()
        xp[idx] += h
        xm[idx] -= h
        grad[idx] = (f(xp) - f(xm)) / (2 * h)
    return grad


def formation_setup(rng, m=6, noise=0.01):
    sigma = rng.uniform(-1, 1, size=(m, 2))
    edges = graphs.build_edges("delaunay", sigma)
    lap = graphs.laplacian(m, edges)
    z = sigma + np.array([2.0, -1.0]) + rng.normal(scale=noise, size=(m, 2))
    return lap, sigma, z


@pytest.mark.parametrize("seed", range(5))
def test_formation_position_gradient_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    lap, sigma, z = formation_setup(rng)
    assert np.abs(formation.mixup(lap, z, sigma)).max() < P.epsilon  # inside the barrier
    analytic = formation.grad_z(lap, z, sigma, epsilon=P.epsilon, c1z=P.c1z)
    numeric = central_difference(lambda x: formation.cost_z(lap, x, sigma, epsilon=P.epsilon, c1z=P.c1z), z)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-9)
    assert np.abs(analytic).max() > 1e-6  # a test of something


@pytest.mark.parametrize("seed", range(5))
def test_formation_velocity_gradient_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    lap, _, _ = formation_setup(rng)
    v = rng.normal(size=(6, 2))
    analytic = formation.grad_v(lap, v, c1v=P.c1v)
    numeric = central_difference(lambda x: formation.cost_v(lap, x, c1v=P.c1v), v)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-6, atol=1e-8)


def test_formation_cost_is_infinite_outside_the_barrier():
    rng = np.random.default_rng(0)
    lap, sigma, z = formation_setup(rng)
    z[0] += 0.5
    assert formation.cost_z(lap, z, sigma, epsilon=P.epsilon, c1z=P.c1z) == np.inf


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    shift=st.tuples(st.floats(-100, 100), st.floats(-100, 100)),
)
def test_formation_term_is_unchanged_when_the_swarm_translates(seed, shift):
    rng = np.random.default_rng(seed)
    lap, sigma, z = formation_setup(rng)
    moved = z + np.array(shift)
    kw = dict(epsilon=P.epsilon, c1z=P.c1z)
    assert formation.cost_z(lap, moved, sigma, **kw) == pytest.approx(formation.cost_z(lap, z, sigma, **kw), rel=1e-6)
    np.testing.assert_allclose(
        formation.grad_z(lap, moved, sigma, **kw), formation.grad_z(lap, z, sigma, **kw), atol=1e-9, rtol=1e-6
    )


def close_pairs(rng, n=8):
    z, v = random_state(rng, n, spread=0.5, min_gap=2 * P.robot_radius + 0.02)
    pairs = pairs_within(z, P.safe_radius)
    return z, v, pairs


def collision_cost_of(z, pairs_template: Pairs):
    i, j = pairs_template.i, pairs_template.j
    d = z[j] - z[i]
    pairs = Pairs(i, j, d, np.linalg.norm(d, axis=1))
    return collision_position.cost(pairs, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)


@pytest.mark.parametrize("seed", range(5))
def test_collision_position_gradient_matches_finite_differences(seed):
    rng = np.random.default_rng(seed)
    z, _, pairs = close_pairs(rng)
    assert len(pairs) > 0
    near = pairs.select(pairs.dist < P.safe_radius)
    analytic = collision_position.grad(len(z), near, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)
    numeric = central_difference(lambda x: collision_cost_of(x, pairs), z, h=1e-7)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-4, atol=1e-10)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_pairwise_position_forces_are_equal_and_opposite(seed):
    rng = np.random.default_rng(seed)
    z, _, pairs = close_pairs(rng, n=10)
    near = pairs.select(pairs.dist < P.safe_radius)
    total = collision_position.force(len(z), near, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)
    np.testing.assert_allclose(total.sum(axis=0), 0.0, atol=1e-9 * max(1.0, np.abs(total).max()))
    for k in range(len(near)):  # each pair alone: the two forces cancel and push the robots apart
        one = near.select(np.arange(len(near)) == k)
        f = collision_position.force(len(z), one, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)
        np.testing.assert_array_equal(f[one.i[0]], -f[one.j[0]])
        assert np.dot(f[one.i[0]], z[one.i[0]] - z[one.j[0]]) > 0  # repulsive


def sensing_setup(rng, n=8):
    z, noise = random_state(rng, n, spread=1.5, min_gap=2 * P.robot_radius + 0.05)
    v = -0.5 * (z - z.mean(axis=0)) + noise  # converging, so that some pairs are in the cone
    pairs = pairs_within(z, P.sense_radius)
    return z, v, pairs


@pytest.mark.parametrize("seed", range(8))
def test_collision_velocity_gradient_matches_finite_differences_with_active_set_fixed(seed):
    rng = np.random.default_rng(seed)
    z, v, pairs = sensing_setup(rng)
    geometry = collision_velocity.cone(pairs.d, pairs.dist, v[pairs.i] - v[pairs.j], safe_radius=P.safe_radius)
    assert geometry.active.any()
    kw = dict(sense_radius=P.sense_radius, robot_radius=P.robot_radius, c2v=P.c2v)

    def cost(vel):
        held = collision_velocity.Cone(geometry.active, geometry.tangent, vel[pairs.i] - vel[pairs.j])
        return collision_velocity.cost(pairs, held, **kw)

    analytic = collision_velocity.grad(len(z), pairs, geometry, **kw)
    numeric = central_difference(cost, v)
    np.testing.assert_allclose(analytic, numeric, rtol=1e-5, atol=1e-9)


def test_velocity_cone_matches_the_papers_angle_formulas():
    """alpha < beta and theta^pref computed with arccos/arcsin/atan2 as in eqs. (37)-(39), (43)."""
    rng = np.random.default_rng(3)
    z, v, pairs = sensing_setup(rng, n=12)
    rel = v[pairs.i] - v[pairs.j]
    geometry = collision_velocity.cone(pairs.d, pairs.dist, rel, safe_radius=P.safe_radius)
    for k in range(len(pairs)):
        d, vr, dist = pairs.d[k], rel[k], pairs.dist[k]
        alpha = np.arccos(np.clip(d @ vr / (dist * np.linalg.norm(vr)), -1, 1))
        beta = np.arcsin(P.safe_radius / dist) if dist >= P.safe_radius else np.pi / 2
        assert geometry.active[k] == (alpha < beta)
        if d @ vr <= 0:
            continue  # receding: never active, v^pref is not needed
        candidates = []
        for sign in (+1, -1):
            theta = np.arctan2(d[1], d[0]) + sign * beta
            c2 = np.array(
                [
                    [np.cos(theta) ** 2, np.cos(theta) * np.sin(theta)],
                    [np.cos(theta) * np.sin(theta), np.sin(theta) ** 2],
                ]
            )
            candidates.append(c2 @ vr)
        expected = (
            candidates[0] if np.linalg.norm(vr - candidates[0]) <= np.linalg.norm(vr - candidates[1]) else candidates[1]
        )
        got = collision_velocity.preferred_velocity(geometry)[k]
        np.testing.assert_allclose(got, expected, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    d=st.tuples(st.floats(-5, 5), st.floats(-5, 5)).filter(lambda p: np.hypot(*p) > 0.25),
    vel=st.tuples(st.floats(-2, 2), st.floats(-2, 2)),
)
def test_preferred_velocity_is_reciprocal(d, vel):
    """Eq. (48): seen from the other robot (d -> -d, v -> -v), v^pref flips sign exactly."""
    d_arr, v_arr = np.array([d]), np.array([vel])
    dist = np.hypot(d_arr[:, 0], d_arr[:, 1])
    ij = collision_velocity.cone(d_arr, dist, v_arr, safe_radius=P.safe_radius)
    kl = collision_velocity.cone(-d_arr, dist, -v_arr, safe_radius=P.safe_radius)
    assert ij.active[0] == kl.active[0]
    np.testing.assert_array_equal(collision_velocity.preferred_velocity(kl), -collision_velocity.preferred_velocity(ij))


def test_head_on_tie_takes_v_plus():
    d = np.array([[1.0, 0.0]])
    v = np.array([[0.5, 0.0]])  # straight at the other robot: ||v - v+|| == ||v - v-||
    geometry = collision_velocity.cone(d, np.array([1.0]), v, safe_radius=P.safe_radius)
    beta = np.arcsin(P.safe_radius / 1.0)
    np.testing.assert_allclose(geometry.tangent[0], [np.cos(beta), np.sin(beta)])  # theta+ = atan2(d) + beta
    assert geometry.active[0]


def test_zero_relative_velocity_is_inactive():
    geometry = collision_velocity.cone(
        np.array([[1.0, 0.0]]), np.array([1.0]), np.zeros((1, 2)), safe_radius=P.safe_radius
    )
    assert not geometry.active[0]


@pytest.mark.parametrize("seed", range(3))
def test_tracking_gradients_match_finite_differences(seed):
    rng = np.random.default_rng(seed)
    z, z_d, v, v_d = (rng.normal(size=(5, 2)) for _ in range(4))
    np.testing.assert_allclose(
        tracking.grad_z(z, z_d, c3z=P.c3z),
        central_difference(lambda x: tracking.cost_z(x, z_d, c3z=P.c3z), z),
        rtol=1e-6,
        atol=1e-9,
    )
    np.testing.assert_allclose(
        tracking.grad_v(v, v_d, c3v=P.c3v),
        central_difference(lambda x: tracking.cost_v(x, v_d, c3v=P.c3v), v),
        rtol=1e-6,
        atol=1e-9,
    )


# Values of the costs themselves, not only their gradients (found by mutation testing, issue 12
# point 1: an added constant or a divided gain kept every gradient test passing).


def test_formation_cost_is_zero_in_formation_and_grows_with_the_mix_up():
    rng = np.random.default_rng(3)
    lap, sigma, _ = formation_setup(rng, noise=0.0)
    in_formation = sigma + np.array([2.0, -1.0])  # J_1z(z = sigma + c) = (2 eps c1z / pi) (2N - 2N) = 0
    assert formation.cost_z(lap, in_formation, sigma, epsilon=P.epsilon, c1z=P.c1z) == pytest.approx(0.0, abs=1e-12)
    off = in_formation.copy()
    off[0] += 0.2 * P.epsilon
    assert formation.cost_z(lap, off, sigma, epsilon=P.epsilon, c1z=P.c1z) > 0.0


def test_formation_cost_is_infinite_just_past_the_barrier():
    # One mix-up entry at 1.5 eps: the angle of eq. (17) is 3 pi / 4, past pi / 2 but below 2 pi.
    lap = graphs.laplacian(2, graphs.build_edges("complete", np.zeros((2, 2))))
    sigma = np.array([[0.0, 0.0], [1.0, 0.0]])
    z = sigma + np.array([[-0.75 * P.epsilon, 0.0], [0.75 * P.epsilon, 0.0]])
    assert np.abs(formation.mixup(lap, z, sigma)).max() == pytest.approx(1.5 * P.epsilon)
    assert formation.cost_z(lap, z, sigma, epsilon=P.epsilon, c1z=P.c1z) == np.inf


def test_velocity_mismatch_cost_is_half_the_gain_times_the_squared_differences_over_the_edges():
    rng = np.random.default_rng(4)
    sigma = rng.uniform(-1, 1, size=(6, 2))
    edges = graphs.build_edges("delaunay", sigma)
    lap = graphs.laplacian(6, edges)
    v = rng.normal(size=(6, 2))
    # v^T L v = sum over the graph's edges of |v_i - v_j|^2, eq. (15).
    by_edges = sum(float(np.sum((v[a] - v[b]) ** 2)) for a, b in np.asarray(edges))
    for c1v in (1.0, 3.0):
        assert formation.cost_v(lap, v, c1v=c1v) == pytest.approx(0.5 * c1v * by_edges, rel=1e-12)


def test_collision_cost_is_infinite_at_and_below_contact():
    for gap in (2.0 * P.robot_radius, 1.5 * P.robot_radius):
        z = np.array([[0.0, 0.0], [gap, 0.0], [5.0, 5.0]])
        pairs = pairs_within(z, P.safe_radius)
        assert pairs.dist.min() <= 2.0 * P.robot_radius
        cost = collision_position.cost(pairs, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)
        assert cost == np.inf
    z = np.array([[0.0, 0.0], [2.0 * P.robot_radius + 0.01, 0.0]])
    pairs = pairs_within(z, P.safe_radius)
    cost = collision_position.cost(pairs, safe_radius=P.safe_radius, robot_radius=P.robot_radius, c2z=P.c2z)
    assert np.isfinite(cost) and cost > 0.0
