"""The Repair page's figure (docs/repair.md): four-swarms-centre over time before and after its cheapest fix (issue 16).

    python bench/repair_figure.py                          # the Repair page's cheapest fix, docs/repair-four-swarms.png
    python bench/repair_figure.py --search 240             # search again (massgame repair) and plot its cheapest

By default the fix is the one ``massgame repair four-swarms-centre`` ranks first (docs/repair.md, worked example):
red holds at t = 0 and starts its move 5 s later, R_safe 0.36 -> 0.306 m. Either way both programs are
simulated in full here (ZOH at the program's Ts, as a user's run) and the figure shows what those runs
did: the max mix-up index against eps and the smallest distance between two robots against 2r, over
time, with the barrier stop of the original marked. The script prints each run's outcome line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from core.checks.summary import outcome, summarize  # noqa: E402
from core.files import scenario_file
from core.sim.stepper import simulate  # noqa: E402
from core.studies import repair  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
README_FIX = repair.Candidate((
    repair.Change("stagger", 5.0, "red", 0.0),
    repair.Change("params", 0.306, name="safe_radius", before=0.36),
))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "four-swarms-centre.json"))
    ap.add_argument("--search", type=float, metavar="BUDGET", help="run the repair search with this budget, s")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--until", type=float, default=90.0, help="plot t = 0 .. this, s (default 90: the crossing)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "repair-four-swarms.png"))
    args = ap.parse_args(argv)
    scenario = scenario_file.load_scenario(args.scenario)
    if args.search is not None:
        report = repair.repair(scenario, budget=args.search, workers=args.workers)
        print(repair.format_report(report))
        if not report.fixes:
            print("no fix found: no figure", file=sys.stderr)
            return 1
        candidate = report.fixes[0].candidate
    else:
        candidate = README_FIX
    fixed = candidate.apply(scenario)
    runs = {}
    name = "fixed: red waits 5 s, R_safe 0.306 m" if candidate == README_FIX else "fixed: " + candidate.describe()
    for label, sc in (("as it is", scenario), (name, fixed)):
        run = simulate(sc, record=False)
        summary = summarize(run)
        print(f"{label}: {outcome(summary)}")
        runs[label] = (run, summary)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = scenario.params
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 5.2), dpi=110, sharex=True)
    for (label, (run, _summary)), color in zip(runs.items(), ("#d62728", "#2ca02c"), strict=True):
        short = label if len(label) < 60 else label[:57] + "..."
        ax1.plot(run.t, run.mixup, color=color, lw=1.3, label=short)
        ax2.plot(run.t, run.min_distance, color=color, lw=1.3, label=short)
        if run.stop is not None:
            t_stop, value = float(run.stop.t), float(run.stop.value)
            at = value if run.stop.condition == "formation" and np.isfinite(value) else float(run.mixup[-1])
            ax1.plot([t_stop], [at], "x", color=color, ms=9, mew=2)
            ax2.plot([float(run.t[-1])], [run.min_distance[-1]], "x", color=color, ms=9, mew=2)
            ax1.annotate(f"stops at the {run.stop.condition or run.stop.reason} barrier, t = {t_stop:.1f} s "
                         f"(mix-up {at:.3g} m there, past eps)", (t_stop, at), textcoords="offset points",
                         xytext=(8, -4), fontsize=8, color=color)  # fmt: skip
    ax1.axhline(p.epsilon, color="k", ls="--", lw=0.9, label=f"eps = {p.epsilon:g} m")
    ax2.axhline(p.collision_distance, color="k", ls="--", lw=0.9, label=f"2r = {p.collision_distance:g} m")
    ax1.set_ylabel("max mix-up index (m)")
    ax2.set_ylabel("min distance (m)")
    ax2.set_xlabel("t (s)")
    ax2.set_ylim(0.0, 1.1 * max(1.0, float(np.nanmax(runs[next(iter(runs))][0].min_distance[:50]))))
    ax2.set_xlim(0.0, args.until)
    ax1.legend(fontsize=7, loc="center right")
    ax2.legend(fontsize=7, loc="center right")
    ax1.set_title(f"{scenario.name[:60]}: as it is and with its cheapest verified fix\n(ZOH, Ts "
                  f"{p.control_period:g} s; the first {args.until:g} s of {fixed.duration:g})", fontsize=9)  # fmt: skip
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}")
    for run, _ in runs.values():
        run.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
