"""A check's finding: which check, when, which robots, by how much (``Flag``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from core.results.words import at_time, span


@dataclasses.dataclass(frozen=True)
class Flag:
    """One finding of a check.

    Attributes:
        check: ``A1``..``A6``, ``graph``, ``stiffness``, ``radii``, ``(6)``, ``(7)``, ``(8)``, ``picture``
            or ``barrier`` (and the storyboard's ``morph``, the limits' ``limit:...``, the crossing forecast's
            ``crossing``, the gain schedule's ``schedule``).
        t_start, t_end: the interval in which it holds, s (0 for static checks).
        robots: robot ids ``group/index``.
        detail: a readable sentence with the amount.
        value: the worst amount (m, m/s, m/s^2; see the detail), nan where none applies.
        severity: ``"violation"`` or ``"warning"``.
        first_robots: the robots flagged at ``t_start`` (a flag of many control steps gathers every
            robot of them in ``robots``; the view rings these when it jumps to the flag's start).
            Empty: the same as ``robots``.
    """

    check: str
    t_start: float
    t_end: float
    robots: tuple[str, ...]
    detail: str
    value: float = float("nan")
    severity: str = "violation"
    first_robots: tuple[str, ...] = ()

    def __post_init__(self) -> None:  # a flag read back from JSON carries lists
        object.__setattr__(self, "robots", tuple(self.robots))
        object.__setattr__(self, "first_robots", tuple(self.first_robots))

    @property
    def ringed(self) -> tuple[str, ...]:
        """The robots to ring at the flag's start: ``first_robots``, else ``robots``."""
        return tuple(self.first_robots) or tuple(self.robots)

    def counted(self) -> str:
        """The robots a flag names, counted and when: "29 robots at t = 0.1 s" (those flagged at its start, the
        ones the stage rings), or "over t = a..b s" for a flag that gathers no first robots (no time for a
        flag of one moment: its label says it). The flag's button and a barrier stop's cause count this same
        set (``listed``)."""
        n = len(self.ringed)
        noun = "robot" if n == 1 else "robots"
        if self.first_robots and self.t_start != self.t_end:
            return f"{n} {noun} at {at_time(self.t_start)}"
        return f"{n} {noun}" if self.t_start == self.t_end else f"{n} {noun} over {span(self.t_start, self.t_end)}"

    def listed(self, shown: int, more: str = " and {} more") -> str:
        """The first ``shown`` of ``ringed``, the rest counted ("a/0, a/1 and 5 more"), led by ``counted`` where
        ``says_count`` ("29 robots at t = 0.1 s: a/0, a/1 and 27 more")."""
        ids = self.ringed
        listed = ", ".join(ids[:shown]) + (more.format(len(ids) - shown) if len(ids) > shown else "")
        return f"{self.counted()}: {listed}" if self.says_count(shown) else listed

    def says_count(self, shown: int) -> bool:
        """Whether the robots named are said with their count and time (``counted``): more than ``shown`` of
        them, or fewer than the flag gathered over its interval (only those flagged at its start; a flag of one
        moment has no other: its robots are named as the flags of other groups at that moment are)."""
        fewer = bool(self.first_robots) and set(self.first_robots) != set(self.robots) and self.t_start != self.t_end
        return len(self.ringed) > shown or fewer

    def as_dict(self) -> dict[str, object]:
        value = None if not np.isfinite(self.value) else float(self.value)
        return {
            "check": self.check,
            "t_start": float(self.t_start),
            "t_end": float(self.t_end),
            "robots": list(self.robots),
            "detail": self.detail,
            "value": value,
            "severity": self.severity,
            "first_robots": list(self.first_robots),
        }
