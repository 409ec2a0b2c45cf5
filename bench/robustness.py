"""Robustness of the paper's experiment and Simulation 1 to placement error and delay (issue 16).

    python bench/robustness.py                      # N = 20 runs per placement setting, 2 workers
    python bench/robustness.py --runs 40 --figure docs/robustness.png
    python bench/robustness.py --preset mass-game --setting "placement 1 cm" --setting "delay 1 period" --runs 6

For each preset and each setting (placement error 1, 2, 3, 5, 10 cm: standard deviation per axis; a delay
of 1 and 3 control periods, which is deterministic and so one run), runs the study as
``massgame robustness`` does (``core.studies.robustness.RunTask`` in a process pool) and prints one table
row: could not start, the share keeping (6), (7), (8) and all three with the 95 % Wilson interval,
the max mix-up and min distance (min..median..max over the runs that started), brakes, wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line  # noqa: E402
from core.control.perception import Perturbation  # noqa: E402
from core.files import scenario_file  # noqa: E402
from core.studies.robustness import RunTask, study_summary  # noqa: E402
from core.studies.runner import open_runner  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PRESETS = ("experiment", "simulation1")
SETTINGS = (
    ("placement 1 cm", {"placement": 0.01}),
    ("placement 2 cm", {"placement": 0.02}),
    ("placement 3 cm", {"placement": 0.03}),
    ("placement 5 cm", {"placement": 0.05}),
    ("placement 10 cm", {"placement": 0.10}),
    ("delay 1 period", {"delay": 1}),
    ("delay 3 periods", {"delay": 3}),
)


def share_text(share: dict) -> str:
    if not share["runs"]:
        return "-"
    low, high = share["wilson_95"]
    return f"{share['held']}/{share['runs']} ({100 * low:.0f}-{100 * high:.0f} %)"


def spread(margin: dict | None, digits: int = 3) -> str:
    if margin is None:
        return "-"
    return f"{margin['min']:.{digits}f}..{margin['median']:.{digits}f}..{margin['max']:.{digits}f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20, help="runs per random setting (default 20)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--figure", type=Path, help="write the max mix-up of every run per setting here (PNG)")
    parser.add_argument("--preset", action="append", help=f"a preset (repeatable; default {', '.join(PRESETS)})")
    labels = [label for label, _ in SETTINGS]
    parser.add_argument("--setting", action="append", choices=labels, help="a setting (repeatable; default all)")
    args = parser.parse_args()
    settings = [s for s in SETTINGS if args.setting is None or s[0] in args.setting]
    print(machine_line())
    print("| preset | perturbation | could not start | (6) | (7) | (8) | all three | max mix-up (m) | "
          "min distance (m) | brakes | wall |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    collected: dict[str, list[tuple[str, list[float], int]]] = {}
    for preset in args.preset or PRESETS:
        scenario = scenario_file.load_scenario(ROOT / "scenarios" / f"{preset}.json")
        document = scenario_file.to_document(scenario)
        for label, magnitudes in settings:
            perturbation = Perturbation(**magnitudes)
            runs = args.runs if perturbation.is_random else 1
            start = time.perf_counter()
            task = RunTask(perturbation.as_dict(), args.seed)
            with open_runner(args.workers) as runner:
                rows = list(runner.results(task, document, range(runs)))
            wall = time.perf_counter() - start
            s = study_summary(scenario, perturbation, args.seed, rows)
            sh, m = s["shares"], s["margins"]
            print(f"| {preset} | {label} | {s['could_not_start']}/{s['runs']} | {share_text(sh['(6)'])} | "
                  f"{share_text(sh['(7)'])} | {share_text(sh['(8)'])} | {share_text(sh['all'])} | "
                  f"{spread(m['max_mixup'], 4)} | {spread(m['min_distance'], 3)} | {s['brakes']} | {wall:.0f} s |",
                  flush=True)  # fmt: skip
            started = [float(r["max_mixup"]) for r in rows if r["started"] is True]
            collected.setdefault(preset, []).append((label, started, s["could_not_start"]))
    if args.figure:
        plot(collected, args.figure, scenario.params.epsilon)
        print(f"wrote {args.figure}")
    return 0


def plot(collected: dict, out: Path, epsilon: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, axes = plt.subplots(1, len(collected), figsize=(5.2 * len(collected), 3.6), dpi=110, squeeze=False)
    rng = np.random.default_rng(0)
    for ax, (preset, settings) in zip(axes[0], collected.items(), strict=True):
        for x, (_label, values, refused) in enumerate(settings):
            if values:  # a run stopped at the formation barrier drawn at the top edge
                shown = np.minimum(values, 1.55 * epsilon)
                ax.plot(x + rng.uniform(-0.15, 0.15, len(values)), shown, "o", ms=3.5, alpha=0.7, color="#4c72b0")
            ax.text(x, 0.005, f"{refused} not\nstarted" if refused else "", ha="center", fontsize=6, color="#555")
        ax.axhline(epsilon, color="#d62728", linestyle="--", label=f"eps = {epsilon:g} m")
        ax.set_xticks(range(len(settings)), [s[0].replace(" ", "\n", 1) for s in settings], fontsize=7)
        ax.set_ylim(0, epsilon * 1.6)
        ax.set_ylabel("max mix-up index over the run (m)")
        ax.set_title(preset, fontsize=9)
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(out)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
