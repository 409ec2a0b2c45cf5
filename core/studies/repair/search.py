"""The search: the program diagnosed, its candidates verified cheapest first on a study runner (worker
processes, a shared pool or Dask), within a wall-time budget, until enough fixes are found."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.spatial

from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Integration, Scenario, Swarm
from core.studies.repair.batching import InOrder
from core.studies.repair.candidates import (
    involved_groups,
    pair_candidates,
    pass_through_made,
    pass_through_task,
    single_candidates,
)
from core.studies.repair.changes import LEVERS, Candidate, RepairError, settle_follow_up
from core.studies.repair.contacts import contacts
from core.studies.repair.report import Report, Tried, best_scenario
from core.studies.repair.verify import REPAIRED_CHECKS, all_checks, mode_label, verification_modes, verify
from core.studies.runner import WorkerPool, open_runner
from core.studies.work import default_batch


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
    pool: WorkerPool | None = None,
    batch: int | None = None,
    **grids: Any,
) -> Report:
    """Search for the cheapest verified changes that make a failing program hold.

    Args:
        scenario: the program.
        budget: wall-time budget of the whole search, s; runs still going at the deadline are cancelled.
        workers: local worker processes (0: in this process), unless ``dask`` is given; with ``pool``, the
            most runs of this search in flight at once.
        dask: the address of a Dask distributed scheduler to verify on instead.
        fine: also verify in the fine mode with this many RK4 sub-steps.
        keep: stop once this many fixes are verified and every remaining candidate costs more.
        levers: which of ``LEVERS`` to use.
        param_grid: parameter values to try (``parse_param``), default ``default_param_grid``.
        on_result: called with each verified candidate, the number simulated so far and the number of candidates
            generated so far (it never goes down: those skipped as costlier than ``keep`` fixes found, or
            not reached within the budget, still count; the pairs are added when they are generated).
        cancelled: polled between results; True stops the search (the fixes so far are kept) and kills
            the runs in flight.
        pool: a worker pool shared with other studies (``core.studies.runner.WorkerPool``), instead of a
            pool of ``workers`` processes of the search's own.
        batch: candidates at most verified in one task, their ZOH runs stepped as one swarm
            (``core.sim.batch``; 1: one run a simulation); None: ``core.studies.work.default_batch`` of a stage's
            candidates on the runner's workers. The candidates tried, in their order, and their verdicts are
            the same for every batch size (``core.studies.repair.batching``), apart from wall times.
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
    runner = open_runner(workers, pool=pool, dask=dask)
    try:
        original = runner.submit(verify, base_document, modes, list(all_checks()), deadline).result()
        allowed = sorted({x for m in original.modes for x in m.get("checks", ()) if x not in REPAIRED_CHECKS})
        if original.fixed or original.status != "fails":
            return Report(original, [], [], {}, None, time.perf_counter() - started, budget, labels)
        groups, t_fail = involved_groups(scenario, original)
        not_proposed: list[str] = []
        why: dict[str, str] = {}
        # the pass-through's plan (seconds on a dense crossing) is a task on the runner, sent before the other
        # candidates' runs, not a wait before any: its candidate takes its place in cost order when it comes
        planning = runner.submit(pass_through_task, base_document) if "pass-through" in levers else None
        singles = single_candidates(
            scenario, groups, t_fail, levers=[x for x in levers if x != "pass-through"], param_grid=param_grid,
            refused=not_proposed, why=why, **grids,
        )  # fmt: skip
        tried: list[Tried] = []
        fixes: list[Tried] = []
        untried: dict[str, int] = {}
        pairs_too = len(levers) > 1
        # the counter's total is known from the start: every single and every pair (those of the pairs that
        # turn out costlier than a fix found are skipped, and counted as such)
        all_pairs = [len(pair_candidates(scenario, singles, math.inf)) if pairs_too else 0]
        generated = [len(singles) + all_pairs[0]]  # and the settle follow-ups, as they are added
        skipped = [0]
        stages: list[InOrder] = []

        def bound() -> float:
            return fixes[keep - 1].cost if len(fixes) >= keep else math.inf

        def take(item: Tried) -> None:
            tried.append(item)
            if item.verdict.fixed:
                fixes.append(item)
                fixes.sort(key=lambda t: t.cost)
            else:  # a candidate that failed by (8) alone is tried again, longer, if that may be the cheapest fix
                follow = settle_follow_up(item.candidate, item.verdict)
                cheaper = follow is not None and (not fixes or follow.cost(scenario) < fixes[0].cost)
                if cheaper and stages[0].follow(follow):
                    generated[0] += 1
            if on_result is not None:
                on_result(item, len(tried), generated[0])

        zoh = dataclasses.replace(scenario, integration=Integration(**modes[0]))

        def size_of(queue: list[Candidate]) -> int:
            return batch if batch is not None else default_batch(zoh, len(queue), runner.window)

        def the_pairs(stage: InOrder) -> tuple[list[Candidate], int] | None:
            """The pairs, cheaper than the cheapest fix of the singles, once it is known: every single not yet
            taken costs at least as much as a fix taken (singles are in cost order)."""
            left = stage.next_cost()
            if left is not None and not (fixes and fixes[0].cost <= left):
                return None
            below = fixes[0].cost if fixes else math.inf
            pairs = pair_candidates(scenario, singles, below)
            skipped[0] += all_pairs[0] - len(pairs)  # costlier than the cheapest fix
            return pairs, size_of(pairs)

        stage = InOrder(scenario, singles, runner, modes, allowed, deadline, size_of(singles), bound, take,
                        more=the_pairs if pairs_too else None)  # fmt: skip
        stages.append(stage)

        def planned(result: Any) -> list[Candidate]:
            """The pass-through's candidate, when its plan comes (before any result is taken): among the singles
            where ``single_candidates`` sorts it (before the first that costs as much or more), and the counter's
            total with its pairs."""
            made, reasons = pass_through_made(result)
            why.update(reasons)
            for c in made:
                at = next((p for p, x in enumerate(singles) if x.cost(scenario) >= c.cost(scenario)), len(singles))
                singles.insert(at, c)
            before = all_pairs[0]
            if made and pairs_too:
                all_pairs[0] = len(pair_candidates(scenario, singles, math.inf))
            generated[0] += len(made) + all_pairs[0] - before
            return made

        if planning is not None:
            stage.wait_for(planning, planned)
        stage.run(cancelled)
        skipped[0] += stage.skipped
        untried.update(stage.untried)
        if stage.unmade:  # a Cancel before the pass-through's plan came
            untried["pass-through"] = untried.get("pass-through", 0) + stage.unmade
        if stage.more is not None and all_pairs[0]:  # the budget ran out (or Cancel) before the pairs
            untried["combinations"] = untried.get("combinations", 0) + all_pairs[0]
        why = {k: why[k] for k in (*LEVERS, *why) if k in why}  # in the levers' order, as single_candidates gives
        sizes, largest = stage.sizes, stage.largest
        best = best_scenario(scenario, fixes)
        elapsed = time.perf_counter() - started
        report = Report(original, fixes, tried, untried, best, elapsed, budget, labels, end_conflicts(scenario),
                        levers=tuple(levers), not_applicable=why, skipped=skipped[0])  # fmt: skip
        report.cancelled = bool(cancelled is not None and cancelled())
        report.not_proposed = not_proposed
        report.batch = tuple(sizes)
        report.largest_batch = largest
        report.contacts = [] if fixes else contacts(scenario)  # said when nothing is found
        return report
    finally:
        runner.close()


def end_conflicts(scenario: Scenario) -> list[str]:
    """Desired end positions of robots of different groups closer than 2r: no lever here moves an end
    position, so (7) and (8) cannot hold together."""
    swarm = Swarm.from_scenario(scenario)
    if swarm.n_robots < 2:
        return []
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
