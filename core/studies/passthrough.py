"""The pass-through planner: two groups whose pictures would meet cross in interleaved lanes instead.

Marching-band drill writers call this move a pass-through: two blocks slide through each other in lanes.
Here (``core.geometry.lanes``) each group of an interacting pair gets a lane block for the crossing, lanes
parallel to the pair's relative velocity, one block's lanes half a lane across from the other's: seen from
one group, every robot of the other moves along a line half a lane (>= ``lane_clearance`` R_safe) from
every robot of the first, so no pair comes inside R_safe and no relative velocity points into a velocity
cone; neither collision term acts, and the run is the prediction of ``core.geometry.crossings``.
``bench/lanes.py`` measured it: with the predicted cross-group distance above R_safe the mix-up stayed 0
in every run, at or below it (6) broke (lane spacing 0.70 m broke, 0.75 m held, R_safe = 0.36 m).

What the planner writes into the program, for each pair it plans (earliest meeting first):

- a key into the lanes (``transit``: a shape passed through, not a picture due at its time), reached
  ``margin`` before the two groups' circles come within R_sense of each other, after a morph from the
  picture the group stands in then (the morph starts no earlier than that picture's time);
- a morph back out of the lanes into the group's next picture once the pair is clear (no robot of one
  approaches a robot of the other within R_sense any more), ending at that picture's own time: the next
  key's morph starts later when it would have started before (its time and shape are kept); without a next
  picture, a key back into the picture the group stood in (``transit`` when it is not predicted to stand).

Every original key keeps its time and its shape spec verbatim (the same ``ShapeKey.spec``), group names,
graphs and paths are unchanged. Robots go to lane slots by the storyboard's assignment (CAPT: the least
sum of squared distances from the picture they stand in), which keeps A4 along the morph for shapes spaced
more than sqrt(2) R_safe (the lanes are: ``lane_clearance`` and ``along_spacing``); it is checked exactly.
The group's graph stays the one made for its first shape: in lanes its edges stretch across lanes, which
the formation term does not mind (it measures L (z - sigma), not edge lengths).

When the time between the group's keys cannot hold the morphs (each takes at least ``min_morph``, and a
robot moves at most ``morph_speed``), the planner says which morph and by how many seconds it is short.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from core.geometry import crossings, lane_choice, storyboard
from core.model.params import Rule, check_settings, setting
from core.model.scenario import Group, Scenario, ShapeKey
from core.studies import sequencing

Array = npt.NDArray[np.float64]

MAX_ROUNDS = 50
"""Meetings planned in one call (each is re-predicted after the one before)."""
RETURN_TOLERANCE = 0.25
"""x R_safe: a key back into the group's picture is a picture (judged on time) when the predicted lag of the
group behind its path is below this at its time (issue 22's default tolerance), else a transit key."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Options:
    """How pass-throughs are planned (ranges checked; ``bench/lanes.py`` measures the boundaries).

    Attributes:
        lane_clearance: half the lane spacing, in R_safe: how far a robot passes from the other group's
            robots. Above 1 (measured: 0.97 R_safe broke, 1.04 held); 1.25 leaves 0.25 R_safe for the
            relative velocity turning during the crossing.
        min_clearance: the predicted clearance a plan must keep, in R_safe (else wider lanes are tried).
        along_spacing: m between robots of a lane (None: 1.7 R_safe, above sqrt(2) R_safe so the morphs keep
            A4 by the assignment's bound; the crossing does not depend on it).
        morph_speed: m/s: the fastest a robot's slot moves in a morph (1.875 x displacement / duration).
        min_morph: s: the shortest morph.
        margin: s: between the end of the morph into the lanes and the pair coming within R_sense, and
            between the pair being clear and the morph back.
    """

    lane_clearance: float = setting(1.25, "x R_safe: half the lane spacing", Rule(gt=1.0, le=10.0))
    min_clearance: float = setting(1.1, "x R_safe: the predicted clearance a plan keeps", Rule(gt=1.0, le=10.0))
    along_spacing: float | None = setting(
        None, "m between robots of a lane (None: 1.7 R_safe)", Rule(gt=0, nullable=True)
    )
    morph_speed: float = setting(0.5, "m/s: the fastest slot speed of a morph")
    min_morph: float = setting(4.0, "s: the shortest morph")
    margin: float = setting(1.0, "s: before the pair senses each other, after it is clear", Rule(ge=0))

    def __post_init__(self) -> None:
        check_settings(self, "pass-through")


@dataclasses.dataclass(frozen=True)
class Crossing:
    """One planned pass-through.

    Attributes:
        groups: (a, b) the pair's group names.
        direction: (2,) the lanes' direction (unit).
        lane_spacing: m.
        along_spacing: m.
        lanes: (lanes of a, lanes of b).
        clearance: the predicted closest distance between the two groups while in lanes, m.
        lanes_at: s: when both stand in their lanes (the later of the two lane keys).
        clear_at: s: when the pair is clear (the morphs back start after it).
    """

    groups: tuple[str, str]
    direction: Array
    lane_spacing: float
    along_spacing: float
    lanes: tuple[int, int]
    clearance: float
    lanes_at: float
    clear_at: float

    def sentence(self) -> str:
        angle = math.degrees(math.atan2(self.direction[1], self.direction[0]))
        return (
            f"{self.groups[0]} and {self.groups[1]} pass through each other in lanes at {angle:.1f} degrees "
            f"({self.lanes[0]} and {self.lanes[1]} lanes, {self.lane_spacing:.3g} m apart, robots "
            f"{self.along_spacing:.3g} m apart along them), in lanes from t = {self.lanes_at:.1f} s, clear at "
            f"t = {self.clear_at:.1f} s; predicted closest {self.clearance:.3g} m"
        )


@dataclasses.dataclass(frozen=True)
class Inserted:
    """A key the planner inserted: group name, its index in the new program's shapes, its time and morph, s."""

    group: str
    key: int
    time: float
    morph: float
    kind: str  # "lanes" or "return"
    transit: bool


@dataclasses.dataclass(frozen=True)
class Shortfall:
    """A morph that does not fit between a group's keys: needed and available seconds.

    Attributes:
        group: the group's name.
        what: the morph, in words.
        needed: s: how long the morph takes.
        available: s: from ``start`` to ``end`` (negative when ``end`` comes before ``start``).
        start: s: the earliest the morph can start (the picture it leaves is due then).
        end: s: the latest it can end.
        end_why: why it must end by ``end``, in words.
        start_why: why it cannot start before ``start``, in words.
        hint: what would make room, in words (the paper's names: the designer adds its fields' labels).
        sensing: True when ``end`` is set by the pair coming within R_sense (the groups start or meet too close).
    """

    group: str
    what: str
    needed: float
    available: float
    start: float = math.nan
    end: float = math.nan
    end_why: str = ""
    start_why: str = ""
    hint: str = ""
    sensing: bool = False

    @property
    def short_by(self) -> float:
        return self.needed - self.available

    def sentence(self) -> str:
        """Its numbers add up as written: short by = needed - available; with no time at all, the sentence says
        when the morph could start and by when it must end, and the sum."""
        if math.isnan(self.start):
            has = f"has {max(self.available, 0.0):.1f} s"
        elif self.available > 0.0:
            has = f"has {self.available:.1f} s (t = {self.start:.1f}-{self.end:.1f} s; {self.end_why})"
        else:
            has = (
                f"has none: it can start at t = {self.start:.1f} s ({self.start_why}) and must end by "
                f"t = {self.end:.1f} s ({self.end_why})"
            )
        short = f"short by {self.short_by:.1f} s"
        if self.available < 0.0:
            has += f", {-self.available:.1f} s before it can start"
            short += f" ({self.needed:.1f} s + {-self.available:.1f} s)"
        hint = f". To make room: {self.hint}" if self.hint else ""
        return f"{self.group}: {self.what} needs {self.needed:.1f} s but {has}: {short}{hint}"


@dataclasses.dataclass(frozen=True)
class Plan:
    """What the planner did.

    Attributes:
        scenario: the planned program (the input itself when nothing was planned).
        crossings: the pass-throughs planned.
        inserted: the keys inserted, with their places in the new program.
        retimed: (group, key index in the new program, old morph, new morph) of original keys whose morph
            now starts later (their times and shapes are unchanged).
        shortfalls: morphs that did not fit: those pairs were not planned.
        problems: other reasons a meeting was not planned, one sentence each.
        remaining: the meetings still predicted to interact in the planned program.
        waits: what sequencing did (``core.studies.sequencing``), one sentence each.
    """

    scenario: Scenario
    crossings: tuple[Crossing, ...] = ()
    inserted: tuple[Inserted, ...] = ()
    retimed: tuple[tuple[str, int, float, float], ...] = ()
    shortfalls: tuple[Shortfall, ...] = ()
    problems: tuple[str, ...] = ()
    remaining: tuple[crossings.Meeting, ...] = ()
    waits: tuple[str, ...] = ()

    @property
    def changed(self) -> bool:
        return bool(self.inserted or self.waits)

    def report(self) -> str:
        """The plan in a few lines, for the terminal and the designer."""
        lines = [*self.waits, *(c.sentence() for c in self.crossings)]
        lines += [
            f"{k.group}: {'lanes' if k.kind == 'lanes' else 'back to its picture'} key {k.key} at t = {k.time:.1f} s "
            f"(morph {k.morph:.1f} s{', transit' if k.transit else ''})"
            for k in self.inserted
        ]
        lines += [
            f"{g}: key {k}'s morph now {new:.1f} s (was {old:.1f} s), its time unchanged"
            for g, k, old, new in self.retimed
        ]
        lines += [s.sentence() for s in self.shortfalls]
        lines += list(self.problems)
        names = [g.name for g in self.scenario.groups]
        lines += [
            f"{names[m.groups[0]]} and {names[m.groups[1]]} still interact from t = {m.contact.t_interact:.1f} s "
            f"(closest {m.contact.closest:.3g} m at t = {m.contact.t_closest:.1f} s)"
            for m in self.remaining
        ]
        return "\n".join(lines) if lines else "no crossings to plan: no two groups' robots are predicted to meet"


def options_for(scenario: Scenario, options: Options | None) -> Options:
    return options if options is not None else Options()


FASTER_MORPHS = (1.5, 2.0)
"""x ``Options.morph_speed``: what ``massgame repair``'s pass-through lever tries when a morph of the default
plan is too short (a long picture, such as a wedge of 40, needs more than the time before the groups meet
at 0.5 m/s); the robots' ``max_speed`` still caps every morph (at half of it), and the run verifies."""


def complete(plan: Plan) -> bool:
    """Every crossing that needed lanes got them: nothing short, nothing refused, nothing still meeting."""
    return not plan.shortfalls and not plan.problems and not any(needs_lanes(m) for m in plan.remaining)


def plan_faster(scenario: Scenario, factor: float) -> Plan:
    """``plan`` with morphs ``factor`` x the default ``morph_speed`` (1: the default plan)."""
    if factor == 1.0:
        return plan(scenario)
    return plan(scenario, options=Options(morph_speed=Options().morph_speed * factor))


def _along(opts: Options, safe_radius: float) -> float:
    return opts.along_spacing if opts.along_spacing is not None else 1.7 * safe_radius


def _morph_time(start: Array, end: Array, opts: Options, scenario: Scenario) -> float:
    """s: the morph from one shape to the next (slots by the storyboard's assignment) at ``morph_speed``."""
    slots = storyboard.assign(start, end, where="pass-through")
    displacement = float(np.hypot(*(end[slots] - start).T).max()) if len(start) else 0.0
    speed = opts.morph_speed
    if scenario.robot.max_speed is not None:
        speed = min(speed, 0.5 * scenario.robot.max_speed)
    return math.ceil(10.0 * max(opts.min_morph, 1.875 * displacement / speed) - 1e-9) / 10.0


def _with_keys(group: Group) -> Group:
    """The group with a storyboard: a format-1 group gets one key, its formation (what migrating it does)."""
    if group.keys:
        return group
    points = [[float(x), float(y)] for x, y in group.formation]
    return dataclasses.replace(
        group, keys=(ShapeKey(time=0.0, morph=0.0, offsets=group.formation, spec={"points": points}),)
    )


def _composed(group: Group) -> list[Array]:
    return storyboard.composed_offsets(group) if len(group.keys) > 1 else [np.asarray(group.formation)]


def _radius(points: Array, centre: Array) -> float:
    return float(np.hypot(*(points - centre).T).max()) if len(points) else 0.0


def _points_key(points: Array, time: float, morph: float, *, transit: bool, spec: dict | None = None) -> ShapeKey:
    rounded = np.round(points, 6) + 0.0  # + 0.0: no -0.0 in files
    spec = spec if spec is not None else {"points": [[float(x), float(y)] for x, y in rounded]}
    return ShapeKey(time=float(time), morph=float(morph), offsets=rounded, spec=spec, transit=transit)


@dataclasses.dataclass
class _Outcome:
    scenario: Scenario | None = None
    crossing: Crossing | None = None
    inserted: list[Inserted] = dataclasses.field(default_factory=list)
    retimed: list[tuple[str, int, float, float]] = dataclasses.field(default_factory=list)
    shortfalls: list[Shortfall] = dataclasses.field(default_factory=list)
    problem: str | None = None


def _plan_meeting(scenario: Scenario, prediction, meeting, opts: Options, *, delay: float = 0.0) -> _Outcome:
    """Lanes for one meeting: the keys into them and out of them, or why not (``_Outcome``)."""
    a, b = meeting.groups
    p = scenario.params
    ts = p.control_period
    pair = (a, b)
    groups = [_with_keys(scenario.groups[g]) for g in pair]
    names = [g.name for g in groups]
    t_meet = meeting.contact.t_sense
    j = [crossings.key_at(scenario, g, t_meet) for g in pair]
    pictures = [_composed(groups[i])[j[i]] for i in range(2)]
    chosen = lane_choice.choose(
        scenario, prediction, meeting, pictures, lane_clearance=opts.lane_clearance,
        min_clearance=opts.min_clearance, along_spacing=_along(opts, p.safe_radius),
    )  # fmt: skip
    if isinstance(chosen, str):
        return _Outcome(problem=chosen)
    blocks = chosen.shapes
    # The morph's slots move on straight lines, so every robot stays within the farther of its two places
    # from the picture's centre: these circles bound the group during the morph into the lanes.
    centre = [pictures[i].mean(axis=0) for i in range(2)]
    envelope = [max(_radius(pictures[i], centre[i]), _radius(blocks[i], centre[i])) for i in range(2)]
    gap = np.linalg.norm(prediction.reference[a] + centre[0] - prediction.reference[b] - centre[1], axis=1)
    gap = gap - envelope[0] - envelope[1]
    k_close = int(np.searchsorted(prediction.t, meeting.contact.t_closest - 1e-9))
    k_in = k_close
    while k_in > 0 and gap[k_in - 1] < p.sense_radius:
        k_in -= 1
    # Tenths of a second, rounded towards more room: files read as a person would write them.
    t_lanes = math.floor(10.0 * (float(prediction.t[k_in]) - opts.margin) + 1e-9) / 10.0
    # Clear: no robot of one approaches a robot of the other within R_sense (lanes held).
    lanes_gap = (
        np.linalg.norm(
            prediction.reference[a] + blocks[0].mean(axis=0) - prediction.reference[b] - blocks[1].mean(axis=0), axis=1
        )
        - _radius(blocks[0], blocks[0].mean(axis=0))
        - _radius(blocks[1], blocks[1].mean(axis=0))
    )
    after = np.arange(k_close, len(prediction.t))
    after = after[lanes_gap[after] < p.sense_radius]
    last = lane_choice.last_approach(prediction, scenario, a, b, blocks[0], blocks[1], after)
    t_clear = (last if np.isfinite(last) else meeting.contact.t_closest) + ts
    t_back = math.ceil(10.0 * (t_clear + opts.margin + delay) - 1e-9) / 10.0
    out = _Outcome()
    new_groups = list(scenario.groups)
    lanes_times = []
    for i, g in enumerate(pair):
        group = groups[i]
        keys = list(group.keys)
        here = keys[j[i]]
        slots = storyboard.assign(pictures[i], blocks[i], where=f"group {names[i]!r} lanes")
        placed = blocks[i][slots]  # robot order: P of the lanes key
        d_in = _morph_time(pictures[i], blocks[i], opts, scenario)
        available = t_lanes - here.time
        if available < d_in:
            t_sense = float(prediction.t[k_in])
            more = d_in - available
            out.shortfalls.append(Shortfall(
                names[i], f"the morph from its picture {j[i]} into lanes", d_in, available, start=here.time,
                end=t_lanes, sensing=True, start_why=f"its picture {j[i]} is due then",
                end_why=f"{opts.margin:g} s before {names[0]} and {names[1]} come within R_sense = "
                f"{p.sense_radius:g} m of each other, at t = {t_sense:.1f} s",
                hint=f"{names[0]} and {names[1]} sense each other from R_sense = {p.sense_radius:g} m: "
                + (f"they start closer than that, so start them farther apart than {p.sense_radius:g} m"
                   if t_sense <= here.time + ts else "make them meet later")
                + f", or give the crossing {more:.1f} s more before they come that close",
            ))  # fmt: skip
            continue
        # The lanes are reached as late as the meeting allows: the picture before them stands as long as it can.
        lanes_key = _points_key(blocks[i], t_lanes, d_in, transit=True)
        lanes_times.append(t_lanes)
        new_keys = [*keys[: j[i] + 1], lanes_key]
        out.inserted.append(Inserted(names[i], j[i] + 1, t_lanes, d_in, "lanes", True))
        if j[i] + 1 < len(keys):
            nxt = keys[j[i] + 1]
            d_back = _morph_time(placed, nxt.offsets, opts, scenario)
            room = nxt.time - t_back
            morph = min(max(d_back, nxt.morph), room)
            if morph < d_back:
                out.shortfalls.append(Shortfall(
                    names[i], f"the morph from the lanes back into its picture {j[i] + 1}", d_back, room,
                    start=t_back, end=nxt.time, end_why=f"its picture {j[i] + 1} is due then",
                    start_why=f"{opts.margin:g} s after it is clear of {names[1 - i]}",
                    hint=f"it starts {opts.margin:g} s after the pair is clear (t = {t_clear:.1f} s), so "
                    f"make picture {j[i] + 1} due {d_back - room:.1f} s later",
                ))  # fmt: skip
                continue
            if morph != nxt.morph:
                out.retimed.append((names[i], j[i] + 2, float(nxt.morph), float(morph)))
                nxt = dataclasses.replace(nxt, morph=float(morph))
            new_keys += [nxt, *keys[j[i] + 2 :]]
        else:
            d_back = _morph_time(placed, here.offsets, opts, scenario)
            t_return = t_back + d_back
            if t_return > scenario.duration:
                out.shortfalls.append(Shortfall(
                    names[i], f"the morph from the lanes back into its picture {j[i]}", d_back,
                    scenario.duration - t_back, start=t_back, end=scenario.duration, end_why="the run ends then",
                    start_why=f"{opts.margin:g} s after it is clear of {names[1 - i]}",
                    hint=f"it starts once the pair is clear ({opts.margin:g} s after t = {t_clear:.1f} s): make the "
                    f"run {d_back - (scenario.duration - t_back):.1f} s longer",
                ))  # fmt: skip
                continue
            # A picture again, unless the path's lag keeps the group from standing there at its time.
            k_ret = min(int(round(t_return / ts)), prediction.reference.shape[1] - 1)
            lag = float(np.hypot(*(prediction.reference[g, k_ret] - group.path.evaluate(t_return)[0])))
            late = lag > RETURN_TOLERANCE * p.safe_radius
            back = ShapeKey(time=float(t_return), morph=float(d_back), offsets=here.offsets, spec=dict(here.spec),
                            transit=late)  # fmt: skip
            new_keys.append(back)
            out.inserted.append(Inserted(names[i], j[i] + 2, t_return, d_back, "return", late))
        new_groups[g] = dataclasses.replace(group, keys=tuple(new_keys))
    if out.shortfalls:
        return _Outcome(shortfalls=out.shortfalls)
    out.scenario = dataclasses.replace(scenario, groups=tuple(new_groups))
    out.crossing = Crossing(
        (names[0], names[1]), chosen.direction, chosen.spacing,
        _along(opts, p.safe_radius),
        chosen.counts, chosen.contact.closest, max(lanes_times), t_clear,
    )  # fmt: skip
    return out


def _a4_problems(before: Scenario, after: Scenario) -> list[str]:
    """A4 along the morphs the plan made (the inserted keys' and the retimed ones'), exactly."""
    from core.model.scenario import Swarm

    swarm = Swarm.from_scenario(after)
    formation = storyboard.Formation(after, swarm)
    old = {
        (before.groups[m.group].name, m.t_start, m.t_end)
        for m in storyboard.Formation(before, Swarm.from_scenario(before)).morphs
    }
    found = []
    for m in formation.morphs:
        name = after.groups[m.group].name
        if (name, m.t_start, m.t_end) in old:
            continue
        close = storyboard.close_approaches(m, after.params.safe_radius)
        if len(close.pairs):
            k = int(np.argmin(close.distance))
            found.append(
                f"{name}: the morph into key {m.key} (t = {m.t_start:.1f}-{m.t_end:.1f} s) brings robots "
                f"{close.pairs[k, 0]} and {close.pairs[k, 1]} to {close.distance[k]:.3g} m at "
                f"t = {close.time[k]:.1f} s, inside R_safe = {after.params.safe_radius:g} m (A4)"
            )
    return found


def _interacting_during_morphs(scenario: Scenario, prediction, group_names: set[str]) -> list[str]:
    """Morphs of these groups under way while the group interacts with another (A3 with sigma(t))."""
    found = []
    for m in crossings.meetings(scenario, prediction):
        c = m.contact
        if not c.interacts:
            continue
        for g in m.groups:
            group = scenario.groups[g]
            if group.name not in group_names:
                continue
            for k, key in enumerate(group.keys[1:], start=1):
                if key.start < c.t_last_interact and key.time > c.t_interact and key.morph > 0:
                    found.append(
                        f"{group.name}: its morph into key {k} ({key.start:.1f}-{key.time:.1f} s) meets another group"
                    )
    return found


def needs_lanes(meeting: crossings.Meeting) -> bool:
    """Whether a meeting is a crossing the pass-through is for: some robot of one group is predicted inside
    R_safe of a robot of the other (the crossing forecast's rule, ``core.geometry.crossings``)."""
    return bool(np.isfinite(meeting.contact.t_inside))


def plan(scenario: Scenario, *, pair: tuple[str, str] | None = None, options: Options | None = None) -> Plan:
    """Pass-throughs for the crossings of a program, the earliest first, each re-predicted after the one before.

    Args:
        scenario: the program (crossing controller; its paths and keys are kept).
        pair: only this pair of group names (default: every pair whose robots are predicted to meet).
        options: how (``Options``).

    Returns:
        The plan (``Plan``): the program with the lanes, and what was done or could not be.
    """
    opts = options_for(scenario, options)
    program = scenario
    waits: list[sequencing.Wait] = []
    if pair is None:  # lanes serve one pair at a time: a third group through the same place waits
        program, waits, problems_waits = sequencing.sequence(program, needs_lanes)
    else:
        problems_waits = []
    done: list[Crossing] = []
    inserted: list[Inserted] = []
    retimed: list[tuple[str, int, float, float]] = []
    shortfalls: list[Shortfall] = []
    problems: list[str] = list(problems_waits)
    skipped: list[tuple[tuple[int, int], float]] = []
    names = [g.name for g in scenario.groups]

    def wanted(m: crossings.Meeting) -> bool:
        if not needs_lanes(m):
            return False
        if pair is not None and {names[m.groups[0]], names[m.groups[1]]} != set(pair):
            return False
        return not any(m.groups == g and abs(m.contact.t_closest - t) < 5.0 for g, t in skipped)

    for _ in range(MAX_ROUNDS):
        prediction = crossings.predict(program)
        todo = [m for m in crossings.meetings(program, prediction) if wanted(m)]
        if not todo:
            break
        meeting = todo[0]
        outcome = None
        for delay in (0.0, 2.0, 5.0, 10.0):  # the morph back waits when it would meet the other group
            outcome = _plan_meeting(program, prediction, meeting, opts, delay=delay)
            if outcome.scenario is None:
                break
            changed = {k.group for k in outcome.inserted}
            after = crossings.predict(outcome.scenario)
            clash = _interacting_during_morphs(outcome.scenario, after, changed)
            still = [m for m in crossings.meetings(outcome.scenario, after)
                     if m.groups == meeting.groups and m.contact.interacts
                     and m.contact.t_interact < meeting.contact.t_closest + 60.0]  # fmt: skip
            if not clash and not still:
                break
            outcome.problem = "; ".join(clash) or (
                f"{names[meeting.groups[0]]} and {names[meeting.groups[1]]} still interact in their lanes "
                f"(closest {still[0].contact.closest:.3g} m at t = {still[0].contact.t_closest:.1f} s)"
            )
            outcome.scenario = None
        assert outcome is not None
        if outcome.scenario is not None:
            problems_a4 = _a4_problems(program, outcome.scenario)
            if problems_a4:
                outcome = _Outcome(problem="; ".join(problems_a4))
        if outcome.scenario is None:
            skipped.append((meeting.groups, meeting.contact.t_closest))
            shortfalls += outcome.shortfalls
            if outcome.problem:
                problems.append(outcome.problem)
            continue
        program = outcome.scenario
        assert outcome.crossing is not None
        done.append(outcome.crossing)
        inserted += outcome.inserted
        retimed += outcome.retimed
    prediction = crossings.predict(program)
    remaining = tuple(m for m in crossings.meetings(program, prediction) if m.contact.interacts)
    return Plan(
        program, tuple(done), tuple(inserted), tuple(retimed), tuple(shortfalls), tuple(problems), remaining,
        tuple(w.sentence() for w in waits),
    )  # fmt: skip
