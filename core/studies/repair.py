"""Repair of a failing program: candidate changes a choreographer accepts, each verified by a full run.

A program fails when a run stops at a barrier, one of conditions (6), (7), (8) does not hold, or one of
the checks A3, A5, A6 (or another of ``REPAIRED_CHECKS``) is flagged. ``repair`` diagnoses the program
with the same ``simulate`` a user gets, then tries changes with these levers, cheapest first:

- ``stagger``: a group holds where it is (v^d = 0) at the start of the move that led into the failure
  and makes that move, and every later time of its program, ``s`` seconds later (the run gets ``s``
  seconds longer); the groups in the failing interactions first; with three or more groups involved
  also "one after another": every group with a move in progress at the failure, the k-th ``k s``
  later (the groups in the failure first, and in the file's order);
- ``staged``: a group's step move goes to a staging point part of the way, clear of the others'
  desired positions and moves, holds there, and goes on ``h`` seconds later (step waypoints, so v^d
  stays 0 while groups meet);
- ``rate``: a shorter control period Ts on ``RATE_GRID``, each verified (the outcome need not be
  monotone in Ts);
- ``params``: R_safe, R_sense and the gains on grids within bounds the user can set;
- and pairs of them, once the single changes have run, cheaper than the best fix found.

Every candidate is simulated in full (in each mode asked for) in a process pool or on a Dask cluster;
nothing is proposed that was not simulated. Costs are relative and add up: a stagger or staging hold
costs (seconds the program gets longer + a quarter of the total delay) / duration, a control period
Ts_old / Ts_new - 1 (twice the rate costs 1), a parameter |ln(new / old)|.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from core.checks.conditions import verdicts
from core.checks.summary import summarize
from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.model.desired_path import DesiredPath
from core.model.params import Params
from core.model.scenario import Group, Integration, Scenario, Swarm, initial_state
from core.sim.stepper import SimulationRefused, simulate

Array = npt.NDArray[np.float64]

LEVERS: tuple[str, ...] = ("stagger", "staged", "rate", "params")
RATE_GRID: tuple[float, ...] = (0.1, 0.05, 0.02, 0.01)
"""Control periods Ts tried by the rate lever, s (those shorter than the program's)."""
STAGGER_GRID: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 90.0)
"""Delays s tried by the stagger lever, s."""
STAGED_FRACTIONS: tuple[float, ...] = (0.25, 0.5, 0.75)
"""Where a staging point lies on a group's move, as a fraction of the way."""
STAGED_HOLDS: tuple[float, ...] = (10.0, 20.0, 30.0, 60.0)
"""How long a group waits at its staging point before it goes on, s."""
REPAIRED_CHECKS: tuple[str, ...] = ("barrier", "A3", "A5", "A6", "(6)", "(7)", "(8)")
"""A fix raises none of these checks, and no check the original program did not raise."""
PARAM_ALIASES = {"R_safe": "safe_radius", "R_sense": "sense_radius"}
PARAM_NAMES: tuple[str, ...] = ("safe_radius", "sense_radius", "c1z", "c1v", "c2z", "c2v", "c3z", "c3v", "epsilon")
STEP_CHECK = 20
"""A verifying run looks at the clock every this many control steps (the budget's deadline)."""


class RepairError(ValueError):
    """A lever or a --param that cannot be read."""


# ----------------------------------------------------------------------------------------- changes


@dataclasses.dataclass(frozen=True)
class Change:
    """One change to a program.

    Attributes:
        lever: one of ``LEVERS``.
        group: the group changed (stagger, staged), else None.
        at: the time of the move that is delayed or staged, s (stagger, staged), else None.
        amount: seconds of delay (stagger), of hold (staged), the new Ts (rate) or the new value (params).
        name: the parameter (params), else "".
        fraction: where the staging point lies on the move (staged), else 0.
        before: the old value (rate, params), else nan.
    """

    lever: str
    amount: float
    group: str | None = None
    at: float | None = None
    name: str = ""
    fraction: float = 0.0
    before: float = float("nan")

    @property
    def delay(self) -> float:
        """Seconds this change adds to the group's program (stagger, staged), else 0."""
        return self.amount if self.lever in ("stagger", "staged") else 0.0

    def describe(self) -> str:
        if self.lever == "stagger":
            return f"stagger {self.group}: hold at t = {self.at:g} s, start its move {self.amount:g} s later"
        if self.lever == "staged":
            return (
                f"staged approach {self.group}: at t = {self.at:g} s go {100 * self.fraction:g} % of the way, "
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
        if self.lever == "staged":
            out["fraction"] = self.fraction
        if self.name:
            out["name"] = self.name
        if not math.isnan(self.before):
            out["before"] = self.before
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
        """Seconds the program gets longer."""
        return max((c.delay for c in self.changes), default=0.0)

    def cost(self, scenario: Scenario) -> float:
        """The relative cost (module docstring); 0 for no change."""
        total = 0.0
        delays = [c.delay for c in self.changes if c.delay > 0]
        if delays:
            total += (max(delays) + 0.25 * sum(delays)) / scenario.duration
        for c in self.changes:
            if c.lever == "rate":
                total += c.before / c.amount - 1.0
            elif c.lever == "params":
                total += abs(math.log(c.amount / c.before))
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


def apply_change(scenario: Scenario, change: Change) -> Scenario:
    """One change applied (the duration left as it is: ``Candidate.apply`` extends it)."""
    if change.lever == "rate":
        return dataclasses.replace(scenario, params=dataclasses.replace(scenario.params, control_period=change.amount))
    if change.lever == "params":
        params = dataclasses.replace(scenario.params, **{change.name: change.amount})
        return dataclasses.replace(scenario, params=params)
    groups = list(scenario.groups)
    index = [g.name for g in groups].index(change.group)
    g = groups[index]
    assert change.at is not None
    if change.lever == "stagger":
        path = delay_path(g.path, g.start, change.at, change.amount)
    else:
        path = staged_path(g.path, g.start, change.at, change.fraction, change.amount)
    groups[index] = shift_group(g, path, change.at, change.amount)
    return dataclasses.replace(scenario, groups=tuple(groups))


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


# ---------------------------------------------------------------------------------- verification


@dataclasses.dataclass(frozen=True)
class Verdict:
    """What the full runs of one program showed (every mode asked for).

    Attributes:
        status: ``"fix"`` (every mode: (6), (7), (8) hold, no stop, no flag of ``REPAIRED_CHECKS``,
            no new check), ``"fails"``, ``"timeout"`` (the budget ran out during the run) or
            ``"refused"`` (the changed program cannot start).
        modes: per mode, its outcome: label, outcome line, the checks raised, the margins.
        wall_s: wall time of the runs, s.
    """

    status: str
    modes: tuple[dict[str, Any], ...]
    wall_s: float

    @property
    def fixed(self) -> bool:
        return self.status == "fix"

    def margins(self) -> dict[str, Any]:
        """The worst margins over the modes: eps - max mix-up, min distance - 2r (m), the latest
        tracking settle time and end of interactions (s)."""
        ran = [m for m in self.modes if "max_mixup" in m]
        if not ran:
            return {}

        def latest(key: str) -> float | None:
            values = [m[key] for m in ran]
            return None if any(v is None for v in values) else max(values)

        return {
            "max_mixup": max(m["max_mixup"] for m in ran),
            "epsilon": ran[0]["epsilon"],
            "min_distance": min(m["min_distance"] for m in ran),
            "collision_distance": ran[0]["collision_distance"],
            "converged_t": latest("converged_t"),
            "crossing_finished_t": latest("crossing_finished_t"),
        }

    def explain(self) -> str:
        return "; ".join(f"{m['mode']}: {m['outcome']}" for m in self.modes)


def mode_label(integration: Integration, ts: float) -> str:
    return f"ZOH Ts {ts:g} s" if integration.method == "zoh" else f"RK4 x{integration.substeps} Ts {ts:g} s"


def verify(
    document: dict[str, Any], modes: Sequence[dict[str, Any]], allowed: Sequence[str], deadline: float
) -> Verdict:
    """Simulate a scenario document in full in each mode and judge it (picklable in and out).

    Args:
        document: the scenario document (``core.files.scenario_file.to_document``).
        modes: integrations to run, each ``{"method": ..., "substeps": ...}``.
        allowed: checks the original program raised outside ``REPAIRED_CHECKS`` (a fix may keep them).
        deadline: ``time.time()`` after which a run is cancelled (status ``"timeout"``).
    """
    start = time.perf_counter()
    results: list[dict[str, Any]] = []
    status = "fix"
    try:
        scenario = scenario_file.scenario_from_data(document)
    except ValueError as err:
        return Verdict("refused", ({"mode": "-", "outcome": f"refused: {err}"},), 0.0)

    def on_step(info) -> bool:
        return info.k % STEP_CHECK != 0 or time.time() < deadline

    for mode in modes:
        integration = Integration(**mode)
        label = mode_label(integration, scenario.params.control_period)
        try:
            run = simulate(scenario, integration=integration, record=False, on_step=on_step)
        except SimulationRefused as err:
            results.append({"mode": label, "outcome": f"refused: {err}"})
            status = "refused"
            break
        if run.stop is not None and run.stop.reason == "cancelled":
            results.append({"mode": label, "outcome": f"not finished within the budget (t = {run.stop.t:g} s)"})
            status = "timeout"
            break
        summary = summarize(run)
        c = summary["conditions"]
        raised = sorted({f["check"] for f in summary["flags"]})
        held = verdicts(summary)
        ok = held.all_hold and not held.stopped and not [x for x in raised if x in REPAIRED_CHECKS or x not in allowed]
        stop = summary["stop"]
        results.append({
            "mode": label,
            "ok": bool(ok),
            "outcome": ("holds" if ok else "fails") + f" ({_outcome_line(summary)})",
            "checks": raised,
            "stop": None if stop is None else stop["message"],
            "stop_t": None if stop is None else stop["t"],
            "max_mixup": c["mixup"]["worst"],
            "epsilon": c["mixup"]["bound"],
            "min_distance": c["min_distance"]["worst"],
            "collision_distance": c["min_distance"]["bound"],
            "converged_t": c["tracking"]["settled_at"],
            "crossing_finished_t": summary["last_interaction_t"],
            "flags": [
                {"check": f["check"], "t_start": f["t_start"], "robots": f["robots"][:50]} for f in summary["flags"]
            ],
        })  # fmt: skip
        run.close()
        if not ok:
            status = "fails"
            break  # a program that fails in one mode is no fix: the other mode need not run
    return Verdict(status, tuple(results), round(time.perf_counter() - start, 3))


def _outcome_line(summary: dict[str, Any]) -> str:
    from core.checks.summary import outcome

    return outcome(summary)


# ------------------------------------------------------------------------------------- candidates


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
) -> list[Candidate]:
    """Every single-lever candidate, cheapest first (the groups in the failure first among equals)."""
    names = [g.name for g in scenario.groups]
    order = [n for n in groups_first if n in names] + [n for n in names if n not in groups_first]
    by_name = {g.name: g for g in scenario.groups}
    out: list[Candidate] = []
    if "stagger" in levers:
        for name in order:
            at = _move_at(by_name[name], t_fail)
            if at is None:
                continue
            out += [Candidate((Change("stagger", float(s), name, at),)) for s in stagger_grid]
        # every group with a move in progress at the failure: those in it first, then the others
        chain = [n for n in order if _move_at(by_name[n], t_fail) is not None]
        in_file_order = [n for n in names if n in chain]
        for sequence in [chain] + ([in_file_order] if in_file_order != chain else []):
            if len(sequence) < 3:
                continue
            for s in stagger_grid:  # one after another: the first as it is, the k-th k s later
                delays = [(n, k * s) for k, n in enumerate(sequence) if k]
                changes = [Change("stagger", float(d), n, _move_at(by_name[n], t_fail)) for n, d in delays]
                out.append(Candidate(tuple(changes)))
    if "staged" in levers:
        for name in order:
            g = by_name[name]
            at = _move_at(g, t_fail)
            if at is None or g.path.interpolation != "step" or at not in moves(g.path, g.start):
                continue
            source, target = move_ends(g.path, g.start, at)
            for f in staged_fractions:
                staging = source + f * (target - source)
                for h in staged_holds:
                    if _clear(scenario, g, staging, at, at + h):
                        out.append(Candidate((Change("staged", float(h), name, at, fraction=float(f)),)))
    ts = scenario.params.control_period
    if "rate" in levers:
        out += [Candidate((Change("rate", float(x), before=ts),)) for x in rate_grid if x < ts - 1e-12]
    if "params" in levers:
        grid = default_param_grid(scenario.params) if param_grid is None else param_grid
        for name, values in grid.items():
            before = float(getattr(scenario.params, name))
            for v in values:
                if abs(v - before) > 1e-12 and _params_ok(scenario.params, name, v):
                    out.append(Candidate((Change("params", float(v), name=name, before=before),)))
    rank = {n: i for i, n in enumerate(order)}
    return sorted(out, key=lambda c: (c.cost(scenario), min((rank.get(x.group, 0) for x in c.changes), default=0)))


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


# ------------------------------------------------------------------------------------------- runs


class LocalRunner:
    """A process pool of ``workers`` (``0``: in this process, one at a time)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = None
        if workers > 0:
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(max_workers=workers)

    @property
    def window(self) -> int:
        return max(self.workers, 1)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        if self._pool is None:
            from concurrent.futures import Future

            future: Future = Future()
            future.set_result(fn(*args))
            return future
        return self._pool.submit(fn, *args)

    def wait_any(self, futures: set[Any], timeout: float) -> set[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
        return set(done)

    def close(self, wait: bool = True) -> None:
        """Shut the pool down; ``wait=False`` leaves the runs in flight to end by themselves (each
        stops at the budget's deadline at the latest)."""
        if self._pool is not None:
            self._pool.shutdown(wait=wait, cancel_futures=True)


class DaskRunner:
    """An existing Dask distributed scheduler (as ``massgame sweep --dask``)."""

    def __init__(self, address: str) -> None:
        try:
            from dask.distributed import Client
        except ImportError as err:
            raise RepairError("--dask needs dask[distributed]: pip install 'massgame[distributed]'") from err
        self.client = Client(address, timeout="10s")
        self.window = max(2 * sum(self.client.nthreads().values()), 1)

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        return self.client.submit(fn, *args, pure=False)

    def wait_any(self, futures: set[Any], timeout: float) -> set[Any]:
        from dask.distributed import wait

        try:
            done, _ = wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return set()
        return set(done)

    def close(self, wait: bool = True) -> None:
        self.client.close()  # its futures are released, so the scheduler drops what has not run


# ----------------------------------------------------------------------------------------- search


@dataclasses.dataclass(frozen=True)
class Tried:
    """One verified candidate: the changes, their cost and what the runs showed."""

    candidate: Candidate
    cost: float
    verdict: Verdict
    robustness: dict[str, Any] | None = None
    """The fix's perturbed runs (``rank_by_robustness``): runs started, could not start, the share of
    started runs in which all of (6)-(8) held and its 95 % Wilson interval, per condition too."""

    def as_dict(self) -> dict[str, Any]:
        out = {
            "changes": [c.as_dict() for c in self.candidate.changes],
            "text": self.candidate.describe(),
            "levers": list(self.candidate.levers),
            "cost": self.cost,
            "status": self.verdict.status,
            "margins": self.verdict.margins(),
            "modes": [{k: v for k, v in m.items() if k != "flags"} for m in self.verdict.modes],
            "wall_s": self.verdict.wall_s,
        }
        if self.robustness is not None:
            out["robustness"] = self.robustness
        return out


@dataclasses.dataclass
class Report:
    """What a repair found.

    Attributes:
        original: the verdict on the program as it is.
        fixes: the verified fixes, cheapest first.
        tried: every candidate verified, in the order they finished.
        untried: candidates generated but not verified (the budget ran out), by lever.
        best: the cheapest fix as a scenario, or None.
        elapsed_s: wall time of the whole search, s.
        budget_s: the time budget, s.
        modes: the modes every candidate was verified in.
        notes: what the program itself rules out (desired end positions of two groups closer than 2r).
        cancelled: the search was cancelled before it ended.
    """

    original: Verdict
    fixes: list[Tried]
    tried: list[Tried]
    untried: dict[str, int]
    best: Scenario | None
    elapsed_s: float
    budget_s: float
    modes: list[str]
    notes: list[str] = dataclasses.field(default_factory=list)
    cancelled: bool = False
    rank: str = "cost"
    robustness: dict[str, Any] | None = None
    """The robustness study every ranked fix got: perturbation, runs, seed (``rank_by_robustness``)."""

    @property
    def needed(self) -> bool:
        return not self.original.fixed

    def summary_of_tried(self) -> str:
        """What was tried, lever by lever (for "nothing found")."""
        lines = []
        for lever in LEVERS + ("combinations",):
            mine = [t for t in self.tried if _lever_of(t.candidate) == lever]
            if not mine and not self.untried.get(lever):
                continue
            counts = {s: sum(1 for t in mine if t.verdict.status == s) for s in ("fix", "fails", "timeout", "refused")}
            what = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
            amounts = _amounts(lever, mine)
            untried = self.untried.get(lever, 0)
            lines.append(
                f"  {lever}: {len(mine)} simulated ({what or 'none'})" + (f" [{amounts}]" if amounts else "")
                + (f"; {untried} not reached within the budget" if untried else "")
            )  # fmt: skip
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        return {
            "format": "massgame.repair/1",
            "needed": self.needed,
            "original": {
                "status": self.original.status,
                "modes": [{k: v for k, v in m.items() if k != "flags"} for m in self.original.modes],
            },  # fmt: skip
            "modes": self.modes,
            "fixes": [t.as_dict() for t in self.fixes],
            "tried": len(self.tried),
            "untried": self.untried,
            "elapsed_s": round(self.elapsed_s, 3),
            "budget_s": self.budget_s,
            "notes": self.notes,
            "rate": rate_line(self),
            "rank": self.rank,
            "robustness": self.robustness,
        }


def _amounts(lever: str, tried: list[Tried]) -> str:
    if lever == "stagger":
        values = sorted({c.amount for t in tried for c in t.candidate.changes})
        groups = sorted({c.group for t in tried for c in t.candidate.changes if c.group})
        return f"groups {', '.join(groups)}; delays {', '.join(f'{v:g}' for v in values)} s" if tried else ""
    if lever == "staged":
        holds = sorted({c.amount for t in tried for c in t.candidate.changes})
        return f"holds {', '.join(f'{v:g}' for v in holds)} s" if tried else ""
    if lever == "rate":
        return ", ".join(f"Ts {t.candidate.changes[0].amount:g} s: {t.verdict.status}" for t in tried)
    if lever == "params":
        return ", ".join(f"{c.name}={c.amount:.4g}" for t in tried for c in t.candidate.changes)
    return ""


def verification_modes(scenario: Scenario, fine: int | None = None) -> list[dict[str, Any]]:
    """The modes a candidate must hold in: the default ZOH, the scenario's fine mode where its
    integration asks for it, and RK4 x``fine`` where the user asks for it."""
    modes = [{"method": "zoh", "substeps": scenario.integration.substeps}]
    if scenario.integration.method == "rk4":
        modes.append({"method": "rk4", "substeps": scenario.integration.substeps})
    if fine is not None and {"method": "rk4", "substeps": fine} not in modes:
        modes.append({"method": "rk4", "substeps": fine})
    return modes


def _is_rate(candidate: Candidate) -> bool:
    return len(candidate.changes) == 1 and candidate.changes[0].lever == "rate"


def rate_line(report: Report) -> str | None:
    """What the control-rate lever found: every Ts on the grid tried, and the largest that holds."""
    rates = sorted(
        ((t.candidate.changes[0].amount, t.verdict.status) for t in report.tried if _is_rate(t.candidate)), reverse=True
    )
    if not rates:
        return None
    holds = [ts for ts, status in rates if status == "fix"]
    found = f"the largest that holds: Ts = {holds[0]:g} s ({1 / holds[0]:g} Hz)" if holds else "none holds"
    return "control rate alone: " + ", ".join(f"Ts {ts:g} s {status}" for ts, status in rates) + f"; {found}"


def _lever_of(candidate: Candidate) -> str:
    return candidate.levers[0] if len(candidate.levers) == 1 else "combinations"


def repair(
    scenario: Scenario,
    *,
    budget: float = 300.0,
    workers: int = 2,
    dask: str | None = None,
    fine: int | None = None,
    keep: int = 5,
    levers: Sequence[str] = LEVERS,
    param_grid: dict[str, list[float]] | None = None,
    on_result: Callable[[Tried, int, int], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
    **grids: Any,
) -> Report:
    """Search for the cheapest verified changes that make a failing program hold.

    Args:
        scenario: the program.
        budget: wall-time budget of the whole search, s; runs still going at the deadline are cancelled.
        workers: local worker processes (0: in this process), unless ``dask`` is given.
        dask: the address of a Dask distributed scheduler to verify on instead.
        fine: also verify in the fine mode with this many RK4 sub-steps.
        keep: stop once this many fixes are verified and every remaining candidate costs more.
        levers: which of ``LEVERS`` to use.
        param_grid: parameter values to try (``parse_param``), default ``default_param_grid``.
        on_result: called with each verified candidate, the number done and the number queued.
        cancelled: polled between results; True stops the search (the fixes so far are kept).
        **grids: ``stagger_grid``, ``staged_fractions``, ``staged_holds``, ``rate_grid`` overrides.

    Returns:
        The report; ``report.best`` is the cheapest fix, applied to the scenario, or None.
    """
    unknown = [x for x in levers if x not in LEVERS]
    if unknown:
        raise RepairError(f"unknown lever {unknown[0]!r}: expected one of {', '.join(LEVERS)}")
    started = time.perf_counter()
    deadline = time.time() + budget
    modes = verification_modes(scenario, fine)
    labels = [mode_label(Integration(**m), scenario.params.control_period) for m in modes]
    base_document = scenario_file.to_document(scenario)
    runner: LocalRunner | DaskRunner = DaskRunner(dask) if dask else LocalRunner(workers)
    abandoned: list[bool] = []  # cancelled with runs in flight: do not wait for them
    try:
        original = runner.submit(verify, base_document, modes, list(_all_checks()), deadline).result()
        allowed = sorted({x for m in original.modes for x in m.get("checks", ()) if x not in REPAIRED_CHECKS})
        if original.fixed or original.status != "fails":
            return Report(original, [], [], {}, None, time.perf_counter() - started, budget, labels)
        groups, t_fail = involved_groups(scenario, original)
        singles = single_candidates(scenario, groups, t_fail, levers=levers, param_grid=param_grid, **grids)
        tried: list[Tried] = []
        fixes: list[Tried] = []
        untried: dict[str, int] = {}

        def bound() -> float:
            return fixes[keep - 1].cost if len(fixes) >= keep else math.inf

        def run_all(queue: list[Candidate]) -> None:
            queue = list(queue)
            pending: dict[Any, tuple[Candidate, float]] = {}
            while queue or pending:
                stop = time.time() >= deadline or (cancelled is not None and cancelled())
                while queue and len(pending) < runner.window and not stop:
                    candidate = queue.pop(0)
                    cost = candidate.cost(scenario)
                    if cost >= bound() and not _is_rate(candidate):  # the rate grid is always run through
                        continue
                    doc = scenario_file.to_document(candidate.apply(scenario))
                    pending[runner.submit(verify, doc, modes, allowed, deadline)] = (candidate, cost)
                if stop:
                    for c in queue:
                        untried[_lever_of(c)] = untried.get(_lever_of(c), 0) + 1
                    queue = []
                if not pending:
                    break
                if cancelled is not None and cancelled():
                    for candidate, _cost in pending.values():
                        untried[_lever_of(candidate)] = untried.get(_lever_of(candidate), 0) + 1
                    for future in pending:
                        future.cancel()
                    abandoned.append(True)
                    return
                done = runner.wait_any(set(pending), timeout=0.25)
                for future in done:
                    candidate, cost = pending.pop(future)
                    item = Tried(candidate, cost, future.result())
                    tried.append(item)
                    if item.verdict.fixed:
                        fixes.append(item)
                        fixes.sort(key=lambda t: t.cost)
                    if on_result is not None:
                        on_result(item, len(tried), len(tried) + len(pending) + len(queue))

        run_all(singles)
        if time.time() < deadline and not (cancelled is not None and cancelled()) and len(levers) > 1:
            below = fixes[0].cost if fixes else math.inf
            run_all(pair_candidates(scenario, singles, below))
        best = best_scenario(scenario, fixes)
        elapsed = time.perf_counter() - started
        report = Report(original, fixes, tried, untried, best, elapsed, budget, labels, end_conflicts(scenario))
        report.cancelled = bool(cancelled is not None and cancelled())
        return report
    finally:
        runner.close(wait=not abandoned)


def best_scenario(scenario: Scenario, fixes: Sequence[Tried]) -> Scenario | None:
    """The first fix applied to the scenario, its description saying what was changed; None without fixes."""
    if not fixes:
        return None
    best = fixes[0].candidate.apply(scenario)
    note = f"Repaired by massgame repair: {fixes[0].candidate.describe()}."
    return dataclasses.replace(best, description=(best.description + " " + note).strip())


RANKS: tuple[str, ...] = ("cost", "robustness")
"""How the verified fixes are ranked: by cost, or by the share of perturbed runs that hold, then cost."""


def robustness_key(t: Tried) -> tuple[float, float]:
    """Sort key of ``--rank robustness``: the larger share of perturbed runs in which all of (6)-(8)
    held first (a fix none of whose runs could start, or not studied, last), then the cheaper."""
    share = None if t.robustness is None else t.robustness["share"]
    return (-share if share is not None else 1.0, t.cost)


def rank_by_robustness(
    scenario: Scenario,
    report: Report,
    perturbation: Any,
    *,
    runs: int,
    seed: int = 0,
    workers: int = 1,
    keep: int = 5,
    rank: str = "cost",
    on_fix: Callable[[Tried, int, int], None] | None = None,
) -> Report:
    """Give each of the report's first ``keep`` fixes (cheapest first) ``runs`` seeded perturbed runs
    (``core.studies.robustness.run_study``: the same seed, the same draws for every fix) and rank the fixes
    by ``rank``; ``report.best`` becomes the first of the ranking. The report is changed in place.

    Args:
        scenario: the program as it is (each fix is applied to it).
        report: ``repair``'s report.
        perturbation: a ``core.control.perception.Perturbation`` (something on).
        runs: perturbed runs per fix (one when nothing random is perturbed: a delay alone).
        seed: the study's seed.
        workers: processes of each study (1: in this process).
        keep: how many of the cheapest fixes are studied; the others keep their place after them.
        rank: ``"cost"`` (the order stays) or ``"robustness"`` (``robustness_key``).
        on_fix: called with each studied fix, the number done and the number to study.
    """
    from core.studies import robustness

    if rank not in RANKS:
        raise RepairError(f"unknown rank {rank!r}: expected one of {', '.join(RANKS)}")
    if perturbation.is_zero:
        raise RepairError("ranking by robustness needs a perturbation (placement, sensing, actuation, delay, dropout)")
    if runs < 1:
        raise RepairError(f"ranking by robustness needs at least 1 run per fix, got {runs}")
    studied: list[Tried] = []
    by_cost = sorted(report.fixes, key=lambda t: t.cost)  # stable: a second ranking starts from the cheapest again
    todo, rest = by_cost[:keep], by_cost[keep:]
    for i, t in enumerate(todo, 1):
        summary, _rows = robustness.run_study(
            t.candidate.apply(scenario), perturbation, runs=runs, seed=seed, workers=workers
        )
        shares = summary["shares"]
        facts = {
            "runs": summary["runs"],
            "started": summary["started"],
            "could_not_start": summary["could_not_start"],
            "held": shares["all"]["held"],
            "share": shares["all"]["share"],
            "wilson_95": shares["all"]["wilson_95"],
            "conditions": {k: shares[k] for k in ("(6)", "(7)", "(8)")},
            "stops": summary["stops"],
        }
        studied.append(dataclasses.replace(t, robustness=facts))
        if on_fix is not None:
            on_fix(studied[-1], i, len(todo))
    if rank == "robustness":
        studied.sort(key=robustness_key)
    report.fixes = studied + rest
    report.best = best_scenario(scenario, report.fixes)
    report.rank = rank
    report.robustness = {"perturbation": perturbation.as_dict(), "runs": runs if perturbation.is_random else 1,
                         "seed": seed, "studied": len(studied)}  # fmt: skip
    return report


def robustness_line(facts: dict[str, Any]) -> str:
    """One fix's perturbed runs as a line of the report."""
    if not facts["started"]:
        return f"robustness: none of {facts['runs']} perturbed runs could start (A1 at t = 0)"
    low, high = facts["wilson_95"]
    cns = f", {facts['could_not_start']} could not start" if facts["could_not_start"] else ""
    return (
        f"robustness: all of (6)-(8) held in {facts['held']} of {facts['started']} perturbed runs, "
        f"{100 * facts['share']:.0f} % (95 % Wilson {100 * low:.0f}-{100 * high:.0f} %){cns}"
    )


def end_conflicts(scenario: Scenario) -> list[str]:
    """Desired end positions of robots of different groups closer than 2r: no lever here moves an end
    position, so (7) and (8) cannot hold together."""
    swarm = Swarm.from_scenario(scenario)
    if swarm.n_robots < 2:
        return []
    import scipy.spatial

    z_end = DesiredTrajectory(scenario, swarm)(math.inf)[0]
    pairs = scipy.spatial.cKDTree(z_end).query_pairs(scenario.params.collision_distance, output_type="ndarray")
    pairs = pairs[swarm.group_of[pairs[:, 0]] != swarm.group_of[pairs[:, 1]]] if len(pairs) else pairs
    if not len(pairs):
        return []
    gaps = np.hypot(*(z_end[pairs[:, 0]] - z_end[pairs[:, 1]]).T)
    a, b = pairs[int(np.argmin(gaps))]
    return [
        f"{len(pairs)} pair(s) of robots of different groups have desired end positions closer than "
        f"2r = {scenario.params.collision_distance:g} m ({swarm.robot_id(int(a))} and {swarm.robot_id(int(b))}: "
        f"{gaps.min():.3g} m): no lever here moves an end position, so (7) and (8) cannot hold together"
    ]


def _all_checks() -> Iterable[str]:
    """Every check name, so that the original's verdict counts no check as new."""
    from core.checks.dynamic import FLAG_ORDER

    return (*FLAG_ORDER, "radii", "limit:speed", "limit:accel", "limit:jerk", "saturated")


def format_report(report: Report) -> str:
    """The report as text for the terminal."""
    lines = [f"original: {report.original.explain()}"]
    if not report.needed:
        lines.append("nothing to repair: (6), (7) and (8) hold and no check is flagged")
        return "\n".join(lines)
    if report.original.status == "timeout":
        lines.append(f"cannot repair: the program as it is did not finish within the budget of {report.budget_s:g} s")
    elif report.original.status != "fails":
        lines.append(f"cannot repair: the program as it is cannot start: {report.original.explain()}")
        return "\n".join(lines)
    rates = rate_line(report)
    if rates is not None:
        lines.append(rates)
    if report.fixes:
        order = "cheapest first"
        if report.robustness is not None:
            from core.studies.robustness import perturbation_text

            r = report.robustness
            order = (("most robust first, then cheapest" if report.rank == "robustness" else "cheapest first")
                     + f"; the first {r['studied']} each in {r['runs']} perturbed run(s), "
                     f"{perturbation_text(r['perturbation'])}, seed {r['seed']}")  # fmt: skip
        lines.append(f"{len(report.fixes)} verified fix(es), {order} ({len(report.tried)} candidates simulated "
                     f"in {report.elapsed_s:.1f} s):")  # fmt: skip
        for i, t in enumerate(report.fixes, 1):
            m = t.verdict.margins()
            converged = "-" if m["converged_t"] is None else f"{m['converged_t']:g} s"
            lines.append(f"  {i}. [cost {t.cost:.3g}] {t.candidate.describe()}")
            lines.append(
                f"     max mix-up {m['max_mixup']:.4g} m (eps {m['epsilon']:g}), "
                f"min distance {m['min_distance']:.4g} m (2r {m['collision_distance']:g}), converged (8) at {converged}"
            )
            if t.robustness is not None:
                lines.append("     " + robustness_line(t.robustness))
        if report.cancelled:  # the fixes above were verified before the search was stopped
            lines.append(f"cancelled after {len(report.tried)} candidates simulated; cheaper fixes may be untried")
    elif report.cancelled:
        lines.append(f"cancelled after {len(report.tried)} candidates simulated, no fix among them. Tried:")
        lines.append(report.summary_of_tried())
    else:
        lines.append(
            f"nothing found within the budget of {report.budget_s:g} s: no change tried makes (6), (7), (8) hold "
            f"with no flag ({len(report.tried)} candidates simulated in {report.elapsed_s:.1f} s). Tried:"
        )
        lines.append(report.summary_of_tried())
        lines += [f"  note: {n}" for n in report.notes]
    return "\n".join(lines)


__all__ = [
    "LEVERS", "RATE_GRID", "REPAIRED_CHECKS", "Candidate", "Change", "Report", "RepairError", "Tried", "Verdict",
    "RANKS", "delay_path", "format_report", "moves", "parse_param", "rank_by_robustness", "repair",
    "single_candidates", "staged_path", "verify",
]  # fmt: skip
