"""Hostile and broken scenario files: loading either succeeds or raises ScenarioError naming the
place, never another exception, and what the format cannot hold (a required key deleted, a number
replaced by a string or NaN, an unknown key, ...) is refused at its place (property-based, hypothesis)."""

from __future__ import annotations

import json
import math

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


REQUIRED = {"format", "duration", "groups", "formation", "start", "path", "waypoints", "t", "at"}
"""Keys of VALID that the format requires (besides a group's ``name``); the others have defaults."""


def at(doc, path):
    for part in path:
        doc = doc[part]
    return doc


def is_number(x) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def place_of(path) -> str:
    """A path into the document, written as the problems name places: ``groups[0].path.waypoints``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else ("." if out else "") + part
    return out


def related(place: str, other: str) -> bool:
    """The same place, or one inside the other."""
    inside = place.startswith((other + ".", other + "[")) or other.startswith((place + ".", place + "["))
    return place == other or inside


def must_refuse(path, value, mode) -> tuple[str, str] | None:
    """What ``mutate(VALID, path, value, mode)`` broke that the format cannot hold, and where; None
    when the mutation may well be valid (then only a crash or an unplaced error is wrong). Written
    from the format's rules (strict types, finite numbers, required keys, no unknown keys), not from
    the loader."""
    parent, original, key = at(VALID, path[:-1]), at(VALID, path), path[-1]
    if mode == "extra" and isinstance(parent, dict):
        return f"unknown key {key}_extra", place_of((*path[:-1], f"{key}_extra"))
    here = place_of(path)
    if mode == "delete":
        if isinstance(parent, dict):
            required = key in REQUIRED or (key == "name" and path[0] == "groups")
            return (f"required key {key} deleted", here) if required else None
        if len(parent) == 2 and all(map(is_number, parent)):
            return "a coordinate of a point deleted", place_of(path[:-1])
        if path[-2] == "waypoints" and len(parent) == 1:
            return "the only waypoint deleted", place_of(path[:-1])
        return None
    # Replaced ("replace", or "extra" inside a list, which mutate turns into a replace).
    if key == "format":
        return ("the format line replaced", here) if value != original else None
    if is_number(original):
        if not is_number(value):
            return f"a number replaced by {type(value).__name__}", here
        if isinstance(value, float) and not math.isfinite(value):
            return f"a number replaced by {value}", here
        return None
    if isinstance(original, list) and not isinstance(value, list):
        return f"a list replaced by {type(value).__name__}", here
    if isinstance(original, dict) and not isinstance(value, dict):
        return f"an object replaced by {type(value).__name__}", here
    if key in ("name", "interpolation") and not isinstance(value, str):
        return f"{key} replaced by {type(value).__name__}", here
    if key == "interpolation" and value not in ("step", "smooth"):
        return f"interpolation {value!r}", here
    return None


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(ALL_PATHS), value=junk, mode=st.sampled_from(["replace", "delete", "extra"]))
def test_one_broken_field_is_a_placed_error_or_loads(path, value, mode):
    doc = mutate(VALID, path, value, mode)
    err = load_or_placed_error(json.dumps(doc, allow_nan=True))
    broken = must_refuse(path, value, mode)
    if broken is not None:
        what, place = broken
        assert err is not None, f"{what} at {place} was accepted"
        assert any(related(p.place, place) for p in err.problems), (what, place, err.problems)


def test_the_refusal_rules_cover_each_kind_of_break():
    """must_refuse itself, on one case of each kind (so the property above cannot pass by claiming nothing)."""
    cases = [
        ((("groups", 0, "start"), 1, "extra"), "unknown key start_extra"),
        ((("groups", 0, "path", "waypoints", 0, "at"), None, "delete"), "required key at deleted"),
        ((("groups", 1, "name"), None, "delete"), "required key name deleted"),
        ((("groups", 0, "start", 1), None, "delete"), "a coordinate of a point deleted"),
        ((("groups", 0, "path", "waypoints", 0), None, "delete"), "the only waypoint deleted"),
        ((("format",), "massgame.scenario/9", "replace"), "the format line replaced"),
        ((("duration",), "10", "replace"), "a number replaced by str"),
        ((("params", "c1z"), True, "replace"), "a number replaced by bool"),
        ((("groups", 0, "formation", 0, 1), math.nan, "replace"), "a number replaced by nan"),
        ((("params", "c1z"), math.inf, "replace"), "a number replaced by inf"),
        ((("groups", 1, "path", "waypoints", 0, "t"), -math.inf, "replace"), "a number replaced by -inf"),
        ((("groups", 0, "formation"), {}, "replace"), "a list replaced by dict"),
        ((("params",), [], "replace"), "an object replaced by list"),
        ((("groups", 0, "name"), 7, "replace"), "name replaced by int"),
        ((("groups", 0, "path", "interpolation"), "linear", "replace"), "interpolation 'linear'"),
    ]
    for (path, value, mode), what in cases:
        assert must_refuse(path, value, mode)[0] == what
        err = placed_error(json.dumps(mutate(VALID, path, value, mode), allow_nan=True))
        assert any(related(p.place, must_refuse(path, value, mode)[1]) for p in err.problems), (what, err.problems)
    assert must_refuse(("params", "c1z"), None, "delete") is None  # a default stands in
    assert must_refuse(("duration",), 12, "replace") is None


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
    loaded_at = {
        ("groups", 0, "start", 0): lambda sc: sc.groups[0].start[0],
        ("groups", 0, "formation", 1, 0): lambda sc: sc.groups[0].formation[1, 0],
        ("params", "c1z"): lambda sc: sc.params.c1z,
    }
    for path in (("duration",), *loaded_at):
        text = json.dumps(mutate(VALID, path, big, "replace"))
        if big == 10**400 or path == ("duration",):  # beyond float64, or beyond the step limit
            err = placed_error(text)
        else:
            err = load_or_placed_error(text)
        if err is not None:  # refused where the number is (or the point it is a coordinate of)
            assert any(related(p.place, place_of(path)) for p in err.problems), (path, err.problems)
        else:  # or loaded as written: never clipped, wrapped or rounded to another number
            assert loaded_at[path](scenario_file.parse_scenario(text)) == float(big), path


def test_deeply_nested_junk_and_many_groups():
    nested = "[" * 100_000 + "]" * 100_000
    placed_error(nested)
    many = document([group(f"g{i}", [[0.0, 0.0]], [i * 2.0, 0.0]) for i in range(3000)])
    assert len(scenario_file.scenario_from_data(many).groups) == 3000  # loads (and is fast enough)
    dup = document([group("same", TRIANGLE, [0, 0]), group("same", TRIANGLE, [5, 0])])
    err = placed_error(json.dumps(dup))
    assert [(p.place, "duplicate" in p.message) for p in err.problems] == [("groups[1].name", True)], err
