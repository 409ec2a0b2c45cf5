"""Tuning sweeps: the Cartesian product of parameter values, each simulated headless, one row each.

The paper chose R_safe and R_sense "by trial and error"; a sweep answers which radii and gains keep
the formation (6), avoid collisions (7) and still converge (8) for a given program. Its runs go through
the study runner (``core.studies.runner``): ``runner.results(TASK, document, combinations, batch=N)``, with
``batch`` > 1 the combinations that can share a batch stepped as one swarm (``core.sim.batch``), the
same rows apart from ``wall_s``.
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
import math
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from core.checks.conditions import verdicts
from core.checks.summary import summarize
from core.files import scenario_file
from core.model.params import Params
from core.model.scenario import Scenario
from core.results.run import Run
from core.sim.stepper import SimulationRefused, check_can_simulate, simulate
from core.studies.compare import metrics

PARAMETERS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(Params))
RESULT_COLUMNS = (
    "max_mixup", "min_distance", "tracking_worst_m", "crossing_finished_t", "holds_6", "holds_7", "holds_8",
    "all_hold", "stop", "flags", "wall_s",
)  # fmt: skip


class SweepError(ValueError):
    """A --vary that cannot be read, or names no parameter."""


MAX_COMBINATIONS = 10_000
"""Runs of one sweep (the product of the value counts), refused over this before any combination is built."""


def parse_vary(text: str) -> tuple[str, list[float]]:
    """``name=start:stop:count`` (count values, ends included, at most MAX_COMBINATIONS) or ``name=a,b,c``."""
    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not values.strip():
        raise SweepError(f"--vary {text!r}: expected NAME=START:STOP:COUNT or NAME=A,B,C")
    if name not in PARAMETERS:
        raise SweepError(f"--vary {text!r}: unknown parameter {name!r}; expected one of {', '.join(PARAMETERS)}")
    try:
        if ":" in values:
            start, stop, count = values.split(":")
            n = int(count)
            if n < 1:
                raise ValueError("count must be at least 1")
            if n > MAX_COMBINATIONS:
                raise ValueError(f"count {n} is over the limit of {MAX_COMBINATIONS} runs per sweep")
            grid = np.linspace(float(start), float(stop), n).tolist() if n > 1 else [float(start)]
        else:
            grid = [float(v) for v in values.split(",") if v.strip()]
    except ValueError as err:
        raise SweepError(f"--vary {text!r}: {err}") from None
    if not grid or not all(math.isfinite(v) and v > 0 for v in grid):
        raise SweepError(f"--vary {text!r}: every value must be a positive number")
    return name, [round(v, 12) for v in grid]


def combinations(varies: Iterable[tuple[str, list[float]]]) -> list[dict[str, float]]:
    varies = list(varies)
    names = [n for n, _ in varies]
    if len(set(names)) != len(names):
        raise SweepError(f"a parameter is varied twice: {names}")
    runs = math.prod(len(v) for _, v in varies)  # counted before any combination is built
    if runs > MAX_COMBINATIONS:
        counts = " x ".join(str(len(v)) for _, v in varies)
        raise SweepError(f"{counts} = {runs} combinations, over the limit of {MAX_COMBINATIONS} runs per sweep")
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*[v for _, v in varies])]


def key_of(combo: dict[str, float]) -> tuple[tuple[str, str], ...]:
    return tuple(sorted((k, repr(float(v))) for k, v in combo.items()))


def run_combination(document: dict[str, Any], combo: dict[str, float]) -> dict[str, Any]:
    """Simulate the scenario document with these parameter values; one result row (picklable in and out)."""
    start = time.perf_counter()
    try:
        scenario = combination_scenario(document, combo)
        run = simulate(scenario, record=False)  # the summary only: a sweep keeps no timelines
    except (SimulationRefused, ValueError) as err:
        return refused_row(combo, err, time.perf_counter() - start)
    return result_row(combo, run, time.perf_counter() - start)


def combination_scenario(document: dict[str, Any], combo: dict[str, float]) -> Scenario:
    """The program with the combination's parameter values.

    Raises:
        ValueError: a value out of its range; SimulationRefused: the program with it cannot start (A1, A2).
    """
    scenario = scenario_file.scenario_from_data({**document, "params": {**document["params"], **combo}})
    check_can_simulate(scenario)
    return scenario


def refused_row(combo: dict[str, float], err: Exception, wall: float) -> dict[str, Any]:
    """The row of a combination that could not run."""
    row: dict[str, Any] = dict(combo)
    row.update({c: "" for c in RESULT_COLUMNS})
    row.update(stop=f"refused: {err}", all_hold=False, wall_s=round(wall, 3))
    return row


def result_row(combo: dict[str, float], run: Run, wall: float) -> dict[str, Any]:
    """The row of a combination's run."""
    row: dict[str, Any] = dict(combo)
    summary = summarize(run)
    found = metrics(run, summary)
    held = verdicts(summary)
    row.update(
        max_mixup=found["max_mixup"],
        min_distance=found["min_distance"],
        tracking_worst_m=found["tracking_worst_m"],
        crossing_finished_t=found["crossing_finished_t"],
        holds_6=held.mixup,
        holds_7=held.min_distance,
        holds_8=held.tracking,
        all_hold=held.all_hold,
        stop="" if run.stop is None else run.stop.condition or run.stop.reason,
        flags=" ".join(sorted({f["check"] for f in summary["flags"]})),
        wall_s=round(wall, 3),
    )
    return row


class CombinationTask:
    """A sweep's study task (``core.studies.runner``): ``task(document, combo)`` is ``run_combination``, and
    ``task.batch(document, combos)`` the same rows with the combinations that can share a batch
    (``core.sim.batch.share_key``) stepped as one swarm each, apart from ``wall_s`` (the chunk's wall
    time shared evenly). The runner sends chunks to ``batch`` when it is asked for ``batch`` > 1."""

    def __call__(self, document: dict[str, Any], combo: dict[str, float]) -> dict[str, Any]:
        return run_combination(document, combo)

    def batch(self, document: dict[str, Any], combos: list[dict[str, float]]) -> list[dict[str, Any]]:
        from core.sim.batch import Member, share_key, simulate_batch

        start = time.perf_counter()
        rows: dict[int, dict[str, Any]] = {}
        shared: dict[Any, list[tuple[int, Scenario]]] = {}
        for k, combo in enumerate(combos):
            try:
                scenario = combination_scenario(document, combo)
            except (SimulationRefused, ValueError) as err:
                rows[k] = refused_row(combo, err, 0.0)
                continue
            key = share_key(scenario)
            if key is None:
                rows[k] = run_combination(document, combo)
            else:
                shared.setdefault(key, []).append((k, scenario))
        for members in shared.values():
            runs = simulate_batch([Member(scenario) for _, scenario in members])
            for (k, _), run in zip(members, runs, strict=True):
                rows[k] = result_row(combos[k], run, 0.0)
        wall = round((time.perf_counter() - start) / max(len(combos), 1), 3)
        for row in rows.values():
            row["wall_s"] = wall
        return [rows[k] for k in range(len(combos))]


TASK = CombinationTask()
"""The sweep's task, for ``runner.results(TASK, document, combos, batch=N)``."""


def read_done(path: Path, names: list[str]) -> tuple[list[dict[str, str]], set]:
    """Rows already in sweep.csv and the keys of their combinations (a rerun skips them)."""
    if not path.exists():
        return [], set()
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    done = set()
    for row in rows:
        try:
            done.add(key_of({n: float(row[n]) for n in names}))
        except (KeyError, ValueError):
            continue
    return rows, done


class ResultFile:
    """sweep.csv, appended row by row as results arrive (flushed, so an interrupt keeps them)."""

    def __init__(self, path: Path, names: list[str]) -> None:
        self.path = path
        self.columns = [*names, *RESULT_COLUMNS]
        fresh = not path.exists() or path.stat().st_size == 0
        if not fresh:
            with open(path, newline="") as f:
                header = next(csv.reader(f), [])
            if header != self.columns:
                raise SweepError(f"{path} has columns {header}, not those of this sweep: use another --out")
        self._file = open(path, "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=self.columns)
        if fresh:
            self._writer.writeheader()
            self._file.flush()

    def append(self, row: dict[str, Any]) -> None:
        self._writer.writerow({k: row.get(k, "") for k in self.columns})
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def _luminance(rgb: tuple[float, float, float]) -> float:
    """WCAG relative luminance of an sRGB colour with channels in 0..1."""
    lin = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in rgb[:3]]
    return 0.2126 * lin[0] + 0.7152 * lin[1] + 0.0722 * lin[2]


def contrast(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    """WCAG contrast ratio of two sRGB colours (1 to 21)."""
    la, lb = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (la + 0.05) / (lb + 0.05)


def text_color(background: tuple[float, float, float]) -> str:
    """``"white"`` or ``"black"``, whichever reads better on the cell's colour (the larger contrast):
    the heat map's ends (dark red, dark green) need white, its middle (yellow) black."""
    return "white" if contrast(background, (1.0, 1.0, 1.0)) > contrast(background, (0.0, 0.0, 0.0)) else "black"


HEAT_MAP = "RdYlGn"


def plot(rows: list[dict[str, Any]], names: list[str], out: Path) -> Path:
    """Which combinations satisfy all three conditions: a heat map over the first two varied
    parameters, one panel per value of the others (small multiples).

    Drawn on matplotlib's Agg canvas without pyplot (its import, a fifth of a second with the 3D toolkit it
    registers, and its global figure manager are not needed for one PNG): the same PNG as ``plt.subplots``."""
    import matplotlib  # here, not at the top: only a sweep's end draws (a quarter of a second of import)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    def value(row, name):
        return float(row[name])

    xs = sorted({value(r, names[0]) for r in rows})
    ys = sorted({value(r, names[1]) for r in rows}) if len(names) > 1 else [None]
    rest = names[2:]
    panels = sorted({tuple(value(r, n) for n in rest) for r in rows}) or [()]
    fig = Figure(figsize=(4.2 * len(panels), 3.6), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(panels), squeeze=False)
    for ax, panel in zip(axes[0], panels, strict=True):
        grid = np.full((len(ys), len(xs)), np.nan)
        labels = [["" for _ in xs] for _ in ys]
        for r in rows:
            if tuple(value(r, n) for n in rest) != panel:
                continue
            i = ys.index(value(r, names[1])) if len(names) > 1 else 0
            j = xs.index(value(r, names[0]))
            ok = str(r["all_hold"]) == "True"
            grid[i, j] = 1.0 if ok else 0.0
            labels[i][j] = f"{float(r['max_mixup']):.3f}" if r.get("max_mixup") not in ("", None) else "-"
        cmap = matplotlib.colormaps[HEAT_MAP]
        ax.imshow(grid, cmap=cmap, vmin=0, vmax=1, origin="lower", aspect="auto")
        ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs])
        ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys] if len(names) > 1 else [""])
        for i in range(len(ys)):
            for j in range(len(xs)):
                shade = cmap(grid[i, j]) if np.isfinite(grid[i, j]) else (1.0, 1.0, 1.0)
                ax.text(j, i, labels[i][j], ha="center", va="center", fontsize=7, color=text_color(shade))
        ax.set_xlabel(names[0])
        if len(names) > 1:
            ax.set_ylabel(names[1])
        title = ", ".join(f"{n}={v:g}" for n, v in zip(rest, panel, strict=True))
        ax.set_title(("green: (6), (7), (8) hold; text: max mix-up" + (f"\n{title}" if title else "")), fontsize=8)
    fig.tight_layout()
    fig.savefig(out)
    return out
