"""The designer's Robustness tab, driven from Python on a real viser server (conftest.py's ``make_designer``)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import core

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


@pytest.fixture
def designer(make_designer):
    return make_designer(dataclasses.replace(core.load_scenario(PRESETS / "experiment.json"), duration=20.0))


def test_robustness_tab_runs_in_the_background_and_opens_the_worst_placement(designer):
    panel = designer.robustness
    panel.inputs["placement"].value = 0.005
    panel.runs.value = 3
    panel.seed.value = 4
    before = designer.session.document.scenario
    panel.run.value = True  # a click
    assert panel.wait(120)
    assert len(panel.rows) == 3 and panel.summary["started"] == 3
    assert "95 % Wilson" in panel.status.content and "of 3" in panel.status.content
    for image in panel.images.values():
        assert image.visible and image.image.ndim == 3 and image.image.shape[0] > 50
    assert not panel.open_worst.disabled
    panel.open_worst.value = True
    opened = designer.session.document.scenario
    worst = panel.summary["worst_run"]
    z_before, _ = core.model.scenario.initial_state(before)
    z_opened, _ = core.model.scenario.initial_state(opened)
    shift = np.abs(z_opened - z_before).max()
    assert 0 < shift <= 4 * 0.005  # the perturbed placement, clipped at 4 standard deviations
    assert f"robustness run {worst}" in opened.name
    # The run of that placement with the exact controller is the worst row's run.
    run = core.simulate(opened, record=False)
    row = next(r for r in panel.rows if r["run"] == worst)
    assert core.summarize(run)["conditions"]["mixup"]["worst"] == row["max_mixup"]


def test_robustness_tab_refuses_bad_magnitudes_and_a_second_study(designer):
    panel = designer.robustness
    panel.inputs["dropout"].value = 2.0
    assert not panel.start(None)
    panel.inputs["dropout"].value = 0.0
    panel.inputs["placement"].value = 0.002
    panel.runs.value = 2
    assert panel.start(None)
    assert not panel.start(None)  # one at a time
    panel.cancel.value = True  # the runs under way are killed: the panel says so (issue 21 item 3)
    assert panel.wait(120)
    finished = panel.summary is not None and panel.summary["runs"] == 2  # two short runs may end before the click
    assert finished or "cancelled" in panel.status.content, panel.status.content
    assert panel.cancel.disabled and not panel.run.disabled


def test_robustness_histograms_have_titles_a_person_reads(designer):
    """The histograms were titled max_mixup, min_distance, tracking_ratio (runs.csv's columns; wave-3 trial)."""
    labels = [designer.robustness.images[key].label for key in ("max_mixup", "min_distance", "tracking_worst_m")]
    farthest = "Farthest robot from its place, final window, per run"
    assert labels == ["Max mix-up per run", "Min distance per run", farthest]


def test_robustness_tab_steps_its_runs_in_batches_with_the_rows_of_one_run_a_simulation(designer):
    """Six noisy runs on the server's two study workers: one batch of six (core.studies.work.default_batch: six
    runs of six robots do not carry a second batch's fixed cost), every row as the command line's ``--batch 1``
    gives it, apart from wall_s."""
    from core.control.perception import Perturbation
    from core.studies import robustness

    panel = designer.robustness
    panel.inputs["placement"].value = 0.005
    panel.inputs["sense_position"].value = 0.003
    panel.runs.value = 6
    panel.seed.value = 5
    program = designer.session.document.scenario
    panel.run.value = True
    assert panel.wait(120)
    assert panel.batch == 6 and "Up to 6 runs stepped as one swarm" in panel.status.content, panel.status.content
    _, alone = robustness.run_study(program, Perturbation(placement=0.005, sense_position=0.003), runs=6, seed=5,
                                    batch=1)  # fmt: skip

    def without_wall(rows):
        return sorted(({k: v for k, v in r.items() if not k.startswith("wall")} for r in rows), key=lambda r: r["run"])

    assert without_wall(panel.rows) == without_wall(alone)


def test_tune_tab_steps_its_sweep_in_batches_with_the_rows_of_one_run_a_simulation(designer):
    """A six-combination sweep on the server's two study workers: one batch of six
    (core.studies.work.default_batch), every row as ``sweep.run_combination`` gives it alone, apart from wall_s;
    the table the same as one run a simulation gives."""
    from core.files import scenario_file
    from core.studies import sweep

    panel = designer.tune
    panel.vary_a.value = "safe_radius=0.30:0.40:3"
    panel.vary_b.value = "c3z=0.005,0.02"
    document = scenario_file.to_document(designer.session.document.scenario)
    panel.run.value = True  # a click
    assert panel.wait(120)
    assert panel.batch == 6 and "Up to 6 combinations stepped as one swarm" in panel.status.content
    combos = sweep.combinations([("safe_radius", [0.3, 0.35, 0.4]), ("c3z", [0.005, 0.02])])
    alone = [sweep.run_combination(document, c) for c in combos]
    assert len({r["max_mixup"] for r in alone}) == 6

    def without_wall(rows):
        return sorted(({k: v for k, v in r.items() if not k.startswith("wall")} for r in rows),
                      key=lambda r: (r["safe_radius"], r["c3z"]))  # fmt: skip

    assert without_wall(panel.rows) == without_wall(alone)
    batched_table = panel.table()
    panel.rows = sorted(alone, key=lambda r: (r["safe_radius"], r["c3z"]))
    assert batched_table == panel.table() and batched_table in panel.status.content
