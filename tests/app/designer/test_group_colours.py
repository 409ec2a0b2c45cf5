"""Groups whose file gives no ``color`` are told apart: each is drawn in the colour it is named after, else the
palette's colour of its place (the colour a new group gets), not all in one grey (a newcomer on
three-through-one-point saw three grey groups; the next saw "green" drawn blue and "blue" green)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import core
from app.designer.document import PALETTE
from app.designer.scene import default_color, group_color, hex_rgb

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def test_groups_without_a_colour_get_the_palettes_colours_on_the_stage(make_designer):
    scenario = core.load_scenario(PRESETS / "three-through-one-point.json")
    assert all(g.color is None for g in scenario.groups)  # the preset gives none
    designer = make_designer(scenario)
    drawn = np.asarray(designer.layer._robots.batched_colors)
    first = np.cumsum([0] + [g.size for g in scenario.groups])[:-1]  # each group's first robot
    named = {"red": "#d62728", "green": "#2ca02c", "blue": "#1f77b4"}  # the palette's red, green and blue
    assert [g.name for g in scenario.groups] == ["red", "green", "blue"]
    assert [tuple(int(c) for c in drawn[i]) for i in first] == [hex_rgb(named[g.name]) for g in scenario.groups]
    assert len({tuple(c) for c in drawn}) == 3  # one colour a group
    assert designer.groups.color.value == hex_rgb(named["red"])  # the Colour field says the same


def test_a_group_not_named_after_a_colour_gets_the_palettes_colour_of_its_place():
    assert default_color("left wing", 3) == PALETTE[3] and default_color("Green ", 0) == PALETTE[2]


def test_a_groups_own_colour_is_kept():
    scenario = core.load_scenario(PRESETS / "simulation1.json")
    assert [group_color(scenario, gi) for gi in range(len(scenario.groups))] == [g.color for g in scenario.groups]
