"""Robot limits: commands beyond what the real robots can do are flagged (time, robots, by how
much). The clipping itself (saturation) is ``core.control.saturation``."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.checks.intervals import Intervals
from core.checks.static import Flag
from core.model.scenario import Scenario, Swarm
from core.results.run import Run

Array = npt.NDArray[np.float64]


LIMIT_TOLERANCE = 1e-9
"""A command counts as over its limit when above limit x (1 + this)."""


class LimitTracker:
    """Running aggregates of the commands against the robots' limits, fed one control step at a time
    (by the recorder as the run goes, or from the record's blocks): the intervals over each limit,
    the worst command of each, and the intervals where saturation clipped.

    Args:
        scenario: the scenario being run.
        swarm: its robots.
    """

    def __init__(self, scenario: Scenario, swarm: Swarm) -> None:
        self.limits = scenario.robot
        self.swarm = swarm
        self.ts = scenario.params.control_period
        self.over = {name: Intervals() for name in ("speed", "accel", "jerk")}
        self.worst: dict[str, tuple[float, int, int, float]] = {}  # name -> (value, k, robot, t)
        self.saturated = Intervals()
        self.n_steps = 0
        self._u_prev: Array | None = None

    def add_step(self, k: int, t: float, v: Array, u: Array, saturated: npt.ArrayLike = ()) -> None:
        """Control step k at t: velocity v and input u, (N, 2), and the robots whose input was clipped."""
        cmd = v + self.ts * u
        if self._u_prev is None:
            jerk = np.zeros(self.swarm.n_robots)
        else:
            du = (u - self._u_prev) / self.ts
            jerk = np.hypot(du[:, 0], du[:, 1])
        self._u_prev = u
        series = {
            "speed": (self.limits.max_speed, np.hypot(cmd[:, 0], cmd[:, 1])),
            "accel": (self.limits.max_accel, np.hypot(u[:, 0], u[:, 1])),
            "jerk": (self.limits.max_jerk, jerk),
        }
        for name, (limit, values) in series.items():
            if not values.size:
                continue
            i = int(values.argmax())
            if name not in self.worst or values[i] > self.worst[name][0]:
                self.worst[name] = (float(values[i]), k, i, t)
            if limit is not None:
                robots = (values > limit * (1 + LIMIT_TOLERANCE)).nonzero()[0]
                if robots.size:
                    self.over[name].add(k, t, robots, float(values.max()))
        saturated = np.asarray(saturated, dtype=np.int64).ravel()
        if saturated.size:
            self.saturated.add(k, t, saturated, 0.0)
        self.n_steps += 1

    def flags(self) -> list[Flag]:
        """Commands beyond max_speed, max_accel or max_jerk, and the intervals where saturation clipped."""
        limits = self.limits
        flags = []
        units = {"speed": ("m/s", "velocity command"), "accel": ("m/s^2", "acceleration"), "jerk": ("m/s^3", "jerk")}
        for name, intervals in self.over.items():
            limit = {"speed": limits.max_speed, "accel": limits.max_accel, "jerk": limits.max_jerk}[name]
            unit, what = units[name]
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
                        tuple(self.swarm.robot_ids(sorted(it.robots))),
                        f"{what} up to {it.worst:.4g} {unit}, over the robots' limit of {limit:g} {unit} "
                        f"(by {100 * (it.worst / limit - 1):.3g} %){unreachable}",
                        it.worst,
                    )
                )
        for it in self.saturated.items:
            flags.append(
                Flag(
                    "saturated",
                    it.t_start,
                    it.t_end,
                    tuple(self.swarm.robot_ids(sorted(it.robots))),
                    "commands were clipped to the robots' limits (saturation): the run shows what the robots "
                    "would do, not what the controller asked",
                    float("nan"),
                    severity="warning",
                )
            )
        return flags

    def summary(self) -> dict[str, object]:
        """Per limit: the limit, the worst command, where and when, and whether it is kept."""
        limits = self.limits
        out: dict[str, object] = {"saturate": limits.saturate}
        if not self.n_steps:
            return out
        for name, limit in (("speed", limits.max_speed), ("accel", limits.max_accel), ("jerk", limits.max_jerk)):
            worst, _, i, t = self.worst.get(name, (0.0, 0, -1, 0.0))
            out[f"max_{name}"] = {
                "limit": limit,
                "worst": worst,
                "robot": self.swarm.robot_id(i) if i >= 0 else None,
                "t": t,
                "ok": limit is None or worst <= limit * (1 + LIMIT_TOLERANCE),
            }
        return out


def tracker_of(run: Run) -> LimitTracker:
    """The run's limit aggregates: gathered as it ran, or from its record block by block."""
    if run.aggregates is not None:
        return run.aggregates.limits
    tracker = LimitTracker(run.scenario, run.swarm)
    sat_step, sat_robots = run.sat_step, run.sat_robots
    for block in run.blocks():
        for j in range(len(block.t)):
            k = block.k0 + j
            tracker.add_step(k, float(block.t[j]), block.v[j], block.u[j], sat_robots[sat_step == k])
    return tracker


def limit_flags(run: Run) -> list[Flag]:
    """Commands beyond max_speed, max_accel or max_jerk, and the intervals where saturation clipped."""
    return tracker_of(run).flags()


def limits_summary(run: Run) -> dict[str, object]:
    """Per limit: the limit, the worst command, where and when, and whether it is kept."""
    return tracker_of(run).summary()
