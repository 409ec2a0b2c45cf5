"""Fixes ranked by robustness: each of the cheapest verified fixes given the same seeded perturbed runs
(``core.studies.robustness``), then ordered by the share of runs that hold."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

from core.model.scenario import Scenario
from core.studies import robustness
from core.studies.repair.changes import RepairError
from core.studies.repair.report import Report, Tried, best_scenario
from core.studies.runner import WorkerPool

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
    pool: WorkerPool | None = None,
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
        pool: a worker pool shared with other studies, instead of ``workers`` processes of each study's own.
    """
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
            t.candidate.apply(scenario), perturbation, runs=runs, seed=seed, workers=workers, pool=pool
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
