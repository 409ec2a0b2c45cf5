"""Hostile and broken scenario files: loading either succeeds or raises ScenarioError naming the
place, never another exception (property-based, hypothesis)."""

from __future__ import annotations

import json

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import ScenarioError
from core.files import scenario_file
from tests.helpers import TRIANGLE, document, group

VALID = document(
    [group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], params={"c1z": 0.01}
)

junk = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=20,
)


def paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from paths(v, (*prefix, i))


ALL_PATHS = [p for p in paths(VALID) if p]


def mutate(doc, path, value, mode):
    doc = json.loads(json.dumps(doc))
    parent = doc
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    if mode == "delete" and isinstance(parent, dict):
        del parent[last]
    elif mode == "delete" and isinstance(parent, list):
        parent.pop(last)
    elif mode == "extra" and isinstance(parent, dict):
        parent[f"{last}_extra"] = value
    else:
        parent[last] = value
    return doc


def check_placed(err: ScenarioError) -> None:
    assert err.problems and all(isinstance(p.place, str) and p.message for p in err.problems)


def load_or_placed_error(text) -> ScenarioError | None:
    """Loads, or raises ScenarioError with a place and a message for each problem (returned)."""
    try:
        scenario_file.parse_scenario(text, "fuzz.json")
    except ScenarioError as err:
        check_placed(err)
        return err
    return None


def placed_error(text) -> ScenarioError:
    """Must be refused: a ScenarioError with a place and a message for each problem."""
    with pytest.raises(ScenarioError) as info:
        scenario_file.parse_scenario(text, "fuzz.json")
    check_placed(info.value)
    return info.value


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(ALL_PATHS), value=junk, mode=st.sampled_from(["replace", "delete", "extra"]))
def test_one_broken_field_is_a_placed_error_or_loads(path, value, mode):
    doc = mutate(VALID, path, value, mode)
    err = load_or_placed_error(json.dumps(doc, allow_nan=True))
    parent = VALID
    for part in path[:-1]:
        parent = parent[part]
    if mode == "extra" and isinstance(parent, dict):  # an unknown key is always a problem, at its place
        assert err is not None, f"unknown key {path[-1]}_extra was accepted"
        assert any(f"{path[-1]}_extra" in p.place or f"{path[-1]}_extra" in p.message for p in err.problems), err


@settings(max_examples=100, deadline=None)
@given(doc=junk)
def test_arbitrary_json_is_a_placed_error(doc):
    placed_error(json.dumps(doc, allow_nan=True))  # junk cannot spell the format line


@settings(max_examples=100, deadline=None)
@given(data=st.binary(max_size=200))
def test_arbitrary_bytes_are_a_placed_error(data):
    placed_error(data)


@settings(max_examples=30, deadline=None)
@given(big=st.sampled_from([1e308, -1e308, 1e300, 2**63, -(2**63), 10**400]))
def test_huge_numbers_are_a_placed_error_or_load(big):
    for path in (("duration",), ("groups", 0, "start", 0), ("groups", 0, "formation", 1, 0), ("params", "c1z")):
        text = json.dumps(mutate(VALID, path, big, "replace"))
        if big == 10**400 or path == ("duration",):  # beyond float64, or beyond the step limit
            placed_error(text)
        else:
            load_or_placed_error(text)


def test_deeply_nested_junk_and_many_groups():
    nested = "[" * 100_000 + "]" * 100_000
    placed_error(nested)
    many = document([group(f"g{i}", [[0.0, 0.0]], [i * 2.0, 0.0]) for i in range(3000)])
    assert len(scenario_file.scenario_from_data(many).groups) == 3000  # loads (and is fast enough)
    dup = document([group("same", TRIANGLE, [0, 0]), group("same", TRIANGLE, [5, 0])])
    err = placed_error(json.dumps(dup))
    assert [(p.place, "duplicate" in p.message) for p in err.problems] == [("groups[1].name", True)], err
