"""Robot limits: commands beyond what the real robots can do are flagged (time, robots, by how
much), and optionally clipped in the simulation itself (saturation)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.checks import Flag
from core.params import RobotLimits
from core.run import Run
from core.run_checks import Intervals

Array = npt.NDArray[np.float64]


def saturate(u: Array, v: Array, limits: RobotLimits, ts: float) -> tuple[Array, npt.NDArray[np.bool_]]:
    """The input nearest to u that keeps |u| <= max_accel and, where one period allows it, |v + Ts u| <= max_speed.

    The acceleration limit is physical and always holds. The speed limit is a disc of inputs
    centred on -v / Ts (radius max_speed / Ts): where it meets the acceleration disc, the input is
    the point of their intersection nearest to u (the projection onto two convex sets: onto one
    disc if that lands in the other, else the nearer corner where the circles cross); where it
    does not (|v| > max_speed + Ts max_accel), the input brakes at max_accel straight against v,
    the command speed |v| - Ts max_accel is the nearest to max_speed one period allows, and
    ``limit_flags`` reports it as ``limit:speed``.

    Args:
        u: (N, 2) inputs, m/s^2.
        v: (N, 2) velocities, m/s.
        limits: the robots' limits.
        ts: control period, s.

    Returns:
        (clipped inputs, (N,) mask of the robots whose input was changed).
    """
    out = np.array(u, dtype=np.float64, copy=True)
    accel, speed = limits.max_accel, limits.max_speed
    if accel is not None:
        out = _into_disc(out, np.zeros_like(out), accel)
    if speed is not None:
        centre = -v / ts
        radius = speed / ts
        outside = _norm(out - centre) > radius
        if accel is None:
            out[outside] = _into_disc(out[outside], centre[outside], radius)
        elif np.any(outside):
            out[outside] = _into_both(np.asarray(u, np.float64)[outside], centre[outside], radius, accel)
    changed = np.any(out != u, axis=1)
    return out, changed


def _norm(x: Array) -> Array:
    return np.hypot(x[..., 0], x[..., 1])


def _into_disc(p: Array, centre: Array, radius: float) -> Array:
    """(M, 2) points p moved radially onto the disc |x - centre| <= radius where they lie outside."""
    gap = p - centre
    dist = _norm(gap)
    over = dist > radius
    out = p.copy()
    out[over] = centre[over] + gap[over] * (radius / dist[over])[:, None]
    return out


def _into_both(p: Array, centre: Array, radius: float, accel: float) -> Array:
    """(M, 2) nearest points to p in {|x| <= accel} and {|x - centre| <= radius}, or, where the two
    discs do not meet, the point of the first nearest to the second."""
    slack = 1.0 + 1e-12
    on_accel = _into_disc(p, np.zeros_like(p), accel)
    on_speed = _into_disc(p, centre, radius)
    d = _norm(centre)
    out = np.empty_like(p)
    done = np.zeros(p.shape[0], dtype=bool)
    ok = _norm(on_accel - centre) <= radius * slack
    out[ok], done = on_accel[ok], ok
    ok = ~done & (_norm(on_speed) <= accel * slack)
    out[ok], done = on_speed[ok], done | ok
    apart = ~done & (d >= accel + radius)
    if np.any(apart):  # no input keeps the speed: brake at max_accel towards the speed disc
        out[apart] = centre[apart] * (accel / d[apart])[:, None]
        done |= apart
    cross = ~done
    if np.any(cross):  # the nearest of the two points where the circles cross
        dc, c = d[cross], centre[cross]
        e = c / dc[:, None]
        along = (accel**2 - radius**2 + dc**2) / (2.0 * dc)
        h = np.sqrt(np.maximum(accel**2 - along**2, 0.0))
        side = np.stack([-e[:, 1], e[:, 0]], axis=1)
        base = e * along[:, None]
        first, second = base + side * h[:, None], base - side * h[:, None]
        pick = _norm(first - p[cross]) <= _norm(second - p[cross])
        out[cross] = np.where(pick[:, None], first, second)
    return out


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
        intervals = Intervals()
        for k in np.flatnonzero((values > limit * (1 + tol)).any(axis=1)):
            robots = np.flatnonzero(values[k] > limit * (1 + tol))
            intervals.add(int(k), float(run.t[k]), robots, float(values[k].max()))
        unreachable = ""
        if name == "speed" and limits.saturate and limits.max_accel is not None:
            unreachable = (
                f"; saturation could not bring it lower: braking at max_accel = {limits.max_accel:g} m/s^2 "
                f"takes more than one period"
            )
        for it in intervals.items:
            flags.append(
                Flag(
                    f"limit:{name}",
                    it.t_start,
                    it.t_end,
                    tuple(run.swarm.robot_ids(sorted(it.robots))),
                    f"{what} up to {it.worst:.4g} {unit}, over the robots' limit of {limit:g} {unit} "
                    f"(by {100 * (it.worst / limit - 1):.3g} %){unreachable}",
                    it.worst,
                )
            )
    if len(run.sat_step):
        intervals = Intervals()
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
