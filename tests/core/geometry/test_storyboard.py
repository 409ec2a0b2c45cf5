"""The storyboard core: sigma(t) by minimum jerk, the composed assignment, format 2 and its migration."""

from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

from core.errors import ScenarioError
from core.files import scenario_file
from core.geometry import shapes, storyboard
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm
from core.sim import stepper

GRID = [[x * 1.2 - 1.8, y * 1.2 - 0.6] for y in range(2) for x in range(4)]
RING = [[1.6 * math.cos(2 * math.pi * k / 8), 1.6 * math.sin(2 * math.pi * k / 8)] for k in range(8)]
PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
LINE = [[k * 0.8 - 2.8, 1.0] for k in range(8)]


def program(shapes=None, *, duration=40.0, **group_extra):
    """A format-2 document: one group of 8 that morphs grid -> ring (t 10..20) -> line (t 25..30)."""
    if shapes is None:
        shapes = [
            {"time": 0, "morph": 0, "points": GRID},
            {"time": 20, "morph": 10, "points": RING},
            {"time": 30, "morph": 5, "captured": LINE},
        ]
    group = {
        "name": "a",
        "shapes": shapes,
        "graph": "ring",
        "start": [0.0, 0.0],
        "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
    }
    group.update(group_extra)
    return copy.deepcopy({"format": "massgame.scenario/2", "name": "morph", "duration": duration, "groups": [group]})


def problems(doc) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        scenario_file.scenario_from_data(doc)
    return [str(p) for p in info.value.problems]


# ---------------------------------------------------------------------------------------------
# sigma(t)


def test_sigma_follows_the_keys_with_minimum_jerk_and_its_derivatives_are_the_rates():
    sc = scenario_file.scenario_from_data(program())
    swarm = Swarm.from_scenario(sc)
    form = storyboard.Formation(sc, swarm)
    p0, p1, p2 = storyboard.composed_offsets(sc.groups[0])
    # Held before, between and after the morphs, with zero derivatives.
    for t, expected in ((0.0, p0), (9.99, p0), (10.0, p0), (20.0, p1), (24.0, p1), (30.0, p2), (99.0, p2)):
        sigma, rate, accel = form(t)
        np.testing.assert_allclose(sigma, expected, atol=1e-12, err_msg=f"t = {t}")
    for t in (5.0, 22.0, 35.0):
        assert not form.moving(t) and not np.any(form(t)[1]) and not np.any(form(t)[2])
    # Halfway (s(1/2) = 1/2) on the straight line between the composed offsets.
    np.testing.assert_allclose(form(15.0)[0], 0.5 * (p0 + p1), atol=1e-12)
    assert form.moving(15.0) and form.moving(27.5)
    # The derivatives are the finite differences of sigma and of sigmadot (central, h = 1e-4 s).
    h = 1e-4
    for t in (10.3, 12.0, 15.0, 19.7, 25.2, 28.0):
        fd_rate = (form(t + h)[0] - form(t - h)[0]) / (2 * h)
        fd_accel = (form(t + h)[1] - form(t - h)[1]) / (2 * h)
        np.testing.assert_allclose(form(t)[1], fd_rate, atol=1e-6, err_msg=f"t = {t}")
        np.testing.assert_allclose(form(t)[2], fd_accel, atol=1e-5, err_msg=f"t = {t}")
    # C^2 at the ends of a morph: rate and acceleration go to zero.
    for t in (10.0 + 1e-6, 20.0 - 1e-6, 25.0 + 1e-6, 30.0 - 1e-6):
        assert np.abs(form(t)[1]).max() < 1e-9 and np.abs(form(t)[2]).max() < 1e-4


def test_profile_and_its_inverse():
    for tau in np.linspace(0.0, 1.0, 11):
        s, ds, dds = storyboard.profile(float(tau))
        assert s == pytest.approx(10 * tau**3 - 15 * tau**4 + 6 * tau**5, abs=1e-13)
        assert ds == pytest.approx(30 * tau**2 - 60 * tau**3 + 30 * tau**4, abs=1e-12)
        assert dds == pytest.approx(60 * tau - 180 * tau**2 + 120 * tau**3, abs=1e-12)
        back = storyboard.profile_inverse(s)
        assert storyboard.profile(back)[0] == pytest.approx(s, abs=1e-15)  # the profile is flat at the ends
        if 0.05 < tau < 0.95:
            assert back == pytest.approx(tau, abs=1e-12)
    assert storyboard.profile(0.0) == (0.0, 0.0, 0.0) and storyboard.profile(1.0) == (1.0, 0.0, 0.0)


def test_a_static_program_hands_back_the_swarm_sigma_without_allocating():
    sc = scenario_file.scenario_from_data(program([{"time": 0, "morph": 0, "points": GRID}]))
    swarm = Swarm.from_scenario(sc)
    form = storyboard.Formation(sc, swarm)
    assert form.static
    sigma, rate, accel = form(3.0)
    assert sigma is swarm.sigma and rate is form(7.0)[1] and not np.any(rate) and not np.any(accel)
    moving = storyboard.Formation(scenario_file.scenario_from_data(program()), swarm)
    assert moving(3.0)[0] is moving(4.0)[0]  # held: the same read-only array each step
    assert not moving(3.0)[0].flags.writeable


def test_desired_trajectory_adds_sigma_and_its_derivatives():
    doc = program()
    doc["groups"][0]["path"] = {
        "interpolation": "smooth",
        "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 40.0, "at": [8.0, 4.0]}],
    }
    sc = scenario_file.scenario_from_data(doc)
    swarm = Swarm.from_scenario(sc)
    desired = DesiredTrajectory(sc, swarm)
    path = sc.groups[0].path
    for t in (5.0, 14.0, 27.0):
        z_d, v_d, u_d = desired(t)
        sigma, rate, accel = desired.formation(t)
        zbar, vbar, ubar = path.evaluate(t)
        np.testing.assert_allclose(z_d, zbar + sigma, atol=1e-12)
        np.testing.assert_allclose(v_d, vbar + rate, atol=1e-12)
        np.testing.assert_allclose(u_d, ubar + accel, atol=1e-12)


# ---------------------------------------------------------------------------------------------
# Assignment


def test_assignment_is_the_minimum_sum_of_squares_over_every_permutation():
    rng = np.random.default_rng(3)
    for _ in range(5):
        a, b = rng.uniform(-2, 2, (6, 2)), rng.uniform(-2, 2, (6, 2))
        slots = storyboard.assign(a, b)
        best = min(np.sum((a - b[list(p)]) ** 2) for p in itertools.permutations(range(6)))
        assert np.sum((a - b[slots]) ** 2) == pytest.approx(best, abs=1e-12)
        assert sorted(slots.tolist()) == list(range(6))


def test_assignments_compose_from_key_to_key():
    # Key 2 is assigned from P_1 (where the robots are), not from the file's slot order of key 1.
    sc = scenario_file.scenario_from_data(program())
    p0, p1, p2 = storyboard.composed_offsets(sc.groups[0])
    ring, line = np.array(RING), np.array(LINE)
    np.testing.assert_array_equal(p1, ring[storyboard.assign(p0, ring)])
    np.testing.assert_array_equal(p2, line[storyboard.assign(p1, line)])
    # Swapping two robots of P_1 never lowers the cost to P_2 (optimal against every swap).
    cost = np.sum((p1 - p2) ** 2)
    for j, k in itertools.combinations(range(8), 2):
        swapped = p2.copy()
        swapped[[j, k]] = swapped[[k, j]]
        assert np.sum((p1 - swapped) ** 2) >= cost - 1e-12


def test_unequal_counts_are_refused_with_their_place():
    doc = program()
    doc["groups"][0]["shapes"][2]["captured"] = LINE[:7]
    assert problems(doc) == [
        "groups[0].shapes[2].captured: 7 points, but the group has 8 robots (its first shape's count); "
        "they must be equal"
    ]
    with pytest.raises(ValueError, match="the shape has 7 points, the group has 8 robots"):
        storyboard.assign(np.zeros((8, 2)), np.zeros((7, 2)))


# ---------------------------------------------------------------------------------------------
# Runs


def test_a_morphing_run_tracks_the_moving_formation():
    sc = scenario_file.scenario_from_data(program())
    run = stepper.simulate(sc)
    assert run.stop is None
    form = storyboard.Formation(sc, Swarm.from_scenario(sc))
    # Recomputed from the positions: the offsets from the group's centre follow sigma(t) - its mean.
    for k in (0, 100, 150, 200, 275, 399):
        t = float(run.t[k])
        offsets = run.z[k] - run.z[k].mean(axis=0)
        target = form(t)[0] - form(t)[0].mean(axis=0)
        assert np.abs(offsets - target).max() < 0.02, t
        np.testing.assert_allclose(run.z_d[k], form(t)[0], atol=1e-12)  # the path holds at (0, 0)
    final = run.z[-1] - run.z[-1].mean(axis=0)
    p2 = storyboard.composed_offsets(sc.groups[0])[2]
    assert np.abs(final - (p2 - p2.mean(axis=0))).max() < 0.01
    assert run.mixup.max() < sc.params.epsilon


V1_PRESETS = [p.stem for p in sorted(PRESETS.glob("*.json")) if '"massgame.scenario/1"' in p.read_text()[:200]]


@pytest.mark.parametrize("name", V1_PRESETS)
def test_a_v1_preset_and_its_migrated_v2_give_the_same_timeline_bit_for_bit(name, tmp_path):
    v1 = scenario_file.load_scenario(PRESETS / f"{name}.json")
    text = scenario_file.dumps(scenario_file.migrate(v1), version=2)
    assert json.loads(text)["format"] == "massgame.scenario/2"
    v2 = scenario_file.parse_scenario(text)
    assert v2.groups[0].keys and not v1.groups[0].keys
    duration = min(v1.duration, 12.0)  # the first 12 s: bit-identical steps stay identical
    a = stepper.simulate(v1, duration=duration)
    b = stepper.simulate(v2, duration=duration)
    for what in ("z", "v", "u", "z_d", "v_d", "u_d", "t", "tracking_error", "min_distance", "mixup_per_group"):
        x, y = getattr(a, what), getattr(b, what)
        assert x.shape == y.shape and x.tobytes() == y.tobytes(), what


# ---------------------------------------------------------------------------------------------
# Format 2


def test_format_2_round_trip_is_byte_for_byte():
    text = scenario_file.dumps(scenario_file.scenario_from_data(program()))
    assert json.loads(text)["format"] == "massgame.scenario/2"
    again = scenario_file.parse_scenario(text)
    assert scenario_file.dumps(again) == text
    keys = again.groups[0].keys
    assert [(k.time, k.morph) for k in keys] == [(0.0, 0.0), (20.0, 10.0), (30.0, 5.0)]
    assert list(keys[2].spec) == ["captured"]
    np.testing.assert_array_equal(keys[1].offsets, RING)  # the file's slot order, not the assignment's


def test_format_1_stays_format_1_and_a_storyboard_cannot_be_written_as_format_1():
    v1 = scenario_file.load_scenario(PRESETS / "fig2-crossing.json")
    assert json.loads(scenario_file.dumps(v1))["format"] == "massgame.scenario/1"
    with pytest.raises(ValueError, match="storyboard"):
        scenario_file.dumps(scenario_file.scenario_from_data(program()), version=1)


def test_malformed_format_2_files_give_placed_messages():
    def broken(edit):
        doc = program()
        edit(doc["groups"][0])
        return problems(doc)

    def both(g):
        g["shapes"][1]["captured"] = LINE

    assert broken(both) == [
        "groups[0].shapes[1]: expected exactly one of points, template, text, captured; got points, captured"
    ]

    def none(g):
        del g["shapes"][1]["points"]

    assert broken(none) == ["groups[0].shapes[1]: expected exactly one of points, template, text, captured; got none"]

    def no_time(g):
        del g["shapes"][2]["time"]
        g["shapes"][1]["colour"] = "red"

    assert broken(no_time) == [
        "groups[0].shapes[1].colour: unknown key",
        "groups[0].shapes[2].time: missing required key",
    ]

    def negative(g):
        g["shapes"][1]["morph"] = -1.0

    assert broken(negative) == ["groups[0].shapes[1].morph: Input should be greater than or equal to 0"]

    def order(g):
        g["shapes"][2]["time"] = 15.0

    assert broken(order) == ["groups[0].shapes[2].time: times must increase: 15 after 20"]

    def overlap(g):
        g["shapes"][2]["morph"] = 12.0

    assert broken(overlap) == [
        "groups[0].shapes[2].morph: the morph of 12 s would start at 18 s, before the previous shape is reached at 20 s"
    ]

    def first(g):
        g["shapes"][0]["time"] = 1.0
        g["shapes"][0]["morph"] = 1.0

    assert broken(first) == [
        "groups[0].shapes[0].time: the first shape is the start: time must be 0, got 1",
        "groups[0].shapes[0].morph: the first shape is the start: morph must be 0, got 1",
    ]

    def formation_too(g):
        g["formation"] = GRID

    assert broken(formation_too) == ["groups[0].formation: unknown key"]

    def bad_point(g):
        g["shapes"][1]["points"][3] = [1.0]

    assert broken(bad_point) == ["groups[0].shapes[1].points[3]: expected [x, y], two numbers"]


def test_a_zero_length_morph_that_jumps_the_mixup_index_is_refused():
    doc = program()
    doc["groups"][0]["shapes"][1]["morph"] = 0.0
    (found,) = problems(doc)
    assert found.startswith("groups[0].shapes[1].morph: a zero-length morph jumps the formation mix-up index by ")
    assert "not below eps = 0.1 m (condition (6))" in found
    # A jump smaller than eps is allowed: the same ring turned by a hair.
    doc = program()
    turned = [[x * math.cos(0.001) - y * math.sin(0.001), x * math.sin(0.001) + y * math.cos(0.001)] for x, y in GRID]
    doc["groups"][0]["shapes"][1] = {"time": 5.0, "morph": 0.0, "points": turned}
    doc["groups"][0]["shapes"][2]["time"] = 30.0
    sc = scenario_file.scenario_from_data(doc)
    jump = storyboard.mixup_jump(sc.groups[0].edges, np.array(turned) - np.array(GRID))
    assert 0 < jump < 0.1


def test_storyboard_limits_are_placed_and_checked_before_building():
    doc = program()
    doc["groups"][0]["shapes"] = [
        {"time": float(k), "morph": 0.5, "points": GRID} for k in range(storyboard.MAX_KEYS + 1)
    ]
    # counted on the decoded document: the first problem is the count, before any shape is validated
    assert problems(doc) == [
        f"groups[0].shapes: {storyboard.MAX_KEYS + 1} shapes, over the limit of {storyboard.MAX_KEYS} per group"
    ]
    m = storyboard.MAX_ASSIGNMENT_ROBOTS + 1
    big = [[float(i), 0.0] for i in range(m)]
    doc = program([{"time": 0, "morph": 0, "points": big}, {"time": 10, "morph": 5, "points": big}], graph="path")
    assert problems(doc) == [
        f"groups[0].shapes: a group of {m} robots cannot morph: the assignment is limited to "
        f"{storyboard.MAX_ASSIGNMENT_ROBOTS} robots per group (its cost matrix is m^2)"
    ]
    shapes = [{"time": float(k), "morph": 0.5 if k else 0.0, "points": big[:2000]} for k in range(12)]
    found = problems(program(shapes, graph="path"))
    assert found == [
        f"groups: the morphs need {2000 * 2000 * 11} assignment cost entries in all (m^2 per morph), over the limit "
        f"of {storyboard.MAX_ASSIGNMENT_ENTRIES}"
    ]


def test_the_schema_covers_both_formats():
    schema = scenario_file.json_schema()
    assert schema["$id"] == "massgame.scenario"
    assert set(schema["discriminator"]["mapping"]) == {"massgame.scenario/1", "massgame.scenario/2"}
    assert "ShapeModel" in schema["$defs"] and "GroupModel2" in schema["$defs"]
    shape = schema["$defs"]["ShapeModel"]
    assert shape["properties"]["morph"]["minimum"] == 0 and set(shape["required"]) == {"time", "morph"}
    assert scenario_file.json_schema(1)["$id"] == "massgame.scenario/1"
    assert scenario_file.json_schema(2)["$id"] == "massgame.scenario/2"


def test_keys_built_in_python_are_checked_and_an_edited_formation_is_saved_as_key_0():
    import dataclasses

    sc = scenario_file.scenario_from_data(program())
    g = sc.groups[0]
    late = dataclasses.replace(g.keys[2], time=12.0, morph=1.0)
    bad = dataclasses.replace(sc, groups=(dataclasses.replace(g, keys=(g.keys[0], g.keys[1], late)),))
    with pytest.raises(ValueError, match=r"group 'a' shape 2: times must increase: 12 after 20"):
        storyboard.Formation(bad, Swarm.from_scenario(bad))
    moved = (np.array(GRID) * 1.05).tolist()
    edited = dataclasses.replace(sc, groups=(dataclasses.replace(g, formation=np.array(moved)),))
    doc = json.loads(scenario_file.dumps(edited))
    assert doc["groups"][0]["shapes"][0] == {"time": 0.0, "morph": 0.0, "points": moved}


def test_template_and_text_shapes_resolve_through_core_shapes():
    doc = program(
        [
            {"time": 0, "morph": 0, "text": {"text": "A", "spacing": 0.5}},
            {"time": 20, "morph": 10, "template": {"kind": "circle", "spacing": 0.6}},
        ]
    )
    sc = scenario_file.scenario_from_data(doc)
    keys = sc.groups[0].keys
    m = sc.groups[0].size
    expected = np.asarray(shapes.text_points("A", spacing=0.5), dtype=np.float64)
    np.testing.assert_array_equal(keys[0].offsets, expected)
    assert keys[1].offsets.shape == (m, 2)  # made with the group's robot count
    np.testing.assert_array_equal(keys[1].offsets, np.asarray(shapes.template("circle", m, 0.6)).reshape(-1, 2))
    again = scenario_file.parse_scenario(scenario_file.dumps(sc))
    assert [k.spec for k in again.groups[0].keys] == [k.spec for k in keys]


def test_a_formation_pickles_for_process_pools():
    import pickle

    sc = scenario_file.scenario_from_data(program())
    form = storyboard.Formation(sc, Swarm.from_scenario(sc))
    form(15.0)
    again = pickle.loads(pickle.dumps(form))
    for t in (5.0, 15.0, 27.0):
        for x, y in zip(form(t), again(t), strict=True):
            np.testing.assert_array_equal(x, y)
