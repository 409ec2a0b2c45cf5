"""A timeline of one repair search: every task (which candidates, when sent, when it started and ended in
which worker, its CPU there), the search's own phases, and when each fix was verified and taken.

    python bench/repair_trace.py four-swarms-centre --budget 120 [--batch 1] [--workers 2] [--rates-first]
        [--runs-in-full]

Times are seconds from the start of ``repair.repair`` (as the designer's click starts it). It wraps the
task functions of ``core.studies.repair.batching`` (the same candidates, order and verdicts); it only
records. Prints one line per task, then the fixes.
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import tempfile
import time
from pathlib import Path

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.files import scenario_file  # noqa: E402
from core.studies import repair  # noqa: E402
from core.studies.repair import batching, candidates  # noqa: E402


def traced(log: str, tag: int, fn, *args):
    """Run one task in a worker; append where and how long (wall, CPU) to ``log``."""
    start, cpu = time.time(), time.process_time()
    result = fn(*args)
    with open(log, "a") as out:
        out.write(json.dumps({"tag": tag, "pid": os.getpid(), "start": start, "end": time.time(),
                              "cpu": time.process_time() - cpu}) + "\n")  # fmt: skip
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="four-swarms-centre")
    parser.add_argument("--budget", type=float, default=120.0)
    parser.add_argument("--batch", type=int, default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rates-first", action="store_true", help="send the rate candidates first (as before)")
    parser.add_argument("--runs-in-full", action="store_true",
                        help="run every candidate to its end or barrier (ENDS_EARLY off, as before)")
    args = parser.parse_args()
    if hasattr(batching, "RATES_AFTER_CHEAPER"):
        batching.RATES_AFTER_CHEAPER = not args.rates_first
    if hasattr(batching, "ENDS_EARLY"):
        batching.ENDS_EARLY = not args.runs_in_full
    path = Path(args.scenario)
    path = path if path.exists() else Path(__file__).resolve().parent.parent / "scenarios" / f"{args.scenario}.json"
    scenario = scenario_file.load_scenario(path)
    tasks: list[dict] = []
    phases: list[tuple[str, float]] = []
    t0 = [0.0]

    log = tempfile.mktemp(suffix=".jsonl")
    real_submit = batching.InOrder.submit

    def submit(self, chosen):
        tasks.append({"sent": time.time(), "what": [self.queue[i].describe()[:70] for i in chosen], "n": len(chosen)})
        real_runner_submit = self.runner.submit
        self.runner.submit = lambda fn, *a: real_runner_submit(functools.partial(traced, log, len(tasks) - 1, fn), *a)
        try:
            return real_submit(self, chosen)
        finally:
            del self.runner.submit

    real_single = candidates.single_candidates

    def single(*a, **k):
        phases.append(("candidates generated: start", time.time()))
        out = real_single(*a, **k)
        phases.append((f"candidates generated: {len(out)} singles", time.time()))
        return out

    batching.InOrder.submit = submit
    repair_search = sys.modules["core.studies.repair.search"]
    repair_search.single_candidates = single
    fixes_seen: list[tuple[float, str]] = []
    planner = getattr(repair_search, "pass_through_task", None)  # the pass-through's plan, a task of its own
    if planner is not None:
        tasks.append({"sent": None, "what": ["pass-through plan"], "n": 1})
        repair_search.pass_through_task = functools.partial(traced, log, len(tasks) - 1, planner)

    def on_result(item, done, total):
        if item.verdict.fixed:
            fixes_seen.append((time.time() - t0[0], item.candidate.describe()))

    t0[0] = time.time()
    report = repair.repair(scenario, budget=args.budget, workers=args.workers, batch=args.batch, on_result=on_result)
    wall = time.time() - t0[0]
    if os.path.exists(log):
        for line in open(log):
            r = json.loads(line)
            tasks[r["tag"]].update(r)
            if tasks[r["tag"]]["sent"] is None:
                tasks[r["tag"]]["sent"] = r["start"]
        os.remove(log)
    for name, at in phases:
        print(f"{at - t0[0]:7.2f}  {name}")
    pids: dict[int, str] = {}
    for r in sorted(tasks, key=lambda r: r.get("start", r["sent"])):
        if "start" not in r:
            print(f"sent {r['sent'] - t0[0]:7.2f} (no result)  {r['n']}: {r['what'][0]}")
            continue
        w = pids.setdefault(r["pid"], f"w{len(pids) + 1}")
        print(f"sent {r['sent'] - t0[0]:7.2f}  {w} {r['start'] - t0[0]:7.2f}-{r['end'] - t0[0]:7.2f}  "
              f"cpu {r['cpu']:5.2f}  {r['n']:3d}: {r['what'][0]}" + (" ..." if r["n"] > 1 else ""))  # fmt: skip
    for at, what in fixes_seen:
        print(f"fix taken at {at:7.2f}: {what}")
    print(f"search {wall:.1f} s, {len(report.tried)} tried, {len(report.fixes)} fixes; tasks' CPU "
          f"{sum(r.get('cpu', 0) for r in tasks):.1f} s; load {os.getloadavg()[0]:.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
