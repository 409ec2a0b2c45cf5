"""One batch of a robustness study's runs in this process (no pool, no start-up of a command): its CPU and wall.

    python bench/batch_inprocess.py time 40          # 40 runs of experiment, placement 1 cm, sensing 5 mm
    python bench/batch_inprocess.py time 5 0         # 5 runs on the true state (the designer's tab's batch)
    python bench/batch_inprocess.py prof 40          # the same under cProfile: the top functions
    python bench/batch_inprocess.py calls 20         # Python-level calls a step (cProfile's count), by caller

For a ratio against another tree, time two whole processes in turn with ``farm-bench --vs`` (each
tree first on ``PYTHONPATH``), as docs/performance.md does; the figure printed here is the batch alone.
"""

from __future__ import annotations

import cProfile
import json
import pstats
import sys
import time
from pathlib import Path

from core.control.perception import Perturbation
from core.files import scenario_file
from core.sim.batch import Member, simulate_batch
from core.studies.robustness import prepare

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str]) -> None:
    mode = argv[0] if argv else "time"
    runs = int(argv[1]) if len(argv) > 1 else 40
    sense = float(argv[2]) if len(argv) > 2 else 0.005
    scenario = scenario_file.scenario_from_data(json.loads((ROOT / "scenarios" / "experiment.json").read_text()))
    perturbation = Perturbation(placement=0.01, sense_position=sense)
    members = [Member(*prepare(scenario, perturbation, 11, i)) for i in range(runs)]
    cpu, wall = time.process_time(), time.perf_counter()
    if mode in ("prof", "calls"):
        profile = cProfile.Profile()
        profile.enable()
        done = simulate_batch(members)
        profile.disable()
    else:
        done = simulate_batch(members)
    cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
    print(f"{runs} runs, sensing {sense:g} m: cpu {cpu:.2f} s, wall {wall:.2f} s")
    if mode == "prof":
        pstats.Stats(profile).sort_stats("cumtime").print_stats(40)
    elif mode == "calls":
        print_calls(pstats.Stats(profile), max(len(r.t) for r in done))


def print_calls(stats: pstats.Stats, steps: int, top: int = 25) -> None:
    """The Python-level calls a step (cProfile counts calls of Python functions and of C functions called
    from Python, not of ufuncs or operators: a lower bound of the numpy calls), in all and by caller."""
    by_caller: dict[str, float] = {}
    total = 0
    for (_, _, _, _, callers) in stats.stats.values():  # type: ignore[attr-defined]
        for (path, line, name), (_, calls, _, _) in callers.items():
            where = f"{Path(path).name}:{line}({name})"
            by_caller[where] = by_caller.get(where, 0.0) + calls
            total += calls
    print(f"{steps} states; {total / steps:.0f} calls a state; the callers making the most:")
    for where, calls in sorted(by_caller.items(), key=lambda x: -x[1])[:top]:
        print(f"  {calls / steps:7.1f}  {where}")


if __name__ == "__main__":
    main(sys.argv[1:])
