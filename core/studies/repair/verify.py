"""A candidate verified: the changed program simulated in full in every mode asked for, and judged
(conditions (6), (7), (8), no barrier stop, no flag of ``REPAIRED_CHECKS``, no new check)."""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from core.checks.conditions import verdicts
from core.checks.dynamic import FLAG_ORDER, check_run
from core.checks.summary import outcome, summarize
from core.files import scenario_file
from core.model.scenario import Integration, Scenario
from core.results.words import at_time
from core.sim.batch import Member, share_key, simulate_batch
from core.sim.stepper import SimulationRefused, check_can_simulate, simulate
from core.studies.repair.explain import shortfall, what_broke

REPAIRED_CHECKS: tuple[str, ...] = ("barrier", "A3", "A5", "A6", "(6)", "(7)", "(8)")
"""A fix raises none of these checks, and no check the original program did not raise."""
STEP_CHECK = 20
"""A verifying run looks at the clock every this many control steps (the budget's deadline)."""
ENDING_CHECKS: tuple[str, ...] = ("A3", "A5", "(6)", "(7)")
"""A candidate's run ends at the first state that raises one of these (``RunChecker.raised``): they are final once
raised and a fix raises none, so the rest of the run cannot change its verdict (``fails``), nor make it a settle
follow-up's ((8) alone). The program as it is runs in full (its checks are what a fix may keep)."""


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
    document: dict[str, Any], modes: Sequence[dict[str, Any]], allowed: Sequence[str], deadline: float,
    end: bool = False,
) -> Verdict:
    """Simulate a scenario document in full in each mode and judge it (picklable in and out).

    Args:
        document: the scenario document (``core.files.scenario_file.to_document``).
        modes: integrations to run, each ``{"method": ..., "substeps": ...}``.
        allowed: checks the original program raised outside ``REPAIRED_CHECKS`` (a fix may keep them).
        deadline: ``time.time()`` after which a run is cancelled (status ``"timeout"``).
        end: end each run at the first state that raises one of ``ENDING_CHECKS`` (a candidate's; status
            ``"fails"``, its result saying where it ended).
    """
    start = time.perf_counter()
    try:
        scenario = scenario_file.scenario_from_data(document)
    except ValueError as err:
        return Verdict("refused", ({"mode": "-", "outcome": f"refused: {err}"},), 0.0)
    status, results = run_modes(scenario, modes, allowed, deadline, end)
    return Verdict(status, tuple(results), round(time.perf_counter() - start, 3))


def verify_batch(
    documents: Sequence[dict[str, Any]], modes: Sequence[dict[str, Any]], allowed: Sequence[str], deadline: float,
    end: bool = False,
) -> list[Verdict]:
    """``verify`` of several candidates, their first mode (ZOH) stepped as one batch (``core.sim.batch``), the
    other modes of those that hold in it run alone: each verdict the one ``verify`` gives that document, apart
    from ``wall_s`` (the batch's time shared evenly, plus the candidate's own runs alone).

    The documents must share one ``core.sim.batch.share_key`` in the first mode; else each is verified alone, as
    ``verify`` does (one that cannot start: refused).
    """
    start = time.perf_counter()
    verdicts: list[Verdict | None] = [None] * len(documents)
    first = Integration(**modes[0])
    members: list[tuple[int, Scenario]] = []
    for i, document in enumerate(documents):
        try:
            scenario = scenario_file.scenario_from_data(document)
        except ValueError as err:
            verdicts[i] = Verdict("refused", ({"mode": "-", "outcome": f"refused: {err}"},), 0.0)
            continue
        members.append((i, scenario))
    keys = {share_key(dataclasses.replace(sc, integration=first)) for _, sc in members}
    if first.method != "zoh" or None in keys or len(keys) > 1:  # not one batch: each alone, as verify does
        for i, scenario in members:
            mine = time.perf_counter()
            status, results = run_modes(scenario, modes, allowed, deadline, end)
            verdicts[i] = Verdict(status, tuple(results), round(time.perf_counter() - mine, 3))
        return [v for v in verdicts if v is not None]
    label = mode_label(first, members[0][1].params.control_period) if members else ""
    batch: list[tuple[int, Scenario]] = []
    for i, scenario in members:
        try:
            check_can_simulate(scenario)
        except SimulationRefused as err:
            verdicts[i] = Verdict("refused", ({"mode": label, "outcome": f"refused: {err}"},), 0.0)
            continue
        batch.append((i, scenario))
    own: dict[int, float] = {}
    if batch:
        tracks = [Positions() for _ in batch]
        runs = simulate_batch(
            [Member(dataclasses.replace(sc, integration=first), on_state=track.keep, end_once_raised=end)
             for (_, sc), track in zip(batch, tracks, strict=True)], cancelled=lambda: time.time() >= deadline,
        )  # fmt: skip
        shared = (time.perf_counter() - start) / len(batch)
        for (i, scenario), run, track in zip(batch, runs, tracks, strict=True):
            result, status = judge(run, label, allowed, track.where(run.swarm), end)
            run.close()
            results = [result]
            mine = time.perf_counter()
            if status == "fix" and len(modes) > 1:
                status, rest = run_modes(scenario, modes[1:], allowed, deadline, end)
                results += rest
            own[i] = shared + time.perf_counter() - mine
            verdicts[i] = Verdict(status, tuple(results), round(own[i], 3))
    return [v for v in verdicts if v is not None]


def run_modes(
    scenario: Scenario, modes: Sequence[dict[str, Any]], allowed: Sequence[str], deadline: float, end: bool = False
) -> tuple[str, list[dict[str, Any]]]:
    """The program simulated alone in each mode, in order, until one fails: the status and each mode's result
    (``end``: each run ends at the first state that raises one of ``ENDING_CHECKS``)."""
    results: list[dict[str, Any]] = []
    status = "fix"
    for mode in modes:
        integration = Integration(**mode)
        label = mode_label(integration, scenario.params.control_period)
        track = Positions()
        try:
            run = simulate(scenario, integration=integration, record=False, on_step=track.step_until(deadline, end))
        except SimulationRefused as err:
            results.append({"mode": label, "outcome": f"refused: {err}"})
            return "refused", results
        result, status = judge(run, label, allowed, track.where(run.swarm), end)
        run.close()
        results.append(result)
        if status != "fix":
            break  # a program that fails in one mode is no fix: the other mode need not run
    return status, results


def judge(run, label: str, allowed: Sequence[str], where, end: bool = False) -> tuple[dict[str, Any], str]:
    """One mode's result of a run and the status it gives (``"fix"``, ``"fails"`` or ``"timeout"``).

    Args:
        run: the run (``core.results.run.Run``).
        label: the mode's label.
        allowed: checks the original program raised outside ``REPAIRED_CHECKS``.
        where: ``(t, robot ids) -> [x, y]``, where those robots were (``Positions.where``).
        end: the run was asked to end once it raised one of ``ENDING_CHECKS``: a cancelled run that raised one
            ended there (``"fails"``), else the deadline cancelled it.
    """
    cancelled = run.stop is not None and run.stop.reason == "cancelled"
    summary = summarize(run) if not cancelled or end else None
    ended = None
    if cancelled and summary is not None and check_run(run).raised():  # it ended there, not at the deadline
        ended = min((f for f in summary["flags"] if f["check"] in ENDING_CHECKS), key=lambda f: f["t_start"])
    if cancelled and ended is None:
        return {"mode": label, "outcome": f"not finished within the budget ({at_time(run.stop.t)})"}, "timeout"
    if ended is not None:
        return ended_result(summary, label, allowed, where, ended), "fails"
    c = summary["conditions"]
    raised = sorted({f["check"] for f in summary["flags"]})
    held = verdicts(summary)
    ok = held.all_hold and not held.stopped and not [x for x in raised if x in REPAIRED_CHECKS or x not in allowed]
    stop = summary["stop"]
    broke = [] if ok else what_broke(summary, allowed, REPAIRED_CHECKS, where)
    result = {
        "mode": label,
        "ok": bool(ok),
        "outcome": ("holds" if ok else "fails") + f" ({outcome(summary)})",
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
        "broke": broke,
        "shortfall": shortfall(summary, broke),
    }  # fmt: skip
    return result, "fix" if ok else "fails"


def ended_result(summary: dict[str, Any], label: str, allowed: Sequence[str], where, ended: dict[str, Any]
                 ) -> dict[str, Any]:  # fmt: skip
    """The result of a run that ended once it raised ``ended`` (a flag of ``ENDING_CHECKS``): what broke up to
    there and its margins so far; no stop, and none of ``AT_THE_END`` (the run was not let reach its end)."""
    t = float(summary["stop"]["t"])
    whole = {**summary, "stop": None}
    broke = [b for b in what_broke(whole, allowed, REPAIRED_CHECKS, where) if b["check"] not in AT_THE_END]
    c = summary["conditions"]
    raised = sorted({f["check"] for f in summary["flags"]} - set(AT_THE_END))
    return {
        "mode": label,
        "ok": False,
        "outcome": f"fails ({ended['check']} raised at {at_time(ended['t_start'])}: the run ended there, at "
                   f"{at_time(t)} of {summary['duration']:g} s, since it cannot hold; flags: {', '.join(raised)})",
        "checks": raised,
        "stop": None,
        "stop_t": None,
        "ended_t": t,
        "max_mixup": c["mixup"]["worst"],
        "epsilon": c["mixup"]["bound"],
        "min_distance": c["min_distance"]["worst"],
        "collision_distance": c["min_distance"]["bound"],
        "converged_t": None,
        "crossing_finished_t": summary["last_interaction_t"],
        "flags": [{"check": f["check"], "t_start": f["t_start"], "robots": f["robots"][:50]} for f in summary["flags"]
                  if f["check"] not in AT_THE_END],
        "broke": broke,
        "shortfall": shortfall(whole, broke),
    }  # fmt: skip


AT_THE_END: tuple[str, ...] = ("(8)", "A6", "picture")
"""Checks only a run's end can show (tracking settled over the last settle_time, interactions then, a picture's
hold): a run that ended early says nothing of them."""


class Positions:
    """The robots' positions at every control step of a verifying run (float32), to say where a failure was."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.z: list[np.ndarray] = []

    def step_until(self, deadline: float, end: bool = False):
        """The run's per-step callback: keeps the positions; False (stop) once ``deadline`` has passed, or with
        ``end`` at the first state that raises one of ``ENDING_CHECKS``."""

        def on_step(info) -> bool:
            self.keep(info.t, info.z)
            if end and info.checker.raised():
                return False
            return info.k % STEP_CHECK != 0 or time.time() < deadline

        return on_step

    def keep(self, t: float, z) -> None:
        """State t's positions kept (a batched run's ``core.sim.batch.Member.on_state``)."""
        self.t.append(float(t))
        self.z.append(np.asarray(z, dtype=np.float32))

    def where(self, swarm):
        """``(t, robot ids) -> [x, y]``: the middle of those robots at the step nearest t, m (None unknown)."""

        def at(t: float, robots: list[str]) -> list[float] | None:
            index = {swarm.robot_id(i): i for i in range(swarm.n_robots)}
            mine = [index[r] for r in robots if r in index]
            if not self.t or not mine:
                return None
            k = min(int(np.searchsorted(self.t, t)), len(self.t) - 1)
            return [round(float(x), 3) for x in self.z[k][mine].astype(np.float64).mean(axis=0)]

        return at


def verification_modes(scenario: Scenario, fine: int | None = None) -> list[dict[str, Any]]:
    """The modes a candidate must hold in: the default ZOH, the scenario's fine mode where its
    integration asks for it, and RK4 x``fine`` where the user asks for it."""
    modes = [{"method": "zoh", "substeps": scenario.integration.substeps}]
    if scenario.integration.method == "rk4":
        modes.append({"method": "rk4", "substeps": scenario.integration.substeps})
    if fine is not None and {"method": "rk4", "substeps": fine} not in modes:
        modes.append({"method": "rk4", "substeps": fine})
    return modes


def all_checks() -> Iterable[str]:
    """Every check name, so that the original's verdict counts no check as new."""
    return (*FLAG_ORDER, "radii", "limit:speed", "limit:accel", "limit:jerk", "saturated")
