"""The designer's "Plan pass-through" (Repair tab): plan in the background, preview the lane formations as ghosts at
their key times, apply as one undoable edit (a real viser server, tests/app/designer/conftest.py's designer)."""

from __future__ import annotations

import numpy as np
import viser

from core.files import scenario_file
from core.geometry import storyboard
from tests.core.studies import crossing_programs as programs


def transit_keys(scenario) -> int:
    return sum(k.transit for g in scenario.groups for k in g.keys)


def test_plan_preview_and_apply_a_pass_through_as_one_undoable_edit(designer):
    session = designer.session
    session.load_document(scenario_file.to_document(programs.letters(90.0)))
    designer.render_now()
    panel = designer.passthrough
    assert panel.pair.options == ("all crossings", "red + green")
    panel.plan_button.value = True  # a click
    assert panel.wait(120)
    assert panel.plan is not None and panel.plan.crossings, panel.plan_status.content
    assert "red and green pass through each other in lanes" in panel.plan_status.content
    assert not panel.apply_button.disabled
    designer.render_now()
    clouds = [h for h in panel.preview_nodes if isinstance(h, viser.PointCloudHandle)]
    labels = [h.text for h in panel.preview_nodes if isinstance(h, viser.LabelHandle)]
    assert len(clouds) == len(panel.plan.inserted) == 2
    planned = panel.plan.scenario
    for ins, cloud in zip(panel.plan.inserted, clouds, strict=True):
        g = next(x for x in planned.groups if x.name == ins.group)
        places = g.path.evaluate(ins.time)[0] + storyboard.composed_offsets(g)[ins.key]
        np.testing.assert_allclose(cloud.points[:, :2], places, atol=0.02)  # viser keeps float16 points
        assert f"{ins.group} lanes t = {ins.time:g} s" in labels
    panel.preview_toggle.value = False
    designer.render_now()
    assert not panel.preview_nodes
    panel.preview_toggle.value = True
    designer.render_now()
    assert panel.preview_nodes

    revision = session.revision
    panel.apply_button.value = True
    assert session.revision == revision + 1  # one edit
    assert transit_keys(session.document.scenario) == 2
    designer.render_now()
    assert not panel.preview_nodes and panel.apply_button.disabled
    designer.edits.press(None, "Undo")
    assert transit_keys(session.document.scenario) == 0


def test_a_plan_is_not_applied_to_a_program_edited_since(designer):
    session = designer.session
    session.load_document(scenario_file.to_document(programs.letters(90.0)))
    designer.render_now()
    panel = designer.passthrough
    panel.plan_button.value = True
    assert panel.wait(120) and panel.plan is not None and panel.plan.crossings
    session.load_document(scenario_file.to_document(programs.letters(60.0)))
    designer.render_now()
    revision = session.revision
    assert not panel.apply(None)
    assert session.revision == revision and not panel.preview_nodes


def test_the_flags_warn_of_pictures_that_meet_without_lanes_and_not_of_their_pass_through(designer):
    """The crossing forecast runs with the static checks on the player's checking thread (not on the edit)."""
    from core.studies import passthrough

    session = designer.session
    drawn = programs.letters(120.0)
    session.load_document(scenario_file.to_document(drawn))
    session.player.wait_checked()
    crossing = [f for f in session.player.flags if f.check == "crossing"]
    assert len(crossing) == 1 and crossing[0].severity == "warning", [f.check for f in session.player.flags]
    assert crossing[0].detail.startswith("red's M meets green's A around t = ")
    designer.render_now()
    assert any(b.label.startswith("crossing") for b in designer.flags._buttons)
    session.load_document(scenario_file.to_document(passthrough.plan(drawn).scenario))
    session.player.wait_checked()
    assert not [f for f in session.player.flags if f.check == "crossing"]
    designer.render_now()
    assert not any(b.label.startswith("crossing") for b in designer.flags._buttons)
