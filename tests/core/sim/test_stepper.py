"""The zero-order-hold step, the fine (RK4) mode, and barrier stops."""

from __future__ import annotations

import numpy as np
import pytest

from core.control.controller import CrossingController
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Integration, Swarm
from core.sim import stepper
from tests.helpers import TRIANGLE, group, scenario


def crossing_pair(duration=8.0, interpolation="smooth"):
    """Two triangles crossing on smooth paths: interactions, moving targets, non-zero u^d."""
    waypoints_a = [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 20.0, "at": [3.0, 3.0]}]
    waypoints_b = [{"t": 0.0, "at": [3.0, 0.0]}, {"t": 20.0, "at": [0.0, 3.0]}]
    return scenario(
        [
            group("a", TRIANGLE, [0.0, 0.0], interpolation=interpolation, waypoints=waypoints_a),
            group("b", TRIANGLE, [3.0, 0.0], interpolation=interpolation, waypoints=waypoints_b),
        ],
        duration=duration,
    )


def test_zoh_step_reproduces_the_exact_discretisation():
    sc = crossing_pair(duration=3.0)
    run = stepper.simulate(sc)
    swarm = Swarm.from_scenario(sc)
    controller = CrossingController(sc.params, swarm)
    desired = DesiredTrajectory(sc, swarm)
    ts = sc.params.control_period
    assert run.completed and run.u.shape[0] == 30
    for k in (0, 7, 29):
        u = controller(run.z[k], run.v[k], *desired(run.t[k])).u
        np.testing.assert_array_equal(run.u[k], u)
        np.testing.assert_allclose(run.z[k + 1], run.z[k] + ts * run.v[k] + 0.5 * ts**2 * u, rtol=0, atol=1e-14)
        np.testing.assert_allclose(run.v[k + 1], run.v[k] + ts * u, rtol=0, atol=1e-14)
    assert np.abs(run.u).max() > 1e-3  # the robots really accelerate


def test_fine_mode_converges_as_substeps_grow():
    sc = crossing_pair(duration=6.0)
    finals = {
        n: stepper.simulate(sc, integration=Integration(method="rk4", substeps=n)).z[-1] for n in (1, 2, 4, 8, 32)
    }
    errors = [np.abs(finals[n] - finals[32]).max() for n in (1, 2, 4, 8)]
    assert all(a > b for a, b in zip(errors, errors[1:], strict=False)), errors
    assert errors[-1] < errors[0] / 100, errors  # fourth order: about 16x per doubling
    zoh = stepper.simulate(sc).z[-1]
    assert np.abs(zoh - finals[32]).max() > errors[-1]  # ZOH is a different (sampled) system


def test_fine_mode_reports_mean_acceleration_so_commands_reach_the_next_velocity():
    sc = crossing_pair(duration=2.0)
    run = stepper.simulate(sc, integration=Integration(method="rk4", substeps=4))
    np.testing.assert_allclose(run.command_velocity(), run.v[1:], atol=1e-12)


def head_on(speed=3.0, gap=1.0):
    return scenario(
        [
            group("a", [[0.0, 0.0]], [0.0, 0.0], initial_velocities=[[speed, 0.0]]),
            group("b", [[0.0, 0.0]], [gap, 0.0], initial_velocities=[[-speed, 0.0]]),
        ],
        duration=5.0,
    )


def test_stepping_past_the_collision_barrier_stops_the_run_with_time_and_robots():
    run = stepper.simulate(head_on(speed=6.0))
    assert run.stop is not None and run.stop.reason == "barrier"
    assert run.stop.condition == "collision"
    assert set(run.stop.robots) == {"a/0", "b/0"}
    assert 0 < run.stop.t < run.scenario.params.control_period  # inside the first period, between samples
    assert "between control steps" in run.stop.message
    assert "shorter control period or the fine mode" in run.stop.message
    # Every recorded state is valid, and no input is kept for the step that crossed the barrier.
    assert run.min_distance.min() > 2 * run.scenario.params.robot_radius
    assert run.u.shape[0] == run.n_states - 1
    assert np.all(np.isfinite(run.z)) and np.all(np.isfinite(run.u))


def test_fine_mode_finds_the_barrier_inside_a_period():
    run = stepper.simulate(head_on(speed=50.0), integration=Integration(method="rk4", substeps=4))
    assert run.stop is not None and run.stop.condition == "collision"
    assert "More RK4 sub-steps" in run.stop.message
    steps = run.stop.t / run.scenario.params.control_period
    assert abs(steps - round(steps)) > 1e-6, run.stop.t  # at an RK4 stage, not a control step
    assert run.stop.t < run.scenario.params.control_period * (run.n_states)  # inside the period after the last state


def test_a_run_can_be_cancelled_from_the_callback():
    sc = crossing_pair(duration=5.0)
    seen = []

    def on_step(info):
        seen.append(info.k)
        return info.k < 10

    run = stepper.simulate(sc, on_step=on_step)
    assert run.stop is not None and run.stop.reason == "cancelled"
    assert seen == list(range(11)) and run.n_states == 11


def test_simulate_refuses_overlapping_robots():
    sc = scenario([group("a", [[0.0, 0.0]], [0.0, 0.0]), group("b", [[0.0, 0.0]], [0.1, 0.0])])
    with pytest.raises(stepper.SimulationRefused, match="A1"):
        stepper.simulate(sc)
