"""The one home of conditions (6), (7), (8) and their verdicts.

``conditions`` builds the summary's ``conditions`` entries of a run (worst value, where, when, and a
boolean ``holds`` each) from the run's measurements and its checker; nothing else builds them.
Every reader of a verdict (the summary's text, the CLI, REST, the designer, the report, sweeps,
repair, robustness, the comparison with ORCA) reads the summary through ``verdicts``, never
recombines the entries itself.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import numpy.typing as npt

from core.checks.flag import Flag
from core.model.desired_path import DesiredPath
from core.model.scenario import Scenario, Swarm
from core.results.run import Run
from core.results.words import at_time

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
        j = int(errors.argmax()) if errors.size else -1
        self._t.append(t)
        self._worst.append(float(errors[j]) if j >= 0 else 0.0)
        self._robot.append(j)
        self._last = errors
        if t >= self._window_start:
            np.maximum(self._window_max, errors, out=self._window_max)

    @property
    def window_start(self) -> float:
        """s: states at or after this time are in the final window of a run that reaches its duration."""
        return self._window_start

    def restore(self, t: list[float], worst: list[float], robot: list[int], window_max: Array, last: Array) -> None:
        """The watch as ``add`` of each state would have left it (a batch feeds its runs' at once,
        ``core.checks.batch_checks``): each state's time, farthest distance and robot, each robot's
        farthest over the window and at the last state."""
        self._t, self._worst, self._robot = t, worst, robot
        self._window_max, self._last = window_max, last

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


# ---------------------------------------------------------------------------------------------
# Pictures: each group stands as picture k at its place, on time, through the hold


@dataclasses.dataclass
class PictureWatch:
    """Whether group ``group`` stands as picture ``key`` at its place, fed state by state.

    Picture k of a group is due at t_k; its hold lasts to the start of the next morph (the end of the
    run for the last picture). Robot j's place in the picture is zbar^d(t) + P_k[j] (its desired
    position during the hold, made here from the path and the composed offsets, so that a robot the
    perception model dropped, whose recorded z^d is where it rests, still counts as missing): the
    picture stands at a state when every robot of the group is within the tolerance of its place.
    It holds when it stands at t_k and at every state of the hold (``storyboard-notes.md``).

    Attributes:
        group: group index.
        key: key index k (>= 1).
        due: t_k, s.
        hold_end: the next morph's start (inf for the last key), s.
        rows: (first, last + 1) global robot indices of the group.
        tolerance: m.
        path: the group's desired path zbar^d(t).
        offsets: (m, 2) P_k, the picture's offsets in robot order, m.
        due_t: the first state of the hold (at or just after t_k), s; None before it.
        worst_due: at that state, the farthest robot's distance from its place, m.
        due_robot: that robot.
        worst_hold, hold_t, hold_robot: the farthest any robot got over the hold, when, which.
        best, best_t: the smallest farthest distance of a state of the hold, m, and when.
        stood_at: the first state of the hold at which the picture stands, s (None: not yet).
        worst_after, after_t, after_robot: the farthest any robot got after it stood.
        states: states of the hold seen.
        closed: a state after the hold's end was seen (the hold is over).
        transit: a key the group passes through on its way (``ShapeKey.transit``: the lanes a pass-through
            inserts): judged as a picture, but its flag is a warning and it leaves the pictures' verdict alone.
    """

    group: int
    key: int
    due: float
    hold_end: float
    rows: tuple[int, int]
    tolerance: float
    path: DesiredPath = dataclasses.field(repr=False)
    offsets: Array = dataclasses.field(repr=False)
    due_t: float | None = None
    worst_due: float = float("nan")
    due_robot: int = -1
    worst_hold: float = -1.0
    hold_t: float = float("nan")
    hold_robot: int = -1
    best: float = float("inf")
    best_t: float = float("nan")
    stood_at: float | None = None
    worst_after: float = -1.0
    after_t: float = float("nan")
    after_robot: int = -1
    states: int = 0
    closed: bool = False
    transit: bool = False

    def add(self, t: float, z: Array) -> None:
        """State at t: z (N, 2) the positions of every robot, m."""
        if t < self.due - 1e-9 or self.closed:
            return
        if t > self.hold_end + 1e-9:
            self.closed = True
            return
        a, b = self.rows
        if b <= a:
            return
        gap = z[a:b] - (self.path.evaluate(t)[0] + self.offsets)
        errors = np.hypot(gap[:, 0], gap[:, 1])
        j = int(np.argmax(errors))
        worst = float(errors[j])
        if self.due_t is None:
            self.due_t, self.worst_due, self.due_robot = t, worst, a + j
        self.states += 1
        if worst > self.worst_hold:
            self.worst_hold, self.hold_t, self.hold_robot = worst, t, a + j
        if worst < self.best:
            self.best, self.best_t = worst, t
        if self.stood_at is None:
            if worst <= self.tolerance:
                self.stood_at = t
        elif worst > self.worst_after:
            self.worst_after, self.after_t, self.after_robot = worst, t, a + j

    def over(self, completed: bool) -> bool:
        """Whether the whole hold has been seen (a later state came, or the run reached its end)."""
        return self.closed or (completed and self.states > 0)

    def holds(self, completed: bool) -> bool:
        return self.over(completed) and self.states > 0 and self.worst_hold <= self.tolerance

    @property
    def late_s(self) -> float | None:
        """How late the picture first stood, s (0: at its first state), None if it never did."""
        if self.stood_at is None:
            return None
        return 0.0 if self.stood_at == self.due_t else float(self.stood_at - self.due)

    def as_dict(self, scenario: Scenario, completed: bool) -> dict[str, Any]:
        """The summary's entry (``pictures``): exactly the fields the issue names."""
        return {
            "group": scenario.groups[self.group].name,
            "key": self.key,
            "time": self.due,
            "tolerance_m": self.tolerance,
            "holds": self.holds(completed),
            "worst_m": None if self.due_t is None else self.worst_due,
            "worst_hold_m": None if not self.states else self.worst_hold,
            "stood_at": self.stood_at,
            "late_s": self.late_s,
        } | ({"transit": True} if self.transit else {})

    def flag(self, scenario: Scenario, swarm: Swarm, t_now: float, completed: bool, final: bool) -> Flag | None:
        """The ``picture`` flag of a picture that does not hold, or None.

        Args:
            scenario, swarm: the run's.
            t_now: the time of the last state seen, s.
            completed: the run reached its duration.
            final: the run has ended (else only a picture whose hold is over is flagged).
        """
        if self.holds(completed) or not (final or self.closed):
            return None
        g = scenario.groups[self.group]
        kind = "transit key" if self.transit else "picture"
        what = f"group {g.name!r} {kind} {self.key} (due at {at_time(self.due)}"
        what += f", held to {self.hold_end:g} s)" if np.isfinite(self.hold_end) else ", held to the end of the run)"
        tol = f"{self.tolerance:.4g} m"
        ids = tuple(swarm.robot_ids([r for r in (self.due_robot, self.hold_robot, self.after_robot) if r >= 0]))
        end = min(self.hold_end, t_now)
        if self.states == 0:
            if self.due > scenario.duration + 1e-9:
                return Flag("picture", self.due, self.due, (), f"{what}: due after the end of the run "
                            f"({at_time(scenario.duration)}), so it is never shown", severity="warning")  # fmt: skip
            ended = f"{what}: the run ended at {at_time(t_now)}, before it was due"
            return Flag("picture", self.due, self.due, (), ended, severity="warning")
        at_due = (
            f"at {at_time(self.due_t)} robot {swarm.robot_id(self.due_robot)} is {self.worst_due:.4g} m from its place"
        )
        if self.stood_at is None:
            detail = (f"{what} is missed: at no state of its hold is every robot within {tol} of its place "
                      f"zbar^d + P_k; {at_due}, and at best ({at_time(self.best_t)}) a robot is {self.best:.4g} m "
                      "from it")  # fmt: skip
        else:
            late = self.late_s or 0.0
            detail = (f"{what} stands late by {late:g} s: every robot is within {tol} of its place only from "
                      f"{at_time(self.stood_at)} ({at_due})" if late > 0 else
                      f"{what} stands on time")  # fmt: skip
            if self.worst_after > self.tolerance:
                detail += (f"{',' if late > 0 else ''} but leaves its place during the hold: at "
                           f"{at_time(self.after_t)} robot {swarm.robot_id(self.after_robot)} is "
                           f"{self.worst_after:.4g} m from it (tolerance {tol})")  # fmt: skip
        if not self.over(completed):
            detail += f"; the run stopped at {at_time(t_now)}, during the hold"
        if self.transit:
            detail += "; a transit key (the group passes through it on its way), so only a warning"
        return Flag("picture", self.due, end, ids, detail, self.worst_hold,
                    severity="warning" if self.transit else "violation",
                    first_robots=tuple(swarm.robot_ids([self.due_robot])))  # fmt: skip


def picture_watches(scenario: Scenario, swarm: Swarm, offsets: list[list[Array]]) -> list[PictureWatch]:
    """One watch per storyboard key after the first, of every group with a storyboard.

    Args:
        scenario, swarm: the run's.
        offsets: every group's composed offsets P_0, P_1, ... (``core.geometry.storyboard.Formation.offsets``).
    """
    found = []
    tolerance = scenario.picture_tolerance_m
    for gi, g in enumerate(scenario.groups):
        rows = (int(swarm.group_start[gi]), int(swarm.group_start[gi + 1]))
        for k in range(1, len(g.keys)):
            end = g.keys[k + 1].start if k + 1 < len(g.keys) else float("inf")
            found.append(PictureWatch(gi, k, float(g.keys[k].time), float(end), rows, tolerance, g.path,
                                      np.asarray(offsets[gi][k], dtype=np.float64),
                                      transit=bool(g.keys[k].transit)))  # fmt: skip
    return found


def shape_error(z: Array, offsets: Array) -> float:
    """The shape error of a picture: the farthest robot from its offset P_k[j], both about their own
    centre, m (z, offsets: (m, 2)). Wherever the group stands: a measure of the shape alone, never the
    picture's verdict (a picture drawn 2 m from where the program puts it has no shape error)."""
    here = z - z.mean(axis=0)
    there = offsets - offsets.mean(axis=0)
    return float(np.hypot(here[:, 0] - there[:, 0], here[:, 1] - there[:, 1]).max(initial=0.0))


@dataclasses.dataclass(frozen=True)
class Verdicts:
    """What a run's summary says of the paper's conditions and the program's pictures, read in one place.

    Attributes:
        mixup: (6) holds.
        min_distance: (7) holds.
        tracking: (8) holds.
        stopped: the run ended early (a barrier, a cancel, cut short).
        pictures: every picture stands at its place on time and through its hold (True without a storyboard;
            transit keys, whose flags are warnings, left out).
    """

    mixup: bool
    min_distance: bool
    tracking: bool
    stopped: bool
    pictures: bool = True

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
        pictures=all(bool(p["holds"]) for p in summary.get("pictures", ()) if not p.get("transit")),
    )
