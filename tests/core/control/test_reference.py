"""The vectorised controller against a plain loop over robots that follows eq. (57) term by term,
with the paper's angles (arccos, arcsin, atan2), on random states. Whatever the neighbour search or
the kernels do for speed, the input must stay the same to 1e-12 relative."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.control import controller
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from tests.helpers import group, scenario


def reference_input(sc, swarm, z, v, z_d, v_d, u_d, sigma=None, sigma_dot=None):
    """Eq. (57) robot by robot; with a storyboard's sigma(t) and sigmadot(t) (notes: L(z - sigma(t)),
    c1v [(v_ij - sigmadot_ij) - (v_il - sigmadot_il)]), default the constant formation."""
    p = sc.params
    sigma = swarm.sigma if sigma is None else sigma
    sigma_dot = np.zeros_like(v) if sigma_dot is None else sigma_dot
    n = swarm.n_robots
    neighbours = [[] for _ in range(n)]
    for a, b in swarm.edges:
        neighbours[a].append(b)
        neighbours[b].append(a)
    mix = np.array(
        [
            sum((z[i] - sigma[i]) - (z[m] - sigma[m]) for m in neighbours[i])
            if neighbours[i]
            else np.zeros(2)
            for i in range(n)
        ]
    )
    angle = math.pi / (2 * p.epsilon) * mix
    d_sc = np.sin(angle) / np.cos(angle) ** 2
    u = np.zeros((n, 2))
    for i in range(n):
        for m in neighbours[i]:
            u[i] -= p.c1z * (d_sc[i] - d_sc[m]) + p.c1v * ((v[i] - sigma_dot[i]) - (v[m] - sigma_dot[m]))
        for k in range(n):
            if k == i:
                continue
            dist = float(np.linalg.norm(z[i] - z[k]))
            if dist < p.safe_radius:
                cz = (p.safe_radius**2 - dist**2) / (dist**2 - (2 * p.robot_radius) ** 2) ** 3
                u[i] += p.c2z * cz * (z[i] - z[k])
            if swarm.group_of[k] != swarm.group_of[i] and dist < p.sense_radius:
                rel = v[i] - v[k]
                if np.linalg.norm(rel) == 0:
                    continue
                d = z[k] - z[i]
                alpha = math.acos(max(-1.0, min(1.0, float(d @ rel) / (dist * float(np.linalg.norm(rel))))))
                beta = math.asin(p.safe_radius / dist) if dist >= p.safe_radius else math.pi / 2
                if not alpha < beta:
                    continue
                cands = []
                for sign in (1.0, -1.0):
                    th = math.atan2(d[1], d[0]) + sign * beta
                    c2 = np.array(
                        [
                            [math.cos(th) ** 2, math.cos(th) * math.sin(th)],
                            [math.cos(th) * math.sin(th), math.sin(th) ** 2],
                        ]
                    )
                    cands.append(c2 @ rel)
                pref = cands[0] if np.linalg.norm(rel - cands[0]) <= np.linalg.norm(rel - cands[1]) else cands[1]
                cv = (p.sense_radius**2 - dist**2) ** 2 / (dist**2 - (2 * p.robot_radius) ** 2) ** 2
                u[i] -= p.c2v * cv * (rel - pref)
        u[i] += -p.c3z * (z[i] - z_d[i]) - p.c3v * (v[i] - v_d[i]) + u_d[i]
    return u


CASES = [(0, 10.0, True), (3, 10.0, True), (0, 10.0, False), (1, 1.5, False), (2, 0.8, False), (3, 10.0, False)]


@pytest.mark.parametrize("seed, sense, direct", CASES, ids=lambda x: {True: "all-pairs", False: "k-d-trees"}.get(x, x))
def test_vectorised_controller_equals_the_loop_reference(seed, sense, direct, monkeypatch):
    # Small swarms that sense most of themselves enumerate every pair; the others use k-d trees:
    # both paths must agree. Which one ran is checked, not assumed (the direct path also needs
    # R_sense >= half the swarm's extent, so it only exists for the R_sense = 10 m cases).
    monkeypatch.setattr(controller, "SMALL_SWARM", 10_000 if direct else 0)
    calls = {"all_pairs": 0, "pairs_within": 0}

    def spy(name, real):
        def wrapper(*args, **kwargs):
            calls[name] += 1
            return real(*args, **kwargs)

        return wrapper

    monkeypatch.setattr(controller, "all_pairs", spy("all_pairs", controller.all_pairs))
    monkeypatch.setattr(controller, "pairs_within", spy("pairs_within", controller.pairs_within))
    rng = np.random.default_rng(seed)
    grid = [[x * 0.5, y * 0.5] for y in range(3) for x in range(3)]
    sc = scenario(
        [
            group("a", grid, [0.0, 0.0], graph="delaunay"),
            group("b", grid, [0.25, 0.25], graph="path"),
            group("c", grid[:5], [-0.2, 1.6], graph="ring"),
            group("d", [[0.0, 0.0], [0.3, 0.0], [0.15, 0.5]], [1.8, -0.6], graph="path"),  # d/0-d/1 inside R_safe
        ],
        params={"sense_radius": sense},
    )
    swarm = Swarm.from_scenario(sc)
    z = np.concatenate([g.start + g.formation for g in sc.groups]) + rng.normal(scale=0.005, size=(swarm.n_robots, 2))
    v = rng.normal(scale=0.3, size=z.shape)
    z_d, v_d, u_d = DesiredTrajectory(sc, swarm)(0.0)
    v_d = rng.normal(scale=0.1, size=z.shape)
    u_d = rng.normal(scale=0.1, size=z.shape)
    out = controller.CrossingController(sc.params, swarm)(z, v, z_d, v_d, u_d)
    expected = reference_input(sc, swarm, z, v, z_d, v_d, u_d)
    assert len(out.nv_active_pairs) > 0 and len(out.nz_pairs) > 0  # every term is exercised
    same = swarm.group_of[out.nz_pairs[:, 0]] == swarm.group_of[out.nz_pairs[:, 1]]
    assert same.any() and (~same).any()  # same-group and cross-group pairs inside R_safe
    assert (calls["all_pairs"] > 0, calls["pairs_within"] > 0) == (direct, not direct), calls
    np.testing.assert_allclose(out.u, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    gaps = np.linalg.norm(z[:, None] - z[None], axis=2) + np.diag(np.full(len(z), np.inf))
    assert out.nearest[0] == pytest.approx(gaps.min(), rel=1e-12)


# The controller's refusals: which robots, what value (found by mutation testing, issue 12 point 1:
# the barrier errors' robots and values were read by no test of the controller).


def _barrier(z, sc=None):
    from core.errors import BarrierError
    from tests.helpers import TRIANGLE

    sc = sc or scenario([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [5.0, 0.0])])
    swarm = Swarm.from_scenario(sc)
    zero = np.zeros_like(z)
    with pytest.raises(BarrierError) as info:
        controller.CrossingController(sc.params, swarm)(z, zero, swarm.sigma + 0.0, zero, zero)
    return sc, swarm, info.value


@pytest.mark.parametrize("gap_in_r", [2.0, 1.5])
def test_the_controller_refuses_a_pair_at_or_below_2r_and_names_it(gap_in_r):
    from tests.helpers import TRIANGLE

    sc = scenario([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [5.0, 0.0])])
    r = sc.params.robot_radius
    # group b is a's triangle moved by (gap, 0): no mix-up; b/0 is gap from a/0 (and a/1 from b/0)
    z = Swarm.from_scenario(sc).sigma + np.repeat([[0.0, 0.0], [gap_in_r * r, 0.0]], 3, axis=0)
    assert np.linalg.norm(z[3] - z[0]) <= 2 * r
    _, _, err = _barrier(z, sc)
    assert err.condition == "collision" and sorted(err.robots)[:1] == [0] and 3 in err.robots
    gaps = np.linalg.norm(z[:, None] - z[None], axis=2) + np.eye(len(z)) * 1e9
    assert set(err.robots) == set(np.flatnonzero((gaps <= 2 * r).any(axis=1)).tolist())  # every robot in contact
    assert err.value == pytest.approx(np.linalg.norm(z[3] - z[0]))
    assert f"{err.value:.6g} m apart" in err.detail


def test_the_controller_refuses_a_mixup_at_eps_and_names_the_robots_over_it():
    from tests.helpers import TRIANGLE

    sc = scenario([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [5.0, 0.0])])
    swarm = Swarm.from_scenario(sc)
    eps = sc.params.epsilon
    z = swarm.sigma + np.repeat([[0.0, 0.0], [5.0, 0.0]], 3, axis=0)
    z[5] += [0.0, 2.0 * eps]  # b/2 leaves its triangle
    mix = np.asarray(swarm.laplacian @ (z - swarm.sigma))  # eq. (6), recomputed
    over = np.flatnonzero(np.abs(mix).max(axis=1) >= eps)
    assert over.size and set(over.tolist()) <= {3, 4, 5}
    _, _, err = _barrier(z, sc)
    assert err.condition == "formation" and sorted(err.robots) == over.tolist()
    assert err.value == pytest.approx(np.abs(mix).max())
    assert "mix-up" in err.detail and f"eps = {eps:g} m" in err.detail


def test_the_controller_output_says_what_the_input_was_made_of():
    rng = np.random.default_rng(7)
    from tests.helpers import TRIANGLE

    sc = scenario([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [0.9, 0.0])])
    swarm = Swarm.from_scenario(sc)
    z = swarm.sigma + np.repeat([[0.0, 0.0], [0.9, 0.0]], 3, axis=0) + rng.normal(scale=0.01, size=(6, 2))
    v = rng.normal(scale=0.3, size=(6, 2))
    v[3:] -= [1.0, 0.0]  # b drives into a: some velocity cones are active
    out = controller.CrossingController(sc.params, swarm)(z, v, z, np.zeros_like(v), np.zeros_like(v))
    np.testing.assert_allclose(out.mixup_rate, np.asarray(swarm.laplacian @ v))  # L' v
    assert set(out.terms) == {"formation", "collision_position", "collision_velocity", "tracking"}
    np.testing.assert_allclose(sum(out.terms.values()), out.u, atol=1e-12)  # eq. (13), u^d = 0
    pairs = {tuple(p) for p in out.nv_active_pairs.tolist()}
    assert pairs and all(swarm.group_of[i] != swarm.group_of[j] for i, j in pairs)  # cross-group only
    assert np.abs(out.terms["collision_velocity"]).max() > 0.0


def test_a_lone_robot_has_no_nearest_pair():
    lone = scenario([group("a", [[0.0, 0.0]], [0.0, 0.0])])
    one = Swarm.from_scenario(lone)
    zero = np.zeros((1, 2))
    out = controller.CrossingController(lone.params, one)(zero, zero, zero, zero, zero)
    assert out.nearest[0] == np.inf and tuple(out.nearest[1:]) == (-1, -1)
