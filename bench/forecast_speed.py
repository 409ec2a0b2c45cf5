"""How long the crossing forecast (``core.checks.forecast.crossing_flags``) takes, before any run.

The programs: two 40-robot letters crossing (``tests/core/studies/crossing_programs.letters``-like, drawn here),
the ``mass-game`` preset, and N small groups of 2 robots standing 3 m apart in a row (100, 500, 2,000 groups:
the program of the A6 attack that kept ``check`` busy for minutes). Each is timed ``--repeat`` times (the best
is printed) after one warm-up call; the programs are loaded once, outside the timing.

Usage: ``python bench/forecast_speed.py [--repeat 3] [--groups 100,500,2000] [--no-limit]``. To compare two
commits, run it in each (``farm-bench`` times two commands in turn); it prints one line per program: its name,
groups, robots, warnings, seconds.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line  # noqa: E402
from core.checks import forecast  # noqa: E402
from core.files import scenario_file  # noqa: E402
from core.model.scenario import Scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def row_of_groups(n: int) -> Scenario:
    groups = [{"name": f"g{k}", "formation": [[0.0, 0.0], [0.3, 0.0]], "graph": "path", "start": [3.0 * k, 0.0],
               "path": {"waypoints": [{"t": 0, "at": [3.0 * k, 0.0]}]}} for k in range(n)]  # fmt: skip
    doc = {"format": "massgame.scenario/1", "name": f"{n} groups", "duration": 10.0, "groups": groups}
    return scenario_file.scenario_from_data(doc)


def letters() -> Scenario:
    sys.path.insert(0, str(ROOT))
    from tests.core.studies import crossing_programs

    return crossing_programs.letters(90.0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timed calls per program (the best is printed)")
    ap.add_argument("--groups", default="100,500,2000", help="sizes of the row of small groups, comma-separated")
    ap.add_argument("--no-limit", action="store_true", help="lift MAX_FORECAST_GROUPS (to time the pair search itself)")
    args = ap.parse_args(argv)
    if args.no_limit:
        forecast.MAX_FORECAST_GROUPS = 10**9
    print(machine_line())
    programs = [("letters at 90 degrees", letters())]
    programs.append(("mass-game", scenario_file.load_scenario(ROOT / "scenarios/mass-game.json")))
    programs += [(f"row of {n} groups", row_of_groups(int(n))) for n in args.groups.split(",") if n]
    for name, sc in programs:
        flags = forecast.crossing_flags(sc)  # warm-up (imports, glyph caches)
        best = float("inf")
        for _ in range(args.repeat):
            started = time.perf_counter()
            flags = forecast.crossing_flags(sc)
            best = min(best, time.perf_counter() - started)
        robots = sum(g.size for g in sc.groups)
        skipped = any("was not made" in f.detail for f in flags)
        print(f"{name:24s} groups {len(sc.groups):5d} robots {robots:5d} warnings {len(flags):3d}"
              f"{' (not made)' if skipped else ''}  {best:.3f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
