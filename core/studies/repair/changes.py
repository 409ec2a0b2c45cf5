"""The changes a repair makes to a program: a group's move delayed (stagger) or staged, a shorter control
period (rate), a parameter (params); a candidate is a set of changes tried together, with its relative cost
(``core.studies.repair``'s docstring)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import numpy.typing as npt

from core.model.desired_path import DesiredPath
from core.model.scenario import Group, Scenario
from core.results.words import at_time
from core.studies.sequencing import delayed_path

Array = npt.NDArray[np.float64]
LEVERS: tuple[str, ...] = ("pass-through", "stagger", "staged", "rate", "params")
LEVER_WORDS: dict[str, str] = {
    "pass-through": "interleaved lanes where groups cross",
    "stagger": "staggered starts",
    "staged": "staged approaches (on step waypoints)",
    "rate": "a shorter control period",
    "params": "R_safe / R_sense",
}
"""Every lever of ``LEVERS`` in a few words, for the panel that offers the search (the report names each lever
that gave no candidate, with the reason)."""
PASS_THROUGH_COST = 0.001
"""The cost of a pass-through, per crossing planned: below every other lever's (it moves no key and no
time of the program, only adds lane keys between them), so it is tried first when pictures cross."""


class RepairError(ValueError):
    """A lever or a --param that cannot be read."""


@dataclasses.dataclass(frozen=True)
class Change:
    """One change to a program.

    Attributes:
        lever: one of ``LEVERS``.
        group: the group changed (stagger, staged), else None.
        at: the time of the move that is delayed or staged, s (stagger, staged), else None.
        amount: seconds of delay (stagger), of hold (staged), the new Ts (rate) or the new value (params).
        name: the parameter (params), else "".
        fraction: where the staging point lies on the move (staged); the pass-through's morph speed in
            ``core.studies.passthrough.Options.morph_speed``s (1: the default plan; 0 is read as 1); else 0.
        before: the old value (rate, params), else nan.
        until: s: on a storyboard, when the group is back on its original path (a stagger or staging hold
            that waits, then catches up before its next picture: no key and no later time moves, the
            program keeps its length); None: every later time of the group shifts by ``amount``.
    """

    lever: str
    amount: float
    group: str | None = None
    at: float | None = None
    name: str = ""
    fraction: float = 0.0
    before: float = float("nan")
    until: float | None = None

    @property
    def delay(self) -> float:
        """Seconds the group waits (stagger, staged), else 0."""
        return self.amount if self.lever in ("stagger", "staged") else 0.0

    @property
    def extension(self) -> float:
        """Seconds this change adds to the program: a wait that is not caught up (``until`` None); a settle's."""
        if self.lever == "settle":
            return self.amount
        return self.delay if self.until is None else 0.0

    def describe(self) -> str:
        if self.lever == "settle":
            return f"{self.amount:g} s more at the end for the robots to settle into their places ((8))"
        if self.lever == "pass-through":
            faster = self.fraction if self.fraction > 1.0 else 1.0
            speed = f", morphs {faster:g} x as fast as the default" if faster > 1.0 else ""
            return f"pass-through: {self.amount:g} crossing(s) in interleaved lanes{speed} (every original key kept)"
        back = f", then faster to be back on its path by {at_time(self.until)} (every key kept)" if self.until else ""
        if self.lever == "stagger" and self.until is not None:
            return f"stagger {self.group}: hold at {at_time(self.at)} for {self.amount:g} s" + back
        if self.lever == "stagger":
            return f"stagger {self.group}: hold at {at_time(self.at)}, start its move {self.amount:g} s later"
        if self.lever == "staged" and self.until is not None:
            return (
                f"staged approach {self.group}: at {at_time(self.at)} go {100 * self.fraction:g} % of the way, "
                f"hold {self.amount:g} s" + back
            )
        if self.lever == "staged":
            return (
                f"staged approach {self.group}: at {at_time(self.at)} go {100 * self.fraction:g} % of the way, "
                f"hold, go on {self.amount:g} s later"
            )
        if self.lever == "rate":
            return f"control period Ts {self.before:g} -> {self.amount:g} s (robots at {1 / self.amount:g} Hz)"
        change = 100 * (self.amount / self.before - 1)
        return f"{self.name} {self.before:g} -> {self.amount:.4g} ({change:+.0f} %)"

    def as_dict(self) -> dict[str, Any]:
        out = {"lever": self.lever, "amount": self.amount}
        if self.group is not None:
            out.update(group=self.group, at=self.at)
        if self.lever == "staged" or (self.lever == "pass-through" and self.fraction > 1.0):
            out["fraction"] = self.fraction
        if self.name:
            out["name"] = self.name
        if not math.isnan(self.before):
            out["before"] = self.before
        if self.until is not None:
            out["until"] = self.until
        out["text"] = self.describe()
        return out


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A set of changes, tried together."""

    changes: tuple[Change, ...]

    @property
    def levers(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(c.lever for c in self.changes))

    @property
    def extension(self) -> float:
        """Seconds the program gets longer: the longest wait not caught up, then a settle's seconds on top."""
        waits = max((c.extension for c in self.changes if c.lever != "settle"), default=0.0)
        return waits + sum(c.amount for c in self.changes if c.lever == "settle")

    def cost(self, scenario: Scenario) -> float:
        """The relative cost (module docstring); 0 for no change."""
        total = 0.0
        delays = [c.delay for c in self.changes if c.delay > 0]
        if delays:
            waits = max((c.extension for c in self.changes if c.lever != "settle"), default=0.0)
            total += (waits + 0.25 * sum(delays)) / scenario.duration
        for c in self.changes:
            if c.lever == "settle":
                total += c.amount / scenario.duration
            elif c.lever == "rate":
                total += c.before / c.amount - 1.0
            elif c.lever == "params":
                total += abs(math.log(c.amount / c.before))
            elif c.lever == "pass-through":
                total += PASS_THROUGH_COST * c.amount
        return total

    def describe(self) -> str:
        text = "; ".join(c.describe() for c in self.changes)
        return text + (f" (program {self.extension:g} s longer)" if self.extension > 0 else "")

    def apply(self, scenario: Scenario) -> Scenario:
        """The changed scenario (the program longer by ``extension`` s)."""
        for change in self.changes:
            scenario = apply_change(scenario, change)
        if self.extension > 0:
            scenario = dataclasses.replace(scenario, duration=scenario.duration + self.extension)
        return scenario


SETTLE_S = 60.0
"""Seconds a settle follow-up adds at the end of a candidate that failed by (8) alone (``settle_follow_up``)."""


def settle_follow_up(candidate: Candidate, verdict: Any) -> Candidate | None:
    """The candidate with ``SETTLE_S`` s more at the end, when its runs failed only because the robots had not
    settled into their places by the end ((8) alone: no stop, (6) and (7) held, the crossing finished, no
    other check), and it has no settle yet; else None. (With a smaller R_safe, (8)'s tolerance shrinks with
    it: the robots need longer to settle. Measured on four-swarms-centre: red 5 s later and R_safe -15 %
    fails by (8) alone, 0.063 m from its place at the end against 0.031 m; 50 s more holds.)"""
    if verdict.status != "fails" or any(c.lever == "settle" for c in candidate.changes):
        return None
    modes = [m for m in verdict.modes if not m.get("ok", False)]
    broke = [b for m in modes for b in m.get("broke", ())]
    if not modes or any("broke" not in m or m.get("stop") is not None for m in modes):
        return None
    if not broke or any(b["check"] != "(8)" for b in broke):
        return None
    return Candidate(candidate.changes + (Change("settle", SETTLE_S),))


def is_rate(candidate: Candidate) -> bool:
    return len(candidate.changes) == 1 and candidate.changes[0].lever == "rate"


def lever_of(candidate: Candidate) -> str:
    return candidate.levers[0] if len(candidate.levers) == 1 else "combinations"


def apply_change(scenario: Scenario, change: Change) -> Scenario:
    """One change applied (the duration left as it is: ``Candidate.apply`` extends it)."""
    if change.lever == "settle":
        return scenario  # only the program's length: ``Candidate.apply``
    if change.lever == "pass-through":
        return planned(scenario, change.fraction if change.fraction > 1.0 else 1.0)
    if change.lever == "rate":
        return dataclasses.replace(scenario, params=dataclasses.replace(scenario.params, control_period=change.amount))
    if change.lever == "params":
        params = dataclasses.replace(scenario.params, **{change.name: change.amount})
        return dataclasses.replace(scenario, params=params)
    groups = list(scenario.groups)
    index = [g.name for g in groups].index(change.group)
    g = groups[index]
    assert change.at is not None
    if change.until is not None:
        groups[index] = dataclasses.replace(g, path=caught_up_path(g, change))
        return dataclasses.replace(scenario, groups=tuple(groups))
    if change.lever == "stagger":
        path = delay_path(g.path, g.start, change.at, change.amount)
    else:
        path = staged_path(g.path, g.start, change.at, change.fraction, change.amount)
    groups[index] = shift_group(g, path, change.at, change.amount)
    return dataclasses.replace(scenario, groups=tuple(groups))


_PLANNED: dict[tuple[int, float], tuple[Scenario, Scenario]] = {}


def planned(scenario: Scenario, faster: float = 1.0) -> Scenario:
    """The program with pass-throughs for its crossings (``core.studies.passthrough.plan``, morphs ``faster`` x
    the default speed), the last one kept (every candidate of a search is applied to the same program)."""
    from core.studies import passthrough

    hit = _PLANNED.get((id(scenario), faster))
    if hit is not None and hit[0] is scenario:
        return hit[1]
    out = passthrough.plan_faster(scenario, faster).scenario
    _PLANNED.clear()
    _PLANNED[id(scenario), faster] = (scenario, out)
    return out


def held_point(group: Group, change: Change) -> Array:
    """Where a caught-up wait holds the group's target, m: a stagger where the group is at ``at`` (a step
    path's target before its move there), a staged approach at its staging point."""
    path, at = group.path, float(change.at)  # type: ignore[arg-type]
    if change.lever == "staged":
        source, target = move_ends(path, group.start, at)
        return source + change.fraction * (target - source)
    if path.interpolation != "step":
        return path.evaluate(at)[0]
    before = np.flatnonzero(path.times < at)
    return path.points[before[-1]] if before.size else np.asarray(group.start, dtype=np.float64)


def caught_up_path(group: Group, change: Change) -> DesiredPath:
    """The path of a caught-up wait (``Change.until``): held over [at, at + amount], its waypoints in
    [at, until) flown faster in [at + amount, until), the same from ``until`` on
    (``core.studies.sequencing.delayed_path``)."""
    assert change.at is not None and change.until is not None
    return delayed_path(group.path, change.at, change.amount, change.until, held_point(group, change))


def shift_group(group: Group, path: DesiredPath, at: float, seconds: float) -> Group:
    """The group with its new path and every later time of its program shifted by ``seconds``: its
    storyboard keys (``Group.keys`` of format 2, where present) reached after ``at``, and those reached
    at ``at`` but the first (key 0 is the starting picture at t = 0); each keeps its morph, so a morph
    that starts at or after ``at`` starts ``seconds`` later."""
    keys = getattr(group, "keys", None)
    if not keys:
        return dataclasses.replace(group, path=path)
    shifted = tuple(
        dataclasses.replace(k, time=k.time + seconds) if k.time > at or (k.time == at and i > 0) else k
        for i, k in enumerate(keys)
    )
    return dataclasses.replace(group, path=path, keys=shifted)  # type: ignore[call-arg]


def group_moves(group: Group) -> list[float]:
    """When the group's program starts a move, s: its path's ``moves`` and the start of each morph
    of its storyboard keys (format 2) after key 0."""
    starts = set(moves(group.path, group.start))
    starts |= {float(k.time - k.morph) for k in getattr(group, "keys", ())[1:]}
    return sorted(starts)


def moves(path: DesiredPath, start: Array) -> list[float]:
    """The times at which a group's desired point starts to move, s: for a step path each waypoint
    whose point differs from the one before (the first from the start: it is taken at t = 0, or at its
    time if that is earlier); for a smooth path the start of each segment that moves; for a timed path
    (which stops only at its ends) its first waypoint, where it can wait."""
    times, points = path.times, path.points
    out: list[float] = []
    if path.interpolation == "timed":
        return [float(times[0])] if np.any(np.diff(points, axis=0) != 0) else []
    if path.interpolation == "step":
        if np.any(points[0] != start):
            out.append(min(float(times[0]), 0.0))
        out += [float(times[k]) for k in range(1, times.size) if np.any(points[k] != points[k - 1])]
    else:
        out += [float(times[k]) for k in range(times.size - 1) if np.any(points[k + 1] != points[k])]
    return out


def delay_path(path: DesiredPath, start: Array, at: float, seconds: float) -> DesiredPath:
    """The path with its move at ``at`` (one of ``moves``) made ``seconds`` later: z^d held over
    [at, at + seconds], every later waypoint time shifted by ``seconds``."""
    times, points = path.times.copy(), path.points.copy()
    if path.interpolation == "timed":  # it waits at its first waypoint: the whole flight goes later
        times = np.where(times >= at, times + seconds, times)
    elif path.interpolation == "step":
        if at <= times[0] and np.any(points[0] != start):  # the first move: hold at the start
            times = np.concatenate([[at, at + seconds], times[1:] + seconds])
            points = np.concatenate([start[None, :], points])
        else:
            times = np.where(times >= at, times + seconds, times)
    elif at in times:
        k = int(np.flatnonzero(times == at)[0])
        times = np.concatenate([times[: k + 1], [at + seconds], times[k + 1 :] + seconds])
        points = np.concatenate([points[: k + 1], points[k : k + 1], points[k + 1 :]])
    elif times[0] < at < times[-1]:  # inside a smooth move (a morph starts there): stop where it is, hold
        k = int(np.searchsorted(times, at))
        here = path.evaluate(at)[0]
        times = np.concatenate([times[:k], [at, at + seconds], times[k:] + seconds])
        points = np.concatenate([points[:k], here[None, :], here[None, :], points[k:]])
    else:
        times = np.where(times >= at, times + seconds, times)
    return DesiredPath(interpolation=path.interpolation, times=times, points=points)


def move_ends(path: DesiredPath, start: Array, at: float) -> tuple[Array, Array]:
    """Where a step move at ``at`` goes from and to."""
    times, points = path.times, path.points
    if at <= times[0] and np.any(points[0] != start):
        return np.asarray(start, dtype=np.float64), points[0]
    k = int(np.flatnonzero(times == at)[0])
    return points[k - 1], points[k]


def staged_path(path: DesiredPath, start: Array, at: float, fraction: float, hold: float) -> DesiredPath:
    """A step path whose move at ``at`` goes to a staging point ``fraction`` of the way, holds, and
    goes on ``hold`` s later; every later waypoint time shifted by ``hold``."""
    if path.interpolation != "step":
        raise RepairError("a staged approach needs a step path (a smooth move has v^d != 0 while groups meet)")
    source, target = move_ends(path, start, at)
    staging = source + fraction * (target - source)
    times, points = path.times.copy(), path.points.copy()
    if at <= times[0] and np.any(points[0] != start):
        times = np.concatenate([[at, at + hold], times[1:] + hold])
        points = np.concatenate([staging[None, :], points])
    else:
        k = int(np.flatnonzero(times == at)[0])
        times = np.concatenate([times[: k + 1], [at + hold], times[k + 1 :] + hold])
        points = np.concatenate([points[:k], staging[None, :], points[k:]])
    return DesiredPath(interpolation="step", times=times, points=points)
