"""Repair on programs that fail today: repaired or not, with what change, in how long.

Prints one row per program (`python bench/repair_table.py [--budget S] [--stadium-budget S] [--workers N]
[--only NAME]`): four-swarms-centre, the stadium showcase with its staggered starts removed, and programs
made here (three- and five-way crossings at the centre, an unequal three-line crossing). Each is first
simulated as it is (it must fail), then repaired with `core.studies.repair.repair` within the budget.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from core.files import scenario_file
from core.model.scenario import Scenario
from core.studies import repair

ROOT = Path(__file__).resolve().parent.parent


def grid(nx: int, ny: int, spacing: float) -> list[list[float]]:
    return [[(i - (nx - 1) / 2) * spacing, (j - (ny - 1) / 2) * spacing] for j in range(ny) for i in range(nx)]


def _group(name: str, formation, start, goal) -> dict:
    return {"name": name, "formation": formation, "graph": "path", "start": [float(x) for x in start],
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [float(x) for x in goal]}]}}  # fmt: skip


def _doc(name: str, groups: list[dict], duration: float, **params) -> Scenario:
    doc = {"format": "massgame.scenario/1", "name": name, "duration": duration, "groups": groups}
    if params:
        doc["params"] = params
    return scenario_file.scenario_from_data(doc)


def way_crossing(n: int, radius: float = 5.0) -> Scenario:
    """n swarms of 2 x 3 (0.6 m) on a circle, each crossing the centre to the opposite side at once."""
    groups = []
    for k in range(n):
        a = 2 * math.pi * k / n
        start = radius * np.array([math.cos(a), math.sin(a)])
        groups.append(_group(f"g{k + 1}", grid(3, 2, 0.6), start, -start))
    return _doc(f"{n}-way crossing at the centre", groups, 250.0)


def unequal_lines() -> Scenario:
    """Three lines of 3, 5 and 8 robots (0.5 m apart) crossing one point from three directions."""
    groups = []
    for m, angle in ((3, 0.0), (5, 120.0), (8, 240.0)):
        a = math.radians(angle)
        direction = np.array([math.cos(a), math.sin(a)])
        normal = np.array([-direction[1], direction[0]])
        line = [list((i - (m - 1) / 2) * 0.5 * normal) for i in range(m)]
        groups.append(_group(f"line{m}", line, -5.0 * direction, 5.0 * direction))
    return _doc("unequal three-line crossing", groups, 250.0)


def stadium_all_at_once() -> Scenario:
    """scenarios/stadium-showcase.json with every swarm crossing at t = 0 (its staggered starts removed)."""
    sc = scenario_file.load_scenario(ROOT / "scenarios" / "stadium-showcase.json")
    groups = []
    for g in sc.groups:
        target = g.path.points[-1]
        path = dataclasses.replace(g.path, times=np.array([0.0]), points=target[None, :].copy())
        groups.append(dataclasses.replace(g, path=path))
    return dataclasses.replace(sc, name="stadium, all at once", groups=tuple(groups), duration=200.0)


def cases() -> dict[str, Scenario]:
    return {
        "four-swarms-centre": scenario_file.load_scenario(ROOT / "scenarios" / "four-swarms-centre.json"),
        "three-way": way_crossing(3),
        "five-way": way_crossing(5),
        "unequal-lines": unequal_lines(),
        "stadium-all-at-once": stadium_all_at_once(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--budget", type=float, default=240.0, help="budget per program, s")
    parser.add_argument("--stadium-budget", type=float, default=1500.0, help="budget for the 1,024-robot stadium, s")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--only", action="append", help="run only this program (repeatable)")
    parser.add_argument("--json", type=Path, help="also write the rows here")
    args = parser.parse_args()
    print(f"# {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"{args.workers} workers")  # fmt: skip
    rows = []
    for name, sc in cases().items():
        if args.only and name not in args.only:
            continue
        budget = args.stadium_budget if name.startswith("stadium") else args.budget
        start = time.perf_counter()
        report = repair.repair(sc, budget=budget, workers=args.workers)
        wall = time.perf_counter() - start
        n = sum(g.size for g in sc.groups)
        fails = report.original.explain()
        if report.fixes:
            best = report.fixes[0]
            m = best.verdict.margins()
            change = best.candidate.describe()
            margins = (f"mix-up {m['max_mixup']:.3g}/{m['epsilon']:g} m, min dist {m['min_distance']:.3g}/"
                       f"{m['collision_distance']:g} m, (8) at {m['converged_t']:.0f} s")  # fmt: skip
        else:
            change, margins = "none found", ""
        row = {"program": name, "robots": n, "original": fails, "repaired": bool(report.fixes), "change": change,
               "margins": margins, "fixes": len(report.fixes), "simulated": len(report.tried),
               "untried": sum(report.untried.values()), "wall_s": round(wall, 1), "budget_s": budget}  # fmt: skip
        print(f"## {name}\n{repair.format_report(report)}", flush=True)
        row["tried"] = report.summary_of_tried()
        row["rate"] = repair.rate_line(report)
        row["timeouts"] = sum(1 for t in report.tried if t.verdict.status == "timeout")
        rows.append(row)
        print(json.dumps(row), flush=True)
    print()
    print("| program | robots | as it is (ZOH, 10 Hz) | repaired | cheapest verified change | margins | simulated "
          "| time |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        original = r["original"].split(": ", 1)[-1]
        done = f"{'yes' if r['repaired'] else 'no'} ({r['fixes']} fixes)"
        print(f"| {r['program']} | {r['robots']} | {original} | {done} "
              f"| {r['change']} | {r['margins']} | {r['simulated']} ({r['untried']} not reached) "
              f"| {r['wall_s']:.0f} s of {r['budget_s']:g} |")  # fmt: skip
    for r in rows:
        print(f"\n{r['program']}: {r['rate']}; {r['timeouts']} runs cut by the budget\n{r['tried']}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
