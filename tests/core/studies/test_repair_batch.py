"""Repair's candidates verified in batches (issue 25): each batched verdict is the one the candidate gets alone,
and ``--batch 1`` and ``--batch N`` try the same candidates, in the same order, with the same verdicts."""

from __future__ import annotations

import dataclasses

from core.files import scenario_file
from core.model.scenario import Integration
from core.sim.batch import share_key
from core.studies import repair
from core.studies.repair.changes import Candidate, Change
from core.studies.repair.verify import verify, verify_batch
from tests.core.studies.test_repair import crossing_document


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
    options = {"levers": ("stagger", "params"), "stagger_grid": (0.5, 5.0, 10.0), "keep": 1, "budget": 600}

    def search(**where):
        report = repair.repair(sc, **options, **where)
        return report, [(t.candidate, t.cost, without_wall(t.verdict)) for t in report.tried]

    one, tried_one = search(workers=0, batch=1)  # one candidate at a time, in this process: the rule itself
    many, tried_many = search(workers=2, batch=6)
    assert many.batch == (6, 6) and one.batch == (1, 1)
    assert tried_many == tried_one
    assert [t.candidate for t in many.fixes] == [t.candidate for t in one.fixes] and len(one.fixes) == 1
    assert (many.skipped, many.untried) == (one.skipped, one.untried) and one.skipped > 0  # the bound applied
