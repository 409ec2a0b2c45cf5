"""Condition (8) has one meaning: the tracking error at the end of the run is at most 1 % of its
peak since the last change of the desired positions (issue 12, point 5). Every expected value here
is recomputed from the run's positions and the scenario's waypoints, not from the checker."""

from __future__ import annotations

import numpy as np

from core.checks import dynamic, summary
from core.sim import stepper
from core.studies import compare
from tests.helpers import TRIANGLE, group, scenario

FAST = {"c3z": 1.0, "c3v": 2.0}  # critically damped tracking (poles at -1 1/s): 1 % within ~7 s


def two_moves(duration):
    """One triangle: a 3 m move at t = 0, converged by t = 15, then a 0.05 m move at t = 15."""
    waypoints = [{"t": 0.0, "at": [3.0, 0.0]}, {"t": 15.0, "at": [3.05, 0.0]}]
    return scenario([group("a", TRIANGLE, [0.0, 0.0], waypoints=waypoints)], duration=duration, params=FAST)


def error_m(run):
    """sqrt(sum over robots of ||z - z^d||^2) at every state, from the positions."""
    return np.sqrt(np.sum((run.z - run.z_d) ** 2, axis=(1, 2)))


def test_the_recorded_tracking_error_is_in_metres():
    run = stepper.simulate(two_moves(duration=2.0))
    np.testing.assert_allclose(run.tracking_error, error_m(run), rtol=1e-12, atol=0)
    assert run.tracking_error[0] == np.sqrt(3 * 3.0**2)  # three robots, each 3 m from its place


def test_a_late_second_move_that_has_not_settled_violates_8():
    # The first move dwarfs the second: measured from t = 0 the final error is far below 1 % of the
    # peak, but the second move (peak 0.087 m at t = 15) is still under way at t = 17.
    run = stepper.simulate(two_moves(duration=17.0))
    e = error_m(run)
    assert run.completed and e[-1] <= 0.01 * e.max()  # the peak-since-t=0 reading would pass
    after = run.t >= 15.0
    assert e[-1] > 0.01 * e[after].max()  # measured from the last waypoint it has not settled
    c = summary.summarize(run)["conditions"]["tracking"]
    assert c["holds"] is False and c["since_t"] == 15.0
    assert c["peak"] == e[after].max() and c["final"] == e[-1]
    flags = [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]
    assert len(flags) == 1 and "t = 15 s" in flags[0].detail
    assert compare.metrics(run, summary.summarize(run))["tracking_1pct_t"] is None


def test_the_same_program_run_long_enough_holds_and_settles_after_the_last_waypoint():
    run = stepper.simulate(two_moves(duration=30.0))
    e = error_m(run)
    after = np.flatnonzero(run.t >= 15.0)
    peak = e[after].max()
    assert e[-1] <= 0.01 * peak
    above = after[e[after] > 0.01 * peak]
    expected = float(run.t[above[-1] + 1])  # first state from which e stays within 1 % of the peak
    assert 15.0 < expected < 30.0
    c = summary.summarize(run)["conditions"]["tracking"]
    assert c["holds"] is True and c["settled_t"] == expected
    assert compare.metrics(run, summary.summarize(run))["tracking_1pct_t"] == expected
    assert not [f for f in dynamic.dynamic_checks(run) if f.check == "(8)"]


def test_a_program_that_starts_on_its_places_and_moves_later_converges():
    # e(0) = 0: a fraction of the initial value can never be met; since the move at t = 5 it is.
    waypoints = [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 5.0, "at": [0.5, 0.0]}]
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], waypoints=waypoints)], duration=20.0, params=FAST)
    run = stepper.simulate(sc)
    e = error_m(run)
    assert e[0] == 0.0 and e[-1] > 0.0
    c = summary.summarize(run)["conditions"]["tracking"]
    assert c["holds"] is True and c["since_t"] == 5.0
    settled = compare.metrics(run, summary.summarize(run))["tracking_1pct_t"]
    assert settled is not None and 5.0 < settled < 20.0
    k = int(np.searchsorted(run.t, settled))
    assert np.all(e[k:] <= 0.01 * e[run.t >= 5.0].max()) and e[k - 1] > 0.01 * e[run.t >= 5.0].max()


def test_a_smooth_path_still_moving_at_the_end_does_not_hold():
    waypoints = [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 30.0, "at": [3.0, 0.0]}]
    sc = scenario(
        [group("a", TRIANGLE, [0.0, 0.0], interpolation="smooth", waypoints=waypoints)], duration=10.0, params=FAST
    )
    run = stepper.simulate(sc)
    c = summary.summarize(run)["conditions"]["tracking"]
    assert c["since_t"] == 30.0 and c["holds"] is False and c["peak"] == c["final"] == error_m(run)[-1]
    assert error_m(run)[-1] > 1e-6


def test_no_change_of_the_desired_positions_measures_from_t_0():
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [1.0, 0.0])], duration=15.0, params=FAST)
    assert dynamic.last_desired_change(sc) == 0.0
    run = stepper.simulate(sc)
    c = summary.summarize(run)["conditions"]["tracking"]
    assert c["holds"] is True and c["peak"] == error_m(run).max() == error_m(run)[0]
