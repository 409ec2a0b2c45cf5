"""What the tracking gain schedule changes on a one-group step: the time the worst robot comes within 2 cm.

    python dev/gain_schedule_step.py            # 8 robots (2 x 4 grid, 1 m), a 30 m step at t = 0

Runs the same program twice, without the ``gain_schedule`` block (Table 1's gains: the baseline) and
with it (arrival c3z = 0.05, c3v = 0.6, blend_s = 10 s), and prints the time after which the worst robot
stays within 2 cm of its place, and its distance at 60 s and 120 s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.files import scenario_file  # noqa: E402
from core.sim import stepper  # noqa: E402

BLOCK = {"arrival_c3z": 0.05, "arrival_c3v": 0.6, "blend_s": 10.0}


def program(gain_schedule: dict | None) -> dict:
    grid = [[x, y] for y in (0.0, 1.0) for x in (0.0, 1.0, 2.0, 3.0)]
    doc = {
        "format": "massgame.scenario/1", "name": "step", "duration": 300.0,
        "groups": [{"name": "solo", "formation": grid, "graph": "complete", "start": [0.0, 0.0],
                    "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [30.0, 0.0]}]}}],
    }  # fmt: skip
    if gain_schedule is not None:
        doc["gain_schedule"] = gain_schedule
    return doc


def main() -> None:
    for label, block in (("Table 1 (no schedule)", None), ("gain schedule", BLOCK)):
        run = stepper.simulate(scenario_file.scenario_from_data(program(block)))
        worst = np.linalg.norm(run.z - run.z_d, axis=2).max(axis=1)
        out = np.flatnonzero(worst > 0.02)
        settled = run.t[out[-1] + 1] if out.size and out[-1] + 1 < len(run.t) else float("nan")
        at = {t: worst[int(round(t / run.scenario.params.control_period))] for t in (60.0, 120.0)}
        print(f"{label:24s} within 2 cm from t = {settled:6.1f} s; worst at 60 s {at[60.0]:.3f} m, "
              f"at 120 s {at[120.0]:.4f} m; stop: {run.stop}")  # fmt: skip


if __name__ == "__main__":
    main()
