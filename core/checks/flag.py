"""A check's finding: which check, when, which robots, by how much (``Flag``)."""

from __future__ import annotations

import dataclasses

import numpy as np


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
