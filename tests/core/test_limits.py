"""Saturation keeps the acceleration limit always, and the speed limit wherever one period allows
it (issue 12, point 6)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import core
from core.limits import saturate
from core.params import RobotLimits

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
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
