"""Issue 24 items 5 and 6: when repair finds nothing it says in plain words which condition broke, where and
when, in the candidates that came closest, and what to try; every lever it has is named, one that gives no
candidate with the reason; its counter's total never goes down."""

from __future__ import annotations

import numpy as np

from core.files import scenario_file
from core.model.scenario import Swarm
from core.sim.stepper import simulate
from core.studies import repair
from tests.core.studies.test_repair import SQUARE, crossing_document, impossible_document
from tests.helpers import document, group


def small_search(**more):
    return dict(
        budget=300, workers=2, levers=("stagger", "staged", "rate", "params"), stagger_grid=(10.0,),
        staged_fractions=(0.5,), staged_holds=(10.0,), rate_grid=(0.05,), param_grid={"safe_radius": [0.3]}, **more,
    )  # fmt: skip


def test_nothing_found_says_what_broke_where_and_when_the_closest_candidates_and_what_to_try():
    sc = scenario_file.scenario_from_data(impossible_document())
    report = repair.repair(sc, **small_search())
    assert report.needed and not report.fixes and not report.untried, repair.format_report(report)
    text = repair.format_report(report)
    lines = text.splitlines()
    why = next((line for line in lines if line.startswith("why: the program as it is: ")), None)
    assert why is not None, text
    assert "(8) broke" in why and "near x = " in why, why
    at = lines.index("the closest candidates, and what still broke in them:")
    closest = [line for line in lines[at + 1 : at + 4] if line.startswith("  ") and ". " in line]
    assert closest and all("broke" in line or "A6" in line for line in closest), text
    tips = lines[lines.index("what to try:") + 1 :]
    assert any("move the end pictures apart" in tip for tip in tips), text
    # every lever of the search has its line in "Tried:" (staged too: it had candidates here)
    for lever in report.levers:
        assert any(line.startswith(f"  {lever}: ") for line in lines), (lever, text)
    data = report.as_dict()
    assert data["closest"] and data["advice"] and data["closest"][0]["broke"]

    # where: the (8) failure's robot at its time, from a run of the program with its positions kept
    broke = next(m for m in report.original.modes if m.get("ok") is False)["broke"]
    tracking = next((b for b in broke if b["check"] == "(8)"), None)
    assert tracking is not None, broke
    run = simulate(sc)
    try:
        swarm = Swarm.from_scenario(sc)
        robot = [swarm.robot_id(i) for i in range(swarm.n_robots)].index(tracking["robots"][0])
        k = int(np.argmin(np.abs(run.t - tracking["t"])))
        np.testing.assert_allclose(tracking["where"], run.z[k, robot], atol=1e-3)
    finally:
        run.close()


def test_a_barrier_stop_is_said_with_its_robots_and_the_groups_that_meet():
    """The crossing as built steps past the collision barrier: the report says so, names both groups
    and says what to try about their meeting (one lever and tiny grids: nothing holds)."""
    sc = scenario_file.scenario_from_data(crossing_document())
    report = repair.repair(sc, budget=300, workers=2, levers=("params",), param_grid={"epsilon": [0.11]})
    assert not report.fixes, repair.format_report(report)
    text = repair.format_report(report)
    why = next(line for line in text.splitlines() if line.startswith("why: "))
    assert "a barrier stopped the run" in why and "at t = " in why and "near x = " in why, why
    assert "red" in why and "blue" in why
    tip = next(line for line in text.splitlines() if "meet at t = " in line)
    assert "red and blue" in tip or "blue and red" in tip, tip


def test_a_lever_with_no_candidate_is_named_with_the_reason():
    """A smooth path has no step move to stage, and Ts already the grid's shortest leaves no rate to try:
    the report says both, instead of leaving the lever out of "Tried:"."""
    doc = document([group("red", SQUARE, [-4, 0], [4, 0], interpolation="smooth",
                          waypoints=[{"t": 0.0, "at": [-4, 0]}, {"t": 30.0, "at": [4, 0]}]),
                    group("blue", SQUARE, [0, -4], [0, 4], interpolation="smooth",
                          waypoints=[{"t": 0.0, "at": [0, -4]}, {"t": 30.0, "at": [0, 4]}])],
                   duration=60.0)  # fmt: skip
    sc = scenario_file.scenario_from_data(doc)
    why: dict[str, str] = {}
    repair.single_candidates(sc, ["red"], 10.0, levers=("staged", "rate"), rate_grid=(0.2,), why=why)
    assert "red moves on a smooth path" in why["staged"] and "step waypoints" in why["staged"], why
    assert "already as short as the grid goes" in why["rate"], why
    report = repair.Report(repair.Verdict("fails", (), 0.0), [], [], {}, None, 1.0, 1.0, [],
                           levers=("staged", "rate"), not_applicable=why)  # fmt: skip
    summary = report.summary_of_tried()
    assert "staged: not tried: red moves on a smooth path" in summary and "rate: not tried: Ts" in summary


def test_the_counter_total_never_goes_down_when_the_budget_runs_out():
    """[13/22] then [14/14] (the newcomer's trial): the total must not shrink when the budget ends the search."""
    sc = scenario_file.scenario_from_data(impossible_document())
    seen: list[tuple[int, int]] = []
    report = repair.repair(sc, budget=8.0, workers=2, on_result=lambda item, done, total: seen.append((done, total)))
    assert report.untried, "the budget should end this search"
    assert seen and [d for d, _ in seen] == list(range(1, len(seen) + 1))
    totals = [t for _, t in seen]
    assert all(b >= a for a, b in zip(totals, totals[1:], strict=False)), totals
    assert all(t >= d for d, t in seen)
    assert totals[-1] >= len(report.tried) + sum(report.untried.values())


def test_a_margin_of_a_rounding_errors_size_is_said_as_zero():
    from core.studies.repair.report import metres

    assert metres(3.4e-14) == "0" and metres(-1e-12) == "0"  # a mix-up that never happened
    assert metres(0.07482) == "0.07482" and metres(1.2e-6) == "1.2e-06"  # a micrometre is still said
