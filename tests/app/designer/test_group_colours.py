"""Groups whose file gives no ``color`` are told apart: each is drawn in the palette's colour of its place (the
colour a new group gets), not all in one grey (a newcomer on three-through-one-point saw three grey groups)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import core
from app.designer.document import PALETTE
from app.designer.scene import group_color, hex_rgb

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def test_groups_without_a_colour_get_the_palettes_colours_on_the_stage(make_designer):
    scenario = core.load_scenario(PRESETS / "three-through-one-point.json")
    assert all(g.color is None for g in scenario.groups)  # the preset gives none
    designer = make_designer(scenario)
    drawn = np.asarray(designer.layer._robots.batched_colors)
    first = np.cumsum([0] + [g.size for g in scenario.groups])[:-1]  # each group's first robot
    assert [tuple(int(c) for c in drawn[i]) for i in first] == [hex_rgb(PALETTE[gi]) for gi in range(3)]
    assert len({tuple(c) for c in drawn}) == 3  # one colour a group


def test_a_groups_own_colour_is_kept():
    scenario = core.load_scenario(PRESETS / "simulation1.json")
    assert [group_color(scenario, gi) for gi in range(len(scenario.groups))] == [g.color for g in scenario.groups]
