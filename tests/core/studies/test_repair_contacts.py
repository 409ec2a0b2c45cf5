"""Issue 24, newcomer round 6, item 1: "Find a fix" on letters that start overlapping found nothing in 149
candidates and its "what to try" never said that the groups start inside R_safe of each other, which no
lever of the search changes. The no-fix words now say it first: the groups, the time, the distance and the
designer's field to change, in the text and the JSON of ``massgame repair`` (the Repair tab shows the text)."""

from __future__ import annotations

import pytest

from core.files import scenario_file
from core.studies import repair
from core.studies.repair.contacts import contacts, contacts_advice
from tests.core.studies.test_repair import SQUARE
from tests.helpers import document, group


def letters(second_start=(4.0, 0.0)) -> dict:
    """The newcomer's program: "HI" and "OK" of 12 robots at 1 m spacing side by side, crossing; group1/6 and
    group2/4 start 0.342 m apart, inside R_safe = 0.36 m."""
    x, y = second_start

    def lettered(name, text, start, goal):
        return {"name": name, "start": list(start), "graph": "delaunay",
                "shapes": [{"time": 0.0, "morph": 0.0, "text": {"text": text, "spacing": 1.0, "count": 12}}],
                "path": {"interpolation": "smooth", "waypoints": [{"t": 0.0, "at": list(start)},
                                                                  {"t": 30.0, "at": list(goal)}]}}  # fmt: skip

    return {"format": "massgame.scenario/2", "name": "hi-ok", "duration": 60.0, "settle_time": 20.0,
            "groups": [lettered("group1", "HI", (0.0, 0.0), (10.0, 0.0)),
                       lettered("group2", "OK", (x, y), (x - 10.0, y))]}  # fmt: skip


def test_letters_that_start_overlapping_are_said_first_with_groups_time_distance_and_field():
    sc = scenario_file.scenario_from_data(letters())
    report = repair.repair(sc, budget=120, workers=1, levers=("stagger",), stagger_grid=(10.0,))
    assert not report.fixes, repair.format_report(report)
    lines = repair.format_report(report).splitlines()
    first = lines[lines.index("what to try:") + 1]
    assert first.startswith("  - group1 and group2 start overlapping: group1/6 and group2/4 are 0.34 m apart at "
                            "t = 0.0 s, inside R_safe = 0.36 m"), first  # fmt: skip
    assert "Start x, y (m)" in first and "Groups tab" in first, first
    data = report.as_dict()
    assert data["advice"][0] == first[len("  - ") :]
    (c,) = data["contacts"]
    assert c["kind"] == "safe" and c["groups"] == ["group1", "group2"] and c["t"] == 0.0 and c["picture"] is None
    assert c["robots"] == ["group1/6", "group2/4"] and c["distance"] == pytest.approx(0.3423, abs=1e-4)


def test_a_picture_that_lands_on_another_group_is_said_with_its_time_and_fields():
    """Red's second picture, due at t = 20 s, is placed 0.2 m beside blue's robots (blue stands still there)."""
    red = group("red", SQUARE, [-6.0, 0.0], waypoints=[{"t": 0.0, "at": [-6.0, 0.0]}, {"t": 20.0, "at": [0.7, 0.0]}])
    red["shapes"] = [{"time": 0.0, "morph": 0.0, "points": SQUARE}, {"time": 20.0, "morph": 5.0, "points": SQUARE}]
    red.pop("formation")
    blue = group("blue", SQUARE, [0.0, 0.0])
    blue["shapes"] = [{"time": 0.0, "morph": 0.0, "points": blue.pop("formation")}]
    doc = dict(document([red, blue], duration=40.0), format="massgame.scenario/2")
    found = contacts(scenario_file.scenario_from_data(doc))
    safe = [c for c in found if c["kind"] == "safe"]
    assert len(safe) == 1 and safe[0]["t"] == 20.0 and safe[0]["picture"] == ["red", 1], found
    assert safe[0]["distance"] == pytest.approx(0.2, abs=1e-9) and safe[0]["pairs"] == 2, safe
    (said,) = contacts_advice(safe, [])
    assert said.startswith("red and blue, when red's picture 1 is due (t = 20.0 s), are overlapping: "), said
    assert "0.20 m apart" in said and "Shape spacing (m)" in said and "Reached at (s)" in said, said


def test_groups_closer_than_r_sense_are_said_only_where_a_failure_follows():
    """The paper's simulation1 starts every pair of its groups within R_sense = 10 m and holds: closer than
    R_sense alone is no cause. It is said when a failure of one of the two groups follows within 5 s."""
    sc = scenario_file.scenario_from_data(letters(second_start=(9.0, 0.0)))
    found = contacts(sc)
    assert [c["kind"] for c in found] == ["sense"] and found[0]["t"] == 0.0, found
    early = [{"check": "A3", "t": 0.1, "robots": ["group1/0"], "where": None, "text": "A3"}]
    late = [{"check": "A3", "t": 12.0, "robots": ["group1/0"], "where": None, "text": "A3"}]
    (said,) = contacts_advice(found, early)
    assert said.startswith("group1 and group2 start closer than R_sense = 10 m: "), said
    assert "R_sense (m) (Parameters tab" in said and "Start x, y (m)" in said, said
    assert contacts_advice(found, late) == []
    preset = scenario_file.load_scenario("scenarios/simulation1.json")
    assert {c["kind"] for c in contacts(preset)} == {"sense"}
