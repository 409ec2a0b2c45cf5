"""The Tune and Robustness panels share one Cancel and one wait (``app.designer.panels.base.StudyPanel``):
Tune's Cancel kills its sweep's workers at once and says so, as Robustness's does
(``test_designer_studies.py``). A real viser server and real worker processes read from /proc."""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import time

import pytest

import core
from app.designer.panels.base import StudyPanel
from app.designer.panels.robustness import RobustnessPanel
from app.designer.panels.tune import TunePanel
from tests.app.designer.test_designer_studies import LONG_S, PRESETS, open_designer, study_workers, wait_for
from tests.proc import descendants, still_there


def test_the_study_panels_cancel_and_wait_with_the_one_base_method():
    for panel in (TunePanel, RobustnessPanel):
        assert issubclass(panel, StudyPanel)
        assert panel.stop is StudyPanel.stop and panel.wait is StudyPanel.wait, panel


@pytest.fixture
def long_tune(tmp_path):
    long = dataclasses.replace(core.load_scenario(PRESETS / "simulation1.json"), duration=LONG_S)
    server, app = open_designer(tmp_path, long)
    yield app.tune
    app.close()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def test_tunes_cancel_kills_the_sweeps_workers_at_once_and_the_panel_says_so(long_tune):
    panel = long_tune
    panel.vary_a.value = "c3v=0.2,0.25"  # runs of tens of seconds each (0.3 m stops at a barrier at once)
    panel.vary_b.value = ""
    before = descendants(os.getpid())
    assert panel.start(None)
    assert wait_for(lambda: len(study_workers(before)) >= 1, 30), "no sweep worker started"
    time.sleep(1.0)  # the runs are under way (each takes tens of seconds)
    running = study_workers(before)
    assert panel.rows == []
    panel.cancel.value = True  # a click
    assert panel.cancel.disabled and "cancel" in panel.status.content  # at once: "cancelling..." (or done already)
    assert panel.wait(10), "the sweep's thread did not end within 10 s of Cancel"
    assert wait_for(lambda: not still_there(running), 5), still_there(running)
    assert "cancelled" in panel.status.content, panel.status.content
    assert panel.cancel.disabled and not panel.run.disabled
