"""Where the batched robustness command's wall time goes: a timeline of its phases, this tree against another.

    python bench/robustness_phases.py                         # 3 rounds of this tree's command
    python bench/robustness_phases.py --base /tmp/base --rounds 3   # and another checkout's, in turn

The command is ``massgame robustness scenarios/experiment.json --runs 40 --seed 11 --placement 0.01
--sense-pos 0.005`` (its default batch), run as a fresh process (``python -c`` on each tree, the tree
first on ``PYTHONPATH``) with ``time.perf_counter`` stamps put round its phases from outside (the code
measured is not changed): the imports (``import app.cli``), each worker's batch (``simulate_batch``),
the margins drawn (``plot_margins``), the worst run simulated again (``WorstTask``), the end. Each
command is one row, its phases in seconds from the process's start (the load average when it ended
beside it); this tree and the base in turn (A B A B ...), so that both share the machine's load. Wall
time only: the figures are a timeline, not a speed claim (``farm-bench`` and ``bench/studies.py`` give those).
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMAND = ["robustness", "scenarios/experiment.json", "--runs", "40", "--seed", "11", "--placement", "0.01",
           "--sense-pos", "0.005"]  # fmt: skip

STAMPED = r'''
import os, sys, time
T0 = time.perf_counter()
def stamp(what):
    print(f"\n@stamp {time.perf_counter() - T0:.4f} {os.getpid()} {what}", file=sys.stderr, flush=True)
import app.cli
stamp("imports")
import core.sim.batch as sb
from core.studies import robustness as rb
def wrap(owner, name, label):
    fn = getattr(owner, name, None)
    if fn is None:
        return
    def stamped(*a, **k):
        stamp(label + " start")
        try:
            return fn(*a, **k)
        finally:
            stamp(label + " end")
    setattr(owner, name, stamped)
wrap(sb, "simulate_batch", "batch")
wrap(rb, "plot_margins", "plots")
wrap(rb.WorstTask, "__call__", "worst")
code = app.cli.main(sys.argv[1:])
stamp("end")
sys.exit(code)
'''

PHASES = (
    ("imports done", "imports", min),
    ("first batch starts", "batch start", min),
    ("batch starts", "batch start", max),
    ("first batch ends", "batch end", min),
    ("last batch ends", "batch end", max),
    ("plots start", "plots start", min),
    ("plots end", "plots end", max),
    ("worst run starts", "worst start", min),
    ("worst run ends", "worst end", max),
    ("command ends", "end", max),
)


def timeline(tree: Path, out: Path) -> dict[str, float]:
    """One command on ``tree``: each stamp's time (the first or last of its kind, as PHASES says)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run([sys.executable, "-c", STAMPED, *COMMAND, "--out", str(out)], cwd=tree, env=env,
                          capture_output=True, text=True)  # fmt: skip
    if done.returncode not in (0, 3):
        raise SystemExit(f"the command on {tree} exited {done.returncode}:\n{done.stderr[-2000:]}")
    stamps: dict[str, list[float]] = {}
    for t, what in re.findall(r"@stamp ([\d.]+) \d+ ([a-z ]*[a-z])", done.stderr):
        stamps.setdefault(what, []).append(float(t))
    phases = {label: pick(stamps[key]) for label, key, pick in PHASES if key in stamps}
    return {**phases, "load": os.getloadavg()[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", type=Path, help="another checkout, timed in turn with this one")
    parser.add_argument("--rounds", type=int, default=3, help="commands on each tree (default 3)")
    args = parser.parse_args()
    trees = [("this tree", ROOT)] + ([("base", args.base.resolve())] if args.base else [])
    runs: dict[str, list[dict[str, float]]] = {name: [] for name, _ in trees}
    with tempfile.TemporaryDirectory() as scratch:
        for k in range(args.rounds):
            for name, tree in trees:
                runs[name].append(timeline(tree, Path(scratch) / f"{name.replace(' ', '-')}-{k}"))
    print("| command | load | imports done | batches start | batches end | plots | worst run "
          "(worker) | last batch end to command end | command ends |")
    print("|---" * 9 + "|")
    for k in range(args.rounds):
        for name, _ in trees:
            r = runs[name][k]
            cells = [f"{name}, round {k + 1}", f"{r['load']:.1f}", f"{r['imports done']:.2f}",
                     span(r, "first batch starts", "batch starts"),
                     f"{r['first batch ends']:.2f}-{r['last batch ends']:.2f}",
                     span(r, "plots start", "plots end"), span(r, "worst run starts", "worst run ends"),
                     f"{r['command ends'] - r['last batch ends']:.2f}", f"{r['command ends']:.2f}"]  # fmt: skip
            print("| " + " | ".join(cells) + " |")


def span(r: dict[str, float], first: str, last: str) -> str:
    """'a-b (b - a)' of two phases, or '-' where the tree has no such phase."""
    if first not in r or last not in r:
        return "-"
    if first.endswith("batch starts"):
        return f"{r[first]:.2f}-{r[last]:.2f}"
    return f"{r[first]:.2f}-{r[last]:.2f} ({r[last] - r[first]:.2f})"

if __name__ == "__main__":
    main()
