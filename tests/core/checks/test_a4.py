"""A4 over every pair of robots of a group, not only graph neighbours, and the warning for desired
end positions of different groups inside R_safe (issue 12, point 8)."""

from __future__ import annotations

import itertools
import re

import numpy as np

from core.checks import static
from core.model.scenario import Swarm
from tests.helpers import TRIANGLE, group, scenario

R_SAFE = 0.36


def flags_of(sc, check):
    return [f for f in static.static_checks(sc) if f.check == check]


def test_a4_flags_a_ring_whose_non_adjacent_robots_are_too_close():
    # A rhombus walked as a ring: every ring edge is 0.4 m (> R_safe), but robots 1 and 3, not
    # neighbours on the graph, are 0.3 m apart in the desired formation.
    rhombus = [[-0.371, 0.0], [0.0, 0.15], [0.371, 0.0], [0.0, -0.15]]
    sc = scenario([group("a", rhombus, [0, 0], graph="ring"), group("b", TRIANGLE, [4, 0])])
    edges = Swarm.from_scenario(sc).edges
    ring = {tuple(sorted(e)) for e in edges.tolist() if max(e) < 4}
    assert ring == {(0, 1), (1, 2), (2, 3), (0, 3)}
    a4 = flags_of(sc, "A4")
    assert len(a4) == 1 and a4[0].severity == "violation"
    assert set(a4[0].robots) == {"a/1", "a/3"}
    assert abs(a4[0].value - 0.3) < 1e-12
    assert "a/1 - a/3 (0.3 m)" in a4[0].detail and a4[0].detail.startswith("1 pair(s)")


def test_a4_finds_exactly_the_same_group_pairs_within_r_safe():
    rng = np.random.default_rng(12)
    for trial in range(20):
        n = int(rng.integers(3, 25))
        formation = rng.uniform(-1.5, 1.5, size=(n, 2))
        other = rng.uniform(-1.5, 1.5, size=(5, 2))  # overlaps group a's offsets: must not count
        sc = scenario([group("a", formation, [0, 0], graph="path"), group("b", other, [20, 0], graph="path")])
        expected = {
            (i, j)
            for i, j in itertools.combinations(range(n), 2)
            if np.linalg.norm(formation[i] - formation[j]) <= R_SAFE
        }
        expected |= {
            (n + i, n + j)
            for i, j in itertools.combinations(range(5), 2)
            if np.linalg.norm(other[i] - other[j]) <= R_SAFE
        }
        a4 = flags_of(sc, "A4")
        if not expected:
            assert a4 == [], trial
            continue
        assert len(a4) == 1, trial
        assert int(re.match(r"(\d+) pair", a4[0].detail).group(1)) == len(expected), trial
        swarm = Swarm.from_scenario(sc)
        assert set(a4[0].robots) == set(swarm.robot_ids(sorted({r for p in expected for r in p}))), trial
        sigma = np.vstack([formation, other])
        closest = min(np.linalg.norm(sigma[i] - sigma[j]) for i, j in expected)
        assert abs(a4[0].value - closest) < 1e-12, trial


def test_desired_end_positions_of_two_groups_inside_r_safe_warn_that_a6_cannot_hold():
    # b ends 0.5 m above a: a/2 (5, 5.35) is 0.304 m from b/0 (4.7, 5.3) and from b/1 (5.3, 5.3).
    sc = scenario([group("a", TRIANGLE, [0, 0], [5, 5]), group("b", TRIANGLE, [3, 0], [5, 5.5])], duration=10.0)
    a6 = flags_of(sc, "A6")
    assert len(a6) == 1 and a6[0].severity == "warning"
    assert set(a6[0].robots) == {"a/2", "b/0", "b/1"}
    assert abs(a6[0].value - np.hypot(0.3, 0.05)) < 1e-12
    assert "a/2 - b/0" in a6[0].detail and "a/2 - b/1" in a6[0].detail
    assert flags_of(sc, "A4") == []


def test_end_positions_are_those_at_the_end_of_the_run():
    # The same close spot visited at t = 0..5, then left: no warning. Arriving there late: warned.
    visit = [{"t": 0.0, "at": [5.0, 5.5]}, {"t": 5.0, "at": [9.0, 5.5]}]
    sc = scenario([group("a", TRIANGLE, [0, 0], [5, 5]), group("b", TRIANGLE, [3, 0], waypoints=visit)])
    assert flags_of(sc, "A6") == []
    late = [{"t": 0.0, "at": [9.0, 5.5]}, {"t": 8.0, "at": [5.0, 5.5]}]
    sc = scenario([group("a", TRIANGLE, [0, 0], [5, 5]), group("b", TRIANGLE, [3, 0], waypoints=late)])
    assert len(flags_of(sc, "A6")) == 1
