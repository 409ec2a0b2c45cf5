"""Where a study command's wall time goes: a timeline of its phases (robustness, sweep, repair), this tree
against another, with the main process's CPU time beside.

    python bench/study_phases.py                                   # the three commands, 2 rounds each
    python bench/study_phases.py --only sweep --rounds 3           # one command
    python bench/study_phases.py --base /tmp/base --rounds 3       # and another checkout's, in turn
    python bench/study_phases.py --batch 1                         # one run a simulation instead of batched

The commands are ``bench/studies.py``'s (robustness of experiment, 40 runs; the README's sweep of simulation1;
``repair --budget 600`` of ``bench/three-way-crossing.json``), each run as a fresh process (``python -c`` on
each tree, the tree first on ``PYTHONPATH``) with ``time.perf_counter`` stamps put round its phases from
outside: functions are wrapped when their module is first imported (an import hook), so nothing is
imported earlier than the command imports it and the workers fork from the same process as without
the stamps. The phases: the imports (``import app.cli``), the scenario loaded, each worker process's
start, the simulations (``core.sim.batch.simulate_batch`` and ``core.sim.stepper.simulate``, in workers),
the figures' imports begun early (``core.studies.figure_imports``), the figures (``plot_margins``,
``sweep.plot``), the worst run simulated again (``WorstTask``), the repair
search (``repair.repair``), the end. Each command is one row, its phases in seconds from the process's
start; ``main CPU`` is the CPU time of the command's own process (not its workers') at its end. This tree
and the base in turn (A B A B ...), so that both share the machine's load. The figures are a timeline,
not a speed claim (``farm-bench`` and ``bench/studies.py`` give those).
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
COMMANDS = {
    "robustness": ["robustness", "scenarios/experiment.json", "--runs", "40", "--seed", "11", "--placement", "0.01",
                   "--sense-pos", "0.005", "--out", "{out}"],
    "sweep": ["sweep", "scenarios/simulation1.json", "--vary", "safe_radius=0.30:0.50:5", "--vary",
              "sense_radius=1,2,5,10", "--out", "{out}"],
    "repair": ["repair", "bench/three-way-crossing.json", "--budget", "600", "--json", "--out", "{out}/fixed.json"],
}  # fmt: skip

STAMPED = r'''
import importlib.abc, os, sys, time
T0 = time.perf_counter()
MAIN = os.getpid()
def stamp(what):
    print(f"\n@stamp {time.perf_counter() - T0:.4f} {os.getpid()} {what}", file=sys.stderr, flush=True)
def wrapped(fn, label):
    def stamped(*a, **k):
        stamp(label + " start")
        try:
            return fn(*a, **k)
        finally:
            stamp(label + " end")
    stamped.__wrapped__ = fn
    return stamped
WRAP = {  # module: (attribute path, label): wrapped as the module is first imported, by whoever imports it
    "core.sim.batch": [("simulate_batch", "batch")],
    "core.sim.stepper": [("simulate", "simulate")],
    "core.studies.robustness": [("plot_margins", "plots"), ("WorstTask.__call__", "worst")],
    "core.studies.sweep": [("plot", "plots")],
    "core.studies.repair": [("repair", "search")],
    "core.studies.pool": [("_serve", "worker")],
    "core.files.scenario_file": [("load_scenario", "load")],
    "core.studies.figure_imports": [("import_figure_modules", "early")],
}
class Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name not in WRAP:
            return None
        for finder in sys.meta_path:
            if finder is self or not hasattr(finder, "find_spec"):
                continue
            spec = finder.find_spec(name, path, target)
            if spec is not None:
                break
        else:
            return None
        run = spec.loader.exec_module
        def exec_module(module):
            run(module)
            for where, label in WRAP[name]:
                *owner, attr = where.split(".")
                obj = module
                for part in owner:
                    obj = getattr(obj, part)
                setattr(obj, attr, wrapped(getattr(obj, attr), label))
        spec.loader.exec_module = exec_module
        return spec
sys.meta_path.insert(0, Hook())
import app.cli
stamp("imports")
code = app.cli.main(sys.argv[1:])
if os.getpid() == MAIN:
    stamp(f"end cpu {time.process_time():.4f}")
sys.exit(code)
'''

PHASES = (
    ("imports done", "imports", min),
    ("loaded", "load end", min),
    ("first worker starts", "worker start", min),
    ("last worker starts", "worker start", max),
    ("first run starts", "run start", min),
    ("last run ends", "run end", max),
    ("search starts", "search start", min),
    ("search ends", "search end", max),
    ("early imports start", "early start", min),
    ("early imports end", "early end", max),
    ("plots start", "plots start", min),
    ("plots end", "plots end", max),
    ("worst run starts", "worst start", min),
    ("worst run ends", "worst end", max),
    ("command ends", "end", max),
)


def timeline(tree: Path, name: str, out: Path, batch: str | None) -> dict[str, float]:
    """One command on ``tree``: each stamp's time (the first or last of its kind, as PHASES says)."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out.mkdir(parents=True, exist_ok=True)
    command = [word.format(out=out) for word in COMMANDS[name]] + (["--batch", batch] if batch else [])
    done = subprocess.run([sys.executable, "-c", STAMPED, *command], cwd=tree, env=env, capture_output=True,
                          text=True)  # fmt: skip
    if done.returncode not in (0, 1, 3):
        raise SystemExit(f"{name} on {tree} exited {done.returncode}:\n{done.stderr[-2000:]}")
    stamps: dict[str, list[float]] = {}
    cpu = 0.0
    in_worst: set[str] = set()
    for t, pid, what in re.findall(r"@stamp ([\d.]+) (\d+) ([a-z ]*[a-z])", done.stderr):
        if what.startswith("worst "):
            (in_worst.add if what == "worst start" else in_worst.discard)(pid)
        if what.split()[0] in ("batch", "simulate"):
            if pid in in_worst:
                continue  # the worst run's second simulation: a phase of its own
            what = "run " + what.split()[1]  # a batch or a single run: the simulations' span
        stamps.setdefault(what, []).append(float(t))
    found = re.search(r"@stamp ([\d.]+) \d+ end cpu ([\d.]+)", done.stderr)
    if found:
        stamps["end"] = [float(found.group(1))]
        cpu = float(found.group(2))
    phases = {label: pick(stamps[key]) for label, key, pick in PHASES if key in stamps}
    return {**phases, "main cpu": cpu, "load": os.getloadavg()[0]}


def span(r: dict[str, float], first: str, last: str) -> str:
    """'a-b (b - a)' of two phases, or '-' where the command has no such phase."""
    if first not in r or last not in r:
        return "-"
    return f"{r[first]:.2f}-{r[last]:.2f} ({r[last] - r[first]:.2f})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--base", type=Path, help="another checkout, timed in turn with this one")
    parser.add_argument("--rounds", type=int, default=2, help="commands on each tree (default 2)")
    parser.add_argument("--only", choices=list(COMMANDS), action="append", help="only these commands (repeatable)")
    parser.add_argument("--batch", help="the commands' --batch (default: theirs)")
    args = parser.parse_args()
    trees = [("this tree", ROOT)] + ([("base", args.base.resolve())] if args.base else [])
    names = args.only or list(COMMANDS)
    print("| command | tree, round | load | imports done | loaded | workers start | simulations | search "
          "| figure imports (early) | plots | worst run (worker) | last simulation to end | end | main CPU |")
    print("|---" * 14 + "|")
    with tempfile.TemporaryDirectory() as scratch:
        for name in names:
            for k in range(args.rounds):
                for label, tree in trees:
                    r = timeline(tree, name, Path(scratch) / f"{name}-{label.replace(' ', '-')}-{k}", args.batch)
                    cells = [name, f"{label}, {k + 1}", f"{r['load']:.1f}", f"{r.get('imports done', 0):.2f}",
                             f"{r.get('loaded', 0):.2f}",
                             f"{r['first worker starts']:.2f}-{r['last worker starts']:.2f}"
                             if "first worker starts" in r else "-",
                             span(r, "first run starts", "last run ends"), span(r, "search starts", "search ends"),
                             span(r, "early imports start", "early imports end"), span(r, "plots start", "plots end"),
                             span(r, "worst run starts", "worst run ends"),
                             f"{r['command ends'] - r['last run ends']:.2f}" if "last run ends" in r else "-",
                             f"{r['command ends']:.2f}", f"{r['main cpu']:.2f}"]  # fmt: skip
                    print("| " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
