"""Issue 21 #1 and #2 in the core: text shapes counted before any is made, every number of a shape in range."""

from __future__ import annotations

import pytest

from core.errors import ScenarioError
from core.files import scenario_file
from core.geometry import shapes
from core.geometry.shapes import glyphs
from tests.security.big_documents import text_bomb, text_doc


@pytest.fixture
def no_shape_is_made(monkeypatch):
    """Any text or template made fails the test: the refusal must come before."""

    def made(*args, **kwargs):
        raise AssertionError("a shape was made before the file was refused")

    monkeypatch.setattr(shapes, "text_points", made)
    monkeypatch.setattr(shapes, "template", made)
    monkeypatch.setattr(glyphs, "outlines", made)


def test_text_bomb_is_refused_on_its_characters_before_any_shape_is_made(no_shape_is_made):
    with pytest.raises(ScenarioError) as err:
        scenario_file.scenario_from_data(text_bomb(keys=20, chars=200))
    assert [(p.place, p.message) for p in err.value.problems] == [
        (
            "groups",
            f"the text shapes have 4000 characters in all, over the limit of {scenario_file.MAX_ALL_TEXT_CHARS} "
            "text characters per scenario (MAX_ALL_TEXT_CHARS)",
        )
    ]


def test_text_characters_at_the_limit_are_not_refused_by_the_count():
    doc = text_bomb(keys=5, chars=200)
    assert scenario_file.MAX_ALL_TEXT_CHARS == 1_000
    assert scenario_file.cost_problems(doc) == []
    doc["groups"][0]["shapes"][1]["text"]["text"] += "M"
    assert [p.place for p in scenario_file.cost_problems(doc)] == ["groups"]


def two_keys(kind: str, **spec) -> dict:
    second = {"kind": "grid", **spec} if kind == "template" else {"text": "AB", **spec}
    return text_doc(
        [
            {"time": 0.0, "morph": 0.0, "template": {"kind": "grid", "spacing": 1.0, "count": 4}},
            {"time": 10.0, "morph": 5.0, kind: second},
        ]
    )


@pytest.mark.parametrize("kind", ["text", "template"])
@pytest.mark.parametrize(
    ("value", "says"),
    [
        (1e308, "less than or equal to 100"),
        (100.01, "less than or equal to 100"),
        (1e-320, "greater than or equal to 0.05"),
        (0.049, "greater than or equal to 0.05"),
        (float("nan"), "finite"),
    ],
)
def test_a_spacing_out_of_range_is_placed_before_any_shape_is_made(no_shape_is_made, kind, value, says):
    with pytest.raises(ScenarioError) as err:
        scenario_file.scenario_from_data(two_keys(kind, spacing=value))
    (problem,) = err.value.problems
    assert problem.place == f"groups[0].shapes[1].{kind}.spacing" and says in problem.message


@pytest.mark.parametrize("value", [1e308, 1e-320, 0.0])
def test_a_text_height_out_of_range_is_placed(no_shape_is_made, value):
    with pytest.raises(ScenarioError) as err:
        scenario_file.scenario_from_data(two_keys("text", spacing=0.6, height=value))
    assert [p.place for p in err.value.problems] == ["groups[0].shapes[1].text.height"]


@pytest.mark.parametrize("value", [float("inf"), 1e308])
def test_a_template_heading_out_of_range_is_placed(no_shape_is_made, value):
    with pytest.raises(ScenarioError) as err:
        scenario_file.scenario_from_data(two_keys("template", spacing=1.0, heading=value))
    assert [p.place for p in err.value.problems] == ["groups[0].shapes[1].template.heading"]


def test_the_range_ends_load():
    for spacing in (0.05, 100.0):
        scenario_file.scenario_from_data(two_keys("template", spacing=spacing))


def test_an_arithmetic_error_of_a_shape_maker_is_a_placed_problem(monkeypatch):
    def fails(*args, **kwargs):
        raise ArithmeticError("text points are 0 m apart, under the spacing 1e-320 m")

    monkeypatch.setattr(shapes, "text_points", fails)
    with pytest.raises(ScenarioError) as err:
        scenario_file.scenario_from_data(two_keys("text", spacing=0.6))
    assert [p.place for p in err.value.problems] == ["groups[0].shapes[1].text"]


def test_text_scale_search_ends_for_a_spacing_past_any_file_range():
    # The file's range keeps 1e308 out; the maker itself still ends (it doubled forever before).
    with pytest.raises(ValueError, match="no letter height holds"):
        shapes.text_points("AB", spacing=1e308, count=40)


def test_a_repeated_line_is_outlined_once():
    glyphs._line_pieces.cache_clear()
    shapes.text_points("MASS", spacing=0.6, count=40)
    shapes.text_points("MASS", spacing=0.5, count=60)
    info = glyphs._line_pieces.cache_info()
    assert (info.misses, info.hits) == (1, 1)
