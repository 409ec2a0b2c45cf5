"""The candidates of a repair: which groups and moves the failure involves, every single-lever change on
its grid (cheapest first), and pairs of them."""

from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Sequence

import numpy as np

from core.geometry.desired import DesiredTrajectory
from core.model.params import Params
from core.model.scenario import Group, Scenario, Swarm, initial_state
from core.results.words import at_time
from core.studies import sequencing
from core.studies.repair.changes import (
    LEVERS,
    Array,
    Candidate,
    Change,
    RepairError,
    caught_up_path,
    group_moves,
    move_ends,
    moves,
)
from core.studies.repair.verify import REPAIRED_CHECKS, Verdict

RATE_GRID: tuple[float, ...] = (0.1, 0.05, 0.02, 0.01)
"""Control periods Ts tried by the rate lever, s (those shorter than the program's)."""
STAGGER_GRID: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)
"""Delays s tried by the stagger lever, s."""
STAGED_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.75)
"""Where a staging point lies on a group's move, as a fraction of the way."""
STAGED_HOLDS: tuple[float, ...] = (10.0, 20.0, 30.0, 60.0)
"""How long a group waits at its staging point before it goes on, s."""
PARAM_ALIASES = {"R_safe": "safe_radius", "R_sense": "sense_radius"}
PARAM_NAMES: tuple[str, ...] = ("safe_radius", "sense_radius", "c1z", "c1v", "c2z", "c2v", "c3z", "c3v", "epsilon")


def involved_groups(scenario: Scenario, verdict: Verdict) -> tuple[list[str], float]:
    """The groups in the failing interactions, in the order they first appear, and the time of the
    first failure, s (the barrier stop, else the first flag of ``REPAIRED_CHECKS``, else the end)."""
    failed = [m for m in verdict.modes if not m.get("ok", False) and "flags" in m]
    if not failed:
        return [], scenario.duration
    mode = failed[0]
    flags = [f for f in mode["flags"] if f["check"] in REPAIRED_CHECKS]
    if mode["stop_t"] is not None:
        t_fail = float(mode["stop_t"])
    else:
        firsts = [f["t_start"] for f in flags if f["check"] != "(8)" and f["t_start"] > 0]
        t_fail = min(firsts) if firsts else scenario.duration
    order = sorted(flags, key=lambda f: (f["check"] == "(8)", f["check"] != "barrier", f["t_start"]))
    names: list[str] = []
    for f in order:
        for robot in f["robots"]:
            name = robot.rsplit("/", 1)[0]
            if name not in names:
                names.append(name)
    return names, t_fail


def _move_at(group: Group, t_fail: float) -> float | None:
    """The move in progress at the failure: the latest one that starts at or before it."""
    starts = [t for t in group_moves(group) if t <= t_fail]
    return max(starts) if starts else None


def _clear(scenario: Scenario, group: Group, staging: Array, t0: float, t1: float) -> bool:
    """Whether the group's formation at the staging point keeps more than 2 R_safe from every other
    group's desired positions and moves over [t0, t1] (their straight steps between desired points)."""
    swarm = Swarm.from_scenario(scenario)
    desired = DesiredTrajectory(scenario, swarm)
    times = sorted({t0, t1, *[float(t) for g in scenario.groups for t in g.path.times if t0 <= t <= t1]})
    before = initial_state(scenario)[0] if t0 <= 0 else desired(t0 - 1e-9)[0]  # where the move at t0 starts
    samples = [before] + [desired(t)[0] for t in times]
    mine = staging + group.formation
    others = swarm.group_names.index(group.name) != swarm.group_of
    limit = 2.0 * scenario.params.safe_radius
    for a, b in itertools.pairwise(samples):
        a, b = a[others], b[others]
        seg = b - a
        length_sq = np.maximum((seg**2).sum(axis=1), 1e-18)
        # distance of every staged robot to every other robot's straight step from a to b
        rel = mine[:, None, :] - a[None, :, :]
        s = np.clip((rel * seg[None, :, :]).sum(axis=2) / length_sq[None, :], 0.0, 1.0)
        closest = a[None, :, :] + s[..., None] * seg[None, :, :]
        if np.hypot(*(mine[:, None, :] - closest).transpose(2, 0, 1)).min() <= limit:
            return False
    return True


def is_storyboard(scenario: Scenario) -> bool:
    """Whether the program has pictures (format 2 keys after key 0): then no lever may move a key."""
    return any(len(g.keys) > 1 for g in scenario.groups)


def caught_up(scenario: Scenario, change: Change) -> Change | str:
    """A stagger or staging hold on a storyboard as a wait that is caught up before the group's next picture
    (``Change.until``), or why it cannot be: every key keeps its time and shape, and the path its position
    at every key time and through its hold (``core.studies.sequencing``'s promise).

    Returns:
        The change with ``until`` set, or the reason (without the delay, which the caller lists).
    """
    names = [g.name for g in scenario.groups]
    g = names.index(change.group)
    group = scenario.groups[g]
    path, at = group.path, float(change.at)  # type: ignore[arg-type]
    if path.interpolation != "step" and float(np.hypot(*path.evaluate(at)[1])) > 1e-9:
        return f"its path is moving at {at_time(at)}, so it cannot hold there"
    spans = sequencing.protected(scenario, g)
    later = [lo for lo, _hi in spans if lo > at]
    until = min(later) if later else scenario.duration
    what = "its next picture is due" if later else "the program ends"
    if at + change.amount >= until:
        return f"{what} at {at_time(until)}, and a wait that long cannot be made up before then"
    out = dataclasses.replace(change, until=float(until))
    new = caught_up_path(group, out)
    ts = scenario.params.control_period
    if not sequencing.same_positions(path, new, spans, ts):
        return "the wait would move the path at a picture's time or through its hold"
    limit = scenario.robot.max_speed
    if limit is not None and path.interpolation != "step" and sequencing.peak_speed(new, at, until, ts) > limit:
        return f"catching up before {at_time(until)} needs more than the robots' max_speed of {limit:g} m/s"
    return out


def _on_storyboard(scenario: Scenario, changes: Sequence[Change], refused: dict[tuple, list[float]] | None):
    """The candidate of these changes, each caught up on a storyboard; None (the reason kept) when one cannot be."""
    if not is_storyboard(scenario):
        return Candidate(tuple(changes))
    out = []
    for c in changes:
        made = caught_up(scenario, c)
        if isinstance(made, str):
            if refused is not None:
                refused.setdefault((c.lever, c.group, c.at, made), []).append(c.amount)
            return None
        out.append(made)
    return Candidate(tuple(out))


def refusal_lines(refused: dict[tuple, list[float]]) -> list[str]:
    """The candidates not proposed on a storyboard, one line per lever, group, move and reason."""
    lines = []
    for (lever, group, at, why), amounts in refused.items():
        values = ", ".join(f"{a:g}" for a in sorted(set(amounts)))
        lines.append(f"{lever} {group}: a wait of {values} s at {at_time(at)} not tried: {why} "
                     "(a fix never moves a picture's time)")
    return lines


def parse_param(text: str, params: Params) -> tuple[str, list[float]]:
    """``NAME=LO:HI`` (4 values, ends included) or ``NAME=LO:HI:COUNT``; NAME a parameter of the
    scenario (``R_safe`` and ``R_sense`` stand for safe_radius and sense_radius)."""
    name, sep, spec = text.partition("=")
    name = PARAM_ALIASES.get(name.strip(), name.strip())
    if not sep:
        raise RepairError(f"--param {text!r}: expected NAME=LO:HI or NAME=LO:HI:COUNT")
    if name == "control_period":
        raise RepairError(f"--param {text!r}: the control period is the rate lever (Ts on {RATE_GRID})")
    if name not in PARAM_NAMES:
        raise RepairError(
            f"--param {text!r}: unknown parameter {name!r}; expected R_safe, R_sense or one of {', '.join(PARAM_NAMES)}"
        )
    parts = spec.split(":")
    try:
        if len(parts) not in (2, 3):
            raise ValueError("expected LO:HI or LO:HI:COUNT")
        lo, hi = float(parts[0]), float(parts[1])
        count = int(parts[2]) if len(parts) == 3 else 4
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ValueError("the bounds must be positive numbers with LO <= HI")
        if not 1 <= count <= 50:
            raise ValueError("COUNT must be 1 to 50")
    except ValueError as err:
        raise RepairError(f"--param {text!r}: {err}") from None
    values = np.linspace(lo, hi, count).tolist() if count > 1 else [lo]
    return name, [round(v, 12) for v in values]


def default_param_grid(params: Params) -> dict[str, list[float]]:
    """The parameters tried when the user bounds none: R_safe 15 % either way, R_sense down to a half,
    a quarter and 0.15 of its value (a smaller R_sense softens the velocity term, which is what steps
    past the barriers at 10 Hz)."""
    return {
        "safe_radius": [round(params.safe_radius * f, 12) for f in (0.85, 1.15)],
        "sense_radius": [round(params.sense_radius * f, 12) for f in (0.5, 0.25, 0.15)],
    }


def _params_ok(params: Params, name: str, value: float) -> bool:
    try:
        changed = dataclasses.replace(params, **{name: value})
    except ValueError:
        return False
    return changed.radii_warning() is None or params.radii_warning() is not None


def single_candidates(
    scenario: Scenario,
    groups_first: Sequence[str],
    t_fail: float,
    *,
    levers: Sequence[str] = LEVERS,
    param_grid: dict[str, list[float]] | None = None,
    stagger_grid: Sequence[float] = STAGGER_GRID,
    staged_fractions: Sequence[float] = STAGED_FRACTIONS,
    staged_holds: Sequence[float] = STAGED_HOLDS,
    rate_grid: Sequence[float] = RATE_GRID,
    refused: list[str] | None = None,
    why: dict[str, str] | None = None,
) -> list[Candidate]:
    """Every single-lever candidate, cheapest first (the groups in the failure first among equals).

    On a storyboard (``is_storyboard``) a stagger or staging hold waits, then catches up before the group's
    next picture (``caught_up``); one that cannot is not proposed, and why is appended to ``refused``.
    ``why``, when given, gets for each lever of ``levers`` that gives no candidate the reason, in words.
    """
    why = {} if why is None else why
    held_back: dict[tuple, list[float]] = {}  # the storyboard's refusals, for ``refused``
    names = [g.name for g in scenario.groups]
    order = [n for n in groups_first if n in names] + [n for n in names if n not in groups_first]
    by_name = {g.name: g for g in scenario.groups}
    out: list[Candidate] = []
    if "pass-through" in levers:
        out += pass_through_candidates(scenario, why)
    if "stagger" in levers:
        for name in order:
            at = _move_at(by_name[name], t_fail)
            if at is None:
                continue
            made = [_on_storyboard(scenario, [Change("stagger", float(s), name, at)], held_back) for s in stagger_grid]
            out += [c for c in made if c is not None]
        # every group with a move in progress at the failure: those in it first, then the others
        chain = [n for n in order if _move_at(by_name[n], t_fail) is not None]
        in_file_order = [n for n in names if n in chain]
        for sequence in [chain] + ([in_file_order] if in_file_order != chain else []):
            if len(sequence) < 3:
                continue
            for s in stagger_grid:  # one after another: the first as it is, the k-th k s later
                delays = [(n, k * s) for k, n in enumerate(sequence) if k]
                changes = [Change("stagger", float(d), n, _move_at(by_name[n], t_fail)) for n, d in delays]
                chained = _on_storyboard(scenario, changes, held_back)
                if chained is not None:
                    out.append(chained)
        if not any(c.levers == ("stagger",) for c in out):
            why["stagger"] = (
                "no delay can be caught up before the group's next picture (no lever moves a key)"
                if chain
                else f"no group has a move in progress at the failure ({at_time(t_fail)}) to delay"
            )
    if "staged" in levers:
        reasons = []
        for name in order:
            g = by_name[name]
            at = _move_at(g, t_fail)
            if at is None:
                continue
            if g.path.interpolation != "step":
                reasons.append(f"{name} moves on a {g.path.interpolation} path (a staged approach needs step "
                               "waypoints)")  # fmt: skip
                continue
            if at not in moves(g.path, g.start):
                reasons.append(f"{name}'s move at {at_time(at)} is a morph of its storyboard, not a step waypoint")
                continue
            source, target = move_ends(g.path, g.start, at)
            before = len(out)
            for f in staged_fractions:
                staging = source + f * (target - source)
                for h in staged_holds:
                    if _clear(scenario, g, staging, at, at + h):
                        change = Change("staged", float(h), name, at, fraction=float(f))
                        made = _on_storyboard(scenario, [change], held_back)
                        if made is not None:
                            out.append(made)
            if len(out) == before:
                reasons.append(f"no staging point on {name}'s move at {at_time(at)} keeps 2 R_safe from the others"
                               " and is caught up before its next picture")  # fmt: skip
        if not any(c.levers == ("staged",) for c in out):
            why["staged"] = "; ".join(reasons) or f"no group has a move in progress at the failure ({at_time(t_fail)})"
    ts = scenario.params.control_period
    if "rate" in levers:
        shorter = [Candidate((Change("rate", float(x), before=ts),)) for x in rate_grid if x < ts - 1e-12]
        out += shorter
        if not shorter:
            grid_text = ", ".join(f"{x:g}" for x in rate_grid)
            why["rate"] = f"Ts = {ts:g} s is already as short as the grid goes ({grid_text} s)"
    if "params" in levers:
        grid = default_param_grid(scenario.params) if param_grid is None else param_grid
        before_params = len(out)
        for name, values in grid.items():
            before = float(getattr(scenario.params, name))
            for v in values:
                if abs(v - before) > 1e-12 and _params_ok(scenario.params, name, v):
                    out.append(Candidate((Change("params", float(v), name=name, before=before),)))
        if len(out) == before_params:
            why["params"] = "no value on the grid keeps R_safe, R_sense and r consistent"
    if refused is not None:
        refused += refusal_lines(held_back)
    rank = {n: i for i, n in enumerate(order)}
    return sorted(out, key=lambda c: (c.cost(scenario), min((rank.get(x.group, 0) for x in c.changes), default=0)))


def pass_through_candidates(scenario: Scenario, why: dict[str, str] | None = None) -> list[Candidate]:
    """The pass-through, when the planner finds crossings whose robots are predicted to meet and plans lanes for
    every one of them (``core.studies.passthrough``); when only the morphs are too short for the default plan,
    with faster morphs (``passthrough.FASTER_MORPHS``, the first that fits; none is tried when a morph has no time
    at all, which no speed fits). Else none, and
    ``why["pass-through"]`` says why."""
    from core.studies import passthrough

    why = {} if why is None else why
    if scenario.controller != "crossing" or len(scenario.groups) < 2:
        why["pass-through"] = ("it needs two groups or more" if len(scenario.groups) < 2
                               else f"it is for the crossing controller, not {scenario.controller}")  # fmt: skip
        return []
    for factor in (1.0, *passthrough.FASTER_MORPHS):
        plan = passthrough.plan_faster(scenario, factor)
        if plan.crossings and passthrough.complete(plan):
            return [Candidate((Change("pass-through", float(len(plan.crossings)), fraction=factor),))]
        if not plan.shortfalls or any(x.available <= 0 for x in plan.shortfalls):
            break  # faster morphs help only a morph that is short, not one with no time at all (the groups in
            # contact when it should begin: four-swarms-centre's within R_sense at t = 0; each plan ~3 s there)
    if not (plan.crossings or plan.shortfalls or plan.problems):
        why["pass-through"] = "no two pictures cross with robots predicted to meet"
    else:
        why["pass-through"] = (f"lanes could not be planned for every crossing ({len(plan.crossings)} planned, "
                               f"{len(plan.shortfalls) + len(plan.problems)} not)")  # fmt: skip
    return []


def pass_through_task(document: dict) -> tuple[list[tuple[float, float]], dict[str, str]]:
    """``pass_through_candidates`` of a scenario document, as a task on the study runner (picklable in and out): the
    search sends it with the other candidates' first runs instead of planning before any run (four-swarms-centre:
    about 2 s of a plan that finds none). Each candidate as its change's (amount, fraction), made again by
    ``pass_through_made`` where the search runs (an unpickled change holds another NaN, unequal to the default's)."""
    from core.files import scenario_file

    why: dict[str, str] = {}
    made = pass_through_candidates(scenario_file.scenario_from_data(document), why)
    return [(c.changes[0].amount, c.changes[0].fraction) for c in made], why


def pass_through_made(result: tuple[list[tuple[float, float]], dict[str, str]]) -> tuple[list[Candidate], dict]:
    """``pass_through_task``'s result as the candidates ``pass_through_candidates`` gives, and the reasons."""
    specs, why = result
    return [Candidate((Change("pass-through", float(a), fraction=float(f)),)) for a, f in specs], dict(why)


def pair_candidates(scenario: Scenario, singles: Sequence[Candidate], below: float) -> list[Candidate]:
    """Pairs of single changes of different levers (and of different groups), cheaper than ``below``,
    cheapest first."""
    out = []
    for a, b in itertools.combinations(singles, 2):
        if set(a.levers) & set(b.levers):
            continue
        groups_a = {c.group for c in a.changes if c.group}
        if groups_a & {c.group for c in b.changes if c.group}:
            continue
        pair = Candidate(a.changes + b.changes)
        if pair.cost(scenario) < below:
            out.append(pair)
    return sorted(out, key=lambda c: c.cost(scenario))
