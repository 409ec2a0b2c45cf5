"""The one home of conditions (6), (7), (8) and their verdicts.

``conditions`` builds the summary's ``conditions`` entries of a run (worst value, where, when, and a
boolean ``holds`` each) from the run's measurements and its checker; nothing else builds them.
Every reader of a verdict (the summary's text, the CLI, REST, the designer, the report, sweeps,
repair, robustness, the comparison with ORCA) reads the summary through ``verdicts``, never
recombines the entries itself.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from core.model.scenario import Scenario, Swarm
from core.results.run import Run

if TYPE_CHECKING:
    from core.checks.dynamic import RunChecker

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

COLLISION_TOLERANCE = 1e-6
"""m: a pair closer than 2r by less than this touches rather than overlaps (RVO2 computes in float32)."""


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _barrier(run: Run) -> str | None:
    """The condition of a barrier stop (``"formation"``, ``"collision"``, ...), None without one."""
    return run.stop.condition if run.stop is not None and run.stop.reason == "barrier" else None


def mixup_condition(run: Run) -> dict[str, Any]:
    """Condition (6): the largest mix-up index, when, which group and robot; it holds when at most eps
    on every state and no formation barrier stopped the run."""
    p = run.scenario.params
    swarm = run.swarm
    mix = run.mixup
    k = int(np.argmax(mix))
    robot = int(run.mixup_robot[k])
    group = int(np.argmax(run.mixup_per_group[k]))
    return {
        "condition": "(6)",
        "bound": p.epsilon,
        "worst": float(mix[k]),
        "t": float(run.t[k]),
        "group": swarm.group_names[group],
        "robot": swarm.robot_id(robot) if robot >= 0 else None,
        "per_group_worst": {name: float(run.mixup_per_group[:, i].max()) for i, name in enumerate(swarm.group_names)},
        "holds": bool(mix[k] <= p.epsilon) and _barrier(run) != "formation",
    }


def distance_condition(run: Run) -> dict[str, Any]:
    """Condition (7): the smallest distance between two robots, when, which pair; it holds when at
    least 2r (to COLLISION_TOLERANCE) on every state and no collision barrier stopped the run."""
    p = run.scenario.params
    k = int(np.argmin(run.min_distance))
    pair = run.min_pair[k]
    return {
        "condition": "(7)",
        "bound": p.collision_distance,
        "worst": _finite_or_none(run.min_distance[k]),
        "t": float(run.t[k]),
        "robots": [run.swarm.robot_id(int(i)) for i in pair if i >= 0],
        "holds": bool(run.min_distance[k] >= p.collision_distance - COLLISION_TOLERANCE)
        and _barrier(run) != "collision",
    }


# ---------------------------------------------------------------------------------------------
# (8): every robot near its place over the final window


@dataclasses.dataclass(frozen=True)
class TrackingVerdict:
    """Condition (8) over one run, from ``tracking_condition``.

    Attributes:
        holds: the run completed and every robot stayed within ``tolerance_m`` of its desired
            position over the whole final window.
        tolerance_m: the tolerance, m.
        worst_m: the largest distance of any robot from its desired position over the window, m.
        settled_at: the first time from which every robot stays within the tolerance to the end
            of the run, s; None when some robot is beyond it at the end.
        window: (start, end) of the final window, s: the last ``settle_time`` seconds of the run.
        t: when ``worst_m`` was reached, s.
        robot: the robot at ``worst_m`` (global index; -1 without robots).
        robots: the robots beyond the tolerance at some state of the window, farthest first
            (global indices, at most ``NAMED_ROBOTS``; for a run that stopped early, at its last state).
        final_m: the farthest robot's distance at the last state, m.
        completed: the run reached its duration.
    """

    holds: bool
    tolerance_m: float
    worst_m: float
    settled_at: float | None
    window: tuple[float, float]
    t: float
    robot: int
    robots: tuple[int, ...]
    final_m: float
    completed: bool

    def as_dict(self, swarm: Swarm) -> dict[str, Any]:
        return {
            "holds": self.holds,
            "tolerance_m": self.tolerance_m,
            "worst_m": self.worst_m,
            "settled_at": self.settled_at,
            "window": list(self.window),
            "t": self.t,
            "robot": swarm.robot_id(self.robot) if self.robot >= 0 else None,
            "final_m": self.final_m,
        }


NAMED_ROBOTS = 8
"""Robots a flag of (8) or of a picture names at most (the farthest ones)."""


def tracking_condition(
    t: Array,
    worst: Array,
    robot: IndexArray,
    *,
    tolerance: float,
    settle_time: float,
    completed: bool,
    beyond_robots: Array | None = None,
) -> TrackingVerdict:
    """Condition (8), the one definition every check, report and study uses.

    The paper's (8) is a limit, z_ij - z_ij^d -> 0; a finite run can show it only by an absolute
    tolerance: (8) holds when the run completed and, at every state of its last ``settle_time``
    seconds, every robot is within ``tolerance`` of its desired position. Per robot (the worst one,
    not a sum over robots, which grows with sqrt N) and in metres (not a ratio to the error's own
    peak, which measures how long the run went on).

    Args:
        t: (S,) state times, s.
        worst: (S,) at each state the largest ||z_ij - z_ij^d|| over the robots, m.
        robot: (S,) the robot at that distance (global index).
        tolerance: m.
        settle_time: the final window's length, s (0: the last state alone).
        completed: the run reached its duration.
        beyond_robots: (N,) each robot's largest distance over the window, m, to name every robot
            beyond the tolerance (without it: the farthest robot of each state).
    """
    if not t.size:
        return TrackingVerdict(completed, tolerance, 0.0, None, (0.0, 0.0), 0.0, -1, (), 0.0, completed)
    end = float(t[-1])
    inside = np.flatnonzero(t >= end - settle_time - 1e-9)
    k = int(inside[np.argmax(worst[inside])])
    beyond = np.flatnonzero(worst > tolerance)
    settled_at = None if beyond.size and beyond[-1] == t.size - 1 else float(t[beyond[-1] + 1 if beyond.size else 0])
    if beyond_robots is None:  # the farthest robot of each state of the window, where beyond the tolerance
        over = inside[worst[inside] > tolerance]
        named = _farthest_first(robot[over], worst[over])
    else:
        named = _farthest_first(np.flatnonzero(beyond_robots > tolerance), beyond_robots[beyond_robots > tolerance])
    return TrackingVerdict(
        holds=bool(completed and worst[k] <= tolerance),
        tolerance_m=float(tolerance),
        worst_m=float(worst[k]),
        settled_at=settled_at,
        window=(float(t[inside[0]]), end),
        t=float(t[k]),
        robot=int(robot[k]),
        robots=tuple(named[:NAMED_ROBOTS]),
        final_m=float(worst[-1]),
        completed=completed,
    )


def _farthest_first(robots: IndexArray, distance: Array) -> list[int]:
    """The distinct robots, the one seen farthest first."""
    order = np.argsort(-distance, kind="stable")[: 64 * NAMED_ROBOTS]
    seen: dict[int, None] = {}
    for r in robots[order]:
        seen.setdefault(int(r), None)
    return list(seen)


class TrackingWatch:
    """Feeds condition (8) state by state: the farthest robot from its place and its distance (a
    few numbers a state), and each robot's largest distance over the final window of a run that
    reaches its duration (N numbers), to name every robot beyond the tolerance.

    Args:
        scenario: the scenario being run (its duration, settle time, tolerance).
        n_robots: N.
    """

    def __init__(self, scenario: Scenario, n_robots: int) -> None:
        self.scenario = scenario
        self._t: list[float] = []
        self._worst: list[float] = []
        self._robot: list[int] = []
        self._window_start = scenario.duration - scenario.settle_time - 1e-9
        self._window_max = np.zeros(n_robots)
        self._last = np.zeros(n_robots)

    def add(self, t: float, errors: Array) -> None:
        """State at t: errors (N,) ||z_ij - z_ij^d||, m."""
        j = int(np.argmax(errors)) if errors.size else -1
        self._t.append(t)
        self._worst.append(float(errors[j]) if j >= 0 else 0.0)
        self._robot.append(j)
        self._last = errors
        if t >= self._window_start:
            np.maximum(self._window_max, errors, out=self._window_max)

    def verdict(self, completed: bool) -> TrackingVerdict:
        t = np.array(self._t, dtype=np.float64)
        # The window is the run's last settle_time seconds: for a run that ended at its duration, the one
        # the per-robot maxima were kept over; for one that stopped early, the robots of its last state.
        whole = completed and t.size and abs(t[-1] - self.scenario.duration) < 1e-6
        return tracking_condition(
            t,
            np.array(self._worst, dtype=np.float64),
            np.array(self._robot, dtype=np.int64),
            tolerance=self.scenario.tracking_tolerance_m,
            settle_time=self.scenario.settle_time,
            completed=completed,
            beyond_robots=self._window_max if whole else self._last,
        )


def robot_errors(z: Array, z_d: Array) -> Array:
    """(N,) ||z_ij - z_ij^d|| of every robot, m, from (N, 2) positions and desired positions."""
    return np.hypot(z[:, 0] - z_d[:, 0], z[:, 1] - z_d[:, 1])


def conditions(run: Run, checker: RunChecker) -> dict[str, dict[str, Any]]:
    """The summary's ``conditions``: (6) ``mixup``, (7) ``min_distance``, (8) ``tracking``.

    Args:
        run: the run (finished or stopped).
        checker: the run's checker, fed every state (``core.checks.dynamic.check_run``).
    """
    return {
        "mixup": mixup_condition(run),
        "min_distance": distance_condition(run),
        "tracking": {"condition": "(8)", **checker.tracking(completed=run.completed).as_dict(run.swarm)},
    }


@dataclasses.dataclass(frozen=True)
class Verdicts:
    """What a run's summary says of the paper's conditions, read in one place.

    Attributes:
        mixup: (6) holds.
        min_distance: (7) holds.
        tracking: (8) holds.
        stopped: the run ended early (a barrier, a cancel, cut short).
    """

    mixup: bool
    min_distance: bool
    tracking: bool
    stopped: bool

    @property
    def all_hold(self) -> bool:
        """(6), (7) and (8) all hold (the sweep's and the robustness study's "all")."""
        return self.mixup and self.min_distance and self.tracking


def verdicts(summary: dict[str, Any]) -> Verdicts:
    """The verdicts of a summary (``core.checks.summary.summarize``, or ``summary.json`` read back)."""
    c = summary["conditions"]
    return Verdicts(
        mixup=bool(c["mixup"]["holds"]),
        min_distance=bool(c["min_distance"]["holds"]),
        tracking=bool(c["tracking"]["holds"]),
        stopped=summary["stop"] is not None,
    )
