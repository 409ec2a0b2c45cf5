"""The between-samples collision check is exact: the closest approach of a held-input pair is the
minimum of a quartic, found through the roots of its cubic derivative (issue 12, point 5)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from core.checks import between_samples
from core.errors import BarrierError


def reference_min(a, b, c, period):
    """The minimum of ||a + tau b + tau^2 c|| on [0, period], by dense sampling then Brent's method
    around the best few samples (independent of the closed form)."""

    def dist(tau):
        p = a + tau * b + tau * tau * c
        return float(np.hypot(p[0], p[1]))

    tau = np.linspace(0.0, period, 4001)
    p = a[None, :] + tau[:, None] * b[None, :] + (tau**2)[:, None] * c[None, :]
    sampled = np.hypot(p[:, 0], p[:, 1])
    best = float(sampled.min())
    for k in np.argsort(sampled)[:6]:
        lo, hi = tau[max(k - 1, 0)], tau[min(k + 1, tau.size - 1)]
        res = scipy.optimize.minimize_scalar(dist, bounds=(lo, hi), method="bounded", options={"xatol": 1e-13})
        best = min(best, float(res.fun))
    return best, float(sampled.min())


coord = st.floats(-3.0, 3.0, allow_nan=False, allow_subnormal=False)
pair_motion = st.tuples(
    st.tuples(coord, coord),
    st.tuples(coord, coord),
    st.tuples(coord, coord),
    st.sampled_from([1.0, 1.0, 1e-3, 1e-7, 0.0]),  # scale of c: nearly equal accelerations included
)


@settings(max_examples=60, deadline=None)
@given(motions=st.lists(pair_motion, min_size=1, max_size=8), period=st.floats(0.01, 2.0))
def test_closest_approach_matches_dense_sampling(motions, period):
    a = np.array([m[0] for m in motions], dtype=np.float64)
    b = np.array([m[1] for m in motions], dtype=np.float64) * 3.0
    c = np.array([m[2] for m in motions], dtype=np.float64) * np.array([m[3] for m in motions])[:, None] * 5.0
    dist, when = between_samples.closest_approach(a, b, c, period)
    assert dist.shape == when.shape == (len(motions),)
    assert np.all((when >= 0.0) & (when <= period))
    for k in range(len(motions)):
        p = a[k] + when[k] * b[k] + when[k] ** 2 * c[k]
        assert dist[k] == pytest.approx(float(np.hypot(*p)), abs=1e-12)  # the distance at the time it names
        ref, sampled = reference_min(a[k], b[k], c[k], period)
        # Never above the reference (no minimum missed); below it only by the reference's own
        # tolerance (Brent's bracket, which matters where the path passes through a contact).
        assert dist[k] <= min(ref, sampled) + 1e-12, (a[k], b[k], c[k], period)
        assert dist[k] >= ref - 1e-7, (a[k], b[k], c[k], period)


def test_random_pairs_against_dense_sampling():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(300, 2)), 3.0 * rng.normal(size=(300, 2))
    c = 5.0 * rng.normal(size=(300, 2)) * rng.choice([1.0, 1e-4, 0.0], size=(300, 1))
    dist, _ = between_samples.closest_approach(a, b, c, 0.5)
    ref = np.array([reference_min(a[k], b[k], c[k], 0.5)[0] for k in range(300)])
    assert np.all(dist <= ref + 1e-12) and np.all(dist >= ref - 1e-7)


def dipping_pair(period=1.0):
    """Two robots whose relative path bends towards each other: 0.22 m apart at tau ~ 0.56 period,
    but every chord of an 8-piece split of the period stays beyond 2r = 0.24 m, and so do both samples."""
    h, y0, x = 2.0, 2.188, 20.0
    a = np.array([x * -0.5625, y0])  # relative position p(s) = (x (s - 0.5625), y0 - 4 h s (1 - s))
    b = np.array([x, -4.0 * h]) / period
    c = np.array([0.0, 4.0 * h]) / period**2
    z = np.array([[0.0, 0.0], a])
    v = np.array([[0.0, 0.0], b])
    accel = np.array([[0.0, 0.0], 2.0 * c])
    return z, v, accel


def test_a_pair_that_dips_below_2r_only_between_samples_is_caught():
    z, v, accel = dipping_pair()
    start, end = z, z + v + 0.5 * accel
    assert np.linalg.norm(start[1] - start[0]) > 0.24 and np.linalg.norm(end[1] - end[0]) > 0.24
    # Eight chords of the parabola stay outside 2r: a chord check would miss this pair.
    s = np.linspace(0.0, 1.0, 9)
    pts = (z[1] - z[0]) + s[:, None] * (v[1] - v[0]) + (s**2)[:, None] * 0.5 * (accel[1] - accel[0])
    seg = np.diff(pts, axis=0)
    t = np.clip(-np.sum(pts[:-1] * seg, axis=1) / np.sum(seg * seg, axis=1), 0.0, 1.0)
    assert np.hypot(*(pts[:-1] + t[:, None] * seg).T).min() > 0.24
    ref, _ = reference_min(z[1] - z[0], v[1] - v[0], 0.5 * (accel[1] - accel[0]), 1.0)
    assert ref < 0.23
    hit = between_samples.swept_collision(z, v, accel, 1.0, 0.24, scipy.spatial.cKDTree(z))
    assert hit is not None
    dist, i, j, tau = hit
    assert (i, j) == (0, 1) and dist == pytest.approx(ref, abs=1e-9) and 0.5 < tau < 0.625
    with pytest.raises(BarrierError) as err:
        between_samples.check_period(
            z, v, accel, 1.0, collision_distance=0.24, mix=None, laplacian=None, epsilon=0.1,
            tree=scipy.spatial.cKDTree(z),
        )  # fmt: skip
    assert err.value.condition == "collision" and err.value.robots == [0, 1] and err.value.tau == pytest.approx(tau)


def test_a_pair_that_stays_outside_2r_is_not_flagged():
    z, v, accel = dipping_pair()
    assert between_samples.swept_collision(z, v, accel, 1.0, 0.20, scipy.spatial.cKDTree(z)) is None


@pytest.mark.parametrize("scale", [1.0, 1e-2, 1e-4, 1e-6, 1e-8])
def test_a_path_through_contact_is_found_to_rounding(scale):
    # Relative paths built to pass through the origin at a known tau0: the true minimum is 0, and the
    # distance grows linearly away from it, so an error in the time of the minimum shows in full
    # (an unpolished closed-form root is off by up to ~1e-7 here). Accelerations down to nearly equal.
    rng = np.random.default_rng(7)
    n = 2000
    b = 3.0 * rng.normal(size=(n, 2))
    c = 5.0 * scale * rng.normal(size=(n, 2))
    tau0 = rng.uniform(0.05, 0.95, size=(n, 1))
    a = -(tau0 * b + tau0**2 * c)  # a + tau0 b + tau0^2 c = 0
    for period in (1.0, 0.1):
        dist, when = between_samples.closest_approach(a, b / period, c / period**2, period)
        assert dist.max() <= 1e-12
        assert np.abs(when - tau0[:, 0] * period).max() <= 1e-9 * period


@pytest.mark.filterwarnings("error")
def test_degenerate_pairs_raise_no_numpy_warning():
    # No relative motion at all (every coefficient of the cubic 0), motion without acceleration
    # (k3 = 0), a pair at rest at a distance (k1 = 0, k0 = 0), a path through contact, and one whose
    # cubic has k1 = 2 a.c + b.b = 0 but k0 = a.b != 0 (x/0 in Newton's step at s = 0 and in the
    # linear root), and a relative acceleration so small (1e-110) that the cubic's normalised
    # coefficients overflow: no 0/0, x/0 or overflow warning escapes, and each answer is a distance
    # at a time inside the period.
    a = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [-1.0, 0.0], [0.5, 0.5], [1.0, 0.0], [-0.5, 0.0]])
    b = np.array([[0.0, 0.0], [-1.0, 0.0], [0.0, 0.0], [2.0, 0.0], [0.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    c = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [-0.5, 0.0], [1e-110, 0.0]])
    dist, when = between_samples.closest_approach(a, b, c, 1.0)
    # the sixth: p(s) = (1 + s - s^2 / 2, 0) grows on [0, 1], so its minimum is 1 at s = 0
    assert np.allclose(dist, [1.0, 0.0, 0.0, 0.0, np.sqrt(0.5), 1.0, 0.0], atol=1e-15)
    assert when[5] == 0.0 and when[6] == pytest.approx(0.5)
    assert when[1] == pytest.approx(1.0) and when[3] == pytest.approx(0.5)
    assert np.all((when >= 0.0) & (when <= 1.0))


def _tree(z):
    return scipy.spatial.cKDTree(z)


@pytest.mark.parametrize("period", [0.5, 2.0, 4.0])
def test_a_pair_brought_together_by_acceleration_alone_is_found(period):
    # At rest 2 m apart, accelerating towards each other: each covers 1.5 m in the period, so only
    # the acceleration's reach brings them within the pair search; they pass through each other at
    # tau = period sqrt(2/3). Away from the origin, and with robots at rest 1 m apart before them
    # (pairs found first, never within 2r), so the pair reported must be the closest.
    accel = 3.0 / period**2
    z = np.array([[7.0, 5.0], [8.0, 5.0], [10.0, 5.0], [12.0, 5.0]])
    a = np.array([[0.0, 0.0], [0.0, 0.0], [accel, 0.0], [-accel, 0.0]])
    hit = between_samples.swept_collision(z, np.zeros_like(z), a, period, 0.24, _tree(z))
    assert hit is not None
    dist, i, j, tau = hit
    assert (i, j) == (2, 3) and dist == pytest.approx(0.0, abs=1e-9)
    assert tau == pytest.approx(period * np.sqrt(2.0 / 3.0), rel=1e-9)


def test_a_pair_exactly_at_2r_is_a_hit_and_one_just_beyond_is_not():
    z = np.array([[0.0, 0.0], [0.24, 0.0]])
    still = np.zeros_like(z)
    assert between_samples.swept_collision(z, still, still, 0.1, 0.24, _tree(z)) == (0.24, 0, 1, 0.0)
    z = np.array([[0.0, 0.0], [0.2400001, 0.0]])
    assert between_samples.swept_collision(z, still, still, 0.1, 0.24, _tree(z)) is None


def test_the_mixup_parabola_is_read_inside_the_period_only():
    # Vertices outside [0, period] (at tau = -1 and tau = 100) must not count: inside the period
    # the entry stays within 0.105 of zero.
    mix = np.zeros((2, 2))
    rate = np.array([[1.0, 0.0], [-1.0, 0.0]])
    accel = np.array([[1.0, 0.0], [0.01, 0.0]])
    assert between_samples.swept_mixup(mix, rate, accel, 0.1, 0.2) is None
    # An entry exactly at eps reaches it (robot 1, not the first): reported at tau = 0.
    mix = np.array([[0.0, 0.0], [0.0, 0.15]])
    assert between_samples.swept_mixup(mix, np.zeros((2, 2)), np.zeros((2, 2)), 0.1, 0.15) == (0.15, 1, 0.0)


@pytest.mark.filterwarnings("error")
def test_the_mixup_check_raises_no_numpy_warning_without_acceleration():
    mix = np.array([[0.1, 0.0], [0.0, 0.0]])
    rate = np.array([[1.0, 0.0], [0.0, 0.0]])  # one entry moving (x/0 at its vertex), one still (0/0)
    over = between_samples.swept_mixup(mix, rate, np.zeros((2, 2)), 0.1, 0.15)
    assert over == (pytest.approx(0.2), 0, pytest.approx(0.1))


def test_check_period_reports_the_distance_and_the_mixup_rate_it_is_given():
    laplacian = np.array([[1.0, -1.0], [-1.0, 1.0]])
    z = np.array([[0.0, 0.0], [0.2, 0.0]])
    still = np.zeros_like(z)
    common = dict(collision_distance=0.24, laplacian=laplacian, epsilon=0.15, tree=_tree(z))
    with pytest.raises(BarrierError) as err:
        between_samples.check_period(z, still, still, 0.1, mix=None, **common)
    assert err.value.condition == "collision" and err.value.value == pytest.approx(0.2)
    assert "0.2 m apart between control steps" in str(err.value)
    z = np.array([[0.0, 0.0], [3.0, 0.0]])
    common["tree"] = _tree(z)
    mix = np.array([[0.1, 0.0], [0.0, 0.0]])
    # The mix-up rate given wins over L v (here 0): the entry of robot 0 reaches 0.2 at the end.
    with pytest.raises(BarrierError) as err:
        between_samples.check_period(z, still, still, 0.1, mix=mix, mix_rate=np.array([[1.0, 0.0], [0.0, 0.0]]),
                                     **common)  # fmt: skip
    assert err.value.condition == "formation" and err.value.value == pytest.approx(0.2)
    assert "mix-up reaches 0.2 m between control steps" in str(err.value)
    # Without a rate, L v: robot 0 moving at 1 m/s gives rates (1, -1): robot 0 reaches 0.2 again.
    v = np.array([[1.0, 0.0], [0.0, 0.0]])
    with pytest.raises(BarrierError) as err:
        between_samples.check_period(z, v, still, 0.1, mix=mix, **common)
    assert err.value.robots == [0] and err.value.value == pytest.approx(0.2)


def test_a_slow_close_pair_beyond_2r_at_the_start_is_searched():
    # 0.3 m apart, closing at 0.2 m/s for 0.5 s: they end 0.2 m apart. The search radius must reach
    # 0.3 m (2r plus both robots' travel), not 2r minus it.
    z = np.array([[0.0, 0.0], [0.3, 0.0]])
    v = np.array([[0.1, 0.0], [-0.1, 0.0]])
    hit = between_samples.swept_collision(z, v, np.zeros_like(z), 0.5, 0.24, _tree(z))
    assert hit is not None and hit[0] == pytest.approx(0.2) and hit[3] == pytest.approx(0.5)


class _CountingTree(scipy.spatial.cKDTree):
    searches = 0

    def query_pairs(self, *args, **kwargs):
        self.searches += 1
        return super().query_pairs(*args, **kwargs)


def test_no_pair_search_when_the_closest_pair_is_beyond_the_reach_of_the_period():
    # Robots 1 m apart moving at 1 m/s: the search radius is 2r + 2 Ts |v| = 0.44 m.
    z = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    still = np.zeros_like(z)
    tree = _CountingTree(z)
    assert between_samples.swept_collision(z, v, still, 0.1, 0.24, tree, closest=1.0) is None
    assert tree.searches == 0
    # Told of a closer pair than the radius, it searches (and a real approach is found as before).
    assert between_samples.swept_collision(z, v, still, 0.1, 0.24, tree, closest=0.4) is None
    assert tree.searches == 1
    fast = np.array([[4.0, 0.0], [-4.0, 0.0], [0.0, 0.0]])  # radius 2r + 0.8 m: robots 0 and 1 meet
    hit = between_samples.swept_collision(z, fast, still, 0.1, 0.24, tree, closest=1.0)
    assert hit is not None and hit[1:3] == (0, 1) and tree.searches == 2


def _every_candidate(mix, rate, accel, period, epsilon):
    """The largest |m(tau)| over the candidates 0, T and the clipped vertex, every entry evaluated (no bound)."""
    best = None
    for robot in range(mix.shape[0]):
        for axis in range(2):
            m, r, a = mix[robot, axis], rate[robot, axis], accel[robot, axis]
            vertex = min(max(-r / a, 0.0), period) if a != 0 else 0.0
            for tau in (0.0, period, vertex):
                value = abs(m + tau * r + 0.5 * tau**2 * a)
                if best is None or value > best[0]:
                    best = (value, robot, tau)
    return best if best is not None and best[0] >= epsilon else None


@settings(max_examples=300, deadline=None)
@given(
    n=st.integers(1, 6),
    seed=st.integers(0, 2**32 - 1),
    scale=st.sampled_from([(1.0, 0.0, 0.0), (0.5, 1.0, 0.0), (0.5, 0.0, 50.0), (0.9, 0.5, 10.0), (0.99, 0.05, 1.0)]),
)
def test_the_swept_mixup_bound_skips_only_periods_that_stay_below_eps(n, seed, scale):
    # The bound |m| + T |m'| + T^2/2 |m''| lets most periods skip the candidates: the answer must be the
    # one every candidate gives, whether the mix-up stays below eps, reaches it by its rate or by its
    # acceleration alone, or ends just below it.
    rng = np.random.default_rng(seed)
    epsilon, period = 0.15, 0.1
    mix = rng.uniform(-1.0, 1.0, (n, 2)) * scale[0] * epsilon
    rate = rng.uniform(-1.0, 1.0, (n, 2)) * scale[1]
    accel = rng.uniform(-1.0, 1.0, (n, 2)) * scale[2]
    got = between_samples.swept_mixup(mix, rate, accel, period, epsilon)
    want = _every_candidate(mix, rate, accel, period, epsilon)
    if want is None:
        assert got is None
    else:
        assert got is not None and got[0] == pytest.approx(want[0], rel=1e-12) and got[1] == want[1]


@settings(max_examples=200, deadline=None)
@given(n=st.integers(2, 30), seed=st.integers(0, 2**32 - 1), speed=st.floats(0.1, 5.0))
def test_swept_collision_without_a_tree_builds_the_same_one(n, seed, speed):
    # A small swarm's controller builds no k-d tree (every pair is listed directly): the between-samples
    # check builds the tree on z itself when it has to search, with the same answer to the last bit.
    rng = np.random.default_rng(seed)
    z = rng.uniform(0.0, 1.5, (n, 2))
    v = rng.normal(scale=speed, size=(n, 2))
    accel = rng.normal(scale=speed, size=(n, 2))
    with_tree = between_samples.swept_collision(z, v, accel, 0.1, 0.24, scipy.spatial.cKDTree(z))
    assert between_samples.swept_collision(z, v, accel, 0.1, 0.24, None) == with_tree
