"""massgame repair: levers that change a program, each fix verified by a full run, within a budget."""

from __future__ import annotations

import dataclasses
import multiprocessing
import time

import numpy as np
import pytest
import scipy.spatial

from core.checks.summary import summarize
from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from core.sim.stepper import simulate
from core.studies import repair
from tests.helpers import document, group


def grid(nx: int, ny: int, spacing: float) -> list[list[float]]:
    return [[(i - (nx - 1) / 2) * spacing, (j - (ny - 1) / 2) * spacing] for j in range(ny) for i in range(nx)]


SQUARE = grid(2, 2, 0.5)


def crossing_document(duration: float = 250.0) -> dict:
    """Two 2 x 2 swarms (0.5 m) crossing at the centre at the same time: at 10 Hz the collision barrier
    is stepped past at about t = 24 s; delaying either swarm by 5 s gets them through."""
    return document([group("red", SQUARE, [-4, 0], [4, 0]), group("blue", SQUARE, [0, -4], [0, 4])], duration=duration)


def impossible_document() -> dict:
    """Blue's desired end positions 0.1 m from red's, below 2r = 0.24 m: (7) and (8) cannot both hold."""
    return document([group("red", SQUARE, [-4, 0], [4, 0]), group("blue", SQUARE, [0, -4], [4.1, 0])], duration=60.0)


def holds_from_positions(sc) -> tuple[float, float]:
    """The closest pair over the run and the final tracking error share, from the positions alone."""
    run = simulate(sc)
    try:
        assert run.stop is None, run.stop.message
        closest = min(
            float(scipy.spatial.cKDTree(z).query(z, k=2)[0][:, 1].min()) for z in run.z[:: max(1, len(run.z) // 400)]
        )
        z_d = DesiredTrajectory(sc, Swarm.from_scenario(sc))(float(run.t[-1]))[0]
        final = float(np.sqrt(((run.z[-1] - z_d) ** 2).sum()))
        return closest, final
    finally:
        run.close()


def test_the_crossing_fails_as_built():
    sc = scenario_file.scenario_from_data(crossing_document())
    run = simulate(sc, record=False)
    assert run.stop is not None and run.stop.condition == "collision" and run.stop.t < 40


def test_repair_finds_a_stagger_and_the_fixed_file_holds_from_disk(tmp_path):
    sc = scenario_file.scenario_from_data(crossing_document())
    report = repair.repair(sc, budget=120, workers=2, keep=2, levers=("stagger",))
    assert report.needed and report.fixes, repair.format_report(report)
    best = report.fixes[0]
    assert best.candidate.levers == ("stagger",) and best.verdict.fixed
    change = best.candidate.changes[0]
    assert change.group in ("red", "blue") and change.amount > 0 and change.at == 0.0
    m = best.verdict.margins()
    assert m["max_mixup"] <= m["epsilon"] and m["min_distance"] >= m["collision_distance"]
    # the fix's line in words: its (8) tolerance from when, in the one time format, margins to 4 digits
    line = repair.format_report(report).splitlines()
    said = line[line.index(next(x for x in line if x.startswith("  1. "))) + 1]
    assert f"(8) tolerance: within it from t = {m['converged_t']:.1f} s" in said, said
    assert f"min distance {m['min_distance']:.4g} m" in said, said
    # and, under the fixes, what was tried lever by lever (a newcomer missed the pass-through tried first)
    tried = line[line.index("Tried, lever by lever:") + 1 :]
    assert any(x.startswith("  stagger: ") and "simulated" in x for x in tried), line
    assert m["converged_t"] is not None

    out = tmp_path / "fixed.json"
    scenario_file.save_scenario(report.best, out)
    fixed = scenario_file.load_scenario(out)
    staggered = next(g for g in fixed.groups if g.name == change.group)
    # held at its start until the delay, then the original target; the program that much longer
    np.testing.assert_array_equal(staggered.path.times, [0.0, change.amount])
    np.testing.assert_array_equal(staggered.path.points[0], staggered.start)
    assert fixed.duration == sc.duration + change.amount
    summary = summarize(simulate(fixed, record=False))
    c = summary["conditions"]
    assert c["mixup"]["holds"] and c["min_distance"]["holds"] and c["tracking"]["holds"] and summary["stop"] is None
    assert not summary["flags"]
    closest, final = holds_from_positions(fixed)  # recomputed from the positions, not from the summary
    assert closest > fixed.params.collision_distance and final < 0.05


def test_a_program_no_lever_can_fix_reports_nothing_and_what_was_tried():
    sc = scenario_file.scenario_from_data(impossible_document())
    report = repair.repair(
        sc, budget=120, workers=2, levers=("stagger", "rate", "params"), stagger_grid=(10.0,), rate_grid=(0.05,),
        param_grid={"safe_radius": [0.3]},
    )  # fmt: skip
    assert report.needed and not report.fixes and report.best is None
    assert not report.untried, "the whole (small) search should fit in the budget"
    levers = {t.candidate.levers for t in report.tried}
    assert {("stagger",), ("rate",), ("params",)} <= levers and any(len(x) == 2 for x in levers)
    assert all(t.verdict.status == "fails" for t in report.tried)
    text = repair.format_report(report)
    assert "nothing found" in text
    for said in (
        "stagger: 2 simulated",
        "rate: 1 simulated",
        "Ts 0.05 s: fails",
        "params: 1 simulated",
        "combinations",
        "closer than 2r = 0.24 m",
        "cannot hold together",
    ):
        assert said in text, text


def test_the_budget_is_honoured():
    sc = scenario_file.scenario_from_data(impossible_document())
    start = time.perf_counter()
    report = repair.repair(sc, budget=4.0, workers=2)
    elapsed = time.perf_counter() - start
    assert elapsed < 4.0 + 6.0, elapsed  # pool start and close, and the last runs cancelling themselves
    assert report.untried and sum(report.untried.values()) > 0
    assert "not reached within the budget" in repair.format_report(report)


def test_a_program_that_holds_needs_no_repair():
    doc = document([group("red", SQUARE, [-4, 0], [4, 0])], duration=250.0)
    report = repair.repair(scenario_file.scenario_from_data(doc), budget=60, workers=0)
    assert not report.needed and not report.tried and report.best is None


def test_delay_path_holds_then_shifts_every_later_time():
    sc = scenario_file.scenario_from_data(
        document([group("red", SQUARE, [0, 0], waypoints=[
            {"t": 0.0, "at": [0, 0]}, {"t": 10.0, "at": [2, 0]}, {"t": 30.0, "at": [2, 2]}])], duration=60.0)
    )  # fmt: skip
    g = sc.groups[0]
    assert repair.moves(g.path, g.start) == [10.0, 30.0]
    path = repair.delay_path(g.path, g.start, 10.0, 5.0)
    for t, where in ((9.9, [0, 0]), (14.9, [0, 0]), (15.0, [2, 0]), (34.9, [2, 0]), (35.0, [2, 2])):
        np.testing.assert_array_equal(path.evaluate(t)[0], where)
    smooth = dataclasses.replace(g.path, interpolation="smooth")
    held = repair.delay_path(smooth, g.start, 20.0, 5.0)  # inside the move from (2, 0) to (2, 2)
    middle = smooth.evaluate(20.0)[0]
    for t, where in ((20.0, middle), (24.9, middle), (25.0, middle), (35.0, [2, 2])):
        np.testing.assert_allclose(held.evaluate(t)[0], where, atol=1e-12)
    assert np.all(held.evaluate(22.0)[1] == 0)  # held: v^d = 0
    staged = repair.staged_path(g.path, g.start, 30.0, 0.5, 20.0)
    for t, where in ((29.9, [2, 0]), (30.0, [2, 1]), (49.9, [2, 1]), (50.0, [2, 2])):
        np.testing.assert_array_equal(staged.evaluate(t)[0], where)


def keyed_document() -> dict:
    """Format 2: red moves at t = 15 s, morphs a square into a line over [15, 20] s and back over [38, 40] s."""
    red = group("red", SQUARE, [-4, 0], [4, 0], waypoints=[{"t": 15.0, "at": [4.0, 0.0]}])
    red.pop("formation")
    line = [[-0.75, 0.0], [-0.25, 0.0], [0.25, 0.0], [0.75, 0.0]]
    red["shapes"] = [{"time": 0.0, "morph": 0.0, "points": SQUARE}, {"time": 20.0, "morph": 5.0, "points": line},
                     {"time": 40.0, "morph": 2.0, "points": SQUARE}]  # fmt: skip
    return {**document([red], duration=100.0), "format": "massgame.scenario/2"}


def test_a_stagger_shifts_a_format_2_groups_keys_with_its_path(tmp_path):
    sc = scenario_file.scenario_from_data(keyed_document())
    assert repair.group_moves(sc.groups[0]) == [0.0, 15.0, 38.0]  # the path's moves, then each morph's start
    changed = repair.Candidate((repair.Change("stagger", 10.0, "red", 15.0),)).apply(sc)
    assert [k.time for k in changed.groups[0].keys] == [0.0, 30.0, 50.0]
    assert [k.morph for k in changed.groups[0].keys] == [0.0, 5.0, 2.0]
    assert changed.duration == 110.0
    # Through the file, as `massgame repair --out` writes it: the keys are where the stagger put them.
    scenario_file.save_scenario(changed, tmp_path / "fixed.json")
    back = scenario_file.load_scenario(tmp_path / "fixed.json")
    assert [(k.time, k.morph) for k in back.groups[0].keys] == [(0.0, 0.0), (30.0, 5.0), (50.0, 2.0)]
    # sigma(t) follows: the line is reached at 30 s (not 20), and the morph back starts at 48 s.
    from core.geometry.storyboard import Formation

    before, after = Formation(sc, Swarm.from_scenario(sc)), Formation(back, Swarm.from_scenario(back))
    np.testing.assert_allclose(after(30.0)[0], before(20.0)[0], atol=1e-12)
    np.testing.assert_allclose(after(24.0)[0], before(15.0)[0], atol=1e-12)  # the morph starts at 25 s now
    np.testing.assert_allclose(after(49.0)[0], before(39.0)[0], atol=1e-12)
    at_start = repair.Candidate((repair.Change("stagger", 10.0, "red", 0.0),)).apply(sc)
    assert [k.time for k in at_start.groups[0].keys] == [0.0, 30.0, 50.0]  # key 0 stays the picture at t = 0


@pytest.mark.parametrize(
    "text, message",
    [
        ("R_safe=0.3", "expected LO:HI or LO:HI:COUNT"),
        ("R_safe", "expected NAME=LO:HI"),
        ("R_safe=0.6:0.3", "LO <= HI"),
        ("speed=1:2", "unknown parameter 'speed'"),
        ("control_period=0.01:0.1", "rate lever"),
    ],
)
def test_bad_param_bounds_say_what_is_wrong(text, message):
    sc = scenario_file.scenario_from_data(crossing_document())
    with pytest.raises(repair.RepairError, match=message):
        repair.parse_param(text, sc.params)


def test_param_bounds_give_the_grid():
    sc = scenario_file.scenario_from_data(crossing_document())
    assert repair.parse_param("R_safe=0.3:0.6", sc.params) == ("safe_radius", [0.3, 0.4, 0.5, 0.6])
    assert repair.parse_param("c2v=0.0001:0.0002:2", sc.params) == ("c2v", [0.0001, 0.0002])


def test_repair_on_a_dask_local_cluster():
    distributed = pytest.importorskip("dask.distributed")
    sc = scenario_file.scenario_from_data(crossing_document())
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, host="127.0.0.1", dashboard_address=None, protocol="tcp"
    ) as cluster:
        report = repair.repair(
            sc, budget=120, dask=cluster.scheduler_address, levers=("stagger",), stagger_grid=(5.0,), keep=1
        )
    assert report.fixes and report.fixes[0].candidate.changes[0].amount == 5.0
    assert report.best is not None and report.best.duration == sc.duration + 5.0


@pytest.mark.parametrize("batch", [1, None])
def test_cancel_stops_the_search_without_waiting_for_the_runs_in_flight(batch):
    """One run a simulation and in batches (the default): a batch's results come together, so the cancel,
    asked at the first result, comes after a whole batch's; the pairs are never reached."""
    sc = scenario_file.scenario_from_data(impossible_document())
    asked: list[float] = []
    total: list[int] = []
    before = {p.pid for p in multiprocessing.active_children()}

    def cancelled() -> bool:
        return bool(asked) and time.perf_counter() >= asked[0]

    def on_result(item, done, queued):
        if not asked:
            asked.append(time.perf_counter())
            total.append(queued)

    report = repair.repair(sc, budget=120, workers=2, on_result=on_result, cancelled=cancelled, batch=batch)
    stopped = time.perf_counter() - asked[0]
    assert report.cancelled and stopped < 3.0, stopped
    left = [p.pid for p in multiprocessing.active_children() if p.pid not in before]
    assert not left, f"worker processes {left} still run after the cancelled search returned"
    most = 10 if batch == 1 else total[0]  # batched: the batches in flight may all have finished by the cancel
    assert len(report.tried) < most and report.untried.get("combinations"), (len(report.tried), report.untried)
    assert "cancelled after" in repair.format_report(report)


def test_the_rate_grid_is_run_through_even_once_cheaper_fixes_are_found():
    sc = scenario_file.scenario_from_data(crossing_document())
    report = repair.repair(
        sc, budget=120, workers=2, keep=1, levers=("stagger", "rate"), stagger_grid=(5.0,), rate_grid=(0.05,)
    )
    assert report.fixes[0].candidate.levers == ("stagger",)
    rates = [t for t in report.tried if t.candidate.levers == ("rate",)]
    assert len(rates) == 1 and rates[0].verdict.status in ("fix", "fails")
    assert f"control rate alone: Ts 0.05 s {rates[0].verdict.status}" in repair.format_report(report)


def test_fixes_ranked_by_robustness_get_reproducible_shares_and_the_more_robust_comes_first():
    from core.control.perception import Perturbation
    from core.studies import robustness

    sc = scenario_file.scenario_from_data(crossing_document())
    report = repair.repair(sc, budget=120, workers=2, keep=4, levers=("stagger",), stagger_grid=(5.0, 20.0))
    assert len(report.fixes) == 4, repair.format_report(report)
    by_cost = [t.candidate for t in sorted(report.fixes, key=lambda t: t.cost)]
    noise = Perturbation(sense_position=0.005)  # each robot sees the others 5 mm off, afresh every period
    repair.rank_by_robustness(sc, report, noise, runs=4, seed=1, workers=2, keep=4, rank="robustness")
    assert report.rank == "robustness" and report.robustness["runs"] == 4
    facts = [t.robustness for t in report.fixes]
    assert all(f is not None and f["started"] == 4 and 0 <= f["held"] <= 4 for f in facts)
    for f in facts:
        low, high = f["wilson_95"]
        assert low <= f["share"] <= high and (low, high) == robustness.wilson_interval(f["held"], 4)
    # ordered by share, then cost; at this seed a 5 s stagger loses runs at the barrier, a 20 s one none
    keys = [(-t.robustness["share"], t.cost) for t in report.fixes]
    assert keys == sorted(keys)
    assert {t.candidate for t in report.fixes} == set(by_cost)
    assert report.fixes[0].candidate.changes[0].amount == 20.0 and report.fixes[0].robustness["share"] == 1.0
    assert min(f["share"] for f in facts) < 1.0, "a perturbation that separates the fixes"
    assert [t.candidate for t in report.fixes] != by_cost
    # the best written is the first of the ranking, and its report lines say so
    assert report.best.duration == sc.duration + 20.0
    text = repair.format_report(report)
    assert "most robust first, then cheapest" in text and "perturbed runs" in text and "95 % Wilson" in text
    # the same seed gives the same runs: a 5 s stagger's study again, row for row
    weak = next(t for t in report.fixes if t.robustness["share"] < 1.0)
    again, rows = robustness.run_study(weak.candidate.apply(sc), noise, runs=4, seed=1, workers=2)
    assert again["shares"]["all"]["held"] == weak.robustness["held"]
    assert again["stops"] == weak.robustness["stops"]
