"""The run checker's pieces on their own: the barrier stop's hint, condition (8) at its edges, and the
second pass over a recorded run (the one a reopened run takes), which must find what the live pass found."""

from __future__ import annotations

import numpy as np
import pytest

from core.checks import conditions, dynamic
from core.checks.static import Flag
from core.model.scenario import Swarm
from core.results.run import Stop
from core.sim import stepper
from tests.helpers import TRIANGLE, group, scenario

STEPPER_HINT = " Try a shorter control period or the fine mode."
MESSAGE = "two robots come 0.2 m apart at t = 4 s (condition (7)). " + dynamic.KEPT + STEPPER_HINT


def stop(condition="collision", robots=("a/0", "b/1"), t=4.0, message=MESSAGE):
    return Stop("barrier", t, condition, list(robots), 0.2, message)


def a3(t_start, robots, first=()):
    return Flag("A3", t_start, t_start + 1.0, tuple(robots), "moving", 0.5, first_robots=tuple(first))


def test_without_a3_before_the_stop_the_message_is_the_steppers():
    assert dynamic.explain_stop(stop(), []) == MESSAGE
    # An A3 that starts after the stop did not cause it.
    assert dynamic.explain_stop(stop(t=4.0), [a3(4.0 + 1e-6, ["a/0"])]) == MESSAGE


@pytest.mark.parametrize("condition", ["non-finite", "cancelled"])
def test_only_a_collision_or_formation_stop_names_a3(condition):
    assert dynamic.explain_stop(stop(condition=condition), [a3(1.0, ["a/0"])]) == MESSAGE


def test_a_message_without_the_kept_sentence_is_left_alone():
    message = "two robots come 0.2 m apart at t = 4 s (condition (7))."
    assert dynamic.explain_stop(stop(message=message), [a3(1.0, ["a/0"])]) == message


@pytest.mark.parametrize("condition", ["collision", "formation"])
def test_the_hint_names_the_a3_flag_that_shares_a_stopped_robot(condition):
    flags = [a3(1.0, ["c/0", "c/1"]), a3(2.5, ["b/1", "b/2"]), a3(3.0, ["a/0"])]
    text = dynamic.explain_stop(stop(condition=condition), flags)
    head, _, tail = text.partition(dynamic.KEPT)
    assert head == MESSAGE.partition(dynamic.KEPT)[0]  # the stepper's sentence kept as it was
    assert STEPPER_HINT.strip() not in tail  # its control-period hint replaced
    # The first A3 flag (by order given) that shares a robot with the stop: t = 2.5, b/1 and b/2.
    assert tail.startswith(" Cause: A3 from t = 2.5 s: robots b/1, b/2 interact while their desired path moves")
    assert "Theorem 1" in tail and "(6) and (7)" in tail
    assert text.count(dynamic.KEPT) == 1


def test_an_a3_at_the_stop_time_counts_as_before_it():
    text = dynamic.explain_stop(stop(t=4.0), [a3(4.0, ["a/0"])])
    assert "Cause: A3 from t = 4.0 s: robots a/0 interact" in text


def test_without_a_shared_robot_the_earliest_a3_is_named():
    text = dynamic.explain_stop(stop(robots=("z/9",)), [a3(1.0, ["c/0"]), a3(2.0, ["d/0"])])
    assert "Cause: A3 from t = 1.0 s: robots c/0 interact" in text


def test_the_hint_rings_the_robots_flagged_first_and_counts_the_rest():
    many = [f"a/{i}" for i in range(7)]
    text = dynamic.explain_stop(stop(), [a3(1.0, ["a/0", "x/0"], first=many)])
    assert "Cause: A3 from t = 1.0 s: 7 robots at t = 1.0 s (a/0, a/1, a/2, a/3 and 3 more) interact" in text
    text = dynamic.explain_stop(stop(), [a3(1.0, many[:4])])
    assert "robots a/0, a/1, a/2, a/3 interact" in text and "more" not in text


def test_tracking_as_dict_names_every_field():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    worst = np.array([2.0, 4.0, 0.05, 0.02])
    sc = scenario(SIX)
    verdict = conditions.tracking_condition(t, worst, np.array([0, 1, 2, 4]), tolerance=0.036, settle_time=1.0,
                                            completed=True)  # fmt: skip
    assert verdict.as_dict(Swarm.from_scenario(sc)) == {
        "holds": False,
        "tolerance_m": 0.036,
        "worst_m": 0.05,
        "settled_at": 3.0,
        "window": [2.0, 3.0],
        "t": 2.0,
        "robot": "a/2",
        "final_m": 0.02,
    }


def _flags(run):
    return [f.as_dict() for f in dynamic.dynamic_checks(run)]


@pytest.mark.parametrize(
    "groups, duration",
    [
        # a moves past b on a smooth path: A3 while it moves; A6 as the run ends soon after.
        (
            [
                group("a", TRIANGLE, [-2.0, 0.0], interpolation="smooth",
                      waypoints=[{"t": 0.0, "at": [-2.0, 0.0]}, {"t": 30.0, "at": [2.0, 0.0]}]),
                group("b", TRIANGLE, [0.0, 0.9]),
            ],
            32.0,
        ),
        # Two same-group robots 0.3 m apart (A5 all run long) and an unfinished swap (A6, (8)).
        ([group("a", [[0.0, 0.0], [0.5, 0.5], [0.3, 0.0]], [0, 0], [3, 3], graph="path"),
          group("b", TRIANGLE, [3, 0], [0, 3])], 12.0),
    ],
)  # fmt: skip
def test_the_second_pass_over_the_record_finds_what_the_live_pass_found(groups, duration):
    run = stepper.simulate(scenario(groups, duration=duration))
    live = _flags(run)
    live_checker = run.aggregates.checker
    assert {f["check"] for f in live} & {"A3", "A5", "A6"}, live  # the scenario must raise something
    run.aggregates = None  # as a run reopened from its record: the checker is fed from the record
    again = dynamic.check_run(run)
    assert again is not live_checker
    assert _flags(run) == live
    assert again.last_interaction == live_checker.last_interaction
    assert again.tracking(True) == live_checker.tracking(True)
    # Fed every recorded state, the last one (kept apart from the timeline blocks) included.
    assert again.t == run.t[-1] and len(again.tracking_watch._t) == run.n_states
    farthest = np.linalg.norm(run.z - run.z_d, axis=2).max(axis=1)
    np.testing.assert_allclose(again.tracking_watch._worst, farthest, rtol=1e-12, atol=0)


def test_steps_index_gives_each_states_slice():
    step = np.array([0, 0, 2, 2, 2, 4])
    offsets = dynamic._steps_index(step, 5)
    assert offsets.tolist() == [0, 2, 2, 5, 5, 6]
    for k in range(5):
        assert (step[offsets[k] : offsets[k + 1]] == k).all()
        assert offsets[k + 1] - offsets[k] == np.count_nonzero(step == k)


SIX = [group("a", TRIANGLE, [0.0, 0.0]), group("b", TRIANGLE, [5.0, 0.0])]  # a/0-2 are 0-2, b/0-2 are 3-5


def feed(checker, n_states, *, pairs=None, moving=None, collide=(), errors=None):
    """Feed states at t = k s (k = 0 .. n_states - 1): ``pairs`` k -> N^z pairs, ``moving`` k -> desired
    velocities, ``collide`` the steps whose closest pair (a/0, b/0) is 0.1 m apart, ``errors`` (S, 6)
    each robot's distance from its desired position (along x)."""
    z = np.array(TRIANGLE + [[p[0] + 5.0, p[1]] for p in TRIANGLE])
    for k in range(n_states):
        v_d = np.zeros((6, 2)) if moving is None or k not in moving else moving[k]
        z_d = z.copy()
        if errors is not None:
            z_d[:, 0] -= errors[k]
        checker.add_state(
            k, float(k), z=z, v=np.zeros((6, 2)), z_d=z_d, v_d=v_d, mix=np.zeros((6, 2)),
            nz_pairs=np.array((pairs or {}).get(k, np.zeros((0, 2))), dtype=np.int64).reshape(-1, 2),
            nv_pairs=np.zeros((0, 2), dtype=np.int64), min_distance=0.1 if k in collide else 3.0, min_pair=(0, 3),
        )  # fmt: skip


def checker_of(n_states, **kwargs):
    sc = scenario(SIX, duration=float(n_states - 1))
    checker = dynamic.RunChecker(sc, Swarm.from_scenario(sc))
    feed(checker, n_states, **kwargs)
    return sc, checker


def test_finish_reports_a3_a6_7_and_8_with_their_robots_values_and_sentences():
    v_d = np.zeros((6, 2))
    v_d[0] = [0.5, 0.0]
    errors = np.zeros((41, 6))
    errors[:, 0] = np.linspace(10.0, 0.0, 41)  # a/0 settles at the end
    errors[20:30, 3] = 0.5  # b/0 is beyond the tolerance in the final window (t >= 20), then a/1
    errors[30:, 1] = np.linspace(0.3, 0.1, 11)
    sc, checker = checker_of(
        41, pairs={5: [[0, 3]], 6: [[0, 3]], 30: [[1, 4]], 31: [[2, 5]]}, moving={5: v_d, 6: v_d},
        collide=(10,), errors=errors,
    )  # fmt: skip
    assert sc.settle_time == 20.0
    flags = {f.check: f for f in checker.finish(None)}
    assert set(flags) == {"A3", "A6", "(7)", "(8)"}
    a3 = flags["A3"]
    assert (a3.t_start, a3.t_end, a3.robots, a3.value) == (5.0, 6.0, ("a/0",), 0.5)  # b/0 is not moving
    assert "0.5 m/s" in a3.detail and "Theorem 1" in a3.detail
    a6 = flags["A6"]  # the interactions of the last 20 s: t = 30 (a/1, b/1) and 31 (a/2, b/2)
    assert (a6.t_start, a6.t_end, a6.value) == (30.0, 31.0, 31.0)
    assert a6.robots == ("a/1", "a/2", "b/1", "b/2") and a6.first_robots == ("a/1", "b/1")
    assert "last 20 s" in a6.detail and "t = 31.0 s of 40.0 s" in a6.detail
    collision = flags["(7)"]
    assert (collision.t_start, collision.t_end, collision.robots, collision.value) == (10.0, 10.0, ("a/0", "b/0"), 0.1)
    assert "0.1 m apart" in collision.detail and "2r = 0.24 m" in collision.detail
    eight = flags["(8)"]
    assert (eight.t_start, eight.t_end, eight.value) == (20.0, 40.0, 10.0 / 40 * 20)  # a/0: 5 m at t = 20
    assert eight.robots == ("a/0", "a/1", "b/0")  # every robot beyond the tolerance in the window
    assert "over the last 20 s (t = 20.0..40.0 s) robot a/0 is up to 5 m" in eight.detail
    assert "over the tolerance of 0.036 m" in eight.detail and "still beyond it at the end" in eight.detail


def test_a6_counts_an_interaction_exactly_settle_time_before_the_end():
    _, checker = checker_of(41, pairs={20: [[1, 4]]})  # last interaction at t = 40 - 20
    a6 = [f for f in checker.finish(None) if f.check == "A6"]
    assert len(a6) == 1 and (a6[0].t_start, a6[0].t_end) == (20.0, 20.0)
    _, checker = checker_of(41, pairs={19: [[1, 4]]})
    assert not [f for f in checker.finish(None) if f.check == "A6"]


def test_8_of_a_stopped_run_says_the_run_stopped():
    errors = np.zeros((11, 6))
    errors[:, 2] = np.linspace(10.0, 1.0, 11)
    _, checker = checker_of(11, errors=errors)
    stop = Stop("barrier", 10.06, "collision", ["a/0", "b/0"], float("inf"), MESSAGE)
    flags = {f.check: f for f in checker.finish(stop)}
    assert flags["(8)"].robots == ("a/2",) and flags["(8)"].t_start == 10.0
    # the stop's own time, as the barrier's flag and sentence say it, then the last state kept
    assert flags["(8)"].detail.startswith("the run stopped early (t = 10.1 s of 10 s), so (8) cannot be shown: "
                                          "at the last state kept (t = 10.0 s)")  # fmt: skip
    assert "robot a/2 is 1 m from its desired position" in flags["(8)"].detail
    assert flags["barrier"].robots == ("a/0", "b/0") and np.isnan(flags["barrier"].value)
    assert flags["barrier"].detail == MESSAGE  # no A3 before it: the stepper's own hint


def test_flags_are_ordered_by_check_then_violations_first_then_start():
    def flag(check, t, severity="violation"):
        return Flag(check, t, t, ("a/0",), check, severity=severity)

    given = [flag("radii", 0.0, "warning"), flag("(8)", 0.0), flag("A4", 2.0, "warning"), flag("A3", 7.0),
             flag("barrier", 9.0), flag("A3", 5.0), flag("A4", 3.0), flag("A1", 0.0)]  # fmt: skip
    ordered = [(f.check, f.t_start, f.severity) for f in dynamic.order_flags(given)]
    assert ordered == [
        ("A1", 0.0, "violation"),
        ("barrier", 9.0, "violation"),
        ("A3", 5.0, "violation"),
        ("A3", 7.0, "violation"),
        ("A4", 3.0, "violation"),
        ("A4", 2.0, "warning"),
        ("(8)", 0.0, "violation"),
        ("radii", 0.0, "warning"),  # a check outside FLAG_ORDER comes after every listed one
    ]


def test_the_hint_edges_and_its_advice():
    assert "Cause: A3" in dynamic.explain_stop(stop(t=4.0), [a3(4.0 + 1e-9, ["a/0"])])  # within 1e-9 s
    five = [f"a/{i}" for i in range(5)]
    text = dynamic.explain_stop(stop(), [a3(1.0, five)])
    assert "5 robots over t = 1.0..2.0 s (a/0, a/1, a/2, a/3 and 1 more) interact" in text
    assert "no longer guarantees (6) and (7); hold the path still while the groups meet" in text
    assert text.endswith("held until the crossing is over) or route it clear of the other group.")


def test_a_barrier_after_a3_names_it_through_finish():
    v_d = np.zeros((6, 2))
    v_d[0] = [0.5, 0.0]
    _, checker = checker_of(11, pairs={2: [[0, 3]]}, moving={2: v_d})
    stop = Stop("barrier", 10.0, "collision", ["a/0", "b/0"], 0.2, MESSAGE)
    barrier = next(f for f in checker.finish(stop) if f.check == "barrier")
    assert (barrier.t_start, barrier.t_end, barrier.value) == (10.0, 10.0, 0.2)
    assert "Cause: A3 from t = 2.0 s: robots a/0 interact" in barrier.detail


def test_a_checker_with_no_state_flags_8_at_t_0_when_stopped():
    sc = scenario(SIX)
    checker = dynamic.RunChecker(sc, Swarm.from_scenario(sc))
    stop = Stop("barrier", 0.0, "collision", ["a/0"], 0.1, MESSAGE)
    eight = next(f for f in checker.finish(stop) if f.check == "(8)")
    assert eight.t_start == 0.0 and eight.t_end == 0.0


def test_a5_and_7_keep_the_smallest_distance_of_an_interval():
    sc = scenario(SIX)
    checker = dynamic.RunChecker(sc, Swarm.from_scenario(sc))
    z = np.array(TRIANGLE + [[p[0] + 5.0, p[1]] for p in TRIANGLE])
    gaps = [float(np.linalg.norm(z[1] - z[0])), float(np.linalg.norm(z[2] - z[0]))]
    none = np.zeros((0, 2), dtype=np.int64)
    for k, (pair, dist) in enumerate([([0, 1], 0.2), ([0, 2], 0.05), ([0, 1], 0.1)]):
        checker.add_state(k, float(k), z=z, v=np.zeros((6, 2)), z_d=z, v_d=np.zeros((6, 2)), mix=np.zeros((6, 2)),
                          nz_pairs=np.array([pair]), nv_pairs=none, min_distance=dist, min_pair=(0, 3))  # fmt: skip
    flags = {f.check: f for f in checker.finish(None)}
    assert flags["(7)"].value == 0.05
    assert flags["A5"].value == pytest.approx(min(gaps))


