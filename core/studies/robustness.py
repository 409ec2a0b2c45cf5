"""Robustness studies: N seeded perturbed runs of one program, the share of runs in which each of the
paper's conditions holds (with a 95 % Wilson interval), the margins' distributions, the worst run.

Run i of a study with seed S draws its perturbations (``core.control.perception``) from the streams spawned from
(S, i), so the same seed gives the same runs in any order, in worker processes or on Dask (the study
runner of every study, ``core.studies.runner``). A run whose placement
breaks A1 at t = 0 "could not start" and is counted apart: the shares are over the runs that started.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from core.checks.conditions import verdicts
from core.checks.summary import summarize
from core.control.perception import PerceivingController, Perturbation, Streams, dropout_steps, place
from core.files import scenario_file
from core.model.scenario import Scenario
from core.results.run import Run
from core.sim.stepper import SimulationRefused, check_can_simulate, simulate
from core.studies.runner import Runner, WorkerPool, make_chunks, open_runner

STUDY_FORMAT = "massgame.robustness/1"
WILSON_Z = 1.959963984540054
"""The standard normal quantile of 97.5 %: a two-sided 95 % interval."""

RUN_COLUMNS = (
    "run", "started", "holds_6", "holds_7", "holds_8", "all_hold", "max_mixup", "min_distance", "tracking_worst_m",
    "tracking_settled_at", "stop", "stop_t", "brakes", "brakes_collision", "brakes_formation", "braking_robots",
    "dropped", "graph_split_t", "flags", "refused", "wall_s",
)  # fmt: skip
MARGINS = ("max_mixup", "min_distance", "tracking_worst_m")


def wilson_interval(successes: int, trials: int, z: float = WILSON_Z) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (95 % by default); (0, 1) for no trials.

    Args:
        successes: runs in which the condition held.
        trials: runs counted.
        z: the normal quantile (1.96 for 95 %).
    """
    if trials <= 0:
        return 0.0, 1.0
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: successes must be 0..{trials}, got {successes}")
    p = successes / trials
    z2 = z * z
    centre = (p + z2 / (2 * trials)) / (1 + z2 / trials)
    half = z / (1 + z2 / trials) * math.sqrt(p * (1 - p) / trials + z2 / (4 * trials * trials))
    return max(0.0, centre - half), min(1.0, centre + half)


def prepare(
    scenario: Scenario, perturbation: Perturbation, seed: int, index: int
) -> tuple[Scenario, PerceivingController | None]:
    """Run ``index``'s scenario (its placement drawn) and its perception (None when only placement is perturbed)."""
    streams = Streams.of(seed, index)
    placed = place(scenario, perturbation, streams.placement)
    drop_at = dropout_steps(placed, perturbation, streams.dropout)
    if not perturbation.perceives:
        return placed, None
    return placed, PerceivingController(placed, perturbation, streams, drop_at)


def simulate_one(
    scenario: Scenario, perturbation: Perturbation, seed: int, index: int, *, record: Any = False
) -> tuple[Scenario, Run, PerceivingController | None]:
    """Run ``index`` of a study; zero perturbation gives ``core.simulate(scenario)`` bit for bit.

    Raises:
        SimulationRefused: the placement breaks A1 (or A2) at t = 0: the run could not start.
    """
    placed, perception = prepared(scenario, perturbation, seed, index)
    return placed, simulate(placed, record=record, perception=perception), perception


def prepared(
    scenario: Scenario, perturbation: Perturbation, seed: int, index: int
) -> tuple[Scenario, PerceivingController | None]:
    """Run ``index``'s scenario and perception as it runs (a perceiving run under ZOH), checked to start.

    Raises:
        SimulationRefused: the placement breaks A1 (or A2) at t = 0.
    """
    placed, perception = prepare(scenario, perturbation, seed, index)
    check_can_simulate(placed)
    if perception is not None and placed.integration.method != "zoh":
        placed = dataclasses.replace(placed, integration=dataclasses.replace(placed.integration, method="zoh"))
        perception.scenario = placed
    return placed, perception


def result_row(
    index: int, run: Run, summary: dict[str, Any], perception: PerceivingController | None, wall: float
) -> dict:
    """One run's row: the conditions, the margins, the perception events."""
    c = summary["conditions"]
    p = run.scenario.params
    max_mixup, min_distance = c["mixup"]["worst"], c["min_distance"]["worst"]
    stop = run.stop
    if stop is not None and stop.reason == "barrier" and np.isfinite(stop.value):
        if stop.condition == "formation":  # the value where the barrier was met, past the last state kept
            max_mixup = max(max_mixup, stop.value)
        elif stop.condition == "collision":
            min_distance = min(min_distance if min_distance is not None else math.inf, stop.value)
    ev = perception.events if perception is not None else None
    swarm = run.swarm
    held = verdicts(summary)
    return {
        "run": index,
        "started": True,
        "holds_6": held.mixup,
        "holds_7": held.min_distance,
        "holds_8": held.tracking,
        "all_hold": held.all_hold,
        "max_mixup": max_mixup,
        "min_distance": min_distance,
        "tracking_worst_m": c["tracking"]["worst_m"],
        "tracking_settled_at": c["tracking"]["settled_at"],
        "stop": "" if stop is None else stop.condition or stop.reason,
        "stop_t": "" if stop is None else stop.t,
        "brakes": ev.brakes if ev else 0,
        "brakes_collision": ev.brakes_collision if ev else 0,
        "brakes_formation": ev.brakes_formation if ev else 0,
        "braking_robots": len(ev.braking_robots) if ev else 0,
        "dropped": " ".join(f"{swarm.robot_id(r)}@{t:g}" for r, t in ev.dropped) if ev else "",
        "graph_split_t": "" if ev is None or ev.graph_split_t is None else ev.graph_split_t,
        "flags": " ".join(sorted({f["check"] for f in summary["flags"]})),
        "refused": "",
        "wall_s": round(wall, 3),
        "_bound": (p.epsilon, p.collision_distance),
    }


@dataclasses.dataclass(frozen=True)
class RunTask:
    """One study's runs as a picklable task for a study runner (``core.studies.runner.Runner.results``):
    ``task(document, index)``."""

    perturbation: dict[str, Any]
    seed: int
    duration: float | None = None

    def __call__(self, document: dict[str, Any], index: int) -> dict[str, Any]:
        start = time.perf_counter()
        scenario = scenario_file.scenario_from_data(document)
        if self.duration is not None:
            scenario = dataclasses.replace(scenario, duration=self.duration)
        perturbation = Perturbation(**self.perturbation)
        try:
            _, run, perception = simulate_one(scenario, perturbation, self.seed, index)
        except SimulationRefused as err:
            return refused_row(index, err, time.perf_counter() - start)
        row = result_row(index, run, summarize(run), perception, time.perf_counter() - start)
        row.pop("_bound")
        return row

    def batch(self, document: dict[str, Any], indices: list[int]) -> list[dict[str, Any]]:
        """The rows of runs ``indices`` stepped as one batch (``core.sim.batch``): the same rows as
        ``task(document, i)`` for each, apart from ``wall_s`` (the batch's wall time shared evenly).
        A program that cannot be batched (``core.sim.batch.batchable``) runs one run at a time."""
        from core.sim.batch import Member, batchable, simulate_batch

        start = time.perf_counter()
        scenario = scenario_file.scenario_from_data(document)
        if self.duration is not None:
            scenario = dataclasses.replace(scenario, duration=self.duration)
        perturbation = Perturbation(**self.perturbation)
        rows: dict[int, dict[str, Any]] = {}
        members: list[tuple[int, Member]] = []
        for index in indices:
            try:
                placed, perception = prepared(scenario, perturbation, self.seed, index)
            except SimulationRefused as err:
                rows[index] = refused_row(index, err, 0.0)
                continue
            members.append((index, Member(placed, perception)))
        if members and not batchable(members[0][1].scenario):
            return [self(document, index) for index in indices]
        if members:
            runs = simulate_batch([m for _, m in members])
            for (index, member), run in zip(members, runs, strict=True):
                row = result_row(index, run, summarize(run), member.perception, 0.0)
                row.pop("_bound")
                rows[index] = row
        wall = round((time.perf_counter() - start) / max(len(indices), 1), 3)
        for row in rows.values():
            row["wall_s"] = wall
        return [rows[i] for i in indices]


def refused_row(index: int, err: SimulationRefused, wall: float) -> dict[str, Any]:
    """The row of a run whose placement could not start."""
    row: dict[str, Any] = {c: "" for c in RUN_COLUMNS}
    row.update(run=index, started=False, all_hold=False, refused=str(err), wall_s=round(wall, 3))
    return row


def badness(row: dict[str, Any], epsilon: float, collision_distance: float) -> tuple[int, float, int]:
    """Sort key of the worst run first: most conditions failed, then the smallest relative margin
    (of the mix-up to eps and of the minimum distance to 2r), then the run index."""
    failed = sum(not _true(row[k]) for k in ("holds_6", "holds_7", "holds_8"))
    mix_margin = (epsilon - float(row["max_mixup"])) / epsilon
    dist = row["min_distance"]
    dist_margin = (float(dist) - collision_distance) / collision_distance if dist not in ("", None) else math.inf
    return -failed, min(mix_margin, dist_margin), int(row["run"])


def _true(value: Any) -> bool:
    return value is True or str(value) == "True"


def study_summary(
    scenario: Scenario, perturbation: Perturbation, seed: int, rows: list[dict[str, Any]]
) -> dict[str, Any]:
    """The study's JSON: counts, the share of started runs keeping each condition with its 95 % Wilson
    interval, the margins (min, median, max), the brakes and dropouts, the worst run."""
    p = scenario.params
    started = [r for r in rows if _true(r["started"])]
    n = len(started)
    shares = {}
    for key, label in (("holds_6", "(6)"), ("holds_7", "(7)"), ("holds_8", "(8)"), ("all_hold", "all")):
        held = sum(_true(r[key]) for r in started)
        low, high = wilson_interval(held, n)
        shares[label] = {"held": held, "runs": n, "share": held / n if n else None, "wilson_95": [low, high]}
    margins = {}
    for key in MARGINS:
        values = np.array([float(r[key]) for r in started if r[key] not in ("", None)], dtype=np.float64)
        margins[key] = (
            {"min": float(values.min()), "median": float(np.median(values)), "max": float(values.max())}
            if values.size else None
        )  # fmt: skip
    worst = sorted(started, key=lambda r: badness(r, p.epsilon, p.collision_distance))[0] if started else None
    return {
        "format": STUDY_FORMAT,
        "scenario": scenario.name,
        "n_robots": sum(g.size for g in scenario.groups),
        "duration": scenario.duration,
        "perturbation": perturbation.as_dict(),
        "integration": "zoh" if perturbation.perceives else scenario.integration.method,
        "random": perturbation.is_random,
        "seed": seed,
        "runs": len(rows),
        "could_not_start": len(rows) - n,
        "started": n,
        "shares": shares,
        "bounds": {"epsilon": p.epsilon, "two_r": p.collision_distance, "tracking_m": scenario.tracking_tolerance_m},
        "margins": margins,
        "brakes": sum(int(r["brakes"] or 0) for r in started),
        "runs_with_brakes": sum(1 for r in started if int(r["brakes"] or 0) > 0),
        "runs_with_dropout": sum(1 for r in started if r["dropped"]),
        "runs_with_graph_split": sum(1 for r in started if r["graph_split_t"] not in ("", None)),
        "stops": {s: sum(1 for r in started if r["stop"] == s) for s in sorted({r["stop"] for r in started} - {""})},
        "worst_run": None if worst is None else int(worst["run"]),
    }


def write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(RUN_COLUMNS), extrasaction="ignore")
        writer.writeheader()
        for row in sorted(rows, key=lambda r: int(r["run"])):
            writer.writerow(row)


def plot_margins(summary: dict[str, Any], rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """One histogram PNG per margin (``margin-<name>.png``) with its bound as a red line.

    Drawn on matplotlib's Agg canvas without pyplot, with fixed margins (``MARGIN_LAYOUT``) rather than
    ``tight_layout``, which draws every figure once more to measure its labels (a third of the figures'
    time; the labels here are short and of known size)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    bounds = summary["bounds"]
    what = {
        "max_mixup": ("max mix-up index over the run (m)", bounds["epsilon"], "eps", 1.0),
        "min_distance": ("min distance between two robots (m)", bounds["two_r"], "2r", 1.0),
        "tracking_worst_m": ("farthest robot from its place over the final window (m)", bounds["tracking_m"],
                             "tolerance", 1.0),
    }
    started = [r for r in rows if _true(r["started"])]
    written = []
    for key, (label, bound, bound_name, scale) in what.items():
        values = np.array([scale * float(r[key]) for r in started if r[key] not in ("", None)])
        fig = Figure(figsize=(5.0, 3.2), dpi=110)
        FigureCanvasAgg(fig)
        fig.subplots_adjust(**MARGIN_LAYOUT)
        ax = fig.add_subplot()
        if values.size:
            ax.hist(values, bins=min(30, max(5, values.size // 2)), color="#4c72b0")
        ax.axvline(bound, color="#d62728", linestyle="--", label=f"{bound_name} = {bound:g}")
        share = summary["shares"][{"max_mixup": "(6)", "min_distance": "(7)", "tracking_worst_m": "(8)"}[key]]
        held = f"{share['held']} of {share['runs']} runs hold" if share["runs"] else "no run started"
        ax.set_title(f"{summary['scenario'][:50]}\n{held}; {perturbation_text(summary['perturbation'])}", fontsize=8)
        ax.set_xlabel(label)
        ax.set_ylabel("runs")
        ax.legend(fontsize=8)
        path = out / f"margin-{key.replace('_', '-')}.png"
        fig.savefig(path)
        written.append(path)
    return written


MARGIN_LAYOUT = {"left": 0.13, "right": 0.97, "bottom": 0.15, "top": 0.86}
"""The margin plots' axes within the figure (fractions): room for the tick labels, the axis labels and a
two-line title of 8 pt."""


def perturbation_text(perturbation: dict[str, Any]) -> str:
    units = {"placement": "m", "sense_position": "m", "sense_velocity": "m/s", "actuation": "m/s^2",
             "delay": "periods", "dropout": ""}  # fmt: skip
    on = [f"{k} {v:g} {units[k]}".strip() for k, v in perturbation.items() if v]
    return ", ".join(on) if on else "no perturbation"


def write_worst(
    scenario: Scenario, perturbation: Perturbation, seed: int, index: int, folder: Path
) -> dict[str, Any]:
    """Rerun run ``index`` (the same draws: the same run) with its record, as a run folder
    ``massgame simulate`` would write (the scenario with its perturbed placement), plus
    ``perturbation.json``."""
    from core.files import run_writer

    folder.mkdir(parents=True, exist_ok=True)
    placed, run, perception = simulate_one(scenario, perturbation, seed, index, record=folder)
    summary = run_writer.write_run(run, folder)
    events = perception.events if perception is not None else None
    run_writer.write_json(
        folder / "perturbation.json",
        {
            "format": STUDY_FORMAT,
            "perturbation": perturbation.as_dict(),
            "seed": seed,
            "run": index,
            "brakes": events.brakes if events else 0,
            "dropped": [[run.swarm.robot_id(r), t] for r, t in events.dropped] if events else [],
            "graph_split_t": events.graph_split_t if events else None,
            "graph_split_groups": events.graph_split_groups if events else [],
        },
    )
    run.close()
    return summary


@dataclasses.dataclass(frozen=True)
class WorstTask:
    """``write_worst`` as a picklable task for a study runner: ``task(document, index)`` writes run ``index``'s
    folder (a worker simulates the worst run again while the study's process draws the margins)."""

    perturbation: dict[str, Any]
    seed: int
    folder: str

    def __call__(self, document: dict[str, Any], index: int) -> dict[str, Any]:
        scenario = scenario_file.scenario_from_data(document)
        return write_worst(scenario, Perturbation(**self.perturbation), self.seed, index, Path(self.folder))


def format_study(summary: dict[str, Any]) -> str:
    """The study as a few readable lines for the terminal."""
    lines = [
        f"{summary['scenario']}: {summary['runs']} runs (seed {summary['seed']}), "
        f"{perturbation_text(summary['perturbation'])}; {summary['could_not_start']} could not start (A1 at t = 0)"
    ]
    if not summary["random"]:
        lines.append("  (nothing random is perturbed: every run is the same run)")
    for label, share in summary["shares"].items():
        if not share["runs"]:
            continue
        low, high = share["wilson_95"]
        name = "all three" if label == "all" else label
        lines.append(f"  {name:<9} held in {share['held']:>4} of {share['runs']} runs: {100 * share['share']:5.1f} % "
                     f"(95 % Wilson {100 * low:.1f}-{100 * high:.1f} %)")  # fmt: skip
    m = summary["margins"]
    if m["max_mixup"]:
        lines.append(f"  max mix-up   {m['max_mixup']['min']:.4g} .. {m['max_mixup']['median']:.4g} .. "
                     f"{m['max_mixup']['max']:.4g} m (min, median, max; eps = {summary['bounds']['epsilon']:g})")
        lines.append(f"  min distance {m['min_distance']['min']:.4g} .. {m['min_distance']['median']:.4g} .. "
                     f"{m['min_distance']['max']:.4g} m (2r = {summary['bounds']['two_r']:g})")
        far = m["tracking_worst_m"]
        lines.append(f"  tracking     {far['min']:.4g} .. {far['median']:.4g} .. {far['max']:.4g} m from its place "
                     f"(the farthest robot over the final window; tolerance {summary['bounds']['tracking_m']:.4g} m)")
    if summary["stops"]:
        lines.append("  stopped at a barrier: " + ", ".join(f"{k} {v}" for k, v in summary["stops"].items()))
    lines.append(f"  brakes (a robot's perception at a barrier): {summary['brakes']} robot-periods in "
                 f"{summary['runs_with_brakes']} runs; dropouts in {summary['runs_with_dropout']} runs, "
                 f"graph split in {summary['runs_with_graph_split']}")  # fmt: skip
    return "\n".join(lines)


def batches_text(runs: int, batch: int, runner: Runner) -> str:
    """How ``runs`` runs go with ``batch`` a simulation on ``runner``, as the command says it: the batches its
    ``results`` makes (``core.studies.runner.make_chunks``: at least one a worker, so that every core steps
    one), e.g. "; 2 batches of 20 on 2 workers"; "" for one run a simulation."""
    if batch <= 1 or runs < 2:
        return ""
    sizes = [len(c) for c in make_chunks(list(range(runs)), batch, runner.window)]
    shown = f"{sizes[0]}" if len(set(sizes)) == 1 else f"{max(sizes)} or fewer"
    return f"; {len(sizes)} batch{'es' if len(sizes) > 1 else ''} of {shown} on {runner.window} worker(s)"


def run_study(
    scenario: Scenario,
    perturbation: Perturbation,
    *,
    runs: int,
    seed: int = 0,
    workers: int = 1,
    pool: WorkerPool | None = None,
    batch: int | None = None,
) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A whole study in worker processes (``workers`` > 1, or a shared ``pool``) or in this process: its
    summary and rows.

    For callers that want a robustness figure of a program (ranking repairs by robustness, scripts);
    a delay alone (nothing random) runs once.

    Args:
        scenario: the program.
        perturbation: what is perturbed, and how much.
        runs: perturbed runs.
        seed: the study's seed.
        workers: worker processes of the study's own (1: in this process); with ``pool``, the most runs
            in flight at once.
        pool: a worker pool shared with other studies (``core.studies.runner.WorkerPool``).
        batch: runs stepped as one swarm in one simulation (``core.sim.batch``; 1: one run a simulation);
            None: ``core.studies.work.default_batch``. The rows are the same either way, apart from ``wall_s``.
    """
    from core.studies.work import default_batch

    runs = runs if perturbation.is_random else 1
    task = RunTask(perturbation.as_dict(), seed)
    document = scenario_file.to_document(scenario)
    with open_runner(workers if workers > 1 or pool is not None else 0, pool=pool) as runner:
        size = batch if batch is not None else default_batch(scenario, runs, runner.window)
        rows = list(runner.results(task, document, range(runs), batch=size))
    return study_summary(scenario, perturbation, seed, rows), rows
