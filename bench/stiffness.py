"""Calibration of the stiffness check (``core.checks.stiffness``) on runs: does a graph too stiff for
the control period stop at a formation barrier, as predicted from its Laplacian and the gains alone?

    python bench/stiffness.py            # every case, a table and the accuracy lines

Each case is one group alone, its graph a star (a hub joined to n robots on a circle around it), a
complete graph, the plain Delaunay triangulation of a circle (a fan) or the default ``mesh`` of a
template, under ZOH at Ts = 0.1 or 0.05 s or RK4 sub-steps, with Table 1's gains or c1v = 0.5. The
group's target steps 5 m at t = 0 (what a program does; a group at rest on its formation has nothing
to grow from but rounding) and the run goes 60 s. Printed per case: the largest Laplacian eigenvalue,
the predicted growth per period rho, when a mode that grows from rounding (``ROUNDING_M``) reaches
eps, whether and when the run stopped at the formation barrier, and the measured growth per period
of the mix-up index over the 2 s before the stop (its log slope), to compare with rho. The accuracy
lines count the cases where the check (rho > 1: flagged) and the prediction of a stop within the run
agree with the run, and the relative errors of the measured growth and of the stop time.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line  # noqa: E402
from core.checks import stiffness  # noqa: E402
from core.files import scenario_file  # noqa: E402
from core.sim import stepper  # noqa: E402

DURATION = 60.0


def ring(n: int, radius: float) -> list[list[float]]:
    return [[radius * np.cos(a), radius * np.sin(a)] for a in np.linspace(0, 2 * np.pi, n, endpoint=False)]


def star(n: int) -> tuple[list[list[float]], list[list[int]]]:
    radius = max(1.0, 0.6 * n / (2 * np.pi))  # the leaves 0.6 m apart
    return [[0.0, 0.0], *ring(n, radius)], [[0, j] for j in range(1, n + 1)]


def cases():
    for n in (8, 12, 16, 18, 19, 20, 22, 26, 32, 40):
        points, edges = star(n)
        yield f"star {n}", points, edges
    for n in (12, 18, 20, 24):
        yield f"complete {n}", ring(n, max(1.0, 0.6 * n / (2 * np.pi))), "complete"
    for n in (24, 40):
        yield f"delaunay circle {n}", ring(n, 0.6 * n / (2 * np.pi)), "delaunay"
    yield "mesh grid 40", [[1.0 * (j % 8), 1.0 * (j // 8)] for j in range(40)], "mesh"
    yield "mesh circle 40", ring(40, 0.6 * 40 / (2 * np.pi)), "mesh"


SETTINGS = (
    ("ZOH Ts 0.1", {}, {"method": "zoh"}),
    ("ZOH Ts 0.05", {"control_period": 0.05}, {"method": "zoh"}),
    ("ZOH Ts 0.1 c1v 0.5", {"c1v": 0.5}, {"method": "zoh"}),
    ("RK4 x2 Ts 0.1", {}, {"method": "rk4", "substeps": 2}),
)


def scenario(points, graph, params, integration):
    group = {"name": "g", "formation": points, "graph": graph, "start": [0.0, 0.0],
             "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [5.0, 0.0]}]}}  # fmt: skip
    doc = {"format": "massgame.scenario/1", "name": "stiffness", "duration": DURATION, "groups": [group],
           "params": params, "integration": integration}  # fmt: skip
    return scenario_file.scenario_from_data(json.loads(json.dumps(doc)))


def main() -> int:
    print(machine_line())
    print(f"{'case':<22}{'setting':<20}{'lam_max':>8}{'rho':>8}{'flagged':>9}{'predicted':>11}{'stopped at':>12}"
          f"{'measured':>10}")  # fmt: skip
    agree = agree_time = total = 0
    errors, time_errors = [], []
    for label, params, integration in SETTINGS:
        for name, points, graph in cases():
            sc = scenario(points, graph, params, integration)
            lam, _ = stiffness.largest_mode(sc.groups[0])
            rho = max(stiffness.growth(lam, sc.params, sc.integration.method, sc.integration.substeps),
                      stiffness.growth(0.0, sc.params, sc.integration.method, sc.integration.substeps))  # fmt: skip
            flagged = bool(stiffness.check_stiffness(sc))
            run = stepper.simulate(sc, record=False)
            stop = run.stop.t if run.stop is not None and run.stop.condition == "formation" else None
            measured = ""
            if stop is not None:
                ts = sc.params.control_period
                window = (run.t >= stop - 2.0) & (run.mixup > 0)
                if window.sum() > 3:  # the log slope of the mix-up per period, before the stop
                    slope = np.polyfit(run.t[window], np.log(run.mixup[window]), 1)[0]
                    growth = float(np.exp(slope * ts))
                    measured = f"{growth:.3g}"
                    errors.append(abs(growth - rho) / rho)
            predicted = stiffness.time_to_eps(rho, sc.params, stiffness.ROUNDING_M)
            total += 1
            agree += flagged == (rho > 1.0)
            agree_time += (predicted < DURATION) == (stop is not None)
            if stop is not None:
                time_errors.append(abs(stop - predicted) / stop)
            when = f"{stop:.1f} s" if stop is not None else "-"
            ahead = f"{predicted:.1f} s" if np.isfinite(predicted) else "-"
            print(f"{name:<22}{label:<20}{lam:>8.3g}{rho:>8.4g}{'yes' if flagged else 'no':>9}{ahead:>11}{when:>12}"
                  f"{measured:>10}")  # fmt: skip
    print(f"flagged exactly where rho > 1 in {agree} of {total} cases; a stop predicted within {DURATION:g} s "
          f"(from rounding, {stiffness.ROUNDING_M:g} m) where the run stopped, and none where it did not, in "
          f"{agree_time} of {total}")
    if errors:
        print(f"over the {len(errors)} stopped runs: measured growth per period against rho, largest relative "
              f"error {100 * max(errors):.1f} % (median {100 * float(np.median(errors)):.1f} %); stop time against "
              f"the prediction, largest {100 * max(time_errors):.1f} % "
              f"(median {100 * float(np.median(time_errors)):.1f} %)")
    return 0 if agree == agree_time == total else 1


if __name__ == "__main__":
    raise SystemExit(main())
