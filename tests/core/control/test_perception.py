"""The perturbation model (core/control/perception.py): each robot's input from its own perception, a delay that
feeds k-period-old states and D^sc values, dropouts, brakes, and the exact run when nothing is perturbed."""

from __future__ import annotations

import numpy as np
import pytest

from core.checks.dynamic import TRACKING_TOLERANCE
from core.checks.summary import summarize
from core.control.controller import CrossingController
from core.control.law import Plan
from core.control.perception import PerceivingController, Perturbation, Streams
from core.errors import BarrierError
from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from core.sim import stepper
from core.studies.robustness import RunTask, simulate_one, study_summary
from tests.helpers import TRIANGLE, document, group, random_state, scenario


def crossing(duration=12.0, **params):
    """Two triangles trading places through each other: every term of eq. (57) at work."""
    return scenario(
        [group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [2.0, 0.0], [0.0, 1.6])],
        duration=duration,
        params={"sense_radius": 2.0, **params},
    )


def test_perception_without_noise_is_the_controller_row_by_row():
    """The per-observer kernel (ordered pairs, each summed onto its observer alone) gives the central
    controller's input to rounding, on random states with pairs inside R_safe and in the velocity cone."""
    rng = np.random.default_rng(5)
    sc = scenario(
        [group("a", TRIANGLE * 3, [0.0, 0.0], graph="ring"), group("b", TRIANGLE * 3, [1.0, 0.0], graph="path")],
        params={"sense_radius": 2.0, "epsilon": 100.0},
    )
    swarm = Swarm.from_scenario(sc)
    controller = CrossingController(sc.params, swarm)
    for trial in range(5):
        z, v = random_state(rng, swarm.n_robots, spread=1.5, min_gap=0.27)
        z_d, v_d, u_d = z + rng.normal(size=z.shape), np.zeros_like(z), np.zeros_like(z)
        expected = controller(z, v, z_d, v_d, u_d)
        assert len(expected.nz_pairs) and len(expected.nv_active_pairs), "the state exercises both collision terms"
        perceiving = PerceivingController(sc, Perturbation(), Streams.of(0, trial))
        got = perceiving.control(z, v, Plan(0.0, z_d, v_d, u_d, swarm.sigma))
        np.testing.assert_allclose(got.u, expected.u, rtol=1e-11, atol=1e-14)
        np.testing.assert_array_equal(got.mixup, expected.mixup)


def test_zero_perturbation_is_the_exact_run_bit_for_bit():
    sc = crossing()
    exact = stepper.simulate(sc)
    for index in (0, 3):
        placed, run, perception = simulate_one(sc, Perturbation(), seed=11, index=index, record=None)
        assert perception is None and placed is sc
        for name in ("z", "v", "u", "z_d"):
            np.testing.assert_array_equal(getattr(run, name), getattr(exact, name))
        assert summarize(run) == summarize(exact)


def _rows(task, document_, indices):
    rows = {i: task(document_, i) for i in indices}
    for row in rows.values():
        row.pop("wall_s")
    return rows


def test_runs_are_reproducible_from_the_seed_in_any_order():
    doc = document(
        [group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [2.0, 0.0], [0.0, 1.6])],
        duration=8.0, params={"sense_radius": 2.0},
    )  # fmt: skip
    magnitudes = {"placement": 0.005, "sense_position": 0.005, "sense_velocity": 0.005, "actuation": 0.01,
                  "delay": 1, "dropout": 0.3}  # fmt: skip
    task = RunTask(magnitudes, seed=7)
    first = _rows(task, doc, [0, 1, 2])
    again = _rows(task, doc, [2, 0, 1])
    assert first == again
    other = _rows(RunTask(magnitudes, seed=8), doc, [0, 1, 2])
    assert [first[i]["max_mixup"] for i in range(3)] != [other[i]["max_mixup"] for i in range(3)]
    assert len({first[i]["max_mixup"] for i in range(3)}) == 3, "runs of one seed differ from each other"
    # The states themselves, not only their summaries.
    sc = crossing(duration=8.0)
    p = Perturbation(**magnitudes)
    _, a, _ = simulate_one(sc, p, 7, 1, record=None)
    _, b, _ = simulate_one(sc, p, 7, 1, record=None)
    np.testing.assert_array_equal(a.z, b.z)
    np.testing.assert_array_equal(a.u, b.u)


def _dsc(mix, eps):
    angle = np.pi / (2 * eps) * mix
    return np.sin(angle) / np.cos(angle) ** 2


@pytest.mark.parametrize("k", [1, 3])
def test_a_delay_of_k_periods_feeds_k_period_old_states_and_dsc(k):
    """Three robots: a and its graph neighbour a' (group A), b (group B) inside R_safe of a. The
    velocity term is turned off (c2v = 1e-300) so the input is written out by hand from the
    recorded states: a sees a' and b as they were k periods ago, and receives the D^sc that a'
    computed k periods ago from what a' saw then (a as it was 2k periods ago)."""
    params = {"c2v": 1e-300, "sense_radius": 2.0}
    sc = scenario(
        [
            group("A", [[0.0, 0.0], [0.5, 0.0]], [0.0, 0.0], [0.4, 0.3], graph="path",
                  initial_positions=[[0.0, 0.0], [0.52, 0.01]], initial_velocities=[[0.02, 0.05], [-0.03, 0.0]]),
            group("B", [[0.0, 0.0]], [-0.1, 0.3], [-0.6, 0.3],
                  initial_positions=[[-0.1, 0.3]], initial_velocities=[[-0.01, 0.02]]),
        ],
        duration=2.0, params=params,
    )  # fmt: skip
    p = sc.params
    placed, run, _ = simulate_one(sc, Perturbation(delay=k), 0, 0, record=None)
    assert run.completed
    sigma = Swarm.from_scenario(sc).sigma
    z, v, z_d = run.z, run.v, run.z_d
    eps = p.epsilon

    def expected_a(step, lag):
        old, older = max(step - lag, 0), max(step - 2 * lag, 0)
        mix_a = (z[step, 0] - sigma[0]) - (z[old, 1] - sigma[1])
        mix_a1_then = (z[old, 1] - sigma[1]) - (z[older, 0] - sigma[0])
        u = -p.c1z * (_dsc(mix_a, eps) - _dsc(mix_a1_then, eps)) - p.c1v * (v[step, 0] - v[old, 1])
        for other in (1, 2):
            gap = z[step, 0] - z[old, other]
            dist = np.hypot(*gap)
            if dist < p.safe_radius:
                c = (p.safe_radius**2 - dist**2) / (dist**2 - p.collision_distance**2) ** 3
                u = u + p.c2z * c * gap
        return u - p.c3z * (z[step, 0] - z_d[step, 0]) - p.c3v * v[step, 0]

    assert np.hypot(*(z[2 * k, 0] - z[k, 2])) < p.safe_radius, "b is inside a's R_safe as a sees it"
    for step in (2 * k, 2 * k + 1, 10, 19):
        np.testing.assert_allclose(run.u[step, 0], expected_a(step, k), rtol=1e-12, atol=1e-16)
        with pytest.raises(AssertionError):  # the same formula with the current states is not what a did
            np.testing.assert_allclose(run.u[step, 0], expected_a(step, 0), rtol=1e-6, atol=0)


def test_a_placement_that_breaks_a1_could_not_start_and_is_counted_apart():
    doc = document([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [3.0, 0.0])], duration=2.0)
    far = RunTask({"placement": 0.2}, seed=1)
    rows = [far(doc, i) for i in range(4)]
    assert not any(r["started"] for r in rows)
    assert all("A1" in r["refused"] for r in rows)
    near = RunTask({"placement": 1e-4}, seed=1)
    rows += [dict(near(doc, i), run=4 + i) for i in range(2)]
    summary = study_summary(scenario_file.scenario_from_data(doc), Perturbation(placement=0.2), 1, rows)
    assert summary["could_not_start"] == 4 and summary["started"] == 2
    assert summary["shares"]["(7)"]["runs"] == 2 and summary["shares"]["(7)"]["held"] == 2


def _lone_group_run(graph, dropped_robot, drop_step=30, duration=250.0):
    sc = scenario(
        [group("a", [[0.0, 0.0], [0.6, 0.0], [1.2, 0.0]], [0.0, 0.0], [0.0, 3.0], graph=graph)],
        duration=duration,
    )
    drop_at = np.full(3, -1)
    drop_at[dropped_robot] = drop_step
    perception = PerceivingController(sc, Perturbation(dropout=1.0), Streams.of(0, 0), drop_at)
    return sc, stepper.simulate(sc, perception=perception), perception


def test_a_dropped_robot_stays_put_and_leaves_its_groups_6_and_8():
    sc, run, perception = _lone_group_run("complete", dropped_robot=2)
    assert run.completed
    rest = perception.rest[2]
    k0 = 31  # the drop at step 30 brakes to rest in one period
    np.testing.assert_allclose(run.z[k0:, 2], np.broadcast_to(rest, run.z[k0:, 2].shape), rtol=0, atol=1e-12)
    assert np.abs(run.v[k0:, 2]).max() < 1e-12
    # The rest of the group went on to its goal, 3 m away: with the dropped robot still in the graph
    # the mix-up would be far beyond eps; the run's (6) leaves it out, and so does (8).
    swarm = Swarm.from_scenario(sc)
    full = np.asarray(swarm.laplacian @ (run.z[-1] - swarm.sigma))
    assert np.abs(full).max() > 5 * sc.params.epsilon
    summary = summarize(run)
    assert summary["conditions"]["mixup"]["holds"] and summary["conditions"]["tracking"]["holds"]
    np.testing.assert_allclose(run.z[-1, :2], run.z_d[-1, :2], atol=TRACKING_TOLERANCE * 3.0)
    np.testing.assert_array_equal(run.z_d[k0:, 2], np.broadcast_to(rest, run.z_d[k0:, 2].shape))
    assert perception.events.dropped == [(2, pytest.approx(3.0))]
    assert perception.events.graph_split_t is None


def test_a_dropout_that_splits_the_graph_is_reported():
    _, run, perception = _lone_group_run("path", dropped_robot=1, drop_step=5, duration=2.0)
    assert perception.events.graph_split_t == pytest.approx(0.5)
    assert perception.events.graph_split_groups == ["a"]


def test_a_robot_whose_perception_is_at_a_barrier_brakes_and_the_run_goes_on():
    """Two robots of different groups held 0.27 m apart (2r = 0.24): 2 cm position noise makes each
    now and then see the other at or below 2r. It brakes for that period (u = -v / Ts), each time
    counted, and the run goes on."""
    sc = scenario(
        [group("a", [[0.0, 0.0]], [0.0, 0.0]), group("b", [[0.0, 0.0]], [0.27, 0.0])],
        duration=20.0, params={"sense_radius": 1.0},
    )  # fmt: skip
    _, run, perception = simulate_one(sc, Perturbation(sense_position=0.02), 3, 0, record=None)
    ts = sc.params.control_period
    braked = np.all(run.u == -run.v[:-1] / ts, axis=2) & np.any(run.v[:-1] != 0, axis=2)
    events = perception.events
    assert events.brakes_collision > 0 and events.brakes_formation == 0
    assert int(braked.sum()) == events.brakes
    assert run.completed, run.stop


def test_perturbation_magnitudes_are_checked():
    for bad, message in (({"placement": -1.0}, "placement"), ({"delay": 1.5}, "delay"),
                         ({"dropout": 2.0}, "probability"), ({"actuation": float("nan")}, "actuation")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            Perturbation(**bad)


def test_a_perception_needs_the_sampled_crossing_controller():
    sc = crossing()
    import dataclasses

    from core.model.scenario import Integration

    fine = dataclasses.replace(sc, integration=Integration(method="rk4", substeps=2))
    with pytest.raises(ValueError, match="zoh"):
        stepper.simulate(fine, perception=PerceivingController(fine, Perturbation(delay=1), Streams.of(0, 0)))
    orca = dataclasses.replace(sc, controller="orca")
    with pytest.raises(ValueError, match="crossing"):
        stepper.simulate(orca, perception=PerceivingController(orca, Perturbation(delay=1), Streams.of(0, 0)))


def test_desired_trajectory_is_untouched_without_dropouts():
    sc = crossing()
    swarm = Swarm.from_scenario(sc)
    plan = Plan.at(DesiredTrajectory(sc, swarm), 0.0)
    assert PerceivingController(sc, Perturbation(delay=1), Streams.of(0, 0)).desired(plan) is plan


def _seen_from_force(force, z_i, p):
    """Where robot i perceived the other robot, recovered from i's position-collision force
    c2z c^z(L) (z_i - z_seen) alone (c^z(L) L decreases on (2r, R_safe))."""
    import scipy.optimize

    def excess(dist):
        c = (p.safe_radius**2 - dist**2) / (dist**2 - p.collision_distance**2) ** 3
        return p.c2z * c * dist - np.hypot(*force)

    dist = scipy.optimize.brentq(excess, p.collision_distance * (1 + 1e-9), p.safe_radius)
    return z_i - dist * force / np.hypot(*force)


def test_each_observer_draws_its_own_noise_of_each_robot_it_sees():
    """Robots a0 and a1 both see b inside R_safe (and not each other). Each perceives b at its own
    noisy place (not one draw of b shared by all observers), each within the 4-sigma clip of the
    truth; and b's view of a0 is not a0's view of b (the pair's forces are no longer opposite)."""
    sigma = 0.005
    sc = scenario(
        [group("a", [[-0.3, 0.0], [0.3, 0.0]], [0.0, 0.0], graph="path"), group("b", [[0.0, 0.0]], [0.0, 0.0])],
        params={"sense_radius": 1.0},
    )  # fmt: skip
    p = sc.params
    swarm = Swarm.from_scenario(sc)
    z = swarm.sigma.copy()
    z[2] = [0.0, 0.0]
    v = np.zeros_like(z)
    plan = Plan(0.0, z, v, v, swarm.sigma)
    exact = PerceivingController(sc, Perturbation(), Streams.of(0, 0)).control(z, v, plan).terms["collision_position"]
    np.testing.assert_allclose(_seen_from_force(exact[0], z[0], p), z[2], atol=1e-9)  # the recovery itself
    out = PerceivingController(sc, Perturbation(sense_position=sigma), Streams.of(0, 0)).control(z, v, plan)
    force = out.terms["collision_position"]
    seen_by_0, seen_by_1 = _seen_from_force(force[0], z[0], p), _seen_from_force(force[1], z[1], p)
    for seen in (seen_by_0, seen_by_1):
        assert 0 < np.abs(seen - z[2]).max() <= 4 * sigma + 1e-9
    assert np.abs(seen_by_0 - seen_by_1).max() > 1e-4
    assert np.abs(force[2] + force[0] + force[1]).max() > 1e-6  # exact: the three sum to zero
    np.testing.assert_allclose(exact[2] + exact[0] + exact[1], 0.0, atol=1e-15)


def test_a_perceiving_controller_at_a_barrier_names_every_robot_there_as_the_exact_one_does():
    """Two pairs in contact at once (a/0-b/0 at 0.20 m, a/2-b/2 at 0.22 m, 2r = 0.24 m): both controllers
    refuse the state with the same error, the closest pair first, then every other robot in contact."""
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [5.0, 0.0])],
                  params={"sense_radius": 1.0, "epsilon": 100.0})  # b bent out of shape: no mix-up barrier
    swarm = Swarm.from_scenario(sc)
    z = swarm.sigma.copy()
    z[3] = z[0] + [0.20, 0.0]  # b/0 beside a/0
    z[5] = z[2] + [0.0, 0.22]  # b/2 above a/2
    z[4] = [5.0, 5.0]
    v = np.zeros_like(z)
    gaps = np.linalg.norm(z[:, None] - z[None], axis=2) + np.eye(len(z)) * 1e9
    in_contact = set(np.flatnonzero((gaps <= sc.params.collision_distance).any(axis=1)).tolist())
    assert in_contact == {0, 2, 3, 5}
    errors = []
    perceiving = PerceivingController(sc, Perturbation(delay=2), Streams.of(0, 0))
    for make in (
        lambda: CrossingController(sc.params, swarm)(z, v, z, v, v),
        lambda: perceiving.control(z, v, Plan(0.0, z, v, v, swarm.sigma)),
    ):
        with pytest.raises(BarrierError) as info:
            make()
        errors.append(info.value)
    exact, perceived = errors
    assert exact.condition == perceived.condition == "collision"
    assert perceived.robots[:2] == [0, 3] and set(perceived.robots) == in_contact
    assert (perceived.robots, perceived.value, perceived.detail) == (exact.robots, exact.value, exact.detail)
