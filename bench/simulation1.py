"""The paper's Simulation 1 (48 robots, R_sense = 10 m, its full 200 s) end to end, against the
ORCA baseline on the same scenario in the same run.

    python bench/simulation1.py
"""

from __future__ import annotations

import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import core  # noqa: E402
from bench.common import machine_line  # noqa: E402

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "simulation1.json"


def wall(scenario, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run = core.simulate(scenario)
        times.append(time.perf_counter() - start)
        assert run.completed
    return statistics.median(times)


def main() -> None:
    print(machine_line())
    scenario = core.load_scenario(SCENARIO)
    steps = scenario.n_steps
    crossing = wall(scenario)
    orca = wall(dataclasses.replace(scenario, controller="orca"))
    print(f"{'run':<34} {'wall s':>8} {'ms/step':>8}")
    print(f"{'crossing controller (ZOH, 10 Hz)':<34} {crossing:>8.3f} {1e3 * crossing / steps:>8.3f}")
    print(f"{'ORCA baseline (RVO2, pyrvo)':<34} {orca:>8.3f} {1e3 * orca / steps:>8.3f}")
    print(
        f"simulation1 steps={steps} robots=48 crossing_s={crossing:.3f} orca_s={orca:.3f} ratio={crossing / orca:.3f}"
    )


if __name__ == "__main__":
    main()
