"""Issue 21, finding 3: the designer's studies (Robustness, Tune, Repair) go through the REST work count,
the 120 s-per-run bound and one server-wide pool, and Cancel kills their workers at once.

Before: every panel made a pool of its own (two tabs of Robustness ran 4 workers on 2 cores), a study
of 10x the REST limit started, and Cancel waited for the runs under way (still "running 1 of 4" at 210 s).
Driven from Python on a real viser server, with real worker processes read from /proc.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import time
from pathlib import Path

import pytest
import viser

import core
from app import storage
from app.designer.app import Designer
from app.designer.document import Document
from app.designer.panels.robustness import RobustnessPanel
from app.designer.session import Session
from app.settings import Settings
from tests.proc import descendants, still_there

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
LONG_S = 3000.0
"""A duration of Simulation 1 whose run takes tens of seconds here, within the REST work limit."""


def open_designer(tmp_path, scenario):
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(scenario), tmp_path / "autosave.json")
    app = Designer(server, session, storage.ScenarioStore(tmp_path), live=False)
    app.render_now()
    return server, app


@pytest.fixture
def long_designer(tmp_path):
    long = dataclasses.replace(core.load_scenario(PRESETS / "simulation1.json"), duration=LONG_S)
    server, app = open_designer(tmp_path, long)
    yield app
    app.close()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def study_workers(before: dict[int, int]) -> dict[int, int]:
    """The processes below this one that run study tasks (started since ``before``), pid -> start time:
    not the forkserver nor the resource tracker, which run no task."""
    me = os.getpid()
    new = {p: s for p, s in descendants(me).items() if p not in before}
    helpers = ("resource_tracker", "forkserver import main")
    found = still_there(new)
    return {p: new[p] for p, cmd in found.items() if not (any(h in cmd for h in helpers) and _parent(p) == me)}


def _parent(pid: int) -> int:
    try:
        text = open(f"/proc/{pid}/stat").read()
    except OSError:
        return -1
    return int(text[text.rindex(")") + 2 :].split()[1])


def shown(markdown: str) -> str:
    """Markdown as a person reads it (md_escape's backslashes gone)."""
    return markdown.replace("\\", "")


def wait_for(condition, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


def test_cancel_kills_the_study_workers_at_once_and_the_panel_says_so(long_designer):
    panel = long_designer.robustness
    panel.inputs["placement"].value = 0.005
    panel.runs.value = 4
    before = descendants(os.getpid())
    assert panel.start(None)
    assert wait_for(lambda: len(study_workers(before)) >= 1, 30), "no study worker started"
    time.sleep(1.0)  # the runs are under way (each takes tens of seconds)
    running = study_workers(before)
    assert panel.rows == []
    clicked = time.monotonic()
    panel.cancel.value = True  # a click
    assert panel.cancel.disabled  # at once, in the click
    assert panel.wait(10), "the study's thread did not end within 10 s of Cancel"
    assert wait_for(lambda: not still_there(running), 5), still_there(running)
    took = time.monotonic() - clicked
    assert took < 5.0, f"Cancel took {took:.1f} s"
    assert "cancelled" in panel.status.content, panel.status.content
    assert panel.cancel.disabled and not panel.run.disabled


def test_two_tabs_share_one_pool_of_study_workers(long_designer):
    """Two Robustness panels (two tabs) at once: at most ``study_workers`` processes run their tasks."""
    first = long_designer.robustness
    second = RobustnessPanel(first.server, first.session, first.stage)
    size = getattr(Settings(), "study_workers", 2)  # 2 before the pool existed: one per core here
    before = descendants(os.getpid())
    try:
        for panel in (first, second):
            panel.inputs["placement"].value = 0.005
            panel.runs.value = 3
            assert panel.start(None)
        assert wait_for(lambda: len(study_workers(before)) >= size, 30)
        most = 0
        for _ in range(20):  # 2 s of looking
            most = max(most, len(study_workers(before)))
            time.sleep(0.1)
        assert most <= size, f"{most} study workers for {size} in the pool: {study_workers(before)}"
    finally:
        for panel in (first, second):
            panel.cancel.value = True
        assert first.wait(30) and second.wait(30), "a study did not end within 30 s of Cancel"


def test_a_study_over_the_work_limit_is_refused_naming_it_before_it_starts(long_designer):
    panel = long_designer.robustness
    panel.inputs["placement"].value = 0.005
    panel.runs.value = 40  # 40 runs of 3,000 s of 48 robots: about 400 M robot-evaluations
    before = descendants(os.getpid())
    assert not panel.start(None)
    assert "study_max_work" in shown(panel.status.content), panel.status.content
    assert not panel.run.disabled and panel.cancel.disabled
    time.sleep(0.5)
    assert study_workers(before) == {}


def test_one_run_over_the_rest_limit_is_refused_by_the_tune_tab(tmp_path):
    huge = dataclasses.replace(core.load_scenario(PRESETS / "simulation1.json"), duration=19_000.0)
    server, app = open_designer(tmp_path, huge)
    try:
        app.tune.vary_a.value = "safe_radius=0.3,0.35"
        app.tune.vary_b.value = ""
        assert not app.tune.start(None)
        assert "api_max_work" in shown(app.tune.status.content), app.tune.status.content
    finally:
        app.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def test_each_run_of_a_study_is_held_to_the_run_time_limit(long_designer):
    from app.studies import StudyPool

    session = long_designer.session
    session.studies = StudyPool(2, Settings().work_limits, time_limit=2.0)
    panel = long_designer.robustness
    panel.inputs["placement"].value = 0.005
    panel.runs.value = 2
    start = time.monotonic()
    assert panel.start(None)
    assert panel.wait(30)
    assert time.monotonic() - start < 20
    assert "run_time_limit" in shown(panel.status.content) and "2 s" in panel.status.content, panel.status.content


class _Sleeps:
    """A study task whose every item takes ``seconds`` (a batch: one after another)."""

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def __call__(self, document, item):
        time.sleep(self.seconds)
        return item

    def batch(self, document, items):
        return [self(document, item) for item in items]


def test_a_batch_of_runs_is_held_to_its_runs_run_time_limit():
    """run_time_limit bounds each run: a batch of three runs (core.studies.runner.Batched) gets three times it,
    and one run alone still gets it once."""

    from app.studies import Bounded, RunTimeLimit
    from core.studies.runner import Batched

    limit = 0.6
    assert Bounded(Batched(_Sleeps(0.3)), os.getpid(), limit)({}, [0, 1, 2]) == [0, 1, 2]  # 0.9 s < 3 x 0.6 s
    with pytest.raises(RunTimeLimit, match="a run of the study took over 0.6 s"):
        Bounded(_Sleeps(0.9), os.getpid(), limit)({}, 0)
    with pytest.raises(RunTimeLimit, match="a batch of 2 runs of the study took over 1.2 s"):
        Bounded(Batched(_Sleeps(0.9)), os.getpid(), limit)({}, [0, 1])
