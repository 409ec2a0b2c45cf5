"""The Groups panel's formation templates (app/designer/templates.py): each gives the robots asked for,
``spacing`` apart, centred, turned by ``heading``, rounded to the micrometre for the file. Checked from
the offsets themselves (distances, means, a rotation), not against ``core.geometry.shapes``, which
makes them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from app.designer import templates
from core.geometry import shapes

MICROMETRE = 1e-6


def test_the_groups_panel_adds_a_group_of_every_core_template(designer):
    panel = designer.groups
    assert set(panel.template.options) == set(shapes.TEMPLATES)  # what a person picks from
    panel.rows.value, panel.cols.value, panel.count.value, panel.spacing.value = 2, 3, 5, 0.8
    for kind in shapes.TEMPLATES:
        panel.template.value = kind
        panel.add_button.value = True  # a click
        added = designer.session.document.scenario.groups[-1].formation
        assert len(added) == (6 if kind == "grid" else 5), kind
        assert pdist(added).min() == pytest.approx(0.8, abs=2 * MICROMETRE), kind
    assert len(designer.session.document.scenario.groups) == 2 + len(shapes.TEMPLATES)


@pytest.mark.parametrize("kind", ["grid", "line", "circle", "wedge", "disc"])
@pytest.mark.parametrize("count", [2, 3, 7, 12])
def test_a_template_has_its_count_spacing_centre_and_heading(kind, count):
    spacing, heading = 0.7, 15.0
    rows, cols = (2, math.ceil(count / 2)) if kind == "grid" else (2, 3)
    offsets = np.array(templates.formation(kind, count=count, rows=rows, cols=cols, spacing=spacing, heading=heading))
    assert offsets.shape == (rows * cols if kind == "grid" else count, 2)
    assert np.all(np.abs(offsets * 1e6 - np.round(offsets * 1e6)) < 1e-6)  # whole micrometres
    assert pdist(offsets).min() == pytest.approx(spacing, abs=2 * MICROMETRE)  # neighbours spacing apart
    np.testing.assert_allclose(offsets.mean(axis=0), 0.0, atol=MICROMETRE)  # about the group's position
    unturned = np.array(templates.formation(kind, count=count, rows=rows, cols=cols, spacing=spacing))
    a = math.radians(heading)
    turned = unturned @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])  # counter-clockwise
    np.testing.assert_allclose(offsets, turned, atol=2 * MICROMETRE)


def test_a_bad_template_is_refused_with_its_reason():
    with pytest.raises(ValueError, match="unknown template 'star'"):
        templates.formation("star")
    with pytest.raises(ValueError, match="a grid needs at least 1 x 1 robots, got 0 x 3"):
        templates.formation("grid", rows=0, cols=3)


def test_a_formation_over_the_designers_robot_limit_is_refused_in_the_fields_words():
    with pytest.raises(ValueError, match=r"Rows x Columns = 1,000 x 1,000 = 1,000,000 robots, over the 10,000"):
        templates.formation("grid", rows=1000, cols=1000)
    with pytest.raises(ValueError, match=r"Robots \(line, circle, wedge\) = 100,000, over the 10,000"):
        templates.formation("line", count=100_000)
    assert len(templates.formation("grid", rows=100, cols=100)) == templates.MAX_ROBOTS  # the limit itself is kept


def test_add_group_over_the_limit_changes_nothing(designer):
    """A newcomer typed Rows 1000 x Columns 1000: the page clamped both to 200 without a word and made a
    40,000-robot group (under the file's 50,000). The fields have no maximum now (the Chromium test), and a
    formation over the designer's limit is refused."""
    panel, before = designer.groups, designer.session.document
    panel.template.value, panel.rows.value, panel.cols.value = "grid", 150, 200
    panel.add_button.value = True  # a click
    assert designer.session.document is before  # nothing added, nothing to undo
    panel.template.value, panel.count.value = "line", 20_000
    panel.add_button.value = True
    assert designer.session.document is before
