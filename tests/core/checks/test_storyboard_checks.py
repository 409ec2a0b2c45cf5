"""The storyboard's guarantees, checked from outside: A4 along a morph, the swept mix-up with a
moving formation, the moving-sigma terms of the controller, A3 while morphing, pictures reached,
zero-length jumps, and runs and exports of format-2 files."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import core
from core.checks import between_samples, dynamic, static
from core.control import controller
from core.control.terms import formation
from core.files import scenario_file
from core.files.exporters import get_exporter, read_run_folder
from core.geometry import storyboard
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from core.sim import stepper
from tests.core.control.test_reference import reference_input
from tests.core.control.test_terms import central_difference

R_SAFE = 0.36


def line(m: int, spacing: float, degrees: float = 0.0) -> list[list[float]]:
    c, s = math.cos(math.radians(degrees)), math.sin(math.radians(degrees))
    xs = [(k - (m - 1) / 2) * spacing for k in range(m)]
    return [[c * x, s * x] for x in xs]


def two_key(first, second, *, t_key=20.0, morph=10.0, duration=40.0, graph="path", extra_groups=(), **group_extra):
    group = {
        "name": "a",
        "shapes": [{"time": 0, "morph": 0, "points": first}, {"time": t_key, "morph": morph, "points": second}],
        "graph": graph,
        "start": [0.0, 0.0],
        "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
    }
    group.update(group_extra)
    doc = {"format": "massgame.scenario/2", "name": "t", "duration": duration, "groups": [group, *extra_groups]}
    return scenario_file.scenario_from_data(copy.deepcopy(doc))


def sampled_min_distance(sc, t0, t1, count=4001):
    """(min over sampled t of the closest same-group pair in sigma(t), its t), by dense sampling."""
    form = storyboard.Formation(sc, Swarm.from_scenario(sc))
    best = (np.inf, np.nan)
    for t in np.linspace(t0, t1, count):
        sigma = form(float(t))[0]
        gaps = np.linalg.norm(sigma[:, None] - sigma[None], axis=2) + np.eye(len(sigma)) * 1e9
        if gaps.min() < best[0]:
            best = (float(gaps.min()), float(t))
    return best


# ---------------------------------------------------------------------------------------------
# A4 along a morph


def test_a_line_turned_by_80_degrees_breaks_a4_halfway_and_the_flag_says_when():
    d = 1.15 * R_SAFE  # R_safe < d < 1.3 R_safe
    sc = two_key(line(9, d), line(9, d, 80.0))
    # The assignment keeps the order (rearrangement inequality): robot j goes to slot j.
    np.testing.assert_allclose(storyboard.composed_offsets(sc.groups[0])[1], line(9, d, 80.0), atol=1e-12)
    flags = [f for f in static.static_checks(sc) if f.check == "A4"]
    assert len(flags) == 1 and flags[0].severity == "violation"
    flag = flags[0]
    # Neighbours are d cos 40 deg apart halfway (t = 15 s): recomputed by sampling sigma(t) densely.
    closest, when = sampled_min_distance(sc, 10.0, 20.0)
    assert closest == pytest.approx(d * math.cos(math.radians(40.0)), rel=1e-6)
    assert when == pytest.approx(15.0, abs=0.01)
    assert flag.value == pytest.approx(closest, abs=1e-9)
    assert flag.t_start < 15.0 < flag.t_end and 0.5 * (flag.t_start + flag.t_end) == pytest.approx(15.0, abs=1e-6)
    assert "at t = 15.0 s" in flag.detail and "a/0 - a/1" in flag.detail and "8 pair(s)" in flag.detail
    # The interval is where sigma's neighbours are within R_safe, checked at its ends and just outside.
    form = storyboard.Formation(sc, Swarm.from_scenario(sc))
    for t, inside in ((flag.t_start + 1e-3, True), (flag.t_end - 1e-3, True), (flag.t_start - 1e-3, False)):
        sigma = form(t)[0]
        assert (np.linalg.norm(np.diff(sigma, axis=0), axis=1).min() <= R_SAFE) == inside, t
    # Run: the robots follow sigma into R_safe of each other (A5, inside the A4 interval), no other
    # group is met (no A3).
    found = dynamic.dynamic_checks(stepper.simulate(sc))
    a5 = [f for f in found if f.check == "A5"]
    assert a5 and not [f for f in found if f.check == "A3"]
    assert flag.t_start - 0.5 <= a5[0].t_start <= 15.0 <= a5[0].t_end <= flag.t_end + 0.5


def test_shapes_spaced_beyond_sqrt2_r_safe_keep_a4_through_the_morph():
    d = 1.45 * R_SAFE
    ring = [[2.0 * math.cos(2 * math.pi * k / 9), 2.0 * math.sin(2 * math.pi * k / 9)] for k in range(9)]
    sc = two_key(line(9, d), ring)
    assert not [f for f in static.static_checks(sc) if f.check == "A4"]
    assert sampled_min_distance(sc, 10.0, 20.0)[0] > R_SAFE


def test_a4_at_a_later_key_is_flagged_with_its_time():
    sc = two_key(line(6, 0.5), line(6, 0.3))
    (flag,) = [f for f in static.static_checks(sc) if f.check == "A4" and f.t_start == f.t_end]
    assert flag.t_start == 20.0 and "in shape 1 (reached at t = 20.0 s)" in flag.detail
    assert flag.value == pytest.approx(0.3)


def test_segment_minimum_matches_dense_sampling():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(200, 2)), rng.normal(size=(200, 2))
    dist, s = storyboard.segment_minimum(a, b)
    grid = np.linspace(0.0, 1.0, 20001)
    path = (1 - grid)[None, :, None] * a[:, None] + grid[None, :, None] * b[:, None]
    sampled = np.linalg.norm(path, axis=2).min(axis=1)
    assert np.all(dist <= sampled + 1e-12) and np.all(dist >= sampled - 1e-7)
    np.testing.assert_allclose(np.linalg.norm((1 - s)[:, None] * a + s[:, None] * b, axis=1), dist, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Zero-length morphs


def test_a_zero_length_morph_built_in_python_is_refused_at_simulate():
    sc = two_key(line(5, 0.5), line(5, 0.5, 30.0))
    g = sc.groups[0]
    jumped = dataclasses.replace(
        sc, groups=(dataclasses.replace(g, keys=(g.keys[0], dataclasses.replace(g.keys[1], morph=0.0))),)
    )
    with pytest.raises(stepper.SimulationRefused) as info:
        stepper.simulate(jumped)
    (flag,) = info.value.flags
    assert flag.check == "morph" and flag.t_start == 20.0 and "jumps by" in flag.detail
    # The jump is the mix-up of the new offsets against the old, recomputed from the Laplacian.
    lap = Swarm.from_scenario(jumped).laplacian
    jump = np.abs(lap @ (np.array(line(5, 0.5, 30.0)) - np.array(line(5, 0.5)))).max()
    assert flag.value == pytest.approx(jump)


# ---------------------------------------------------------------------------------------------
# Between samples


def true_mixup(sc, swarm, form, z, v, u, t, tau):
    zt = z + tau * v + 0.5 * tau * tau * u
    return formation.mixup(swarm.laplacian, zt, form(t + tau)[0])


@pytest.mark.parametrize("t", [13.0, 9.95, 19.97, 4.96])  # inside, the start, the end of a morph; a jump
def test_swept_mixup_with_a_moving_formation_matches_dense_sampling(t):
    rng = np.random.default_rng(int(t * 100))
    first = line(6, 0.6)
    ring = [[1.2 * math.cos(k), 1.2 * math.sin(k)] for k in range(6)]  # not linear in the index: L moves
    sc = two_key(first, ring, morph=10.0)
    if t < 5:  # a small jump at t = 5 s instead: the ring turned by 2 degrees
        sc = two_key(ring, ring, morph=10.0)
        g = sc.groups[0]
        c, s = math.cos(math.radians(2.0)), math.sin(math.radians(2.0))
        turned = np.array(ring) @ np.array([[c, s], [-s, c]])
        key = dataclasses.replace(g.keys[1], time=5.0, morph=0.0, offsets=turned)
        sc = dataclasses.replace(sc, groups=(dataclasses.replace(g, keys=(g.keys[0], key)),))
    swarm = Swarm.from_scenario(sc)
    form = storyboard.Formation(sc, swarm)
    assert form.moving_within(t, 0.1)
    z = form(t)[0] + rng.normal(scale=0.01, size=(6, 2))
    v, u = form(t)[1] + rng.normal(scale=0.05, size=(6, 2)), rng.normal(scale=0.2, size=(6, 2))
    mix = formation.mixup(swarm.laplacian, z, form(t)[0])
    found = between_samples.swept_mixup_morphing(mix, v, u, form(t)[0], form.pieces(t, 0.1), swarm.laplacian, 0.0)
    value, robot, tau = found
    taus = np.linspace(0.0, 0.1, 2001)
    sampled = np.array([np.abs(true_mixup(sc, swarm, form, z, v, u, t, x)).max() for x in taus])
    assert value >= sampled.max() - 1e-12 and value <= sampled.max() + 1e-6
    assert np.abs(true_mixup(sc, swarm, form, z, v, u, t, tau)[robot]).max() == pytest.approx(value, abs=1e-9)
    # The stepper's check (a sound quadratic test within a phase first): it sees the maximum just
    # below it, and nothing just above it.
    rate = np.asarray(swarm.laplacian @ (v - form(t)[1]))
    args = (mix, rate, v, u, 0.1, swarm.laplacian)
    assert between_samples.swept_mixup_moving(*args, 0.999 * sampled.max(), form, t) is not None
    assert between_samples.swept_mixup_moving(*args, 1.001 * sampled.max(), form, t) is None


def test_a_morph_that_pulls_the_formation_apart_stops_between_samples():
    # The robots are at the formation; the morph is so fast that, held still, they would fall out of
    # it within one period: the check with sigma's motion sees it, the frozen quadratic does not.
    sc = two_key(line(4, 0.6), line(4, 0.6, 90.0), t_key=10.05, morph=0.1)
    swarm = Swarm.from_scenario(sc)
    form = storyboard.Formation(sc, swarm)
    z = form(9.95)[0]
    zero = np.zeros_like(z)
    mix = formation.mixup(swarm.laplacian, z, form(9.95)[0])
    common = dict(
        collision_distance=0.24, laplacian=swarm.laplacian, epsilon=0.1, tree=__import__("scipy").spatial.cKDTree(z)
    )
    between_samples.check_period(z, zero, zero, 0.1, mix=mix, mix_rate=zero, **common)  # no formation: quiet
    from core.errors import BarrierError

    with pytest.raises(BarrierError) as info:
        between_samples.check_period(z, zero, zero, 0.1, mix=mix, mix_rate=zero, formation=form, t=9.95, **common)
    assert info.value.condition == "formation" and 0.0 < info.value.tau <= 0.1


# ---------------------------------------------------------------------------------------------
# The controller with sigma(t)


def morph_state(seed=0):
    sc = two_key(line(6, 0.6), [[1.5 * math.cos(k), 1.5 * math.sin(k)] for k in range(6)], graph="delaunay")
    swarm = Swarm.from_scenario(sc)
    desired = DesiredTrajectory(sc, swarm)
    t = 14.0
    sigma, sigma_dot, sigma_ddot = desired.formation(t)
    assert np.abs(sigma_dot).max() > 0.05 and np.abs(sigma_ddot).max() > 0.001  # mid-morph
    rng = np.random.default_rng(seed)
    z = sigma + rng.normal(scale=0.01, size=sigma.shape)
    v = sigma_dot + rng.normal(scale=0.05, size=sigma.shape)
    return sc, swarm, desired, t, z, v


@pytest.mark.parametrize("seed", range(3))
def test_the_moving_sigma_terms_are_the_gradients_of_the_costs_at_sigma_t(seed):
    sc, swarm, desired, t, z, v = morph_state(seed)
    p = sc.params
    sigma, sigma_dot, _ = desired.formation(t)
    z_d, v_d, u_d = desired(t)
    out = controller.CrossingController(p, swarm)(z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot)
    lap = swarm.laplacian
    grad_z = central_difference(lambda x: formation.cost_z(lap, x, sigma, epsilon=p.epsilon, c1z=p.c1z), z)
    grad_v = central_difference(lambda x: formation.cost_v(lap, x - sigma_dot, c1v=p.c1v), v)
    np.testing.assert_allclose(out.terms["formation"], -(grad_z + grad_v), rtol=1e-5, atol=1e-9)
    assert np.abs(grad_v).max() > 1e-3  # sigmadot matters: v alone would give another gradient
    assert np.abs(formation.grad_v(lap, v, c1v=p.c1v) - grad_v).max() > 1e-3
    np.testing.assert_allclose(out.mixup_rate, np.asarray(lap @ (v - sigma_dot)), atol=1e-15)
    # Tracking: -dJ_3/dz - dJ_3/dv + u^d with z^d = zbar + sigma, v^d = vbar + sigmadot, u^d = ubar + sigmaddot.
    zbar = sc.groups[0].path.evaluate(t)[0]
    j3 = lambda x: 0.5 * p.c3z * np.sum((x - (zbar + sigma)) ** 2)  # noqa: E731
    j3v = lambda x: 0.5 * p.c3v * np.sum((x - sigma_dot) ** 2)  # noqa: E731
    expected = -central_difference(j3, z) - central_difference(j3v, v) + desired.formation(t)[2]
    np.testing.assert_allclose(out.terms["tracking"], expected, rtol=1e-6, atol=1e-10)


def test_the_controller_equals_the_loop_reference_during_a_morph():
    sc, swarm, desired, t, z, v = morph_state(3)
    sigma, sigma_dot, _ = desired.formation(t)
    z_d, v_d, u_d = desired(t)
    out = controller.CrossingController(sc.params, swarm)(z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot)
    expected = reference_input(sc, swarm, z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot)
    np.testing.assert_allclose(out.u, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    frozen = reference_input(sc, swarm, z, v, z_d, v_d, u_d)  # with the first shape's constant sigma
    assert np.abs(frozen - expected).max() > 1e-3


# ---------------------------------------------------------------------------------------------
# Run checks


def test_a_morph_next_to_another_group_is_a3_and_a_path_flag_is_not_raised():
    other = {
        "name": "b",
        "shapes": [{"time": 0, "morph": 0, "points": [[0.0, 0.0], [0.0, 0.5]]}],
        "graph": "path",
        "start": [1.5, 0.0],
        "path": {"waypoints": [{"t": 0.0, "at": [1.5, 0.0]}]},
    }
    sc = two_key(line(4, 0.8), line(4, 0.8, 20.0), t_key=15.0, morph=10.0, duration=30.0, extra_groups=[other])
    sc = dataclasses.replace(sc, params=dataclasses.replace(sc.params, sense_radius=0.5))  # a/3 is 0.3 m from b/0
    run = stepper.simulate(sc)
    flags = dynamic.dynamic_checks(run)
    a3 = [f for f in flags if f.check == "A3"]
    assert a3 and all("formation morphs" in f.detail for f in a3)
    assert all(5.0 - 1e-9 <= f.t_start and f.t_end <= 15.0 + 1e-9 for f in a3)
    # Recomputed: a robot of a within R_sense (R_safe or the cone) of b while its sigma moves.
    form = storyboard.Formation(sc, run.swarm)
    k = int(round(a3[0].t_start / 0.1))
    gaps = np.linalg.norm(run.z[k][:4, None] - run.z[k][None, 4:], axis=2)
    moving = np.linalg.norm(form(float(run.t[k]))[1][:4], axis=1) > 0
    assert (gaps.min(axis=1) < 0.5)[moving].any()
    assert not [f for f in static.static_checks(sc) if f.check == "A3"]


# ---------------------------------------------------------------------------------------------
# simulate and the exports on a format-2 file


def test_simulate_and_every_export_work_on_a_format_2_file(tmp_path):
    sc = two_key(line(5, 0.6), line(5, 0.6, 45.0), t_key=8.0, morph=4.0, duration=12.0)
    run = core.simulate(sc)
    folder = tmp_path / "run"
    core.write_run(run, folder)
    written = scenario_file.load_scenario(folder / "scenario.json")
    assert len(written.groups[0].keys) == 2  # the run folder keeps the storyboard (format 2)
    back = read_run_folder(folder)
    form = storyboard.Formation(sc, run.swarm)
    for k in (0, 30, 60, 100):
        np.testing.assert_allclose(back.z_d[k], form(float(back.t[k]))[0], atol=1e-12)  # path holds at 0
    for name in ("show", "robot-csv", "csv", "rosbag", "report"):
        out = get_exporter(name).write(back, tmp_path / f"out-{name}")
        assert Path(out).exists(), name


def test_the_report_lists_each_picture_with_how_it_went_and_draws_it_at_its_place(tmp_path):
    import base64
    import io

    import matplotlib.image

    sc = two_key(line(5, 0.6), line(5, 0.6, 45.0), t_key=8.0, morph=4.0, duration=12.0)
    folder = tmp_path / "run"
    run = core.simulate(sc)
    core.write_run(run, folder)
    page = get_exporter("report").write(read_run_folder(folder), tmp_path / "r.html").read_text()
    story = page.split("<h2>Storyboard</h2>")[1].split("<h2>")[0]
    rows = [r for r in story.split("<tr>")[2:]]
    assert len(rows) == 2 and "<td>1</td>" in rows[1] and "<td>8</td><td>4</td>" in rows[1]
    # Independent: at t_k the farthest robot from its place zbar^d + P_k (the path holds at 0: the
    # place is the key's point whose slot the robot took, here the desired position z^d at t_k).
    k = int(np.argmax(run.t >= 8.0 - 1e-9))
    far = np.linalg.norm(run.z[k:] - run.z_d[k:], axis=2).max(axis=1)
    assert far.max() <= 0.25 * R_SAFE  # it stands on time through its hold (to the end of the run)
    assert "<td>on time</td>" in rows[1] and f"<td>{far[0]:.3g} / {far.max():.3g}</td>" in rows[1], rows[1]
    assert "1 of 1 pictures stand at their places on time" in story
    png = story.split('alt="pictures" src="data:image/png;base64,')[1].split('"')[0]
    image = matplotlib.image.imread(io.BytesIO(base64.b64decode(png)))
    assert image.shape[1] > 1.5 * image.shape[0]  # one group, two pictures side by side
    # Without a storyboard there is no such section.
    plain = two_key(line(5, 0.6), line(5, 0.6), t_key=8.0, morph=4.0, duration=2.0)
    plain = dataclasses.replace(plain, groups=tuple(dataclasses.replace(g, keys=()) for g in plain.groups))
    core.write_run(core.simulate(plain), tmp_path / "plain")
    assert "<h2>Storyboard</h2>" not in get_exporter("report").write(
        read_run_folder(tmp_path / "plain"), tmp_path / "p.html").read_text()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), m=st.integers(2, 12))
def test_min_sum_assignment_keeps_every_pair_min_a_b_over_sqrt2_apart(seed, m):
    # The notes' bound, checked by sampling the straight-line morph: with the CAPT assignment every
    # pair stays at least min(|a|, |b|) / sqrt(2) apart at every s; so shapes spaced beyond
    # sqrt(2) R_safe keep A4, and close_approaches (which tests only the pairs that can break it)
    # finds what dense sampling finds.
    rng = np.random.default_rng(seed)
    start, shape = rng.uniform(-2, 2, (m, 2)), rng.uniform(-2, 2, (m, 2))
    end = shape[storyboard.assign(start, shape)]
    s = np.linspace(0.0, 1.0, 2001)[:, None, None]
    path = (1 - s) * start[None] + s * end[None]
    j, k = np.triu_indices(m, 1)
    along = np.linalg.norm(path[:, j] - path[:, k], axis=2).min(axis=0)
    bound = np.minimum(np.linalg.norm(start[j] - start[k], axis=1), np.linalg.norm(end[j] - end[k], axis=1))
    assert np.all(along >= bound / math.sqrt(2) - 1e-9)
    radius = 0.5
    morph = storyboard.Morph(0, 1, (0, m), 0.0, 10.0, start, end)
    found = storyboard.close_approaches(morph, radius)
    expected = {(int(a), int(b)) for a, b, d in zip(j, k, along, strict=True) if d <= radius - 1e-6}
    got = {tuple(p) for p in found.pairs.tolist()}
    assert expected <= got and all(d <= radius for d in found.distance)
    for (a, b), d in zip(found.pairs.tolist(), found.distance, strict=True):
        sampled = along[(j == a) & (k == b)][0]
        assert d <= sampled + 1e-12 and d >= sampled - 1e-5
