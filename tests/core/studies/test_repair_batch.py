"""Repair's candidates verified in batches (issue 25): each batched verdict is the one the candidate gets alone,
and ``--batch 1`` and ``--batch N`` try the same candidates, in the same order, with the same verdicts."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import core
from core.files import scenario_file
from core.model.scenario import Integration
from core.sim.batch import share_key
from core.studies import repair
from core.studies.repair import batching
from core.studies.repair.batching import InOrder
from core.studies.repair.candidates import pass_through_made, pass_through_task, single_candidates
from core.studies.repair.changes import Candidate, Change, settle_follow_up
from core.studies.repair.verify import verification_modes, verify, verify_batch
from core.studies.runner import InlineRunner
from tests.core.studies.test_repair import crossing_document

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


def without_wall(verdict) -> tuple:
    return verdict.status, verdict.modes


def candidates(sc) -> list[Candidate]:
    """A fix (red 5 s later), failures (R_sense 2 m: not at the places at the end; R_safe 0.3 m: a formation
    barrier) and the program as it is (a collision barrier at t = 24 s); the runs of different lengths."""
    return [
        Candidate((Change("stagger", 5.0, "red", 0.0),)),
        Candidate((Change("params", 2.0, name="sense_radius", before=sc.params.sense_radius),)),
        Candidate((Change("params", 0.3, name="safe_radius", before=sc.params.safe_radius),)),
        Candidate(()),
    ]


def test_a_batch_gives_each_candidate_the_verdict_it_gets_alone():
    sc = scenario_file.scenario_from_data(crossing_document())
    documents = [scenario_file.to_document(c.apply(sc)) for c in candidates(sc)]
    documents.append(documents[-1])  # the same program twice
    modes = [{"method": "zoh", "substeps": 1}, {"method": "rk4", "substeps": 2}]  # the fix is run in RK4 too
    zoh = Integration(method="zoh", substeps=1)
    keys = {share_key(dataclasses.replace(scenario_file.scenario_from_data(d), integration=zoh)) for d in documents}
    assert len(keys) == 1 and None not in keys  # one batch: every candidate's ZOH run stepped together
    allowed: list[str] = []
    batched = verify_batch(documents, modes, allowed, deadline=float("inf"))
    alone = [verify(d, modes, allowed, float("inf")) for d in documents]
    assert [v.status for v in alone] == ["fix", "fails", "fails", "fails", "fails"]
    assert len(alone[0].modes) == 2 and alone[1].modes[0]["broke"][0]["where"] is not None  # where it broke
    assert [without_wall(v) for v in batched] == [without_wall(v) for v in alone]


def test_batch_1_and_batched_try_the_same_candidates_and_find_the_same_fixes():
    sc = scenario_file.scenario_from_data(crossing_document())
    options = {
        "levers": ("stagger", "params", "rate"),
        "stagger_grid": (0.5, 5.0, 10.0),
        "rate_grid": (0.05,),
        "keep": 1,
        "budget": 600,
    }  # the rate candidate (never skipped) is sent after the cheaper staggers, its result taken in order

    listed: dict[str, list] = {}

    def search(name, **where):
        seen = listed.setdefault(name, [])  # what the designer lists as the search goes (its on_result)
        report = repair.repair(sc, **options, **where, on_result=lambda t, done, total: seen.append(
            (t.candidate, t.verdict.fixed, done)))  # fmt: skip
        return report, [(t.candidate, t.cost, without_wall(t.verdict)) for t in report.tried]

    one, tried_one = search("one", workers=0, batch=1)  # one candidate at a time, in this process: the rule itself
    many, tried_many = search("many", workers=2, batch=6)
    assert many.batch == (6, 6) and one.batch == (1, 1)
    assert tried_many == tried_one
    # the fixes are reported as they are taken, the same ones at the same step of the search in both modes, the
    # first before the search ends (the designer lists it then, the search going on for cheaper ones)
    assert listed["many"] == listed["one"]
    first_fix = next(done for _c, fixed, done in listed["one"] if fixed)
    assert first_fix < len(tried_one)
    # the order the runs are sent in changes when results come, never what is tried: rate candidates first too
    first = batching.RATES_AFTER_CHEAPER
    try:
        batching.RATES_AFTER_CHEAPER = not first
        again, tried_again = search("again", workers=2, batch=6)
    finally:
        batching.RATES_AFTER_CHEAPER = first
    assert tried_again == tried_one and listed["again"] == listed["one"]
    assert [t.candidate for t in many.fixes] == [t.candidate for t in one.fixes]
    assert [t.candidate.levers for t in one.fixes] == [("stagger",), ("rate",)]  # red 0.5 s later; Ts 0.05 s
    assert (many.skipped, many.untried) == (one.skipped, one.untried) and one.skipped > 0  # the bound applied


def stage_of(sc, queue, batch: int, window: int = 2) -> InOrder:
    """A stage of the search over ``queue`` (nothing sent yet), on a runner that keeps ``window`` tasks in flight."""
    runner = InlineRunner()
    runner.window = window
    modes = verification_modes(sc)
    return InOrder(sc, queue, runner, modes, [], float("inf"), batch, lambda: math.inf, lambda _t: None)


def sent(stage: InOrder) -> list[list[int]]:
    """The tasks ``stage`` would send, in order, each taken as sent (none run)."""
    tasks = []
    while chosen := stage.next_task():
        stage.submitted.update(chosen)
        tasks.append(chosen)
    return tasks


def test_the_candidates_cheaper_than_every_rate_go_first_then_the_longest_rate_then_the_rest_in_cost_order():
    sc = scenario_file.scenario_from_data(crossing_document())
    singles = single_candidates(sc, ["red", "blue"], 24.0, levers=("stagger", "rate", "params"),
                                stagger_grid=(5.0, 10.0), rate_grid=(0.05, 0.02))  # fmt: skip
    rates = [i for i, c in enumerate(singles) if c.levers == ("rate",)]
    assert [singles[i].changes[0].amount for i in rates] == [0.05, 0.02] and rates[0] > 0  # cost order: 20 Hz first
    cheap = [i for i in range(rates[0])]  # the staggers and the smaller parameter changes: cost under 1
    dear = [i for i in range(rates[0] + 1, len(singles)) if i not in rates]  # R_sense to 0.25 and 0.15 of it
    assert cheap and dear
    for batch in (1, 6):
        tasks = sent(stage_of(sc, singles, batch))
        order = [i for task in tasks for i in task]
        k = len(cheap)
        assert order[:k] == cheap  # in cost order, before any rate candidate
        assert order[k : k + 2] == [rates[1], rates[0]] and [rates[1]] in tasks and [rates[0]] in tasks  # Ts 0.02
        # s (12,500 steps), then 0.05 s, each alone at its Ts
        assert order[k + 2 :] == dear  # the others in cost order
    first = batching.RATES_AFTER_CHEAPER
    try:
        batching.RATES_AFTER_CHEAPER = False  # as before: the rate candidates first
        tasks = sent(stage_of(sc, singles, 1))
    finally:
        batching.RATES_AFTER_CHEAPER = first
    assert tasks[:2] == [[rates[1]], [rates[0]]]


def test_a_stage_batches_shrink_towards_its_end_so_both_workers_finish_together():
    sc = scenario_file.scenario_from_data(crossing_document())
    queue = [Candidate((Change("stagger", float(s), "red", 0.0),)) for s in range(1, 41)]  # 40 sharing one key
    sizes = [len(task) for task in sent(stage_of(sc, queue, batch=40))]
    assert sizes == [10, 8, 8, 7, 4, 2, 1]  # a half of a worker's part of those left, 8 at least while each worker
    # can have 8, then what is left split over the workers: no worker waits for the other's one large batch
    assert [len(task) for task in sent(stage_of(sc, queue, batch=4))] == [4] * 9 + [2, 1, 1]  # --batch N: N at most


def test_a_candidate_failing_by_8_alone_is_tried_again_longer_next_in_every_batch_size():
    """The crossing cut to 170 s: red 5 s later gets through, but the robots have not settled into their places
    ((8)) by the end; the same with 60 s more at the end holds. It is tried right after (a follow-up), in the
    same place for one candidate at a time and for batches on two workers."""
    sc = scenario_file.scenario_from_data(crossing_document(duration=170.0))
    options = {"levers": ("stagger",), "stagger_grid": (5.0,), "keep": 1, "budget": 600}
    one = repair.repair(sc, **options, workers=0, batch=1)
    many = repair.repair(sc, **options, workers=2, batch=4)
    tried = [(t.candidate.describe(), t.verdict.status) for t in one.tried]
    assert tried[:2] == [
        ("stagger red: hold at t = 0.0 s, start its move 5 s later (program 5 s longer)", "fails"),
        ("stagger red: hold at t = 0.0 s, start its move 5 s later; 60 s more at the end for the robots to settle "
         "into their places ((8)) (program 65 s longer)", "fix"),
    ]  # fmt: skip
    assert [(t.candidate, without_wall(t.verdict)) for t in many.tried] == [
        (t.candidate, without_wall(t.verdict)) for t in one.tried
    ]
    assert [t.candidate for t in many.fixes] == [t.candidate for t in one.fixes]
    assert one.best is not None and one.best.duration == 235.0
    broke = one.tried[0].verdict.modes[0]["broke"]
    assert [b["check"] for b in broke] == ["(8)"]  # (6), (7) held, no stop: only not settled by the end


def test_a_candidates_run_ends_once_it_raises_a_check_no_fix_raises_in_a_batch_as_alone():
    """four-swarms-centre: the four swarms one after another, 45 s apart, raise A5 at t = 137 s (a barrier would
    stop them at 140 s); Ts 0.01 s raises A5 at t = 30.2 s of 200 (its 20,000 steps are the search's longest run).
    Asked to (a candidate's runs), each ends there, failing, with the same verdict in a batch as alone; a run that
    raises nothing of the kind (R_sense 10 -> 5 m: (8) alone, which a settle follow-up needs) runs to its end."""
    sc = core.load_scenario(SCENARIOS / "four-swarms-centre.json")
    modes = verification_modes(sc)
    singles = single_candidates(sc, ["red", "blue", "green", "orange"], 18.0, levers=("stagger", "params"))
    chain = next(c for c in singles if len(c.changes) == 3 and c.changes[0].amount == 45.0
                 and c.changes[0].group == "green")  # fmt: skip
    sense = next(c for c in singles if c.levers == ("params",) and c.changes[0].amount == 5.0)
    documents = [scenario_file.to_document(c.apply(sc)) for c in (chain, sense)]
    batched = verify_batch(documents, modes, [], float("inf"), True)
    alone = [verify(d, modes, [], float("inf"), True) for d in documents]
    assert [without_wall(v) for v in batched] == [without_wall(v) for v in alone]
    ended, through = alone[0].modes[0], alone[1].modes[0]
    assert alone[0].status == "fails" and 136.0 < ended["ended_t"] < 138.0 and ended["stop"] is None
    assert [b["check"] for b in ended["broke"]] == ["A5"] and "A6" not in ended["checks"]  # A6: only the end shows
    assert "ended_t" not in through and [b["check"] for b in through["broke"]] == ["(8)"]
    assert settle_follow_up(sense, alone[1]) is not None and settle_follow_up(chain, alone[0]) is None
    full = verify(documents[0], modes, [], float("inf"))  # not asked (the program as it is): to its barrier
    assert full.status == "fails" and full.modes[0]["stop_t"] > 139.0
    rate = Candidate((Change("rate", 0.01, before=0.1),))
    fast = verify(scenario_file.to_document(rate.apply(sc)), modes, [], float("inf"), True)
    assert fast.status == "fails" and 30.0 < fast.modes[0]["ended_t"] < 30.5


def test_the_pass_through_plan_runs_as_a_task_while_the_other_candidates_are_sent_and_takes_its_place_first():
    """The pass-through's plan is a task on the runner (``candidates.pass_through_task``), not a wait before any run:
    the stage sends the other candidates meanwhile but takes none until the plan's candidate is in its place in
    cost order; the search tries the candidates in the order of ``single_candidates`` in both modes."""
    from concurrent.futures import Future

    from tests.core.studies.test_repair_passthrough import letters

    drawn = letters(60.0)
    groups = ["red", "green"]
    everything = single_candidates(drawn, groups, 20.0, levers=("pass-through", "stagger"), stagger_grid=(5.0, 10.0))
    assert everything[0].levers == ("pass-through",)
    rest = everything[1:]
    stage = stage_of(drawn, list(rest), batch=1)
    plan: Future = Future()
    stage.wait_for(plan, lambda result: result[0])
    first = stage.next_task()
    assert first == [0]  # the others' runs go while the plan is made
    stage.submitted.update(first)
    stage.results[0] = verify(scenario_file.to_document(rest[0].apply(drawn)), verification_modes(drawn), [],
                              float("inf"))  # fmt: skip
    stage.settle()
    assert stage.done == 0  # nothing taken while a candidate may still come before it
    made = pass_through_made(pass_through_task(scenario_file.to_document(drawn)))
    assert [c.levers for c in made[0]] == [("pass-through",)]
    plan.set_result(made)
    stage.insert(stage.waiting.pop(plan)(plan.result()))
    assert [stage.queue[i] for i in stage.order] == everything
    options = {"levers": ("pass-through", "stagger"), "stagger_grid": (5.0,), "keep": 1, "budget": 600}
    one = repair.repair(drawn, **options, workers=0, batch=1)
    many = repair.repair(drawn, **options, workers=2, batch=4)
    assert one.tried[0].candidate.levers == ("pass-through",) and one.fixes
    assert [(t.candidate, without_wall(t.verdict)) for t in many.tried] == [
        (t.candidate, without_wall(t.verdict)) for t in one.tried
    ]
