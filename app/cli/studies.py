"""The studies: ``sweep`` (parameter combinations), ``robustness`` (seeded perturbed runs), ``repair``
(verified changes that make a failing program hold). Their runs go through the one study runner,
``core.studies.runner``: local worker processes, or a Dask scheduler with ``--dask``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.cli.common import (
    EXIT_INVALID,
    EXIT_OK,
    EXIT_VIOLATION,
    error,
    load,
    perturbation,
    strict_exit,
    strict_parent,
    with_duration,
)  # fmt: skip
from app.cli.options import (
    COUNT,
    SECONDS,
    SUBSTEPS,
    duration_parent,
    out_file,
    out_folder,
    perturbation_parent,
    scenario_parent,
    workers_parent,
)  # fmt: skip
from app.stopping import stop_requests


def cmd_sweep(args: argparse.Namespace) -> int:
    from tqdm import tqdm  # the commands' imports, where they run: see app.cli

    from core.files import scenario_file
    from core.studies import sweep, work
    from core.studies.figure_imports import FigureImports
    from core.studies.runner import LocalRunner, RunnerError, cpu_workers, open_runner

    scenario = load(args.scenario)
    try:
        varies = [sweep.parse_vary(v) for v in args.vary]
        combos = sweep.combinations(varies)
    except sweep.SweepError as err:
        error(str(err))
        return EXIT_INVALID
    scenario = with_duration(scenario, args.duration)
    names = [n for n, _ in varies]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "sweep.csv"
    _, done = sweep.read_done(csv_path, names)
    todo = [c for c in combos if sweep.key_of(c) not in done]
    print(f"{len(combos)} combinations of {', '.join(names)}; {len(combos) - len(todo)} already in {csv_path}")
    document = scenario_file.to_document(scenario)
    try:
        results = sweep.ResultFile(csv_path, names)
    except sweep.SweepError as err:
        error(str(err))
        return EXIT_INVALID
    print(f"work: {work.study_work([work.with_params(scenario, c) for c in todo]):,} robot-evaluations "
          "(core.studies.work)", file=sys.stderr)  # fmt: skip
    finished = 0
    try:
        with (
            stop_requests(raise_at_once=True) as stop,  # Ctrl-C or SIGTERM: the workers killed, the rows kept
            open_runner(cpu_workers(args.workers), dask=args.dask) as runner,
            tqdm(total=len(todo), unit="run", file=sys.stderr, disable=None) as bar,
        ):
            batch = args.batch or work.default_batch(scenario, len(todo), runner.window)
            chosen = "--batch" if args.batch else "core.studies.work.default_batch"
            print(f"batch: {batch} run(s) a simulation ({chosen})", file=sys.stderr)
            early = FigureImports([sweep.key_of(c) for c in todo], batch, runner.window,
                                  at_once=not isinstance(runner, LocalRunner))  # fmt: skip
            for row in runner.results(sweep.TASK, document, todo, batch=batch):
                results.append(row)
                finished += 1
                bar.update(1)
                early.finished(sweep.key_of({n: row[n] for n in names}))
    except KeyboardInterrupt:
        print(f"\nstopped by {stop.name}: {finished} of {len(todo)} finished and kept in {csv_path}; rerun to go on",
              file=sys.stderr)  # fmt: skip
        return stop.exit_code
    except (sweep.SweepError, RunnerError, OSError) as err:
        error(str(err))
        return EXIT_INVALID
    finally:
        results.close()
    rows, _ = sweep.read_done(csv_path, names)
    early.wait()
    figure = sweep.plot(rows, names, out / "sweep.png")
    good = [r for r in rows if r["all_hold"] == "True"]
    print(f"{len(good)} of {len(rows)} combinations keep (6), (7) and (8); wrote {csv_path} and {figure}")
    for r in good[:10]:
        print("  " + ", ".join(f"{n}={float(r[n]):g}" for n in names) + f": max mix-up {float(r['max_mixup']):.4g}")
    if args.strict and rows and not good:
        return strict_exit([f"none of the {len(rows)} combinations keeps (6), (7) and (8)"], "the sweep ran")
    return EXIT_OK


def cmd_robustness(args: argparse.Namespace) -> int:
    from tqdm import tqdm  # see app.cli

    from core.files import run_writer, scenario_file
    from core.studies import robustness, work
    from core.studies.figure_imports import FigureImports
    from core.studies.runner import LocalRunner, RunnerError, cpu_workers, open_runner

    scenario = load(args.scenario)
    scenario = with_duration(scenario, args.duration)
    perturbed = perturbation(args, scenario)
    if perturbed is None:
        return EXIT_INVALID
    if not perturbed.is_random and args.runs > 1:
        print(f"nothing random is perturbed (a delay alone): every run would be the same run; running 1, "
              f"not {args.runs}", file=sys.stderr)  # fmt: skip
        args.runs = 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    task = robustness.RunTask(perturbed.as_dict(), args.seed)
    document = scenario_file.to_document(scenario)
    todo = list(range(args.runs))
    mode = "ZOH" if perturbed.perceives or scenario.integration.method == "zoh" else "RK4"
    print(f"{args.runs} runs of {scenario.name!r} (seed {args.seed}, {mode}): "
          f"{robustness.perturbation_text(perturbed.as_dict())}", file=sys.stderr)  # fmt: skip
    print(f"work: {work.study_work([scenario] * len(todo)):,} robot-evaluations (core.studies.work)", file=sys.stderr)
    rows = []
    try:
        with (
            stop_requests(raise_at_once=True) as stop,  # Ctrl-C or SIGTERM: the workers killed, the runs kept
            open_runner(cpu_workers(args.workers), dask=args.dask) as runner,
            tqdm(total=len(todo), unit="run", file=sys.stderr, disable=None) as bar,
        ):
            batch = args.batch or work.default_batch(scenario, len(todo), runner.window)
            chosen = "--batch" if args.batch else "core.studies.work.default_batch"
            print(f"batch: {batch} run(s) a simulation ({chosen}){robustness.batches_text(len(todo), batch, runner)}",
                  file=sys.stderr)  # fmt: skip
            early = FigureImports(todo, batch, runner.window, at_once=not isinstance(runner, LocalRunner))
            for row in runner.results(task, document, todo, batch=batch):
                rows.append(row)
                bar.update(1)
                bar.set_postfix_str(f"all hold {sum(r['all_hold'] is True for r in rows)}/{len(rows)}")
                early.finished(row["run"])
            bar.close()
            summary = robustness.study_summary(scenario, perturbed, args.seed, rows)
            robustness.write_rows(out / "runs.csv", rows)
            worst = None  # the worst run simulated again with its record: in a worker while the margins are drawn
            if summary["worst_run"] is not None and isinstance(runner, LocalRunner):
                worst = runner.submit(robustness.WorstTask(perturbed.as_dict(), args.seed, str(out / "worst-run")),
                                      document, summary["worst_run"])  # fmt: skip
            early.wait()
            figures = robustness.plot_margins(summary, rows, out)
            if worst is not None:
                worst.result()
            elif summary["worst_run"] is not None:
                robustness.write_worst(scenario, perturbed, args.seed, summary["worst_run"], out / "worst-run")
    except KeyboardInterrupt:
        if rows:  # the runs that finished, and their summary (no figures, no worst run: the person is waiting)
            robustness.write_rows(out / "runs.csv", rows)
            so_far = robustness.study_summary(scenario, perturbed, args.seed, rows)
            run_writer.write_json(out / "robustness.json", so_far)
        kept = f"the {len(rows)} finished are written to {out / 'runs.csv'} and robustness.json" if rows else \
            "nothing written"  # fmt: skip
        print(f"\nstopped by {stop.name} after {len(rows)} of {len(todo)} runs: {kept}", file=sys.stderr)
        return stop.exit_code
    except (RunnerError, OSError) as err:
        error(str(err))
        return EXIT_INVALID
    run_writer.write_json(out / "robustness.json", summary)
    print(robustness.format_study(summary))
    worst = f", worst-run/ (run {summary['worst_run']})" if summary["worst_run"] is not None else ""
    print(f"wrote {out / 'robustness.json'}, runs.csv, {', '.join(f.name for f in figures)}{worst}")
    if not args.strict:
        return EXIT_OK
    failed = [r["run"] for r in rows if r["all_hold"] is not True]
    shown = ", ".join(str(r) for r in failed[:10]) + (" ..." if len(failed) > 10 else "")
    return strict_exit([f"{len(failed)} of {len(rows)} runs do not keep (6), (7) and (8) (runs {shown})"] if failed
                       else [], "the study ran")  # fmt: skip


def cmd_repair(args: argparse.Namespace) -> int:
    from core.files import scenario_file  # see app.cli
    from core.sim import stepper
    from core.studies import repair
    from core.studies.runner import RunnerError, cpu_workers

    scenario = load(args.scenario)
    try:
        param_grid = dict(repair.parse_param(p, scenario.params) for p in args.param) if args.param else None
    except repair.RepairError as err:
        error(str(err))
        return EXIT_INVALID
    perturbed = None
    if args.robustness is not None or args.rank == "robustness":
        if args.robustness is None:
            error("--rank robustness needs --robustness N (perturbed runs per fix, at least 1)")
            return EXIT_INVALID
        perturbed = perturbation(args, scenario)
        if perturbed is None:
            return EXIT_INVALID
        if perturbed.is_zero:
            error("--robustness needs a perturbation: --placement, --sense-pos, --sense-vel, --actuation, "
                  "--delay or --dropout")  # fmt: skip
            return EXIT_INVALID
    workers = cpu_workers(args.workers)
    where = f"on {args.dask}" if args.dask else f"in {workers} worker process(es)"
    print(f"repairing {args.scenario}: budget {args.budget:g} s, every candidate simulated in full {where}",
          file=sys.stderr)  # fmt: skip
    chosen = f"--batch {args.batch}" if args.batch else "default: core.studies.work.default_batch"
    print(f"batch: up to {args.batch or 'the default number of'} candidates a simulation ({chosen}); the same "
          "candidates are tried, in the same order, with any batch", file=sys.stderr)  # fmt: skip

    found: list[repair.Tried] = []

    def on_result(item: repair.Tried, done: int, queued: int) -> None:
        if item.verdict.fixed:
            found.append(item)
        print(f"[{done}/{queued}] {item.verdict.status:<7} cost {item.cost:.3g}: {item.candidate.describe()} "
              f"({item.verdict.wall_s:.1f} s)", file=sys.stderr, flush=True)  # fmt: skip

    try:
        with stop_requests(raise_at_once=True) as stop:  # Ctrl-C or SIGTERM: the workers killed, a fix found kept
            report = repair.repair(
                scenario, budget=args.budget, workers=workers, dask=args.dask, fine=args.fine, keep=args.keep,
                levers=args.lever or repair.LEVERS, param_grid=param_grid, on_result=on_result, batch=args.batch,
            )  # fmt: skip
    except KeyboardInterrupt:
        kept = f"{args.out} not written"
        if found:  # each was verified by its full runs
            cheapest = min(found, key=lambda t: t.cost)
            scenario_file.save_scenario(cheapest.candidate.apply(scenario), args.out)
            kept = f"wrote the cheapest fix found so far ({cheapest.candidate.describe()}) to {args.out}"
        print(f"\nstopped by {stop.name} after {len(found)} fix(es) found: {kept}", file=sys.stderr)
        return stop.exit_code
    except stepper.SimulationRefused as err:
        error(str(err))
        return EXIT_VIOLATION
    except (repair.RepairError, RunnerError) as err:
        error(str(err))
        return EXIT_INVALID
    if perturbed is not None and report.fixes:
        from core.studies.robustness import perturbation_text

        n = min(args.keep, len(report.fixes))
        print(f"robustness of the {n} cheapest fix(es): {args.robustness} run(s) each, "
              f"{perturbation_text(perturbed.as_dict())}, seed {args.seed}", file=sys.stderr)  # fmt: skip

        def on_fix(item: repair.Tried, done: int, total: int) -> None:
            print(f"[{done}/{total}] {repair.robustness_line(item.robustness)}: {item.candidate.describe()}",
                  file=sys.stderr, flush=True)  # fmt: skip

        repair.rank_by_robustness(
            scenario, report, perturbed, runs=args.robustness, seed=args.seed, workers=workers, keep=args.keep,
            rank=args.rank, on_fix=on_fix,
        )  # fmt: skip
    if report.best is not None:
        scenario_file.save_scenario(report.best, args.out)
    if args.json:
        print(json.dumps({**report.as_dict(), "written": str(args.out) if report.best is not None else None}, indent=2))
    else:
        print(repair.format_report(report))
        if report.best is not None:
            print(f"wrote the {'most robust' if report.rank == 'robustness' else 'cheapest'} fix to {args.out}")
        elif report.needed:
            print(f"{args.out} not written")
    if not report.needed:
        return EXIT_OK
    return EXIT_OK if report.best is not None else EXIT_VIOLATION


LEVERS = ("pass-through", "stagger", "staged", "rate", "params")
"""``core.studies.repair.LEVERS`` (a test keeps them equal): the repair package is imported by the command only."""
RANKS = ("cost", "robustness")
"""``core.studies.repair.RANKS``, likewise."""


def add_commands(sub: argparse._SubParsersAction) -> None:
    program, duration, where, perturbed = scenario_parent(), duration_parent(), workers_parent(), perturbation_parent()
    p = sub.add_parser("sweep", parents=[program, where, duration, strict_parent("no combination keeps (6), (7), (8)")],
                       help="simulate every combination of parameter values; sweep.csv and sweep.png")  # fmt: skip
    p.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:COUNT|A,B,C",
                   help="a parameter and its values (repeatable): any of the scenario's params")  # fmt: skip
    p.add_argument("--batch", type=COUNT, metavar="N",
                   help="step up to N combinations as one swarm in one simulation (1: one run a simulation; "
                   "default: from the runs' size, core.studies.work.default_batch); sweep.csv is the same apart "
                   "from wall_s")  # fmt: skip
    p.add_argument("--out", required=True, type=out_folder,
                   help="output folder (a rerun with the same folder skips what is done)")  # fmt: skip
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("robustness", parents=[program, where, duration, perturbed,
                                              strict_parent("a run does not keep (6), (7), (8)")],
                       help="N seeded perturbed runs: shares keeping (6), (7), (8), margins, worst run")  # fmt: skip
    p.add_argument("--runs", type=COUNT, required=True, metavar="N", help="number of perturbed runs")
    p.add_argument("--batch", type=COUNT, metavar="N",
                   help="step up to N runs as one swarm in one simulation (1: one run a simulation; default: "
                   "from the runs' size, core.studies.work.default_batch); runs.csv is the same apart from wall_s")
    p.add_argument("--out", required=True, type=out_folder,
                   help="output folder: robustness.json, runs.csv, margin-*.png, worst-run/")  # fmt: skip
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser("repair", parents=[program, where, perturbed],
                       help="find changes that make a failing program hold, each verified by a full run")  # fmt: skip
    p.add_argument("--out", required=True, type=out_file, metavar="FIXED.json",
                   help="where the cheapest verified fix is written")  # fmt: skip
    p.add_argument("--budget", type=SECONDS, default=300.0, help="wall-time budget of the search, s (default 300)")
    p.add_argument("--fine", type=SUBSTEPS, metavar="N", help="also verify every candidate in the fine mode, RK4 x N")
    p.add_argument("--param", action="append", default=[], metavar="NAME=LO:HI[:COUNT]",
                   help="bound a parameter lever, e.g. R_safe=0.3:0.6 (repeatable; default R_safe and R_sense)")
    p.add_argument("--lever", action="append", choices=LEVERS, help="use only these levers (repeatable; default all)")
    p.add_argument("--keep", type=COUNT, default=5, help="stop after this many fixes once nothing cheaper is left")
    p.add_argument("--json", action="store_true", help="print the report as JSON (massgame.repair/1)")
    p.add_argument("--batch", type=COUNT, metavar="N",
                   help="verify up to N candidates in one simulation, their ZOH runs stepped as one swarm (1: one "
                   "run a simulation; default: core.studies.work.default_batch); the same candidates and fixes")
    p.add_argument("--robustness", type=COUNT, metavar="N",
                   help="give each of the --keep cheapest fixes N seeded perturbed runs (perturbations as robustness)")
    p.add_argument("--rank", choices=RANKS, default="cost",
                   help="rank the fixes by cost (default) or by the share of perturbed runs that hold, then cost")
    p.set_defaults(func=cmd_repair)
