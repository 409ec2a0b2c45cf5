"""The README's sweep of simulation1 (20 runs: safe_radius 0.30:0.50:5 x sense_radius 1,2,5,10) in this process,
batched and one run at a time: CPU and wall of the runs alone (no pool, no start-up of a command, no plot).

    python bench/sweep_inprocess.py batch 10        # the 20 runs as batches of 10, one after the other
    python bench/sweep_inprocess.py batch 20        # one batch of 20
    python bench/sweep_inprocess.py alone           # each run by core.sim.stepper.simulate (record=False)
    python bench/sweep_inprocess.py prof 10         # batches of 10 under cProfile: the top functions
    python bench/sweep_inprocess.py search 10       # batches of 10, and the time in BatchSearch.interactions

The sweep's worker steps its chunk's runs so (``core.studies.sweep.CombinationTask.batch``: two batches of
10 on two workers, ``core.studies.work.default_batch``). The script uses only what main has too, so the same
file times main's tree (``PYTHONPATH=<main's tree>``); for a ratio, run both whole processes in turn with
``farm-bench --vs`` as docs/performance.md does, and read the figure this prints from each.
"""

from __future__ import annotations

import cProfile
import json
import pstats
import sys
import time
from pathlib import Path

from core.sim.batch import Member, simulate_batch
from core.sim.stepper import simulate
from core.studies.sweep import combination_scenario, combinations, parse_vary

ROOT = Path(__file__).resolve().parents[1]
VARY = ("safe_radius=0.30:0.50:5", "sense_radius=1,2,5,10")


def scenarios() -> list:
    document = json.loads((ROOT / "scenarios" / "simulation1.json").read_text())
    return [combination_scenario(document, c) for c in combinations([parse_vary(x) for x in VARY])]


def main(argv: list[str]) -> None:
    mode = argv[0] if argv else "batch"
    size = int(argv[1]) if len(argv) > 1 else 10
    runs = scenarios()
    searched = [0.0]
    if mode == "search":
        from core.control import batch_search

        found = batch_search.BatchSearch.interactions

        def timed(self, *args):
            start = time.process_time()
            try:
                return found(self, *args)
            finally:
                searched[0] += time.process_time() - start

        batch_search.BatchSearch.interactions = timed
    profile = cProfile.Profile() if mode == "prof" else None
    cpu, wall = time.process_time(), time.perf_counter()
    if profile is not None:
        profile.enable()
    if mode == "alone":
        for s in runs:
            simulate(s, record=False)
    else:
        for at in range(0, len(runs), size):
            simulate_batch([Member(s) for s in runs[at : at + size]])
    if profile is not None:
        profile.disable()
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    shown = "alone" if mode == "alone" else f"batches of {size}"
    line = f"sweep simulation1, {len(runs)} runs, {shown}: cpu {cpu:.2f} s, wall {wall:.2f} s"
    print(line + (f", BatchSearch.interactions {searched[0]:.2f} s CPU" if mode == "search" else ""))
    if profile is not None:
        pstats.Stats(profile).sort_stats("tottime").print_stats(30)


if __name__ == "__main__":
    main(sys.argv[1:])
