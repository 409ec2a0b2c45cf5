"""Robot limits: commands beyond what the real robots can do are flagged (time, robots, by how
much), and optionally clipped in the simulation itself (saturation)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.checks import Flag
from core.params import RobotLimits
from core.run import Run
from core.run_checks import _Intervals

Array = npt.NDArray[np.float64]


def saturate(u: Array, v: Array, limits: RobotLimits, ts: float) -> tuple[Array, npt.NDArray[np.bool_]]:
    """Clip inputs to |u| <= max_accel, then so that the command |v + Ts u| <= max_speed.

    Args:
        u: (N, 2) inputs, m/s^2.
        v: (N, 2) velocities, m/s.
        limits: the robots' limits.
        ts: control period, s.

    Returns:
        (clipped inputs, (N,) mask of the robots whose input was changed).
    """
    out = u.copy()
    changed = np.zeros(u.shape[0], dtype=bool)
    if limits.max_accel is not None:
        norm = np.hypot(out[:, 0], out[:, 1])
        over = norm > limits.max_accel
        out[over] *= (limits.max_accel / norm[over])[:, None]
        changed |= over
    if limits.max_speed is not None:
        cmd = v + ts * out
        speed = np.hypot(cmd[:, 0], cmd[:, 1])
        over = speed > limits.max_speed
        target = cmd[over] * (limits.max_speed / speed[over])[:, None]
        out[over] = (target - v[over]) / ts
        changed |= over
    return out, changed


def command_series(run: Run) -> dict[str, tuple[float | None, Array, str, str]]:
    """Per limit: (limit, (K, N) values, unit, what) of the run's commands; jerk is 0 at k = 0."""
    limits = run.scenario.robot
    ts = run.scenario.params.control_period
    cmd = run.command_velocity()
    du = np.diff(run.u, axis=0) / ts
    jerk = np.concatenate([np.zeros((1, run.swarm.n_robots)), np.hypot(du[..., 0], du[..., 1])])
    return {
        "speed": (limits.max_speed, np.hypot(cmd[..., 0], cmd[..., 1]), "m/s", "velocity command"),
        "accel": (limits.max_accel, np.hypot(run.u[..., 0], run.u[..., 1]), "m/s^2", "acceleration"),
        "jerk": (limits.max_jerk, jerk, "m/s^3", "jerk"),
    }


def limit_flags(run: Run) -> list[Flag]:
    """Commands beyond max_speed, max_accel or max_jerk, and the intervals where saturation clipped."""
    limits = run.scenario.robot
    if not limits.any and not len(run.sat_step):
        return []
    flags = []
    series = command_series(run) if run.u.shape[0] else {}
    tol = 1e-9
    for name, (limit, values, unit, what) in series.items():
        if limit is None:
            continue
        intervals = _Intervals()
        for k in np.flatnonzero((values > limit * (1 + tol)).any(axis=1)):
            robots = np.flatnonzero(values[k] > limit * (1 + tol))
            intervals.add(int(k), float(run.t[k]), robots, float(values[k].max()))
        for it in intervals.items:
            flags.append(
                Flag(
                    f"limit:{name}",
                    it.t_start,
                    it.t_end,
                    tuple(run.swarm.robot_ids(sorted(it.robots))),
                    f"{what} up to {it.worst:.4g} {unit}, over the robots' limit of {limit:g} {unit} "
                    f"(by {100 * (it.worst / limit - 1):.3g} %)",
                    it.worst,
                )
            )
    if len(run.sat_step):
        intervals = _Intervals()
        for k in np.unique(run.sat_step):
            intervals.add(int(k), float(run.t[k]), run.sat_robots[run.sat_step == k], 0.0)
        for it in intervals.items:
            flags.append(
                Flag(
                    "saturated",
                    it.t_start,
                    it.t_end,
                    tuple(run.swarm.robot_ids(sorted(it.robots))),
                    "commands were clipped to the robots' limits (saturation): the run shows what the robots "
                    "would do, not what the controller asked",
                    float("nan"),
                    severity="warning",
                )
            )
    return flags


def limits_summary(run: Run) -> dict[str, object]:
    """Per limit: the limit, the worst command, where and when, and whether it is kept."""
    limits = run.scenario.robot
    out: dict[str, object] = {"saturate": limits.saturate}
    if not run.u.shape[0]:
        return out
    for name, (limit, values, _, _) in command_series(run).items():
        k, i = np.unravel_index(int(np.argmax(values)), values.shape)
        worst = float(values[k, i])
        out[f"max_{name}"] = {
            "limit": limit,
            "worst": worst,
            "robot": run.swarm.robot_id(int(i)) if values.size else None,
            "t": float(run.t[k]),
            "ok": limit is None or worst <= limit * (1 + 1e-9),
        }
    return out
