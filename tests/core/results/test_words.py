"""core.results.words: one way to write a moment of a run, to 0.1 s, and the repair candidates' descriptions
written with it (issue 24, newcomer round 7, item 3: "stagger red: hold at t = 0 s")."""

from __future__ import annotations

import re

import pytest

from core.results import words
from core.studies.repair.changes import Change

MOMENT = re.compile(r"t = (\d+\.\d)(?:, \d+\.\d)* s")
"""A moment (or several) as the designer and the command line write it."""


def test_several_times_are_written_to_a_tenth_in_one_unit():
    assert words.times([35.7, 36.14, 170, 220]) == "t = 35.7, 36.1, 170.0, 220.0 s"
    assert words.seconds_list([0.04, -0.04]) == "0.0, 0.0 s"  # never "-0.0"
    assert words.times([]) == "" and words.seconds_list([]) == ""
    assert MOMENT.fullmatch(words.times([1, 2.25]))


@pytest.mark.parametrize("change", [
    Change("stagger", 5.0, group="red", at=0.0),
    Change("stagger", 5.0, group="red", at=12.0, until=40.0),
    Change("staged", 10.0, group="red", at=3.0, fraction=0.5),
    Change("staged", 10.0, group="red", at=3.0, fraction=0.5, until=90.0),
])  # fmt: skip
def test_a_repair_candidates_description_writes_its_moments_to_a_tenth(change):
    said = change.describe()
    moments = re.findall(r"t = [^,;)]*? s\b", said)
    assert moments, said
    assert all(MOMENT.fullmatch(m) for m in moments), (said, moments)
