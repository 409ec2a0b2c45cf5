"""Errors of the simulation core."""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Problem:
    """One thing wrong with a scenario: where (``groups[1].formation[3]``) and what."""

    place: str
    message: str

    def __str__(self) -> str:
        return f"{self.place}: {self.message}" if self.place else self.message


class ScenarioError(ValueError):
    """A scenario file or object is invalid. ``problems`` lists every problem with its place."""

    def __init__(self, problems: list[Problem], source: str | None = None) -> None:
        self.problems = problems
        self.source = source
        head = f"{source}: invalid scenario" if source else "invalid scenario"
        super().__init__(head + "\n" + "\n".join(f"  {p}" for p in problems))


class BarrierError(ArithmeticError):
    """A state left the domain of a barrier cost (or stopped being finite).

    Attributes:
        condition: ``"collision"`` (a pair at or below 2r), ``"formation"`` (a mix-up entry at or
            beyond eps) or ``"non-finite"`` (NaN or infinity in the state or the input).
        robots: global indices of the robots involved.
        value: the offending distance (m), mix-up entry (m), or nan.
        detail: a readable sentence.
        tau: for a barrier met between control steps, the time after the start of the period, s.
    """

    def __init__(self, condition: str, robots: list[int], value: float, detail: str, tau: float | None = None) -> None:
        self.condition = condition
        self.tau = tau
        self.robots = robots
        self.value = value
        self.detail = detail
        super().__init__(detail)
