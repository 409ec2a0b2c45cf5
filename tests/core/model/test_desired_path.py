"""The ``timed`` path (issue 22): through every waypoint at its time, at a steady pace, at rest only at
the first and the last, velocity and acceleration continuous, with exact v^d and u^d; and motion that
keeps the schedule: a picture program on a timed path arrives on time where ``smooth`` stops at every
waypoint and ``step`` jumps.

Expected values come from the waypoints and from finite differences of the path's own positions, not
from its derivatives."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from core.files import scenario_file
from core.model.desired_path import DesiredPath
from core.sim import stepper

TIMES = np.array([0.0, 20.0, 45.0, 60.0, 80.0])
POINTS = np.array([[0.0, 0.0], [6.0, 0.0], [12.0, 4.0], [15.0, 9.0], [15.0, 15.0]])


def timed(times=TIMES, points=POINTS) -> DesiredPath:
    return DesiredPath(interpolation="timed", times=np.asarray(times), points=np.asarray(points))


def test_it_passes_every_waypoint_at_its_time_and_rests_only_at_the_ends():
    path = timed()
    for t, p in zip(TIMES, POINTS, strict=True):
        np.testing.assert_allclose(path.evaluate(t)[0], p, atol=1e-12)
    for end in (TIMES[0], TIMES[-1]):
        _, v, u = path.evaluate(end)
        assert np.abs(v).max() < 1e-12 and np.abs(u).max() < 1e-12
    for t in TIMES[1:-1]:  # passed, not stopped at
        assert np.linalg.norm(path.evaluate(t)[1]) > 0.1
    # held before the first and after the last waypoint
    np.testing.assert_array_equal(path.evaluate(-5.0)[0], POINTS[0])
    np.testing.assert_array_equal(path.evaluate(99.0)[0], POINTS[-1])
    assert not path.is_static_everywhere()


def test_its_velocity_and_acceleration_are_exact_and_continuous():
    path = timed()
    h = 1e-4
    for t in np.linspace(0.5, 79.5, 60):
        z_minus, z, z_plus = (path.evaluate(t + d)[0] for d in (-h, 0.0, h))
        _, v, u = path.evaluate(t)
        np.testing.assert_allclose(v, (z_plus - z_minus) / (2 * h), atol=1e-7)
        np.testing.assert_allclose(u, (z_plus - 2 * z + z_minus) / h**2, atol=1e-4)
    for t in TIMES[1:-1]:  # across each interior waypoint: no jump in velocity or acceleration
        before, after = path.evaluate(t - 1e-9), path.evaluate(t + 1e-9)
        np.testing.assert_allclose(before[1], after[1], atol=1e-8)
        np.testing.assert_allclose(before[2], after[2], atol=1e-8)


def test_a_steady_pace_where_smooth_stops_at_every_waypoint():
    # Waypoints evenly spaced in time and place along a line: timed flies through them at their one
    # speed from the end of the first segment to the start of the last; smooth comes to rest at each.
    times = np.arange(0.0, 101.0, 20.0)
    points = np.stack([times * 0.3, np.zeros_like(times)], axis=1)  # 0.3 m/s
    speeds = np.array([np.linalg.norm(timed(times, points).evaluate(t)[1]) for t in np.linspace(20.0, 80.0, 61)])
    assert np.abs(speeds - 0.3).max() < 1e-9
    first = np.array([np.linalg.norm(timed(times, points).evaluate(t)[1]) for t in np.linspace(0.5, 19.5, 39)])
    assert first.min() > 0.0 and first.max() < 2 * 0.3  # from rest, no loop back, no wild overshoot
    smooth = DesiredPath(interpolation="smooth", times=times, points=points)
    assert np.linalg.norm(smooth.evaluate(40.0)[1]) == 0.0


def test_two_waypoints_are_smooths_blend():
    a = DesiredPath(interpolation="smooth", times=TIMES[:2], points=POINTS[:2])
    b = timed(TIMES[:2], POINTS[:2])
    for t in np.linspace(-1.0, 21.0, 45):
        for x, y in zip(a.evaluate(t), b.evaluate(t), strict=True):
            np.testing.assert_allclose(x, y, atol=1e-12)


def program(interpolation: str, duration: float = 110.0):
    """One group of 8 passes four waypoints; its picture (a ring) is due at 60 s, the third waypoint."""
    grid = [[float(x), float(y)] for y in (-0.5, 0.5) for x in (-1.5, -0.5, 0.5, 1.5)]
    ring = [[1.3 * np.cos(a), 1.3 * np.sin(a)] for a in np.linspace(0.0, 2 * np.pi, 8, endpoint=False)]
    waypoints = [{"t": float(t), "at": [float(x), float(y)]} for t, (x, y) in zip(TIMES, POINTS, strict=True)]
    group = {"name": "g", "graph": "path", "start": [0.0, 0.0], "path": {"interpolation": interpolation,
             "waypoints": waypoints}, "shapes": [{"time": 0.0, "morph": 0.0, "points": grid},
             {"time": 60.0, "morph": 20.0, "points": ring}]}  # fmt: skip
    doc = {"format": "massgame.scenario/2", "name": "timed", "duration": duration, "groups": [group]}
    return scenario_file.scenario_from_data(copy.deepcopy(doc))


def test_a_timed_program_keeps_its_schedule_and_the_file_keeps_the_interpolation():
    sc = program("timed")
    assert scenario_file.scenario_from_data(scenario_file.to_document(sc)).groups[0].path.interpolation == "timed"
    run = stepper.simulate(sc)
    # Independent: from t_k = 60 s the robots are at zbar^d(t) + P_k, every state; no stop on the way.
    k = run.t >= 60.0 - 1e-9
    assert np.linalg.norm(run.z[k] - run.z_d[k], axis=2).max() < 0.25 * 0.36
    np.testing.assert_allclose(run.z_d[np.argmax(run.t >= 45.0)].mean(axis=0), POINTS[2], atol=1e-9)
    speed = np.linalg.norm(run.v_d[(run.t > 5.0) & (run.t < 75.0)].mean(axis=1), axis=1)
    assert speed.min() > 0.05  # it never stops between the ends
    from core.checks.summary import summarize

    (picture,) = summarize(run)["pictures"]
    assert picture["holds"] is True and picture["late_s"] == 0.0


@pytest.mark.parametrize("interpolation", ["step", "smooth"])
def test_the_other_interpolations_are_unchanged(interpolation):
    """step and smooth evaluate as before, term for term (bit-identical timelines rest on it)."""
    path = DesiredPath(interpolation=interpolation, times=TIMES, points=POINTS)
    for t in np.linspace(-2.0, 90.0, 185):
        k = int(np.searchsorted(TIMES, t, side="right")) - 1
        z, v, u = path.evaluate(t)
        if interpolation == "step" or k < 0 or k >= len(TIMES) - 1:
            assert np.array_equal(z, POINTS[max(k, 0)]) and not v.any() and not u.any()
            continue
        tau = (t - TIMES[k]) / (TIMES[k + 1] - TIMES[k])
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        assert np.array_equal(z, POINTS[k] + (POINTS[k + 1] - POINTS[k]) * s)
