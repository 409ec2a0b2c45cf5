"""Flagged states of a check, merged into intervals of consecutive control steps (the run checks and the limits).

``Intervals`` is one run's, fed a flagged state at a time; ``BatchIntervals`` is the same for the runs of a batch
(``core.sim.batch``), fed every run flagged at one state at once and leaving each run's ``Intervals`` as the run
alone would have left it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass
class Interval:
    """Consecutive flagged control steps k_start..k_end (t_start..t_end, s): every robot flagged in them,
    the worst value, and the robots flagged at the first step."""

    k_start: int
    k_end: int
    t_start: float
    t_end: float
    robots: set[int]
    worst: float
    first: set[int]


class Intervals:
    """Flagged states of one check, merged into intervals of consecutive control steps."""

    def __init__(self, worst: str = "max") -> None:
        self.items: list[Interval] = []
        self.worst = worst
        self._better = max if worst == "max" else min

    def add(self, k: int, t: float, robots: npt.ArrayLike, value: float) -> None:
        last = self.items[-1] if self.items else None
        members = {int(r) for r in np.asarray(robots).ravel()}
        if last is not None and k == last.k_end + 1:
            last.k_end, last.t_end = k, t
            last.robots |= members
            last.worst = self._better(last.worst, value)
        else:
            self.items.append(Interval(k, k, t, t, members, value, set(members)))


class BatchIntervals:
    """The ``Intervals`` of one check of K runs of n robots each, fed for all the runs flagged at a state at once.

    Each run's last interval is kept in arrays (its steps, times, worst value, and its robots as a mask) and
    only written into the run's own ``Intervals`` when a new one starts or by ``settle``: the same intervals,
    robots and worst values as ``Intervals.add`` gives, call by call (Python's ``max(a, b)`` keeps ``a``
    unless ``b > a``, and ``min`` unless ``b < a``: the same comparison here).

    Args:
        intervals: each run's own, in the batch's run order, all with the same ``worst`` and none fed yet.
        n: robots per run.
    """

    def __init__(self, intervals: list[Intervals], n: int) -> None:
        if any(it.items or it.worst != intervals[0].worst for it in intervals):
            raise ValueError("BatchIntervals: every run's intervals must be of one kind and unfed")
        k = len(intervals)
        self.intervals = intervals
        self.maximum = intervals[0].worst == "max" if intervals else True
        self.has_last = np.zeros(k, bool)
        self.k_start = np.zeros(k, np.int64)
        self.k_end = np.zeros(k, np.int64)
        self.t_start = np.zeros(k)
        self.t_end = np.zeros(k)
        self.value = np.zeros(k)
        self.robots = np.zeros((k, n), bool)
        self.first = np.zeros((k, n), bool)

    def add(self, k: int, t: float, runs: IndexArray, robots: npt.NDArray[np.bool_], values: npt.NDArray) -> None:
        """State k at t flagged in ``runs`` (distinct run indices): each run's flagged robots, ``robots[a]``
        an (n,) mask, and its value ``values[a]`` (``Intervals.add`` for each run)."""
        if not runs.size:
            return
        extend = self.has_last[runs] & (self.k_end[runs] + 1 == k)
        if extend.any():
            r, vals = runs[extend], values[extend]
            self.k_end[r] = k
            self.t_end[r] = t
            self.robots[r] |= robots[extend]
            now = self.value[r]
            self.value[r] = np.where(vals > now if self.maximum else vals < now, vals, now)
        start = ~extend
        if start.any():
            r = runs[start]
            for run in r[self.has_last[r]].tolist():  # a new interval: the last one is written out
                self._write(run)
            self.has_last[r] = True
            self.k_start[r] = self.k_end[r] = k
            self.t_start[r] = self.t_end[r] = t
            self.value[r] = values[start]
            self.robots[r] = self.first[r] = robots[start]

    def _write(self, run: int) -> None:
        self.intervals[run].items.append(Interval(
            int(self.k_start[run]), int(self.k_end[run]), float(self.t_start[run]), float(self.t_end[run]),
            set(np.flatnonzero(self.robots[run]).tolist()), float(self.value[run]),
            set(np.flatnonzero(self.first[run]).tolist()),
        ))  # fmt: skip

    def settle(self, run: int) -> Intervals:
        """Run ``run``'s ``Intervals`` with its last interval in (call once, when the run has ended)."""
        if self.has_last[run]:
            self._write(run)
            self.has_last[run] = False
        return self.intervals[run]
