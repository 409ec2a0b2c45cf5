"""The scenario file: validation with placed messages, canonical round trips, the schema."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.errors import ScenarioError
from core.files import scenario_file
from tests.helpers import TRIANGLE, document, group


def problems(doc_or_text) -> list[str]:
    text = doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text)
    with pytest.raises(ScenarioError) as info:
        scenario_file.parse_scenario(text, "test.json")
    return [str(p) for p in info.value.problems]


def valid_doc():
    return document([group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3], graph="ring")])


def test_a_valid_document_loads_with_table1_defaults():
    sc = scenario_file.scenario_from_data(valid_doc())
    assert sc.params.safe_radius == 0.36 and sc.params.c2z == 2e-6 and sc.params.control_period == 0.1
    assert [g.name for g in sc.groups] == ["red", "blue"]
    np.testing.assert_array_equal(sc.groups[0].edges, [[0, 1], [0, 2], [1, 2]])


def test_wrong_point_shape_is_placed():
    doc = valid_doc()
    doc["groups"][1]["formation"][2] = [1.0]
    assert problems(doc) == ["groups[1].formation[2]: expected [x, y], two numbers"]


def test_unknown_and_missing_keys_are_placed():
    doc = valid_doc()
    doc["groups"][0]["colour"] = "#ff0000"
    del doc["groups"][1]["start"]
    doc["params"] = {"safe_radius": 0.4, "R_sense": 3}
    found = problems(doc)
    assert "groups[0].colour: unknown key" in found
    assert "groups[1].start: missing required key" in found
    assert "params.R_sense: unknown key" in found


def test_non_finite_numbers_are_rejected_with_their_place():
    text = json.dumps(valid_doc()).replace('"duration": 10.0', '"duration": NaN')
    assert problems(text) == ["duration: expected a finite number (NaN and infinity are not allowed)"]
    doc = valid_doc()
    doc["groups"][0]["start"] = [0.0, float("inf")]
    assert problems(doc) == ["groups[0].start: expected [x, y] of finite numbers (NaN and infinity are not allowed)"]
    assert problems(json.dumps(valid_doc()).replace('"duration": 10.0', '"duration": 1e999')) == [
        "duration: expected a finite number (NaN and infinity are not allowed)"
    ]


def test_disconnected_graph_is_an_error():
    doc = valid_doc()
    doc["groups"][1]["formation"] = [[0, 0], [1, 0], [2, 0], [3, 0]]
    doc["groups"][1]["graph"] = [[0, 1], [2, 3]]
    assert problems(doc) == ["groups[1].graph: the communication graph is disconnected (2 parts); it must be connected"]


def test_edge_list_out_of_range_and_bad_graph_name():
    doc = valid_doc()
    doc["groups"][0]["graph"] = [[0, 1], [1, 7]]
    assert problems(doc) == ["groups[0].graph[1]: robot index out of range 0..2: [1, 7]"]
    doc["groups"][0]["graph"] = "star"
    found = problems(doc)
    assert len(found) == 1 and found[0].startswith("groups[0].graph: unknown graph 'star'")


def test_semantic_problems_duplicate_names_and_waypoint_order():
    doc = valid_doc()
    doc["groups"][1]["name"] = "red"
    doc["groups"][0]["path"]["waypoints"] = [{"t": 5.0, "at": [0, 0]}, {"t": 2.0, "at": [1, 1]}]
    found = problems(doc)
    assert "groups[1].name: duplicate group name 'red' (also groups[0])" in found
    assert "groups[0].path.waypoints[1].t: times must increase: 2 after 5" in found


def test_malformed_json_gives_line_and_column():
    found = problems('{"format": "massgame.scenario/1",\n  "name": }')
    assert len(found) == 1 and found[0].startswith("line 2, column 11: malformed JSON")


def test_wrong_types_and_top_level():
    assert problems("[1, 2]") == ["expected a JSON object at the top level"]
    doc = valid_doc()
    doc["duration"] = "ten"
    assert problems(doc) == ["duration: Input should be a valid number"]
    doc = valid_doc()
    doc["format"] = "massgame.scenario/9"
    assert problems(doc)[0].startswith("format: unsupported format")


def test_non_utf8_and_oversized_input():
    with pytest.raises(ScenarioError, match="not UTF-8"):
        scenario_file.parse_scenario(b'{"name": "\xff"}')
    with pytest.raises(ScenarioError, match="over the limit"):
        scenario_file.parse_scenario(b" " * (scenario_file.MAX_FILE_BYTES + 1))


def test_round_trip_is_the_identity(tmp_path: Path):
    doc = valid_doc()
    doc["groups"][0]["color"] = "#d62728"
    doc["groups"][0]["initial_velocities"] = [[0.1, 0.0], [0.0, 0.0], [0.0, -0.1]]
    doc["groups"][1]["path"] = {
        "interpolation": "smooth",
        "waypoints": [{"t": 0, "at": [3, 0]}, {"t": 12.5, "at": [0.1, 3.3]}],
    }
    first = scenario_file.scenario_from_data(doc)
    path = tmp_path / "s.json"
    scenario_file.save_scenario(first, path)
    text = path.read_text()
    second = scenario_file.load_scenario(path)
    assert scenario_file.dumps(second) == text  # byte-identical on the second save
    assert scenario_file.to_document(second) == scenario_file.to_document(first)
    assert json.loads(text)["groups"][1]["graph"] == "ring"  # named graphs stay named
    resolved = json.loads(scenario_file.dumps(second, resolve_graphs=True))
    assert resolved["groups"][1]["graph"] == [[0, 1], [0, 2], [1, 2]]


def test_json_schema_describes_the_format():
    schema = scenario_file.json_schema(1)
    assert schema["$id"] == "massgame.scenario/1"
    assert set(schema["required"]) >= {"format", "name", "duration", "groups"}
    assert schema["additionalProperties"] is False


def test_limits_on_robots_steps_and_waypoints_are_placed_errors():
    import time

    doc = valid_doc()
    doc["groups"][0]["formation"] = [[float(i), 0.0] for i in range(scenario_file.MAX_ROBOTS)]
    doc["groups"][0]["graph"] = "path"
    start = time.perf_counter()
    assert problems(doc) == [f"groups: {scenario_file.MAX_ROBOTS + 3} robots in all, over the limit of 50000"]
    assert time.perf_counter() - start < 5  # refused without building anything (generous for slow CI)
    doc = valid_doc()
    doc["duration"] = 1e9
    assert problems(doc)[0].startswith("duration: 1e+09 s is 10000000000 control steps, over the limit")
    doc = valid_doc()
    doc["groups"][1]["path"]["waypoints"] = [{"t": float(i), "at": [0.0, 0.0]} for i in range(10_001)]
    assert problems(doc) == ["groups[1].path.waypoints: 10001 waypoints, over the limit of 10000"]
