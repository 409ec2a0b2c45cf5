"""ORCA's open settings on the paper's Experiment 2 (scenarios/experiment.json): a table, no assertions.

The paper fixes K_p = I and says nothing of RVO's speed limit, time horizon or neighbour distance. This
script runs the crossing controller once and ORCA at every combination given, and prints ORCA's max
mix-up index, its ratio to the crossing controller's, the minimum distance against 2r, and when
tracking fell below 1 % (of the initial ||z - z^d||^2).

    python bench/orca_settings.py [--max-speed 0.2,0.3,0.5] [--time-horizon 0.5,1,2,5] [--neighbor-dist 1.5,3.5,10]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from core.files import scenario_file
from core.sim import stepper
from core.studies import compare  # noqa: E402


def floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(Path(__file__).resolve().parents[1] / "scenarios" / "experiment.json"))
    ap.add_argument("--max-speed", type=floats, default=[0.1, 0.2, 0.3, 0.5, 1.0])
    ap.add_argument("--time-horizon", type=floats, default=[0.5, 1.0, 2.0, 5.0, 10.0])
    ap.add_argument("--neighbor-dist", type=floats, default=[1.5, 3.5, 10.0])
    args = ap.parse_args()
    sc = scenario_file.load_scenario(args.scenario)
    p = sc.params
    crossing = stepper.simulate(dataclasses.replace(sc, controller="crossing"))
    speed = np.hypot(crossing.v[..., 0], crossing.v[..., 1])
    base = float(crossing.mixup.max())
    print(f"# {platform.python_version()} numpy {np.__version__}; {sc.name}")
    print(f"# crossing: max mix-up {base:.4g} m, min distance {crossing.min_distance.min():.4g} m, "
          f"peak speed {speed.max():.3g} m/s; eps = {p.epsilon:g}, 2r = {p.collision_distance:g}")
    print("| max_speed | time_horizon | neighbor_dist | ORCA max mix-up (m) | ratio | min distance - 2r (um) | "
          "tracking < 1 % from (s) |")
    print("|---|---|---|---|---|---|---|")
    for ms, th, nd in itertools.product(args.max_speed, args.time_horizon, args.neighbor_dist):
        o = dataclasses.replace(sc.orca, max_speed=ms, time_horizon=th, neighbor_dist=nd)
        run = stepper.simulate(dataclasses.replace(sc, controller="orca", orca=o))
        mix, dmin = float(run.mixup.max()), float(run.min_distance.min())
        settle = compare.settle_time_to(run)
        print(f"| {ms:g} | {th:g} | {nd:g} | {mix:.4g} | {mix / base:.2f} | "
              f"{1e6 * (dmin - p.collision_distance):+.3g} | {settle if settle is None else f'{settle:.1f}'} |",
              flush=True)


if __name__ == "__main__":
    main()
