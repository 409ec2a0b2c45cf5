"""Scenarios built to violate each assumption are flagged for it, with the right robots and times."""

from __future__ import annotations

import numpy as np
import scipy.spatial

from core.checks import dynamic, static
from core.sim import stepper
from tests import preset_claims as claims
from tests.helpers import TRIANGLE, group, scenario


def flags_of(flags, check):
    return [f for f in flags if f.check == check]


def test_clean_crossing_has_no_static_flags():
    sc = scenario([group("a", TRIANGLE, [0, 0], [3, 3]), group("b", TRIANGLE, [3, 0], [0, 3])])
    assert static.static_checks(sc) == []


def test_a1_overlap_at_start_names_the_pair():
    sc = scenario([group("a", TRIANGLE, [0, 0]), group("b", TRIANGLE, [0.1, 0.0])])
    a1 = flags_of(static.static_checks(sc), "A1")
    assert len(a1) == 1
    assert set(a1[0].robots) == {"a/0", "a/1", "a/2", "b/0", "b/1", "b/2"}
    assert a1[0].value < 0.24 and "overlap" in a1[0].detail


def test_a1_mixup_at_start_names_the_displaced_robot():
    start = np.array(TRIANGLE) + [5.0, 5.0]
    start[2] += [0.0, 0.08]  # two graph neighbours each see 0.08: sum 0.16 > eps at robot 2
    sc = scenario([group("a", TRIANGLE, [5, 5], initial_positions=start.tolist())])
    a1 = flags_of(static.static_checks(sc), "A1")
    assert len(a1) == 1 and "a/2" in a1[0].robots
    assert abs(a1[0].value - 0.16) < 1e-9


def test_a2_unbounded_initial_velocity():
    sc = scenario([group("a", TRIANGLE, [0, 0], initial_velocities=[[1e9, 0], [0, 0], [0, 0]])])
    a2 = flags_of(static.static_checks(sc), "A2")
    assert len(a2) == 1 and a2[0].robots == ("a/0",)


def test_a4_short_graph_edge():
    formation = [[0.0, 0.0], [0.3, 0.0], [0.0, 1.0]]  # robots 0 and 1 are 0.3 m apart < R_safe 0.36
    sc = scenario([group("a", formation, [0, 0], graph="complete")])
    a4 = flags_of(static.static_checks(sc), "A4")
    assert len(a4) == 1 and set(a4[0].robots) == {"a/0", "a/1"}
    assert abs(a4[0].value - 0.3) < 1e-12


def test_radii_guideline_warning_is_a_warning():
    sc = scenario([group("a", TRIANGLE, [0, 0])], params={"safe_radius": 0.2})
    radii = flags_of(static.static_checks(sc), "radii")
    assert len(radii) == 1 and radii[0].severity == "warning"


def test_a3_moving_target_during_interaction_flags_only_the_moving_robots():
    # Group b holds still; group a moves past it on a smooth path between t = 0 and t = 30.
    moving = [{"t": 0.0, "at": [-2.0, 0.0]}, {"t": 30.0, "at": [2.0, 0.0]}]
    sc = scenario(
        [
            group("a", TRIANGLE, [-2.0, 0.0], interpolation="smooth", waypoints=moving),
            group("b", TRIANGLE, [0.0, 0.9]),
        ],
        duration=40.0,
    )
    run = stepper.simulate(sc)
    assert run.completed
    a3 = flags_of(dynamic.dynamic_checks(run), "A3")
    assert a3, "an interaction while a's path moves must be flagged"
    robots = set().union(*(f.robots for f in a3))
    assert robots and all(r.startswith("a/") for r in robots)
    for f in a3:
        assert 0.0 < f.t_start <= f.t_end < 30.0  # inside the motion of the path
        k0, k1 = np.searchsorted(run.t, [f.t_start, f.t_end])
        # The flagged interval holds interactions, and a's desired velocity is non-zero there.
        steps = np.concatenate([run.nz_step, run.nv_step])
        assert np.any((steps >= k0) & (steps <= k1))
        assert np.linalg.norm(run.v_d[k0 : k1 + 1, :3], axis=2).min() > dynamic.A3_SPEED_TOLERANCE


def test_a5_same_group_robots_inside_safe_radius():
    # A path graph 0-1-2 with long edges but robots 0 and 2 only 0.3 m apart: A4 (every pair of the
    # group) names them before the run, and A5 sees them inside R_safe during it.
    formation = [[0.0, 0.0], [0.5, 0.5], [0.3, 0.0]]
    sc = scenario([group("a", formation, [0, 0], graph="path")], duration=3.0)
    assert [set(f.robots) for f in flags_of(static.static_checks(sc), "A4")] == [{"a/0", "a/2"}]
    run = stepper.simulate(sc)
    a5 = flags_of(dynamic.dynamic_checks(run), "A5")
    assert len(a5) == 1
    assert set(a5[0].robots) == {"a/0", "a/2"}
    assert a5[0].t_start == 0.0 and a5[0].t_end == run.t[-1]
    assert a5[0].value < 0.36


def test_a6_unfinished_crossing_is_flagged_and_reports_the_last_interaction():
    sc = scenario([group("a", TRIANGLE, [0, 0], [3, 3]), group("b", TRIANGLE, [3, 0], [0, 3])], duration=30.0)
    run = stepper.simulate(sc)
    p = sc.params
    # The last interaction, recomputed from positions and velocities (a pair inside R_safe, or a
    # cross-group pair moving into the velocity cone), not taken from the checker.
    group_of = run.swarm.group_of
    interacting = [
        k
        for k in range(run.n_states)
        if len(scipy.spatial.cKDTree(run.z[k]).query_pairs(p.safe_radius, output_type="ndarray"))
        or len(claims.cone_active(run.z[k], run.v[k], group_of, p.safe_radius, p.sense_radius))
    ]
    assert interacting and run.t[interacting[-1]] > run.t[-1] - sc.settle_time
    last = run.t[interacting[-1]]
    assert dynamic.last_interaction_time(run) == last
    a6 = flags_of(dynamic.dynamic_checks(run), "A6")
    assert len(a6) == 1
    assert a6[0].t_end == last and a6[0].t_start >= run.t[-1] - sc.settle_time - 1e-9
    assert {r.split("/")[0] for r in a6[0].robots} == {"a", "b"}


def test_finished_crossing_is_not_flagged_for_a3_or_a6():
    sc = scenario([group("a", TRIANGLE, [0, 0], [3, 3]), group("b", TRIANGLE, [3, 0], [0, 3])], duration=150.0)
    run = stepper.simulate(sc)
    flags = dynamic.dynamic_checks(run)
    assert dynamic.last_interaction_time(run) is not None  # they did interact
    assert not flags_of(flags, "A3") and not flags_of(flags, "A6")


def test_intervals_join_consecutive_steps_only():
    intervals = dynamic.Intervals()
    times = {k: k * 0.1 for k in (1, 2, 3, 6)}  # t = k Ts, as the stepper computes it
    for k, t in times.items():
        intervals.add(k, t, [k], float(k))
    merged = [(it.t_start, it.t_end, sorted(it.robots), it.worst) for it in intervals.items]
    assert merged == [(times[1], times[3], [1, 2, 3], 3.0), (times[6], times[6], [6], 6.0)]


def test_the_static_checks_run_once_per_scenario_object(monkeypatch):
    """Issue 20: the static checks run once per edit. The stepper's start check and the summary reuse the
    flags found for the same (immutable) scenario; a changed scenario is checked afresh. (The real checks
    run; the spy only counts them.)"""
    import dataclasses

    from core.checks import summary

    calls = []
    real = static._static_checks
    monkeypatch.setattr(static, "_static_checks", lambda sc: calls.append(sc) or real(sc))
    sc = scenario([group("a", TRIANGLE, [0, 0], [0.5, 0.0])], duration=2.0, params={"sense_radius": 0.3})
    first = static.static_checks(sc)
    assert [f.check for f in first] == ["radii"]  # a warning: the run goes on
    summary.summarize(stepper.simulate(sc, record=False))  # the stepper's start check, then the summary's
    assert calls == [sc]
    changed = dataclasses.replace(sc, duration=3.0)
    assert static.static_checks(changed) == first and len(calls) == 2
