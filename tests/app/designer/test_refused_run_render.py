"""A run that cannot start (robots overlapping at t = 0) still leaves a stage that draws: the
snapshot reads the run's pictures before the run has a single state (it once raised AttributeError
in the render thread, so the page never showed "The run cannot start")."""

from __future__ import annotations

import json
import time
from pathlib import Path

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def test_a_refused_run_draws_and_says_why(designer):
    doc = json.loads((PRESETS / "experiment.json").read_text())
    doc["groups"][0]["formation"][1] = list(doc["groups"][0]["formation"][0])  # A1 at t = 0
    session = designer.session
    session.load_text(json.dumps(doc).encode(), "overlap.json")
    designer.render_now()
    player = session.player
    player.play()
    deadline = time.monotonic() + 60
    while player.status != "refused" and time.monotonic() < deadline:
        time.sleep(0.05)
    assert player.status == "refused", player.status
    assert "overlap at t = 0" in player.message
    snap = session.snapshot()
    assert snap.status == "refused" and snap.pictures == ()
    designer.render_now()  # raised before the fix


def test_the_stage_draws_while_a_run_has_no_state_yet(designer):
    """Between Play and the run's first state the token has no checker yet: the snapshot has no pictures."""
    player = designer.session.player
    player.play()
    snap = designer.session.snapshot()  # at once: most often before the first state
    assert isinstance(snap.pictures, tuple)
    designer.render_now()
