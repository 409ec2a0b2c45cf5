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

from core.results.run import Run

if TYPE_CHECKING:
    from core.checks.dynamic import RunChecker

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


def conditions(run: Run, checker: RunChecker) -> dict[str, dict[str, Any]]:
    """The summary's ``conditions``: (6) ``mixup``, (7) ``min_distance``, (8) ``tracking``.

    Args:
        run: the run (finished or stopped).
        checker: the run's checker, fed every state (``core.checks.dynamic.check_run``).
    """
    return {
        "mixup": mixup_condition(run),
        "min_distance": distance_condition(run),
        "tracking": {"condition": "(8)", **checker.tracking(completed=run.completed).as_dict()},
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
