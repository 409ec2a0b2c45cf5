"""Saturation keeps the acceleration limit always, and the speed limit wherever one period allows
it (issue 12, point 6)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import core
from core.control.saturation import saturate
from core.model.params import RobotLimits

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
TOL = 1e-9


def test_clipping_the_speed_keeps_the_acceleration_limit():
    # The case: at rest input, moving at 1 m/s, max_speed 0.5: the old clip asked 5 m/s^2.
    out, changed = saturate(np.zeros((1, 2)), np.array([[1.0, 0.0]]), RobotLimits(max_speed=0.5, max_accel=1.0), 0.1)
    assert np.hypot(*out[0]) <= 1.0 + TOL
    np.testing.assert_allclose(out[0], [-1.0, 0.0])  # brakes at max_accel, straight against v
    assert changed.tolist() == [True]


finite = st.floats(-5.0, 5.0, allow_nan=False)
vec = st.tuples(finite, finite)


@settings(max_examples=400, deadline=None)
@given(
    u=st.lists(vec, min_size=1, max_size=6),
    v_seed=st.lists(vec, min_size=6, max_size=6),
    max_speed=st.one_of(st.none(), st.floats(0.01, 3.0)),
    max_accel=st.one_of(st.none(), st.floats(0.01, 10.0)),
    ts=st.floats(0.01, 0.5),
    seed=st.integers(0, 2**31),
)
def test_saturation_property(u, v_seed, max_speed, max_accel, ts, seed):
    u = np.array(u, dtype=np.float64)
    v = np.array(v_seed[: len(u)], dtype=np.float64)
    limits = RobotLimits(max_speed=max_speed, max_accel=max_accel, saturate=True)
    out, changed = saturate(u, v, limits, ts)
    assert out.shape == u.shape and np.all(np.isfinite(out))
    accel = np.hypot(out[:, 0], out[:, 1])
    cmd = np.hypot(*(v + ts * out).T)
    speed_now = np.hypot(v[:, 0], v[:, 1])
    if max_accel is not None:
        assert np.all(accel <= max_accel * (1 + TOL) + 1e-12), "the acceleration limit always holds"
    if max_speed is not None:
        reach = ts * max_accel if max_accel is not None else np.inf
        reachable = speed_now <= max_speed + reach
        assert np.all(cmd[reachable] <= max_speed * (1 + TOL) + 1e-12), "the speed limit where it is reachable"
        if max_accel is not None:  # where it is not, the command is the slowest one period allows
            np.testing.assert_allclose(cmd[~reachable], speed_now[~reachable] - reach, rtol=1e-9, atol=1e-12)
    # An input already within the limits is kept; a changed one is the nearest allowed input.
    feasible = np.ones(len(u), dtype=bool)
    if max_accel is not None:
        feasible &= np.hypot(u[:, 0], u[:, 1]) <= max_accel
    if max_speed is not None:
        feasible &= np.hypot(*(v + ts * u).T) <= max_speed
    np.testing.assert_array_equal(out[feasible], u[feasible])
    assert not np.any(changed[feasible]) and np.all(changed[~feasible])
    rng = np.random.default_rng(seed)
    for i in np.flatnonzero(~feasible):
        # Random inputs inside both limits are never nearer to the asked input than the answer.
        radius = max_accel if max_accel is not None else 10.0 * (np.hypot(*u[i]) + np.hypot(*v[i]) / ts + 1.0)
        angle, r = rng.uniform(0, 2 * np.pi, 2000), radius * np.sqrt(rng.uniform(0, 1, 2000))
        cand = np.stack([r * np.cos(angle), r * np.sin(angle)], axis=1)
        if max_speed is not None:
            cand = cand[np.hypot(*(v[i] + ts * cand).T) <= max_speed]
        if len(cand):
            assert np.hypot(*(cand - u[i]).T).min() >= np.hypot(*(out[i] - u[i])) - 1e-9


def test_a_run_too_fast_to_slow_in_one_period_keeps_max_accel_and_flags_the_speed():
    sc = core.load_scenario(SCENARIOS / "experiment.json")
    fast = [dataclasses.replace(g, initial_velocities=np.tile([0.0, 1.0], (g.size, 1))) for g in sc.groups]
    limits = RobotLimits(max_speed=0.5, max_accel=1.0, saturate=True)
    run = core.simulate(dataclasses.replace(sc, groups=fast, robot=limits, duration=2.0))
    accel = np.hypot(run.u[..., 0], run.u[..., 1])
    assert accel.max() <= 1.0 * (1 + TOL)
    cmd = np.hypot(*run.command_velocity().transpose(2, 0, 1))
    # 1 m/s down to 0.5 m/s at 1 m/s^2 takes 0.5 s = 5 periods: over the limit at first, then kept.
    over = np.flatnonzero((cmd > 0.5 * (1 + TOL)).any(axis=1))
    assert over.size and over.max() < 5 and np.all(cmd[6:] <= 0.5 * (1 + TOL))
    flags = [f for f in core.summarize(run)["flags"] if f["check"] == "limit:speed"]
    assert len(flags) == 1 and flags[0]["t_start"] == 0.0 and flags[0]["t_end"] == run.t[over.max()]
    assert "could not bring it lower" in flags[0]["detail"]
    assert not [f for f in core.summarize(run)["flags"] if f["check"] == "limit:accel"]


# Flags and summary of the limits, recomputed here from the run's arrays (found by mutation testing,
# issue 12 point 1: nothing read the jerk, the units or the summary's worst command).
LOW = {"max_speed": 0.03, "max_accel": 0.01, "max_jerk": 0.002}  # below what the run asks


def _moving_run(**robot):
    from core.sim import stepper
    from tests.helpers import TRIANGLE, group, scenario

    sc = scenario([group("g", TRIANGLE, [0.0, 0.0], [3.0, 1.0])], duration=4.0, robot=robot)
    return stepper.simulate(sc)


def _expected_intervals(over: np.ndarray, values: np.ndarray, t: np.ndarray):
    """(t_start, t_end, robots, worst) of consecutive steps with any robot over its limit."""
    out = []
    for k in np.flatnonzero(over.any(axis=1)):
        robots = set(np.flatnonzero(over[k]).tolist())
        if out and out[-1]["k_end"] == k - 1:
            out[-1].update(k_end=k, t_end=t[k], worst=max(out[-1]["worst"], values[k].max()))
            out[-1]["robots"] |= robots
        else:
            out.append({"k_end": k, "t_start": t[k], "t_end": t[k], "robots": robots, "worst": values[k].max()})
    return out


def test_limit_flags_and_summary_match_the_commands_recomputed_from_the_run():
    from core.checks.limits import limit_flags, limits_summary

    run = _moving_run(**LOW)
    ts = run.scenario.params.control_period
    cmd = run.v[:-1] + ts * run.u  # the command sent: v + Ts u
    jerk = np.zeros(run.u.shape[:2])
    jerk[1:] = np.hypot(*((run.u[1:] - run.u[:-1]) / ts).transpose(2, 0, 1))
    series = {
        "speed": (np.hypot(cmd[..., 0], cmd[..., 1]), "m/s", "velocity command"),
        "accel": (np.hypot(run.u[..., 0], run.u[..., 1]), "m/s^2", "acceleration"),
        "jerk": (jerk, "m/s^3", "jerk"),
    }
    flags = limit_flags(run)
    summary = limits_summary(run)
    assert summary["saturate"] is False
    for name, (values, unit, what) in series.items():
        limit = LOW[f"max_{name}"]
        want = _expected_intervals(values > limit * (1 + TOL), values, run.t)
        got = [f for f in flags if f.check == f"limit:{name}"]
        assert want, f"the test run must exceed max_{name}"
        assert len(got) == len(want)
        for f, w in zip(got, want, strict=True):
            assert (f.t_start, f.t_end) == (w["t_start"], w["t_end"])
            assert f.robots == tuple(run.swarm.robot_ids(sorted(w["robots"])))
            assert f.value == pytest.approx(w["worst"], rel=1e-12)
            assert f.severity == "violation"
            assert f"{what} up to {w['worst']:.4g} {unit}" in f.detail
            assert f"limit of {limit:g} {unit} (by {100 * (w['worst'] / limit - 1):.3g} %)" in f.detail
            assert f.detail.endswith("%)")  # no saturation in this run: nothing said about braking
        k, i = np.unravel_index(np.argmax(values), values.shape)
        worst = summary[f"max_{name}"]
        assert worst["limit"] == limit and worst["worst"] == pytest.approx(values.max(), rel=1e-12)
        assert worst["robot"] == run.swarm.robot_id(int(i)) and worst["t"] == run.t[k]
        assert worst["ok"] is False
    assert not [f for f in flags if f.check == "saturated"]


def test_limits_summary_says_ok_when_the_commands_stay_within_the_limits():
    from core.checks.limits import limit_flags, limits_summary

    run = _moving_run(max_speed=50.0, max_accel=50.0, max_jerk=1e4)
    summary = limits_summary(run)
    for name in ("speed", "accel", "jerk"):
        assert summary[f"max_{name}"]["ok"] is True
        assert summary[f"max_{name}"]["worst"] > 0.0 and summary[f"max_{name}"]["robot"].startswith("g/")
    assert limit_flags(run) == []
    assert limit_flags(_moving_run()) == []  # no limits, no saturation: nothing to flag


def test_saturated_flags_cover_exactly_the_clipped_steps_and_robots():
    from core.checks.limits import limit_flags

    run = _moving_run(max_speed=0.03, max_accel=0.01, saturate=True)
    assert len(run.sat_step), "the test run must clip some commands"
    accel = np.hypot(run.u[..., 0], run.u[..., 1])
    assert accel.max() <= 0.01 * (1 + TOL)
    from core.checks.limits import limits_summary

    assert limits_summary(run)["max_accel"]["ok"] is True  # clipped onto the limit: kept, not broken
    clipped = np.zeros(run.u.shape[:2], dtype=bool)
    clipped[run.sat_step, run.sat_robots] = True
    want = _expected_intervals(clipped, clipped.astype(float), run.t)
    got = [f for f in limit_flags(run) if f.check == "saturated"]
    assert len(got) == len(want)
    for f, w in zip(got, want, strict=True):
        assert (f.t_start, f.t_end) == (w["t_start"], w["t_end"])
        assert f.robots == tuple(run.swarm.robot_ids(sorted(w["robots"])))
        assert f.severity == "warning" and np.isnan(f.value) and "saturation" in f.detail


def test_saturation_between_the_two_circles_picks_the_nearer_crossing_point():
    # |u| <= 1 and |v + Ts u| <= 0.1 with v = (0.15, 0), Ts = 0.1: the discs |x| <= 1 and
    # |x + (1.5, 0)| <= 1 overlap in a lens whose corners are (-0.75, +-sqrt(1 - 0.75^2)).
    # Neither disc's own projection of u lies in the other, so the answer is the corner nearest u.
    # The same figure turned by 30 degrees, so that no axis is special.
    limits = RobotLimits(max_speed=0.1, max_accel=1.0, saturate=True)
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    turn = np.array([[c, -s], [s, c]])
    v = np.array([[0.15, 0.0], [0.15, 0.0]]) @ turn.T
    out, changed = saturate(np.array([[0.0, 3.0], [0.0, -3.0]]) @ turn.T, v, limits, 0.1)
    corner = np.sqrt(1 - 0.75**2)
    np.testing.assert_allclose(out, np.array([[-0.75, corner], [-0.75, -corner]]) @ turn.T, atol=1e-12)
    assert changed.tolist() == [True, True]


def test_saturation_of_integer_inputs_is_that_of_the_same_float_inputs():
    limits = RobotLimits(max_speed=0.1, max_accel=1.0, saturate=True)
    v = np.array([[0.15, 0.0], [0.0, 0.0]])
    u_int = np.array([[0, 3], [2, 1]])
    out_int, _ = saturate(u_int, v, limits, 0.1)
    out_float, _ = saturate(u_int.astype(np.float64), v, limits, 0.1)
    assert out_int.dtype == np.float64
    np.testing.assert_array_equal(out_int, out_float)
    only_speed, _ = saturate(u_int, v, RobotLimits(max_speed=0.1), 0.1)
    np.testing.assert_allclose(np.hypot(*(v + 0.1 * only_speed).T), [0.1, 0.1])


def test_a_limit_left_unset_does_not_hide_the_limits_after_it():
    from core.checks.limits import limit_flags

    only_jerk = [f.check for f in limit_flags(_moving_run(max_jerk=LOW["max_jerk"]))]
    assert only_jerk and set(only_jerk) == {"limit:jerk"}
