"""Flagged states of a check, merged into intervals of consecutive control steps (the run checks and the limits)."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt


@dataclasses.dataclass
class _Interval:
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
        self.items: list[_Interval] = []
        self._better = max if worst == "max" else min

    def add(self, k: int, t: float, robots: npt.ArrayLike, value: float) -> None:
        last = self.items[-1] if self.items else None
        members = {int(r) for r in np.asarray(robots).ravel()}
        if last is not None and k == last.k_end + 1:
            last.k_end, last.t_end = k, t
            last.robots |= members
            last.worst = self._better(last.worst, value)
        else:
            self.items.append(_Interval(k, k, t, t, members, value, set(members)))
