"""Condition (8) by an absolute tolerance (issue 22): it holds when the run completed and every robot
stays within ``tracking_tolerance`` (default 0.1 R_safe) of its desired position over the last
``settle_time`` seconds, per robot, not summed. Every expected value here is recomputed from the run's
positions and desired positions, not from the checker."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.checks import conditions, dynamic, summary
from core.errors import ScenarioError
from core.sim import stepper
from core.studies import compare
from tests.helpers import TRIANGLE, group, scenario

FAST = {"c3z": 1.0, "c3v": 2.0}  # critically damped tracking (poles at -1 1/s)


def worst_m(run) -> np.ndarray:
    """At every state the largest ||z_ij - z_ij^d|| over the robots, m, from the positions."""
    return np.linalg.norm(run.z - run.z_d, axis=2).max(axis=1)


def window(run) -> np.ndarray:
    return run.t >= run.t[-1] - run.scenario.settle_time - 1e-9


def tracking(run) -> dict:
    return summary.summarize(run)["conditions"]["tracking"]


def two_moves(duration, **extra):
    """One triangle: a 3 m move at t = 0, then a 0.5 m move at t = 15."""
    waypoints = [{"t": 0.0, "at": [3.0, 0.0]}, {"t": 15.0, "at": [3.5, 0.0]}]
    return scenario(
        [group("a", TRIANGLE, [0.0, 0.0], waypoints=waypoints)], duration=duration, params=FAST, **extra
    )


def test_the_default_tolerance_is_a_tenth_of_r_safe_and_a_file_sets_its_own():
    sc = two_moves(10.0)
    assert sc.tracking_tolerance is None and sc.tracking_tolerance_m == pytest.approx(0.1 * sc.params.safe_radius)
    own = two_moves(10.0, tracking_tolerance=0.002)
    assert own.tracking_tolerance_m == 0.002
    with pytest.raises(ScenarioError) as err:
        two_moves(10.0, tracking_tolerance=-1.0)
    assert err.value.problems[0].place == "tracking_tolerance"


def test_robots_within_a_millimetre_at_the_end_pass_whatever_the_peak():
    # A 30 m step: the peak is 30 m, 30,000 times the final error; the ratio rule measured how long the
    # run went on. By the tolerance, what counts is how close every robot is over the final window.
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [30.0, 0.0])], duration=40.0, params=FAST, settle_time=5.0)
    run = stepper.simulate(sc)
    w = worst_m(run)
    assert w.max() == pytest.approx(30.0) and w[window(run)].max() < 1e-3  # independent
    c = tracking(run)
    assert c["holds"] is True and c["worst_m"] == pytest.approx(w[window(run)].max(), abs=1e-12)
    assert c["tolerance_m"] == pytest.approx(0.036)
    assert not [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]


def test_it_is_the_worst_robot_not_a_sum_over_robots():
    # 40 robots each a little under the tolerance: the root of the sum is sqrt(40) = 6.3 times more.
    grid = [[1.0 * (j % 8), 1.0 * (j // 8)] for j in range(40)]
    sc = scenario([group("a", grid, [0.0, 0.0], [2.0, 0.0], graph="path")], duration=20.0, params=FAST,
                  settle_time=2.0)  # fmt: skip
    run = stepper.simulate(sc)
    w = worst_m(run)[window(run)].max()
    summed = np.sqrt(np.sum((run.z - run.z_d) ** 2, axis=(1, 2)))[window(run)].max()
    assert summed > 5 * w
    between = dataclasses.replace(sc, tracking_tolerance=2.0 * w)
    run = stepper.simulate(between)
    assert tracking(run)["holds"] is True and 2.0 * w < summed


def test_a_late_move_that_has_not_settled_violates_8_and_names_its_robots():
    run = stepper.simulate(two_moves(duration=17.0))
    w = worst_m(run)
    assert w[window(run)].max() > 0.036 and w[-1] > 0.036  # independent: 0.5 m moved at 15 s, 2 s ago
    c = tracking(run)
    assert c["holds"] is False and c["settled_at"] is None
    assert c["worst_m"] == pytest.approx(w[window(run)].max(), abs=1e-12)
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]
    farthest = np.linalg.norm(run.z - run.z_d, axis=2)[window(run)].max(axis=0)
    assert set(flag.robots) <= {f"a/{j}" for j in np.flatnonzero(farthest > 0.036)} and flag.robots
    assert "still beyond it at the end" in flag.detail and "0.036 m" in flag.detail


def test_the_same_program_run_long_enough_holds_and_says_when_it_settled():
    run = stepper.simulate(two_moves(duration=40.0))
    w = worst_m(run)
    beyond = np.flatnonzero(w > 0.036)
    expected = float(run.t[beyond[-1] + 1])  # the first state from which every robot stays within
    assert 15.0 < expected < 22.0
    c = tracking(run)
    assert c["holds"] is True and c["settled_at"] == expected
    assert compare.metrics(run, summary.summarize(run))["tracking_settled_t"] == expected


def test_settled_too_late_for_the_settle_window_does_not_hold():
    run = stepper.simulate(two_moves(duration=30.0, settle_time=15.0))  # the window opens at 15 s, with the move
    c = tracking(run)
    assert c["holds"] is False and c["settled_at"] is not None and c["settled_at"] > c["window"][0]
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]
    assert f"only from t = {c['settled_at']:.1f} s" in flag.detail


def test_a_run_that_stopped_early_does_not_hold():
    run = stepper.simulate(two_moves(duration=40.0))
    verdict = run.aggregates.checker.tracking(completed=False)
    assert verdict.holds is False and verdict.worst_m == pytest.approx(worst_m(run)[window(run)].max())


def test_no_state_holds_only_if_completed():
    empty, none = np.zeros(0), np.zeros(0, np.int64)
    done = conditions.tracking_condition(empty, empty, none, tolerance=0.1, settle_time=20.0, completed=True)
    assert done.holds and done.settled_at is None
    assert not conditions.tracking_condition(empty, empty, none, tolerance=0.1, settle_time=20.0,
                                             completed=False).holds  # fmt: skip


def test_the_settled_time_and_the_window_from_a_series():
    t = np.arange(6.0)
    worst = np.array([3.0, 0.2, 0.05, 0.2, 0.01, 0.0])
    robot = np.array([0, 1, 2, 1, 2, 0])
    v = conditions.tracking_condition(t, worst, robot, tolerance=0.1, settle_time=1.0, completed=True)
    assert (v.holds, v.settled_at, v.window, v.worst_m, v.t, v.robot) == (True, 4.0, (4.0, 5.0), 0.01, 4.0, 2)
    v = conditions.tracking_condition(t, worst, robot, tolerance=0.1, settle_time=2.0, completed=True)
    assert (v.holds, v.worst_m, v.robot, v.robots) == (False, 0.2, 1, (1,))
    v = conditions.tracking_condition(t, worst, robot, tolerance=0.1, settle_time=0.0, completed=True)
    assert v.window == (5.0, 5.0) and v.holds
