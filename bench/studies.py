"""Batched studies against one run a simulation (issue 25): the same command with ``--batch 1`` and batched.

    python bench/studies.py                          # robustness, 40 runs of experiment, default batch
    python bench/studies.py --batch 20 --rounds 2    # a given batch size, each pair timed twice
    python bench/studies.py --runs 10 --workers 1    # a quicker look
    python bench/studies.py --designer-only          # the designer's tabs alone (Robustness, Find a fix)
    python bench/studies.py --sweep-only --rounds 3  # the README's sweep of simulation1 alone
    python bench/studies.py --only repair            # repair of bench/three-way-crossing.json alone

Each figure is one whole ``massgame`` process (start-up included) timed from outside with
``time.perf_counter`` (and its CPU time, its workers' included, from ``getrusage``: the fairer figure
on a loaded machine), the ``--batch 1`` command and the batched one in turn (1, B, 1, B ... over
``--rounds``), so that the ratio is taken in the same sitting; the median of each is printed with the
ratio of the medians. The batched run's ``runs.csv`` is compared with ``--batch 1``'s apart from the
columns starting with ``wall`` (the acceptance of issue 25): the ``same runs.csv`` column says yes or
no. The figures wired so far: ``robustness``, the README's ``sweep`` of simulation1 (20 combinations
of R_safe and R_sense; sweep.csv compared, its rows sorted by the combination) and ``repair --budget 600``
of a failing three-group crossing (``bench/three-way-crossing.json``; both must write a fix, and the two
JSON reports are compared apart from wall times) on the command line, and the designer's Robustness tab
and Repair tab's Find a fix on four-swarms-centre (in this process on a real viser server: from the click
to the table or the fix list, one run a simulation against the default batch, the rows or the candidates
and fixes compared).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ROBUSTNESS = ["robustness", "scenarios/experiment.json", "--seed", "11", "--placement", "0.01", "--sense-pos", "0.005"]
SWEEP = ["sweep", "scenarios/simulation1.json", "--vary", "safe_radius=0.30:0.50:5", "--vary", "sense_radius=1,2,5,10"]
"""The README's sweep (docs/sweeps.md's worked example)."""


def massgame() -> list[str]:
    """This tree's command line: the interpreter running this script on ``app.cli``."""
    return [sys.executable, "-m", "app.cli"]


def without_wall(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if not k.startswith("wall")} for row in csv.DictReader(f)]


def sorted_rows(path: Path, names: tuple[str, ...]) -> list[dict[str, str]]:
    """A CSV's rows without the ``wall`` columns, sorted by the named columns (a sweep's rows come as they finish)."""
    return sorted(without_wall(path), key=lambda r: tuple(float(r[n]) for n in names))


def in_turn(one_cmd: list[str], many_cmd: list[str], folders: tuple[Path, Path], rounds: int):
    """Both commands timed in turn ``rounds`` times: the medians (wall, CPU) of each."""
    ones, manys = [], []
    for _ in range(rounds):
        for folder in folders:
            shutil.rmtree(folder, ignore_errors=True)
        ones.append(timed(one_cmd))
        manys.append(timed(many_cmd))
        print(f"  round: --batch 1 {ones[-1][0]:.1f} s wall {ones[-1][1]:.1f} s CPU, batched {manys[-1][0]:.1f} s "
              f"wall {manys[-1][1]:.1f} s CPU", file=sys.stderr, flush=True)  # fmt: skip
    return ((statistics.median(w for w, _ in ones), statistics.median(c for _, c in ones)),
            (statistics.median(w for w, _ in manys), statistics.median(c for _, c in manys)))  # fmt: skip


def timed(command: list[str]) -> tuple[float, float]:
    """The command's wall time and CPU time (user + system of it and the workers it waited for), s."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 3):
        raise SystemExit(f"{' '.join(command)} exited {done.returncode}:\n{done.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def robustness(runs: int, batch: str, workers: int | None, rounds: int, scratch: Path) -> str:
    """One table row: robustness ``runs`` runs, ``--batch 1`` against ``--batch batch`` (or the default)."""
    base = [*massgame(), *ROBUSTNESS, "--runs", str(runs)] + ([] if workers is None else ["--workers", str(workers)])
    one_out, many_out = scratch / "batch-1", scratch / "batched"
    one_cmd = [*base, "--batch", "1", "--out", str(one_out)]
    many_cmd = [*base, *([] if batch == "default" else ["--batch", batch]), "--out", str(many_out)]
    (one, one_cpu), (many, many_cpu) = in_turn(one_cmd, many_cmd, (one_out, many_out), rounds)
    same = without_wall(one_out / "runs.csv") == without_wall(many_out / "runs.csv")
    shown = "default (core.studies.work.default_batch)" if batch == "default" else batch
    return (f"| robustness experiment, {runs} runs, placement 1 cm, sensing 5 mm, seed 11 | {shown} | "
            f"{one:.1f} s ({one_cpu:.1f} s CPU) | {many:.1f} s ({many_cpu:.1f} s CPU) | {one / many:.2f}x "
            f"({one_cpu / many_cpu:.2f}x CPU) | 8x | {'yes' if same else 'NO'} |")  # fmt: skip


def sweep(batch: str, workers: int | None, rounds: int, scratch: Path) -> str:
    """One table row: the README's sweep of simulation1, ``--batch 1`` against ``--batch batch`` (or the default)."""
    base = [*massgame(), *SWEEP] + ([] if workers is None else ["--workers", str(workers)])
    one_out, many_out = scratch / "sweep-1", scratch / "sweep-batched"
    one_cmd = [*base, "--batch", "1", "--out", str(one_out)]
    many_cmd = [*base, *([] if batch == "default" else ["--batch", batch]), "--out", str(many_out)]
    (one, one_cpu), (many, many_cpu) = in_turn(one_cmd, many_cmd, (one_out, many_out), rounds)
    names = ("safe_radius", "sense_radius")
    same = sorted_rows(one_out / "sweep.csv", names) == sorted_rows(many_out / "sweep.csv", names)
    shown = "default (core.studies.work.default_batch)" if batch == "default" else batch
    return (f"| sweep simulation1, safe_radius 0.30:0.50:5 x sense_radius 1,2,5,10 (20 runs) | {shown} | "
            f"{one:.1f} s ({one_cpu:.1f} s CPU) | {many:.1f} s ({many_cpu:.1f} s CPU) | {one / many:.2f}x "
            f"({one_cpu / many_cpu:.2f}x CPU) | 4x | {'yes' if same else 'NO'} (sweep.csv) |")  # fmt: skip


def designer_robustness(runs: int, rounds: int, scratch: Path) -> str:
    """One table row: the designer's Robustness tab (a real viser server, the server's study pool) on the
    experiment, ``runs`` runs at 1 cm placement, one run a simulation against its default batch."""
    import contextlib
    import io

    import viser

    import core
    from app import storage
    from app.designer.app import Designer
    from app.designer.document import Document
    from app.designer.panels import robustness as panel_module
    from app.designer.session import Session

    scenario = core.load_scenario(ROOT / "scenarios" / "experiment.json")
    session = Session(Document.from_scenario(scenario), scratch / "autosave.json")
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    designer = Designer(server, session, storage.ScenarioStore(scratch), live=False)
    default_batch = panel_module.work.default_batch
    times: dict[str, list[float]] = {"1": [], "default": []}
    rows: dict[str, list[dict]] = {}
    try:
        panel = designer.robustness
        panel.inputs["placement"].value = 0.01
        panel.runs.value = runs
        panel.seed.value = 11
        panel.start(None)  # a warm-up: the pool's workers started and their imports made
        panel.wait(600)
        for _ in range(rounds):
            for mode in ("1", "default"):
                panel_module.work.default_batch = (lambda *a, **k: 1) if mode == "1" else default_batch
                start = time.perf_counter()
                assert panel.start(None), panel.status.content
                assert panel.wait(600)
                times[mode].append(time.perf_counter() - start)
                rows[mode] = sorted(({k: v for k, v in r.items() if not k.startswith("wall")} for r in panel.rows),
                                    key=lambda r: r["run"])  # fmt: skip
            print(f"  round: Robustness tab one run a simulation {times['1'][-1]:.1f} s, batched "
                  f"{times['default'][-1]:.1f} s", file=sys.stderr, flush=True)  # fmt: skip
        batch = panel.batch
    finally:
        panel_module.work.default_batch = default_batch
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
    one, many = statistics.median(times["1"]), statistics.median(times["default"])
    same = rows["1"] == rows["default"]
    return (f"| designer Robustness tab, experiment, {runs} runs, placement 1 cm (in process, from Run to the "
            f"table) | default ({batch}) | {one:.1f} s | {many:.1f} s | {one / many:.2f}x | under 5 s | "
            f"{'yes' if same else 'NO'} (rows) |")  # fmt: skip


REPAIR = ["repair", "bench/three-way-crossing.json", "--budget", "600", "--json"]
"""The failing three-group crossing repaired: three 2 x 3 swarms crossing the centre at once (10 Hz)."""


def without_walls(report: dict) -> dict:
    """A repair's JSON report without its wall times (``wall_s``, ``elapsed_s``), its batch sizes and the written
    path: what must be the same for any batch size."""
    drop = ("wall_s", "elapsed_s", "batch", "largest_batch", "written")
    if isinstance(report, dict):
        return {k: without_walls(v) for k, v in report.items() if k not in drop}
    if isinstance(report, list):
        return [without_walls(v) for v in report]
    return report


def timed_output(command: list[str]) -> tuple[float, float, str]:
    """``timed``, with the command's standard output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(command)} exited {done.returncode}:\n{done.stderr[-2000:]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), done.stdout


def repair(batch: str, workers: int | None, rounds: int, scratch: Path) -> str:
    """One table row: ``repair --budget 600`` of the three-way crossing, ``--batch 1`` against batched (or the
    default); each must write a fix, and the two reports (the candidates tried, their verdicts, the fixes) must
    be the same apart from wall times."""
    import json

    base = [*massgame(), *REPAIR] + ([] if workers is None else ["--workers", str(workers)])
    one_out, many_out = scratch / "fixed-batch-1.json", scratch / "fixed-batched.json"
    one_cmd = [*base, "--batch", "1", "--out", str(one_out)]
    many_cmd = [*base, *([] if batch == "default" else ["--batch", batch]), "--out", str(many_out)]
    ones, manys, reports = [], [], {}
    for _ in range(rounds):
        for path in (one_out, many_out):
            path.unlink(missing_ok=True)
        for name, command, times in (("1", one_cmd, ones), ("many", many_cmd, manys)):
            wall, cpu, out = timed_output(command)
            times.append((wall, cpu))
            reports[name] = json.loads(out)
        print(f"  round: repair --batch 1 {ones[-1][0]:.1f} s wall {ones[-1][1]:.1f} s CPU, batched "
              f"{manys[-1][0]:.1f} s wall {manys[-1][1]:.1f} s CPU", file=sys.stderr, flush=True)  # fmt: skip
    written = one_out.exists() and many_out.exists()
    same = without_walls(reports["1"]) == without_walls(reports["many"]) and written
    if written:
        same = same and one_out.read_text() == many_out.read_text()
    one, many = (statistics.median(w for w, _ in ones), statistics.median(w for w, _ in manys))
    one_cpu, many_cpu = (statistics.median(c for _, c in ones), statistics.median(c for _, c in manys))
    sizes = reports["many"].get("batch", [])
    shown = f"default ({', '.join(map(str, sizes))}; largest {reports['many'].get('largest_batch')})" \
        if batch == "default" else batch  # fmt: skip
    fixes = f"{len(reports['1']['fixes'])} / {len(reports['many']['fixes'])} fixes, {reports['1']['tried']} tried"
    return (f"| repair three-way crossing (bench/three-way-crossing.json), --budget 600; {fixes} | {shown} | "
            f"{one:.1f} s ({one_cpu:.1f} s CPU) | {many:.1f} s ({many_cpu:.1f} s CPU) | {one / many:.2f}x "
            f"({one_cpu / many_cpu:.2f}x CPU) | 4x, both write a fix: {'yes' if written else 'NO'} | "
            f"{'yes' if same else 'NO'} (report, fix) |")  # fmt: skip


def designer_repair(rounds: int, scratch: Path) -> str:
    """One table row: the designer's Find a fix (a real viser server, the server's study pool) on
    four-swarms-centre, one run a simulation against its default batch, from the click to the fix list."""
    import contextlib
    import io

    import viser

    import core
    from app import storage
    from app.designer.app import Designer
    from app.designer.document import Document
    from app.designer.panels.repair import NO_FIX
    from app.designer.session import Session

    scenario = core.load_scenario(ROOT / "scenarios" / "four-swarms-centre.json")
    session = Session(Document.from_scenario(scenario), scratch / "autosave-repair.json")
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    designer = Designer(server, session, storage.ScenarioStore(scratch), live=False)
    times: dict[str, list[float]] = {"1": [], "default": []}
    first: dict[str, list[float]] = {"1": [], "default": []}  # from the click to the first fix in the list
    found: dict[str, list] = {}
    largest = 0
    try:
        panel = designer.repair
        budget = panel.budget.value
        panel.budget.value = 10.0  # a warm-up: the pool's workers started and their imports made
        panel.start(None)
        panel.wait(600)
        panel.budget.value = budget
        for mode in ("1", "default") * rounds:
            panel.search_options = {"batch": 1} if mode == "1" else {}
            start = time.perf_counter()
            assert panel.start(None), panel.status.content
            listed = None
            while not panel.wait(0.02):  # the fix list watched as a person sees it (filled as fixes are verified)
                if listed is None and panel.choice.options != (NO_FIX,):
                    listed = time.perf_counter() - start
                assert time.perf_counter() - start < 900
            times[mode].append(time.perf_counter() - start)
            if listed is None and panel.choice.options != (NO_FIX,):
                listed = times[mode][-1]
            first[mode].append(math.inf if listed is None else listed)
            report = panel.report
            found[mode] = [] if report is None else [(t.candidate, t.verdict.status) for t in report.tried]
            found[mode + " fixes"] = list(panel.choice.options)
            if mode == "default" and report is not None:
                largest = report.largest_batch
            print(f"  round: Find a fix ({mode}) {times[mode][-1]:.1f} s, {len(report.fixes) if report else 0} fixes, "
                  f"the first listed at {first[mode][-1]:.1f} s; load {os.getloadavg()[0]:.1f}",
                  file=sys.stderr, flush=True)  # fmt: skip
    finally:
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
    one, many = statistics.median(times["1"]), statistics.median(times["default"])
    one_first, many_first = statistics.median(first["1"]), statistics.median(first["default"])
    same = found["1"] == found["default"] and found["1 fixes"] == found["default fixes"]
    return (f"| designer Find a fix, four-swarms-centre, budget 120 s (in process, from the click: the first fix "
            f"listed; the search's end) | default (largest {largest}) | {one_first:.1f} s; {one:.1f} s | "
            f"{many_first:.1f} s; {many:.1f} s | {one_first / many_first:.2f}x; {one / many:.2f}x | under 20 s "
            f"(first fix: {'met' if max(one_first, many_first) < 20 else 'NOT met'}) | "
            f"{'yes' if same else 'NO'} (candidates, fixes) |")  # fmt: skip


ROWS = ("robustness", "sweep", "repair", "designer-robustness", "designer-repair")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=40, help="robustness runs (default 40)")
    parser.add_argument("--batch", default="default", help="the batched command's --batch (default: its default)")
    parser.add_argument("--workers", type=int, help="--workers of both commands (default: theirs, one per core)")
    parser.add_argument("--rounds", type=int, default=1, help="times each command is run, in turn (default 1)")
    parser.add_argument("--designer-runs", type=int, default=10, help="the Robustness tab's runs (default 10)")
    parser.add_argument("--designer-only", action="store_true",
                        help="only the designer's tabs (Robustness, Repair's Find a fix)")
    parser.add_argument("--sweep-only", action="store_true", help="only the README's sweep of simulation1")
    parser.add_argument("--only", choices=ROWS, action="append", help="only these rows (repeatable)")
    args = parser.parse_args()
    print(machine_line())
    print("| study | batch | --batch 1 | batched | ratio | target | same runs.csv |")
    print("|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory(prefix="bench-studies-") as tmp:
        rows = args.only or (["designer-robustness", "designer-repair"] if args.designer_only else
                             ["sweep"] if args.sweep_only else list(ROWS))  # fmt: skip
        if "robustness" in rows:
            print(robustness(args.runs, args.batch, args.workers, args.rounds, Path(tmp)), flush=True)
        if "sweep" in rows:
            print(sweep(args.batch, args.workers, args.rounds, Path(tmp)), flush=True)
        if "repair" in rows:
            print(repair(args.batch, args.workers, args.rounds, Path(tmp)), flush=True)
        if "designer-robustness" in rows:
            print(designer_robustness(args.designer_runs, args.rounds, Path(tmp)), flush=True)
        if "designer-repair" in rows:
            print(designer_repair(args.rounds, Path(tmp)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
