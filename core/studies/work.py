"""The work of a run, counted before it starts, and the limits it is held to (one home for REST, the
designer's studies and the command line).

The unit is the robot-evaluation: one robot (or one in-group graph edge) through one controller
evaluation. A run's work is control steps x controller evaluations per step (1 for ZOH and ORCA, 4 x
sub-steps for RK4) x (robots + in-group graph edges + EVAL_OVERHEAD). Each evaluation costs about the
same per robot and per graph edge (the cross-group pairs come from a k-d tree within the radii; a worst
case packed beyond that is caught by the wall-clock bound), plus a fixed overhead of about 250 robots
(measured: ~1 us per robot or edge, ~250 us per evaluation of a 16-robot swarm).

A study (robustness, a sweep, a repair search's verifying runs) is the sum of its runs' work.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

from core.model.scenario import Scenario

EVAL_OVERHEAD = 250
"""The fixed cost of one controller evaluation, in robot-equivalents (measured)."""


def evaluations_per_step(scenario: Scenario) -> int:
    """Controller evaluations per control step: 1 (ZOH, ORCA), 4 per sub-step for RK4."""
    if scenario.controller == "crossing" and scenario.integration.method == "rk4":
        return 4 * scenario.integration.substeps
    return 1


def step_work(scenario: Scenario) -> int:
    """The work of one control step: evaluations per step x (robots + in-group edges + 250)."""
    robots = sum(g.size for g in scenario.groups)
    edges = sum(int(g.edges.shape[0]) for g in scenario.groups)
    return evaluations_per_step(scenario) * (robots + edges + EVAL_OVERHEAD)


def run_work(scenario: Scenario) -> int:
    """The work of a run in robot-evaluations: steps x ``step_work``."""
    return scenario.n_steps * step_work(scenario)


def with_params(scenario: Scenario, values: dict[str, float]) -> Scenario:
    """The program with some parameter values changed (a sweep's combination), for counting its work: the
    control period changes the number of steps. Unchanged where the values are not parameters or out of
    range (that run is refused when it runs)."""
    try:
        return dataclasses.replace(scenario, params=dataclasses.replace(scenario.params, **values))
    except (TypeError, ValueError):
        return scenario


def cost_sentence(scenario: Scenario) -> str:
    """How one step's work is made up, as a person reads it."""
    n = sum(g.size for g in scenario.groups)
    edges = sum(int(g.edges.shape[0]) for g in scenario.groups)
    return f"{evaluations_per_step(scenario)} controller evaluations per step x ({n} robots + {edges} graph edges + " \
        f"{EVAL_OVERHEAD})"  # fmt: skip


BATCH_ROBOTS = 2048
"""The most robots of one batch (``core.sim.batch``): its pair arrays grow as runs x n^2."""

BATCH_OVERHEAD = 500
"""The fixed cost of one batched step (``core.sim.batch``: the plan, one evaluation of eq. (57) for the whole
batch, its pair search, the screen, the recording and checks of every run at once), in robot-evaluations,
whatever the number of runs (measured on experiment's 6 robots, perceiving: a batch of 2 runs and one of 80
differ by about 15 us a run a step, and a step of the batch costs about 0.45 ms on top of that)."""

RUN_BOOKKEEPING = 5
"""Each run's own part of a batched step beyond its robots and edges (its rows in the recorder and checks,
its noise draws), in robot-evaluations (measured with ``BATCH_OVERHEAD``)."""


def batch_step_work(scenario: Scenario, runs: int) -> int:
    """The work of one step of ``runs`` runs of ``scenario`` stepped as one swarm (``core.sim.batch``): the
    batched step's fixed cost once for the whole batch, then each run's robots, edges and bookkeeping.
    Against ``runs`` x ``step_work`` (each run alone, each paying an evaluation's overhead), a batch pays
    once its runs' overheads exceed the batched step's."""
    robots = sum(g.size for g in scenario.groups)
    edges = sum(int(g.edges.shape[0]) for g in scenario.groups)
    return BATCH_OVERHEAD + runs * (robots + edges + RUN_BOOKKEEPING)


def default_batch(scenario: Scenario, runs: int, workers: int = 1) -> int:
    """How many runs of ``scenario`` to step as one swarm by default: 1 when they cannot share a batch
    (``core.sim.batch.batchable``: ZOH crossing controller, no gain schedule, at most 128 robots) or when a
    batch of them would not be cheaper than its runs alone (``batch_step_work`` against ``step_work``).

    Else as few batches as can be: every batch pays ``BATCH_OVERHEAD`` a step whatever its runs, so the runs
    are split over more workers (one batch each, at most ``workers``) only as far as each batch's runs
    carry at least that fixed cost of their own (``RUN_BOOKKEEPING`` and their robots and edges): a second
    batch then takes at least as much work off the first as it adds. At most ``BATCH_ROBOTS`` robots a batch.

    This is the most runs a batch, counted in CPU. The runner then weighs wall time: it splits a study's runs
    into at least one batch a worker when there are as many runs (``core.studies.runner.make_chunks``), so
    that no core idles while one steps them all. 40 runs of experiment's 6 robots on 2 workers: a batch of
    at most 40 here, stepped as 2 batches of 20 side by side (in process, one batch of 20 about 1.25 s and
    one of 40 about 1.67 s at load 2: 0.4 s less wall for about 0.8 s more CPU, the second batch's fixed
    cost a step; under load, where the cores are not free, the split costs that CPU and gains less).
    """
    from core.sim.batch import batchable

    if runs < 2 or not batchable(scenario):
        return 1
    robots = sum(g.size for g in scenario.groups)
    edges = sum(int(g.edges.shape[0]) for g in scenario.groups)
    cap = max(1, BATCH_ROBOTS // max(robots, 1))
    carried = runs * (robots + edges + RUN_BOOKKEEPING) // BATCH_OVERHEAD  # batches the runs' own work carries
    batches = max(-(-runs // cap), min(max(workers, 1), carried, runs), 1)
    size = min(-(-runs // batches), cap)
    if size < 2 or batch_step_work(scenario, size) >= size * step_work(scenario):
        return 1
    return size


@dataclasses.dataclass(frozen=True)
class WorkLimits:
    """Bounds of the work, in robot-evaluations, with the names of the settings that hold them.

    Attributes:
        max_run_work: one run (``Settings.api_max_work``).
        max_step_work: one control step of a run (``Settings.api_max_step_work``): a cancel and the
            wall-clock bound take effect at the next step.
        max_study_work: all the runs of one study together (``Settings.study_max_work``).
    """

    max_run_work: int
    max_step_work: int
    max_study_work: int


@dataclasses.dataclass(frozen=True)
class Refusal:
    """Work over a limit: the setting's name, the work counted, the bound and a sentence saying so."""

    limit: str
    work: int
    bound: int
    message: str

    def as_dict(self) -> dict:
        return {"error": self.message, "limit": self.limit, "work": self.work, "max_work": self.bound}


HINT = "fewer RK4 sub-steps, a shorter duration, or the command line for larger runs"


def check_run(scenario: Scenario, limits: WorkLimits, what: str = "one request") -> Refusal | None:
    """None when one run of ``scenario`` is within ``limits`` (per step and per run), else why not."""
    per_step, work = step_work(scenario), run_work(scenario)
    if work > limits.max_run_work:
        sentence = f"{scenario.n_steps} steps x {cost_sentence(scenario)} = {work:,} robot-evaluations"
        return Refusal("api_max_work", work, limits.max_run_work, f"too much work for {what}: {sentence}; the limit "
                       f"is api_max_work = {limits.max_run_work:,} ({HINT})")  # fmt: skip
    if per_step > limits.max_step_work:
        sentence = f"{cost_sentence(scenario)} = {per_step:,} robot-evaluations"
        return Refusal("api_max_step_work", per_step, limits.max_step_work, f"too much work for one control step: "
                       f"{sentence}; the limit is api_max_step_work = {limits.max_step_work:,} ({HINT})")  # fmt: skip
    return None


def study_work(runs: Sequence[Scenario]) -> int:
    """The work of a study: the sum of its runs' work."""
    return sum(run_work(s) for s in runs)


def check_study(runs: Sequence[Scenario], limits: WorkLimits, what: str = "the study") -> Refusal | None:
    """None when every run of a study and their sum are within ``limits``, else the first limit it breaks.

    Args:
        runs: the programs the study would run, one per run (a repeated one for a study of one program).
        limits: the bounds.
        what: the study's name, for the sentence.
    """
    for k, scenario in enumerate(runs):
        refusal = check_run(scenario, limits, f"run {k + 1} of {what}")
        if refusal is not None:
            return refusal
    total = study_work(runs)
    if total > limits.max_study_work:
        return Refusal("study_max_work", total, limits.max_study_work, f"too much work for {what}: {len(runs)} runs, "
                       f"{total:,} robot-evaluations in all; the limit is study_max_work = "
                       f"{limits.max_study_work:,} (fewer runs, a shorter duration, or the command line)")  # fmt: skip
    return None
