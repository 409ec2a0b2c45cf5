"""Three or more groups through one point: one pair at a time, so that every crossing is a two-group pass-through.

Lanes serve one pair: two blocks interleave along their relative velocity, and a third group coming
through at the same time would meet both along another direction. When a group is predicted to meet two
others with overlapping times (each meeting from the morph into lanes before it to the groups being
clear after it), the later meeting's other group waits: its path holds still for a while, then travels
faster to keep its schedule (a smooth path's waypoints after the wait are retimed into the time left
before the group's next picture; a step path's target is held where the group is, then released).

What is kept: every key (time and shape), and the path's position at every key time from the first
picture on and through its hold; the start (key 0) is where the group starts, so its path's target may
be held there. A wait that would move a promised position, or that needs more than the robots'
``max_speed``, is not made: the planner says so.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from core.geometry import crossings
from core.model.desired_path import DesiredPath
from core.model.scenario import Scenario
from core.results.words import at_time

Array = npt.NDArray[np.float64]

MAX_WAITS = 8
"""Waits one sequencing makes at most."""
LEAD = 15.0
"""s: a meeting keeps its groups busy from this long before they sense each other (the morph into lanes)."""
TAIL = 15.0
"""s: and this long after the last time they sense each other (the morph back)."""
STEP = 1.0
"""s: waits are whole multiples of this."""


@dataclasses.dataclass(frozen=True)
class Wait:
    """One group held still, then faster.

    Attributes:
        group: its name.
        start: s: when it starts waiting.
        delay: s: how long.
        catch_up: s: from when its path is the original again.
        reason: the two meetings that would have overlapped, in words.
        step: a step path (its target held, then released; the group follows at its tracking gains).
        path: the new path.
    """

    group: str
    start: float
    delay: float
    catch_up: float
    reason: str
    step: bool
    path: DesiredPath = dataclasses.field(repr=False)

    def sentence(self) -> str:
        back = (
            f"then its target steps on (a step path: its waypoints before {at_time(self.catch_up)} come "
            "later, the robots follow at their tracking gains)"
            if self.step
            else f"then travels faster to be back on its path by {at_time(self.catch_up)}"
        )
        return f"{self.group} waits {self.delay:g} s from {at_time(self.start)} ({self.reason}), {back}"


def protected(scenario: Scenario, g: int) -> list[tuple[float, float]]:
    """The spans of group g whose path positions are promised: each picture's time through its hold (key 1 on)."""
    group = scenario.groups[g]
    spans = []
    for k in range(1, len(group.keys)):
        end = group.keys[k + 1].start if k + 1 < len(group.keys) else scenario.duration
        spans.append((group.keys[k].time, end))
    return spans


def delayed_path(path: DesiredPath, start: float, delay: float, until: float, hold: Array) -> DesiredPath:
    """The path held at ``hold`` over [start, start + delay], its waypoints in [start, until) squeezed into
    [start + delay, until), unchanged before ``start`` and from ``until`` on.

    A smooth path must be at rest at ``start`` (at a waypoint, or before the first): it then stays there for
    ``delay`` and flies its next segments faster. A step path's target is held at ``hold`` (where the group
    is predicted to be), then steps on as before, ``delay`` later at first and back on time at ``until``.

    Args:
        path: the original path.
        start, delay, until: s, with start + delay < until.
        hold: (2,) where the target stays meanwhile, m.
    """
    if not start + delay < until:
        raise ValueError(f"a wait of {delay:g} s from {at_time(start)} does not fit before {at_time(until)}")
    squeeze = (until - start - delay) / (until - start)
    hold = np.asarray(hold, dtype=np.float64)
    new_t: list[float] = []
    new_p: list[Array] = []
    for t, q in zip(path.times.tolist(), path.points, strict=True):
        if t < start:
            new_t.append(t)
            new_p.append(q)
    new_t.append(start)
    new_p.append(hold)
    if path.interpolation != "step":
        new_t.append(start + delay)
        new_p.append(hold)
    for t, q in zip(path.times.tolist(), path.points, strict=True):
        if start <= t < until and not (t == start and path.interpolation != "step"):
            new_t.append(start + delay + (t - start) * squeeze)
            new_p.append(q)
        elif t >= until:
            new_t.append(t)
            new_p.append(q)
    return DesiredPath(
        interpolation=path.interpolation,
        times=np.array(new_t, dtype=np.float64),
        points=np.array(new_p, dtype=np.float64).reshape(-1, 2),
    )


def same_positions(old: DesiredPath, new: DesiredPath, spans: list[tuple[float, float]], ts: float) -> bool:
    """Whether the two paths are at the same place (to 1e-9 m) at every control period of the spans (``protected``)."""
    for lo, hi in spans:
        for t in np.arange(lo, hi + 0.5 * ts, ts):
            if np.abs(old.evaluate(float(t))[0] - new.evaluate(float(t))[0]).max() > 1e-9:
                return False
    return True


def peak_speed(path: DesiredPath, lo: float, hi: float, ts: float) -> float:
    """The path's highest speed over [lo, hi), sampled every ``ts`` s, m/s."""
    return max((float(np.hypot(*path.evaluate(float(t))[1])) for t in np.arange(lo, hi, ts)), default=0.0)


def _busy(m: crossings.Meeting) -> tuple[float, float]:
    return m.contact.t_sense - LEAD, m.contact.t_last_sense + TAIL


def _wait_for(scenario, prediction, g: int, until_free: float, first: crossings.Meeting, second) -> Wait | str:
    """A wait of group g so that its meeting ``second`` starts after ``until_free``; or why none can be made."""
    group = scenario.groups[g]
    path = group.path
    ts = scenario.params.control_period
    busy_start = _busy(second)[0]
    need = math.ceil((until_free - busy_start) / STEP) * STEP
    names = [x.name for x in scenario.groups]
    reason = (
        f"its meeting with {names[second.groups[0] if second.groups[1] == g else second.groups[1]]} would overlap "
        f"{names[first.groups[0]]} and {names[first.groups[1]]}'s crossing"
    )
    spans = protected(scenario, g)
    # Wait from the last moment before the meeting at which no picture is promised, the path is at rest
    # (smooth: at a waypoint, or before the first) and the group does not yet sense the others.
    free_from = max([hi for lo, hi in spans if hi <= busy_start] + [0.0])
    if path.interpolation == "step":
        start = free_from
    else:
        rests = [float(t) for t in path.times if free_from <= t <= busy_start]
        if free_from <= float(path.times[0]):
            rests.append(free_from)
        if not rests:
            return (
                f"{group.name} cannot wait for the others: its path is moving through every moment before it meets them"
            )
        start = max(rests)
    later = [lo for lo, hi in spans if lo > start]
    until = min(later) if later else scenario.duration
    if until - start - need <= 0:
        return (
            f"{group.name} cannot wait {need:g} s for the others from {at_time(start)}: its next picture is due "
            f"{until - start:.1f} s later"
        )
    if path.interpolation == "step":
        hold = prediction.reference[g, min(int(round(start / ts)), prediction.reference.shape[1] - 1)]
    else:
        hold = path.evaluate(start)[0]
    new = delayed_path(path, start, need, until, hold)
    if not same_positions(path, new, spans, ts):
        return f"{group.name} cannot wait for the others without moving a picture it promises"
    limit = scenario.robot.max_speed
    if limit is not None and path.interpolation != "step":
        peak = peak_speed(new, start, until, ts)
        if peak > limit:
            return (
                f"{group.name} would have to travel at {peak:.2f} m/s after waiting {need:g} s, over its robots' "
                f"max_speed of {limit:g} m/s"
            )
    return Wait(group.name, float(start), float(need), float(until), reason, path.interpolation == "step", new)


def sequence(scenario: Scenario, needs_lanes) -> tuple[Scenario, list[Wait], list[str]]:
    """Waits that make every group's crossings one pair at a time.

    Args:
        scenario: the program.
        needs_lanes: which meetings are crossings (``core.studies.passthrough.needs_lanes``).

    Returns:
        (the program with the waits, the waits, problems: waits that could not be made).
    """
    program = scenario
    waits: list[Wait] = []
    problems: list[str] = []
    for _ in range(MAX_WAITS):
        prediction = crossings.predict(program)
        found = [m for m in crossings.meetings(program, prediction) if needs_lanes(m)]
        clash = None
        for i, first in enumerate(found):
            for second in found[i + 1 :]:
                shared = set(first.groups) & set(second.groups)
                if len(shared) == 1 and _busy(second)[0] < _busy(first)[1]:
                    clash = (first, second, (set(second.groups) - shared).pop())
                    break
            if clash:
                break
        if clash is None:
            break
        first, second, g = clash
        wait = _wait_for(program, prediction, g, _busy(first)[1], first, second)
        if isinstance(wait, str):
            problems.append(wait)
            break
        groups = list(program.groups)
        groups[g] = dataclasses.replace(program.groups[g], path=wait.path)
        program = dataclasses.replace(program, groups=tuple(groups))
        waits.append(wait)
    return program, waits, problems
