"""Every preset in scenarios/ is loaded and simulated; the paper's claims are reproduced by running them.

Each preset's description states what a run shows at 10 Hz and in the fine mode; these tests rerun
both and compare, so the record cannot go stale.
"""

from __future__ import annotations

import dataclasses
import re
from functools import cache
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial

from core import checks, run_checks, scenario_file, stepper, summary
from core.model import Integration

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PRESETS = sorted(p.stem for p in SCENARIOS.glob("*.json"))
PAPER = ("experiment", "simulation1", "simulation2", "fig2-crossing", "four-swarms-centre")
STATEMENT = re.compile(r"at 10 Hz \(ZOH\): (?P<zoh>[^.]*)\. Fine mode \(RK4 x(?P<n>\d+)\): (?P<fine>[^.]*)\.")


def load(name: str):
    return scenario_file.load_scenario(SCENARIOS / f"{name}.json")


@cache
def zoh_run(name: str):
    return stepper.simulate(load(name))


def stated(name: str) -> re.Match[str]:
    match = STATEMENT.search(load(name).description)
    assert match, f"{name}: the description must state what a run shows in each mode"
    return match


def test_the_paper_presets_and_the_showcase_are_there():
    assert set(PAPER) <= set(PRESETS)
    showcase = load("stadium-showcase")
    assert sum(g.size for g in showcase.groups) >= 1000 and len(showcase.groups) >= 8


@pytest.mark.parametrize("name", PRESETS)
def test_preset_is_canonical_and_statically_clean(name):
    path = SCENARIOS / f"{name}.json"
    sc = scenario_file.load_scenario(path)
    assert scenario_file.dumps(sc) == path.read_text()  # saving it back changes nothing
    if name in PAPER:
        assert sc.params == type(sc.params)()  # Table 1
    else:  # the showcase: Table 1 but for a realistic sensing radius
        assert dataclasses.replace(sc.params, sense_radius=10.0) == type(sc.params)()
    assert all(g.path.interpolation == "step" for g in sc.groups)  # fixed desired positions
    assert [f for f in checks.static_checks(sc) if f.severity == "violation"] == []


def segments_cross(p1, p2, q1, q2) -> bool:
    def orient(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    return orient(p1, p2, q1) != orient(p1, p2, q2) and orient(q1, q2, p1) != orient(q1, q2, p2)


@pytest.mark.parametrize("name", PRESETS)
def test_preset_is_a_real_crossing(name):
    sc = load(name)
    legs = [(g.start, g.path.points[-1]) for g in sc.groups]
    crossing = [(a, b) for a, b in combinations(range(len(legs)), 2) if segments_cross(*legs[a], *legs[b])]
    assert len(crossing) >= len(sc.groups) - 1, f"{name}: group paths must intersect ({crossing})"
    run = zoh_run(name)
    group_of = run.swarm.group_of
    closest = np.inf
    for z in run.z:
        pairs = scipy.spatial.cKDTree(z).query_pairs(1.0, output_type="ndarray")
        other = pairs[group_of[pairs[:, 0]] != group_of[pairs[:, 1]]]
        if len(other):
            closest = min(closest, float(np.linalg.norm(z[other[:, 0]] - z[other[:, 1]], axis=1).min()))
    assert closest < 1.0, f"{name}: robots of different groups never came within 1 m"


@pytest.mark.parametrize("name", PRESETS)
def test_description_matches_a_fresh_run_at_10_hz(name):
    assert summary.outcome(summary.summarize(zoh_run(name))) == stated(name)["zoh"]


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESETS)
def test_description_matches_a_fresh_run_in_the_fine_mode(name):
    match = stated(name)
    run = stepper.simulate(load(name), integration=Integration(method="rk4", substeps=int(match["n"])))
    assert summary.outcome(summary.summarize(run)) == match["fine"]


@pytest.mark.parametrize("name", ["experiment", "simulation1", "simulation2", "fig2-crossing"])
def test_paper_conditions_hold_at_10_hz(name):
    """The paper's claim, read off the run's own arrays: (6) and (7) throughout, (8) to below 1 %."""
    run = zoh_run(name)
    p = run.scenario.params
    assert run.completed, run.stop
    assert run.mixup.max() < p.epsilon, f"max mix-up {run.mixup.max():.4g}"
    assert run.min_distance.min() > 2 * p.robot_radius, f"min distance {run.min_distance.min():.4g}"
    ratio = run.tracking_error[-1] / run.tracking_error[0]
    assert ratio < 0.01, f"tracking error ends at {100 * ratio:.3g} % of its initial value"
    flags = run_checks.dynamic_checks(run)
    assert not [f for f in flags if f.check in ("A3", "A6")], flags


def test_the_centre_meeting_breaks_at_10_hz_as_described():
    run = zoh_run("four-swarms-centre")
    assert run.stop is not None and run.stop.reason == "barrier"
    assert "four-swarms-centre" in PRESETS and run.t[-1] < run.scenario.duration
