"""Targeted scenarios for three bugs that once survived the quick suite (issue 12, point 1).

Each test builds a scenario where the check in question is the only thing that can tell, and
computes the expected answer from positions, the graph Laplacian and the ZOH parabola, not from the
checker's own records:

- the between-samples mix-up barrier (a mix-up entry that crosses eps inside a period and is back
  below it at both samples);
- A6 for pairs inside R_safe (two robots that settle inside R_safe at rest: no velocity-cone
  interaction, only the N^z pair);
- condition (8) (a run that ends far from its targets, and one that converges).
"""

from __future__ import annotations

import numpy as np

from core.checks import dynamic, summary
from core.control.controller import CrossingController
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from core.sim import stepper
from tests.helpers import TRIANGLE, group, scenario

TS = 0.1
EPS = 0.1
R_SAFE = 0.36
TWO_R = 0.24


def _pair_mixup_parabola(z, v, u, tau):
    """Mix-up entries of a 2-robot path graph (L = [[1, -1], [-1, 1]]) along z + tau v + tau^2/2 u."""
    lap = np.array([[1.0, -1.0], [-1.0, 1.0]])
    sigma = np.array([[0.0, 0.0], [1.0, 0.0]])
    path = z[None] + tau[:, None, None] * v[None] + 0.5 * (tau**2)[:, None, None] * u[None]
    return np.abs(np.einsum("ij,kjd->kid", lap, path - sigma[None]))  # (T, 2, 2)


def test_a_mixup_that_crosses_eps_between_two_samples_stops_the_run_inside_the_period():
    # Two robots of a path graph, pulled apart along x and moving further apart: their mix-up entry
    # rises towards eps, the formation barrier turns it round within the period, and at t = Ts it is
    # back below eps. Only the check along the held-input parabola can see it.
    init = [[-0.047, 0.0], [1.047, 0.0]]
    vel = [[-0.15, 0.0], [0.15, 0.0]]
    sc = scenario(
        [group("a", [[0, 0], [1, 0]], [0, 0], graph="path", initial_positions=init, initial_velocities=vel)],
        duration=2.0,
    )
    z0, v0 = np.array(init), np.array(vel)
    swarm = Swarm.from_scenario(sc)
    z_d, v_d, u_d = DesiredTrajectory(sc, swarm)(0.0)
    u0 = CrossingController(sc.params, swarm)(z0, v0, z_d, v_d, u_d).u
    tau = np.linspace(0.0, TS, 2001)
    entries = _pair_mixup_parabola(z0, v0, u0, tau)
    peak = entries.max(axis=(1, 2))
    assert peak[0] < EPS and peak[-1] < EPS, "both samples must be below eps (else a sample check sees it)"
    crossing = tau[np.flatnonzero(peak >= EPS)]
    assert crossing.size, f"the parabola must reach eps inside the period (peak {peak.max():.6g})"

    run = stepper.simulate(sc)
    assert run.stop is not None and run.stop.reason == "barrier", run.stop
    assert run.stop.condition == "formation"
    assert run.stop.robots == ["a/0"] or set(run.stop.robots) <= {"a/0", "a/1"}
    assert crossing[0] - 1e-3 <= run.stop.t <= crossing[-1] + 1e-3, (run.stop.t, crossing[[0, -1]])
    assert 0.0 < run.stop.t < TS
    assert run.stop.value >= EPS and abs(run.stop.value - peak.max()) < 1e-6
    assert run.n_states == 1  # nothing past the period that broke the barrier is recorded


def _pairs_within(z, radius):
    d = np.linalg.norm(z[:, :, None, :] - z[:, None, :, :], axis=-1)  # (K, N, N)
    i, j = np.triu_indices(z.shape[1], 1)
    return d[:, i, j] < radius, i, j


def test_a6_flags_robots_that_stay_inside_r_safe_at_rest():
    # Two robots of one group placed 0.30 m apart (between 2r and R_safe; A4 is broken on purpose):
    # the collision term keeps them apart a little, the formation term holds them, and they rest
    # inside R_safe. Same group means no velocity-cone pair ever: only the N^z pair tells A6.
    sc = scenario([group("a", [[0, 0], [0.3, 0.0]], [0.0, 0.0], graph="path")], duration=60.0)
    run = stepper.simulate(sc)
    assert run.completed, run.stop
    inside, _, _ = _pairs_within(run.z, R_SAFE)
    inside = inside[:, 0]
    assert inside[-1], "the pair must still be inside R_safe at the end"
    speed = np.linalg.norm(run.v[-1, 0] - run.v[-1, 1])
    assert speed < dynamic.INTERACTION_SPEED_TOLERANCE, f"they must be at rest (relative speed {speed:.3g})"
    window = run.t >= run.t[-1] - sc.settle_time - 1e-9
    a6 = [f for f in dynamic.dynamic_checks(run) if f.check == "A6"]
    assert len(a6) == 1, a6
    assert set(a6[0].robots) == {"a/0", "a/1"}
    assert a6[0].t_end == run.t[np.flatnonzero(inside)[-1]]  # the last state inside R_safe, from positions
    assert a6[0].t_start == run.t[np.flatnonzero(inside & window)[0]]  # the first one in the settle window


def test_a6_is_not_raised_when_the_pair_rests_outside_r_safe():
    # The same two robots 0.40 m apart: no pair inside R_safe at any time, no A6.
    sc = scenario([group("a", [[0, 0], [0.4, 0.0]], [0.0, 0.0], graph="path")], duration=60.0)
    run = stepper.simulate(sc)
    inside, _, _ = _pairs_within(run.z, R_SAFE)
    assert not inside.any()
    assert not [f for f in dynamic.dynamic_checks(run) if f.check == "A6"]


def _farthest_m(z, z_d):
    """The largest ||z_ij - z_ij^d|| over the robots per state, m."""
    return np.linalg.norm(z - z_d, axis=2).max(axis=1)


def test_condition_8_fails_on_a_run_that_ends_far_from_its_targets():
    # Ten seconds of the Table 1 tracking gains cover a fraction of a 3 m move: (8) cannot hold.
    sc = scenario([group("a", TRIANGLE, [0, 0], [3, 3])], duration=10.0)
    run = stepper.simulate(sc)
    assert run.completed
    err = _farthest_m(run.z, run.z_d)
    assert err[-1] > 0.5 * err.max()  # independent: still far from the targets
    flags = [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]
    assert len(flags) == 1 and flags[0].t_start == run.t[0] and flags[0].t_end == run.t[-1]  # window: the run
    assert set(flags[0].robots) == {"a/0", "a/1", "a/2"}
    assert summary.summarize(run)["conditions"]["tracking"]["holds"] is False


def test_condition_8_holds_on_a_run_that_converges():
    sc = scenario([group("a", TRIANGLE, [0, 0], [1, 1])], duration=300.0)
    run = stepper.simulate(sc)
    err = _farthest_m(run.z, run.z_d)
    assert err[run.t >= 280.0].max() <= 0.1 * sc.params.safe_radius  # independent, in metres, every robot
    assert not [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]
    assert summary.summarize(run)["conditions"]["tracking"]["holds"] is True
