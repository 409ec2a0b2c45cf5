"""The loop's batched form (core/sim/batch.py): K runs of one program stepped as one swarm give every run
the numbers it gets alone, to the last bit (runs.csv apart from wall_s, every recorded state, the summary),
whatever stops which run when, and whatever perturbs them."""

from __future__ import annotations

import csv
import dataclasses
import io
import subprocess
import sys

import numpy as np
import pytest

from core.checks.summary import summarize
from core.control.perception import Perturbation
from core.files import scenario_file
from core.sim.batch import Member, batchable, simulate_batch
from core.sim.stepper import SimulationRefused
from core.studies import robustness, work
from core.studies.runner import InlineRunner, make_chunks
from tests.helpers import TRIANGLE, group, scenario

CASES = {
    # preset, duration (s), perturbation, runs
    "experiment-noise": ("experiment", 60.0, dict(placement=0.01, sense_position=0.005, sense_velocity=0.002,
                                                  actuation=0.001), 6),  # fmt: skip
    "simulation2-delay-dropout": ("simulation2", 40.0, dict(placement=0.005, sense_position=0.002, delay=2,
                                                            dropout=0.2), 4),  # fmt: skip
    "fig2-dropout": ("fig2-crossing", 40.0, dict(sense_position=0.003, dropout=0.1), 3),
    "simulation1-placement": ("simulation1", 25.0, dict(placement=0.005), 3),
    "morph-breaks-a4-storyboard": ("morph-breaks-a4", 40.0, dict(placement=0.01, sense_position=0.002), 3),
}


def preset(name: str, duration: float):
    return dataclasses.replace(scenario_file.load_scenario(f"scenarios/{name}.json"), duration=duration)


def csv_text(rows: list[dict]) -> list[dict]:
    """runs.csv as written, without the columns starting with ``wall``."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(robustness.RUN_COLUMNS), extrasaction="ignore")
    writer.writeheader()
    for row in sorted(rows, key=lambda r: int(r["run"])):
        writer.writerow(row)
    return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in csv.DictReader(io.StringIO(
        buffer.getvalue()))]  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_batched_runs_csv_equals_one_run_a_simulation(case):
    name, duration, magnitudes, runs = CASES[case]
    program = preset(name, duration)
    perturbation = Perturbation(**magnitudes)
    assert batchable(program)
    task = robustness.RunTask(perturbation.as_dict(), 11)
    document = scenario_file.to_document(program)
    alone = [task(document, i) for i in range(runs)]
    batched = task.batch(document, list(range(runs)))
    assert sum(r["started"] is True for r in alone) >= 2, "the case must batch at least two runs"
    assert csv_text(batched) == csv_text(alone)


@pytest.mark.parametrize("case", ["experiment-noise", "simulation2-delay-dropout", "morph-breaks-a4-storyboard"])
def test_every_recorded_state_and_summary_equal_alone(case):
    name, duration, magnitudes, runs = CASES[case]
    program, perturbation = preset(name, duration), Perturbation(**magnitudes)
    members, alone = [], []
    for i in range(runs):
        try:
            _, run, _ = robustness.simulate_one(program, perturbation, 11, i, record=None)
        except SimulationRefused:
            continue
        alone.append(run)
        members.append(Member(*robustness.prepared(program, perturbation, 11, i)))
    batched = simulate_batch(members, record=True)
    for one, other in zip(alone, batched, strict=True):
        assert_same_run(one, other)
        assert summarize(one) == summarize(other)


RECORDED = ("t", "mixup_robot", "min_distance", "min_pair", "tracking_error", "mixup_per_group", "z", "v", "z_d",
            "v_d", "u_d", "u", "nz_step", "nz_pairs", "nv_step", "nv_pairs", "sat_step", "sat_robots")  # fmt: skip


def assert_same_run(one, other, recorded=RECORDED):
    assert one.stop == other.stop
    for key in recorded:
        np.testing.assert_array_equal(getattr(one, key), getattr(other, key), err_msg=key)


def test_runs_of_different_lengths_and_stops_leave_the_batch():
    """A run that meets a barrier or ends leaves the batch; the others go on as they would alone."""
    program = preset("experiment", 80.0)
    perturbation = Perturbation(placement=0.01, sense_position=0.005)
    lengths = [80.0, 30.0, 55.0, 80.0, 12.0, 80.0]
    members, alone = [], []
    for i, length in enumerate(lengths):
        placed, perception = robustness.prepared(program, perturbation, 11, i)
        placed = dataclasses.replace(placed, duration=length)
        perception.scenario = placed
        members.append(Member(placed, perception))
        placed_alone, perception_alone = robustness.prepared(program, perturbation, 11, i)
        placed_alone = dataclasses.replace(placed_alone, duration=length)
        perception_alone.scenario = placed_alone
        from core.sim.stepper import simulate

        alone.append(simulate(placed_alone, record=False, perception=perception_alone))
    batched = simulate_batch(members)
    stops = [r.stop.condition if r.stop else None for r in alone]
    assert any(stops) and not all(stops), stops  # some stop at a barrier, some run to their end
    assert len({len(r.t) for r in alone}) >= 3
    for one, other in zip(alone, batched, strict=True):
        assert_same_run(one, other, RECORDED[:6])
        assert summarize(one) == summarize(other)


def test_runs_far_apart_in_one_run_take_each_run_alone():
    """Groups spread beyond R_sense: the pair search of each run is the run's own k-d tree search."""
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [2.0, 1.6]), group("b", TRIANGLE, [6.0, 0.0], [3.0, 1.6])],
                  duration=8.0, params={"sense_radius": 1.0})  # fmt: skip
    task = robustness.RunTask(Perturbation(placement=0.01, sense_position=0.003).as_dict(), 4)
    document = scenario_file.to_document(sc)
    assert csv_text(task.batch(document, [0, 1, 2])) == csv_text([task(document, i) for i in range(3)])


def test_chunks_and_the_runner_hand_back_every_row():
    assert make_chunks(list(range(10)), 4, 1) == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9]]
    assert make_chunks(list(range(10)), 40, 2) == [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]]
    assert make_chunks([1], 8, 4) == [[1]] and make_chunks([], 3, 2) == []
    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [1.0, 1.0]), group("b", TRIANGLE, [3.0, 0.0])], duration=4.0)
    task = robustness.RunTask(Perturbation(placement=0.004, actuation=0.01).as_dict(), 2)
    document = scenario_file.to_document(sc)
    with InlineRunner() as runner:
        rows = list(runner.results(task, document, range(5), batch=2))
    assert sorted(r["run"] for r in rows) == list(range(5))
    assert csv_text(rows) == csv_text([task(document, i) for i in range(5)])


def test_default_batch_follows_the_cost_model():
    experiment = preset("experiment", 220.0)
    # 40 runs of 6 robots do not carry a second batch's fixed cost (40 x 17 < 2 x 500): one batch, not one a worker
    assert work.default_batch(experiment, 40, 2) == 40
    assert work.default_batch(experiment, 40, 1) == 40
    assert work.default_batch(experiment, 200, 2) == 100  # 200 x 17 carries two batches: one a worker
    assert work.default_batch(experiment, 200, 4) == 50
    assert work.default_batch(preset("simulation1", 10.0), 20, 2) == 10  # 48 robots a run: a batch a worker
    assert work.default_batch(experiment, 2, 2) == 1  # two runs do not pay a batched step's fixed cost
    assert work.default_batch(experiment, 1, 1) == 1
    rk4 = dataclasses.replace(experiment, integration=dataclasses.replace(experiment.integration, method="rk4"))
    assert work.default_batch(rk4, 40, 1) == 1  # RK4 runs are not batched
    big = preset("stadium-showcase", 10.0)
    assert work.default_batch(big, 40, 1) == 1  # over SMALL_SWARM robots a run
    assert work.batch_step_work(experiment, 40) < 40 * work.step_work(experiment)


def test_cli_batch_writes_the_same_runs_csv(tmp_path):
    def run(batch: str) -> list[dict]:
        out = tmp_path / f"batch-{batch}"
        subprocess.run([sys.executable, "-m", "app.cli", "robustness", "scenarios/experiment.json", "--runs", "4",
                        "--seed", "11", "--placement", "0.01", "--sense-pos", "0.005", "--duration", "30",
                        "--workers", "1", "--batch", batch, "--out", str(out)], check=True, capture_output=True)
        with open(out / "runs.csv") as f:
            return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in csv.DictReader(f)]

    assert run("4") == run("1")


@pytest.mark.parametrize("saturate, varied", [(False, False), (True, False), (False, True)])
def test_every_runs_limits_fed_for_the_whole_batch_equal_alone(saturate, varied):
    """The limit trackers are fed the whole batch at once (core.sim.batch_recorder.BatchLimits): every run's
    intervals over each limit, worst commands, clipped intervals and step count are its own alone, runs
    of different lengths and stops included, and runs flagged against limits of their own (varied: runs on the
    true state, since perceiving runs of a batch share their limits)."""
    from core.model.params import RobotLimits
    from core.sim.stepper import simulate

    limits = RobotLimits(max_speed=0.06, max_accel=0.02, max_jerk=0.05, saturate=saturate)
    program = dataclasses.replace(preset("experiment", 40.0), robot=limits)
    perturbation = Perturbation(placement=0.01, sense_position=0.005)
    lengths = [40.0, 12.0, 40.0, 27.0]
    members, alone = [], []
    for i, length in enumerate(lengths):
        runs = []
        for _ in range(2):
            placed, perception = robustness.prepared(program, perturbation, 11, i)
            own = RobotLimits(max_speed=0.05 + 0.01 * i, max_jerk=None if i == 1 else 0.05) if varied else limits
            placed = dataclasses.replace(placed, duration=length, robot=own)
            perception.scenario = placed
            # perceiving runs of a batch share their limits (core.control.batch): limits of their own, exact runs
            runs.append((placed, None if varied else perception))
        members.append(Member(*runs[0]))
        alone.append(simulate(runs[1][0], record=False, perception=runs[1][1]))
    batched = simulate_batch(members)
    assert len({len(r.t) for r in alone}) >= 3
    flagged = clipped = 0
    for one, other in zip(alone, batched, strict=True):
        a, b = one.aggregates.limits, other.aggregates.limits
        assert a.n_steps == b.n_steps and a.n_steps > 0
        assert a.worst == b.worst and set(a.worst) == {"speed", "accel", "jerk"}
        for name in ("speed", "accel", "jerk"):
            assert a.over[name].items == b.over[name].items, name
            flagged += len(a.over[name].items)
        assert a.saturated.items == b.saturated.items
        clipped += len(a.saturated.items)
        assert summarize(one) == summarize(other)
    assert flagged > 0  # the limits were crossed, so the intervals were compared
    assert (clipped > 0) == saturate


def test_every_runs_checks_and_measurements_fed_for_the_whole_batch_equal_alone():
    """The recording of a batch is fed the whole batch at once (core.sim.batch_recorder.BatchRecorder,
    core.checks.batch_checks): perturbed runs with dropouts, one stopping at a barrier and others cut at
    different lengths, each get the per-state measurements, the flag intervals (A3, A5, (6), (7)), the
    interactions of the last settle_time seconds (A6), the verdict of (8) and the flags their own alone gives."""
    from core.checks.dynamic import dynamic_checks
    from core.sim.stepper import simulate

    program = preset("fig2-crossing", 40.0)
    perturbation = Perturbation(sense_position=0.003, dropout=0.1)
    lengths = [40.0, 40.0, 23.0, 31.0, 40.0]
    members, alone = [], []
    for i, length in enumerate(lengths):
        for into in (members, alone):
            placed, perception = robustness.prepared(program, perturbation, 11, i)
            placed = dataclasses.replace(placed, duration=length)
            perception.scenario = placed
            into.append((placed, perception))
    alone = [simulate(sc, record=False, perception=p) for sc, p in alone]
    batched = simulate_batch([Member(sc, p) for sc, p in members])
    assert any(r.stop is not None and r.stop.reason == "barrier" for r in alone)
    assert len({len(r.t) for r in alone}) >= 3
    for one, other in zip(alone, batched, strict=True):
        assert_same_run(one, other, RECORDED[:6])
        a, b = one.aggregates.checker, other.aggregates.checker
        for name in ("a3", "a3_morph", "a5", "mixup", "collision"):
            assert getattr(a, name).items == getattr(b, name).items, name
        assert a.tracking(one.completed) == b.tracking(other.completed)
        assert a.t == b.t and a.last_interaction == b.last_interaction is not None
        assert [(t, r.tolist()) for t, r in a._recent] == [(t, r.tolist()) for t, r in b._recent]
        assert [f.as_dict() for f in dynamic_checks(one)] == [f.as_dict() for f in dynamic_checks(other)]
        assert summarize(one) == summarize(other)
