"""The one loop (core/sim/loop.py): any controller behind the interface, one non-finite check for all of
them, a controller that owns its integration, and the run's checks handed to the per-step callback."""

from __future__ import annotations

import dataclasses

import numpy as np

from core.checks.dynamic import RunChecker
from core.control.controller import CrossingController
from core.model.scenario import Swarm
from core.sim.loop import Loop
from tests.core.sim.test_stepper import crossing_pair
from tests.helpers import TRIANGLE, group, scenario


def crossing(duration=3.0):
    return scenario(
        [group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [2.0, 0.0], [0.0, 1.6])],
        duration=duration, params={"sense_radius": 2.0},
    )  # fmt: skip


class Overflowing:
    """The exact controller, except that one robot's input is infinite from time ``at`` on."""

    integrator = None

    def __init__(self, sc, robot: int, at: float) -> None:
        self.inner = CrossingController(sc.params, Swarm.from_scenario(sc), sc.robot)
        self.laplacian = self.inner.laplacian
        self.robot, self.at = robot, at

    def desired(self, plan):
        return plan

    def control(self, z, v, plan):
        out = self.inner.control(z, v, plan)
        if plan.t < self.at - 1e-9:
            return out
        u = out.u.copy()
        u[self.robot] = [np.inf, 0.0]
        return dataclasses.replace(out, u=u)


class Euler:
    """A controller's own integration (as RVO2 is ORCA's): explicit Euler, whose state goes NaN at t_bad."""

    label = "Euler"
    remedy = ""

    def __init__(self, ts: float, robot: int, t_bad: float) -> None:
        self.ts, self.robot, self.t_bad = ts, robot, t_bad

    def start(self, z, v):
        return z.copy(), v.copy()

    def advance(self, t, z, v, out, plan):
        z_next, v_next = z + self.ts * v, v + self.ts * out.u
        if t >= self.t_bad - 1e-9:
            z_next[self.robot] = np.nan
        return z_next, v_next, out.u


class OwnIntegration(Overflowing):
    def __init__(self, sc, robot: int, t_bad: float) -> None:
        super().__init__(sc, robot, at=np.inf)
        self.integrator = Euler(sc.params.control_period, robot, t_bad)


def test_an_input_that_is_not_finite_stops_the_run_at_its_state_naming_the_robot():
    sc = crossing()
    swarm = Swarm.from_scenario(sc)
    ts = sc.params.control_period
    run = Loop(sc, swarm, Overflowing(sc, robot=4, at=7 * ts)).run(None)
    stop = run.stop
    assert stop is not None and stop.reason == "barrier" and stop.condition == "non-finite"
    assert stop.robots == ["b/1"] and np.isnan(stop.value)
    assert stop.t == 7 * ts and "the input overflowed" in stop.message and "ZOH" in stop.message
    assert run.n_states == 7 and run.u.shape[0] == 6  # the state whose input overflowed is not kept
    assert np.all(np.isfinite(run.z)) and np.all(np.isfinite(run.u))


def test_a_controller_that_owns_its_integration_is_integrated_by_it_and_checked_the_same():
    sc = crossing()
    swarm = Swarm.from_scenario(sc)
    ts = sc.params.control_period
    run = Loop(sc, swarm, OwnIntegration(sc, robot=2, t_bad=4 * ts)).run(None)
    # Its own steps (Euler: z + Ts v), not the loop's zero-order hold (z + Ts v + Ts^2 / 2 u).
    np.testing.assert_array_equal(run.z[1:], run.z[:-1] + ts * run.v[:-1])
    assert np.abs(run.u).max() > 1e-3
    stop = run.stop
    assert stop is not None and stop.condition == "non-finite" and stop.robots == ["a/2"]
    assert stop.t == 5 * ts and "NaN" in stop.message and "(Euler," in stop.message
    assert run.n_states == 5 and np.all(np.isfinite(run.z))


def test_the_callback_sees_the_runs_own_checks():
    """What a live view shows (``StepInfo.checker``) is what a checker fed the same states finds, state by state."""
    sc = crossing_pair(duration=8.0)  # the targets move while the groups interact: A3 is flagged
    swarm = Swarm.from_scenario(sc)
    apart = RunChecker(sc, swarm)
    seen = []

    def on_step(info):
        apart.add_state(
            info.k, info.t, z=info.z, v=info.v, v_d=info.v_d, mix=info.output.mixup,
            nz_pairs=info.output.nz_pairs, nv_pairs=info.output.nv_active_pairs,
            min_distance=info.measurement.min_distance, min_pair=info.measurement.min_pair,
            tracking_error=info.measurement.tracking_error,
        )  # fmt: skip
        assert info.checker.flags_so_far() == apart.flags_so_far()
        seen.append(len(info.checker.flags_so_far()))

    run = Loop(sc, swarm, CrossingController(sc.params, swarm, sc.robot)).run(on_step)
    assert run.completed and max(seen) > 0, "the crossing raises flags as it goes"
    assert run.aggregates.checker is not apart
