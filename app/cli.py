"""The ``massgame`` command line.

Exit codes: 0 success; 1 an assumption or condition is violated (``check``) or the scenario cannot
be simulated from its initial state (``simulate``); 2 the input is invalid; 3 the run stopped at a
barrier (its outputs up to the stop are written).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.stopping import stop_requests
from core.checks import static
from core.checks.summary import format_summary
from core.errors import ScenarioError
from core.files import run_writer, scenario_file
from core.model.scenario import Integration, Scenario
from core.sim import stepper

EXIT_OK, EXIT_VIOLATION, EXIT_INVALID, EXIT_BARRIER = 0, 1, 2, 3
SCENARIO_HELP = "scenario file (massgame.scenario/1 or /2 JSON) or a preset's name (simulation1, experiment, ...)"


def scenario_path(arg: str) -> str:
    """A scenario argument as a file path: an existing file, else the preset of that name (``simulation1``)."""
    if Path(arg).exists():
        return arg
    from app import resources

    preset = resources.preset_path(arg)
    return str(preset) if preset is not None else arg


def _load(arg: str) -> Scenario:
    """Load a scenario (a file or a preset's name) or exit 2 with the problems listed (no traceback)."""
    path = scenario_path(arg)
    try:
        return scenario_file.load_scenario(path)
    except ScenarioError as err:
        print(f"error: {err}", file=sys.stderr)
    except OSError as err:
        print(f"error: cannot read {path}: {err.strerror or err}", file=sys.stderr)
    raise SystemExit(EXIT_INVALID)


def format_flags(flags: list[static.Flag]) -> str:
    lines = []
    for f in flags:
        robots = ", ".join(f.robots[:8]) + (f" and {len(f.robots) - 8} more" if len(f.robots) > 8 else "")
        where = f" [{robots}]" if robots else ""
        lines.append(f"  {f.severity.upper():<9} {f.check}: {f.detail}{where}")
    return "\n".join(lines)


def cmd_check(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario)
    flags = static.static_checks(scenario)
    n = sum(g.size for g in scenario.groups)
    print(f"{args.scenario}: {scenario.name!r}, {len(scenario.groups)} groups, {n} robots")
    if not flags:
        print("  static checks (A1, A2, A4, connectivity, radii): all clear")
        return EXIT_OK
    print(format_flags(flags))
    return EXIT_VIOLATION if any(f.severity == "violation" for f in flags) else EXIT_OK


def _progress(total: int):
    """A progress callback for the terminal (tqdm on a TTY, silent otherwise)."""
    from tqdm import tqdm

    bar = tqdm(total=total, unit="step", disable=None, file=sys.stderr, dynamic_ncols=True)

    def on_step(info: stepper.StepInfo) -> None:
        if info.k > 0:
            bar.update(1)
            if info.k % 50 == 0:
                bar.set_postfix_str(f"t={info.t:.1f}s mixup={info.measurement.mixup_per_group.max():.3g}")

    return bar, on_step


def cmd_simulate(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario)
    integration = Integration(method="rk4", substeps=args.fine) if args.fine else None
    if args.duration is not None and args.duration <= 0:
        print(f"error: --duration must be positive, got {args.duration:g}", file=sys.stderr)
        return EXIT_INVALID
    if args.settle_time is not None:
        if args.settle_time < 0:
            print(f"error: --settle-time must be >= 0, got {args.settle_time:g}", file=sys.stderr)
            return EXIT_INVALID
        import dataclasses

        scenario = dataclasses.replace(scenario, settle_time=args.settle_time)
    if args.controller is not None:
        import dataclasses

        scenario = dataclasses.replace(scenario, controller=args.controller)
    import dataclasses

    if args.duration is not None:  # scenario.json, written before the run, says what is being run
        scenario = dataclasses.replace(scenario, duration=args.duration)
    if integration is not None:
        scenario = dataclasses.replace(scenario, integration=integration)
    duration = scenario.duration
    out = Path(args.out)
    try:
        stepper.check_can_simulate(scenario)
    except stepper.SimulationRefused as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_VIOLATION
    needed = run_writer.disk_estimate(scenario, duration, csv=not args.no_csv)
    try:
        run_writer.check_disk(out, needed)
    except run_writer.DiskSpaceError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    what = "timeline.parquet/" + ("" if args.no_csv else " and timeline.csv")
    print(f"writing {what} to {out}: about {needed / 1e6:.0f} MB", file=sys.stderr)
    bar, show_step = _progress(int(round(duration / scenario.params.control_period)))
    with stop_requests() as stop:  # Ctrl-C or SIGTERM: the run ends at its next step, and is written

        def on_step(info: stepper.StepInfo) -> bool:
            show_step(info)
            return not stop.requested

        try:
            out.mkdir(parents=True, exist_ok=True)
            for stale in ("summary.json", "timeline.csv"):  # an earlier run's, which a killed run would seem to have
                (out / stale).unlink(missing_ok=True)
            scenario_file.atomic_write_text(out / "scenario.json", scenario_file.dumps(scenario, resolve_graphs=True))
            run = stepper.simulate(scenario, on_step=on_step, record=out)
            bar.close()
            summary = run_writer.write_run(run, out, csv=not args.no_csv)
        except stepper.SimulationRefused as err:
            print(f"error: {err}", file=sys.stderr)
            return EXIT_VIOLATION
        except KeyboardInterrupt:  # a second stop while the run ended or was written
            print(f"\nstopped by {stop.name} twice: the outputs in {out} may be incomplete", file=sys.stderr)
            return stop.exit_code
        finally:
            bar.close()
    if stop.requested:
        print(format_summary(summary))
        print(f"stopped by {stop.name} at t = {run.t[-1]:g} s: the run so far is written to {out}", file=sys.stderr)
        return stop.exit_code
    print(format_summary(summary))
    csv_note = "" if args.no_csv else f"{out / 'timeline.csv'}, "
    print(f"wrote {csv_note}{out / 'timeline.parquet'}/, summary.json, scenario.json")
    if run.stop is not None and run.stop.reason == "barrier":
        print(f"error: {run.stop.message}", file=sys.stderr)
        return EXIT_BARRIER
    return EXIT_OK


def cmd_serve(args: argparse.Namespace) -> int:
    from app.server import ServeError, choose_token, serve
    from app.settings import Settings, default_data_dir

    if args.scenario is not None:
        args.scenario = scenario_path(args.scenario)
        _load(args.scenario)  # exit 2 with the problems before anything starts
    try:
        token = choose_token(token=args.token, token_file=args.token_file, no_token=args.no_token, host=args.host)
        settings = Settings(
            host=args.host, port=args.port, data_dir=Path(args.data) if args.data else default_data_dir(),
            token=token, allowed_hosts=tuple(args.allow_host),
        )  # fmt: skip
        serve(args.scenario, settings)
    except ServeError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    except KeyboardInterrupt:
        pass
    return EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from core.studies import compare

    scenario = _load(args.scenario)
    if args.duration is not None and args.duration <= 0:
        print(f"error: --duration must be positive, got {args.duration:g}", file=sys.stderr)
        return EXIT_INVALID
    try:
        crossing, orca, table = compare.compare(scenario, duration=args.duration)
    except stepper.SimulationRefused as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_VIOLATION
    out = Path(args.out)
    run_writer.write_run(crossing, out / "crossing")
    run_writer.write_run(orca, out / "orca")
    run_writer.write_json(out / "comparison.json", {k: v for k, v in table.items() if k != "summaries"})
    scenario_file.atomic_write_text(out / "comparison.csv", compare.comparison_csv(table))
    print(compare.format_comparison(table))
    print(f"wrote {out / 'crossing'}/, {out / 'orca'}/, comparison.json, comparison.csv")
    return EXIT_OK


def _export(run_dir: str, name: str, out: str | None, **options) -> int:
    from core.files.exporters import get_exporter, read_run_folder
    from core.files.exporters.base import default_output
    from core.files.run_folder import RunFolderError

    try:
        run = read_run_folder(run_dir)
    except (RunFolderError, ScenarioError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    if run.rebuilt:
        print(f"note: {run.rebuilt}", file=sys.stderr)
    exporter = get_exporter(name)
    target = Path(out) if out else default_output(run, exporter)
    written = exporter.write(run, target, **options)
    print(f"wrote {written} ({exporter.format})")
    return EXIT_OK


def cmd_export(args: argparse.Namespace) -> int:
    return _export(args.run_dir, args.format, args.out, stamped=args.stamped)


def cmd_report(args: argparse.Namespace) -> int:
    return _export(args.run_dir, "report", args.out)


def cmd_sweep(args: argparse.Namespace) -> int:
    import os

    from tqdm import tqdm

    from core.studies import sweep

    scenario = _load(args.scenario)
    try:
        varies = [sweep.parse_vary(v) for v in args.vary]
        combos = sweep.combinations(varies)
    except sweep.SweepError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    if args.duration is not None:
        if args.duration <= 0:
            print(f"error: --duration must be positive, got {args.duration:g}", file=sys.stderr)
            return EXIT_INVALID
        import dataclasses

        scenario = dataclasses.replace(scenario, duration=args.duration)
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
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    workers = args.workers or os.cpu_count() or 1
    source = sweep.run_dask(document, todo, args.dask) if args.dask else sweep.run_local(document, todo, workers)
    finished = 0
    try:
        with tqdm(total=len(todo), unit="run", file=sys.stderr, disable=None) as bar:
            for row in source:
                results.append(row)
                finished += 1
                bar.update(1)
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: {finished} of {len(todo)} finished and kept in {csv_path}; rerun to go on", file=sys.stderr
        )
        return 130
    except (sweep.SweepError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    finally:
        results.close()
    rows, _ = sweep.read_done(csv_path, names)
    figure = sweep.plot(rows, names, out / "sweep.png")
    good = [r for r in rows if r["all_hold"] == "True"]
    print(f"{len(good)} of {len(rows)} combinations keep (6), (7) and (8); wrote {csv_path} and {figure}")
    for r in good[:10]:
        print("  " + ", ".join(f"{n}={float(r[n]):g}" for n in names) + f": max mix-up {float(r['max_mixup']):.4g}")
    return EXIT_OK


def _perturbation(args: argparse.Namespace, scenario: Scenario):
    """The ``--placement``/``--sense-pos``/... options as a ``core.control.perception.Perturbation``, or None
    after saying on stderr what is wrong (a bad magnitude; noise on a controller it does not model)."""
    from core.control.perception import Perturbation

    try:
        perturbation = Perturbation(
            placement=args.placement, sense_position=args.sense_pos, sense_velocity=args.sense_vel,
            actuation=args.actuation, delay=args.delay, dropout=args.dropout,
        )  # fmt: skip
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return None
    if perturbation.perceives and scenario.controller != "crossing":
        print(f"error: sensing, actuation, delay and dropout model the crossing controller; {args.scenario} runs "
              f"{scenario.controller} (placement alone works with it)", file=sys.stderr)  # fmt: skip
        return None
    return perturbation


def cmd_robustness(args: argparse.Namespace) -> int:
    import dataclasses
    import os

    from tqdm import tqdm

    from core.studies import robustness, sweep

    scenario = _load(args.scenario)
    if args.runs < 1:
        print(f"error: --runs must be at least 1, got {args.runs}", file=sys.stderr)
        return EXIT_INVALID
    if args.duration is not None:
        if args.duration <= 0:
            print(f"error: --duration must be positive, got {args.duration:g}", file=sys.stderr)
            return EXIT_INVALID
        scenario = dataclasses.replace(scenario, duration=args.duration)
    perturbation = _perturbation(args, scenario)
    if perturbation is None:
        return EXIT_INVALID
    if not perturbation.is_random and args.runs > 1:
        print(f"nothing random is perturbed (a delay alone): every run would be the same run; running 1, "
              f"not {args.runs}", file=sys.stderr)  # fmt: skip
        args.runs = 1
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    task = robustness.RunTask(perturbation.as_dict(), args.seed)
    document = scenario_file.to_document(scenario)
    todo = list(range(args.runs))
    workers = args.workers or os.cpu_count() or 1
    if args.dask:
        source = sweep.run_dask(document, todo, args.dask, task)
    else:
        source = sweep.run_local(document, todo, workers, task)
    mode = "ZOH" if perturbation.perceives or scenario.integration.method == "zoh" else "RK4"
    print(f"{args.runs} runs of {scenario.name!r} (seed {args.seed}, {mode}): "
          f"{robustness.perturbation_text(perturbation.as_dict())}", file=sys.stderr)  # fmt: skip
    rows = []
    try:
        with tqdm(total=len(todo), unit="run", file=sys.stderr, disable=None) as bar:
            for row in source:
                rows.append(row)
                bar.update(1)
                bar.set_postfix_str(f"all hold {sum(r['all_hold'] is True for r in rows)}/{len(rows)}")
    except KeyboardInterrupt:
        print(f"\ninterrupted after {len(rows)} of {len(todo)} runs; nothing written", file=sys.stderr)
        return 130
    except sweep.SweepError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    summary = robustness.study_summary(scenario, perturbation, args.seed, rows)
    robustness.write_rows(out / "runs.csv", rows)
    figures = robustness.plot_margins(summary, rows, out)
    if summary["worst_run"] is not None:
        robustness.write_worst(scenario, perturbation, args.seed, summary["worst_run"], out / "worst-run")
    run_writer.write_json(out / "robustness.json", summary)
    print(robustness.format_study(summary))
    worst = f", worst-run/ (run {summary['worst_run']})" if summary["worst_run"] is not None else ""
    print(f"wrote {out / 'robustness.json'}, runs.csv, {', '.join(f.name for f in figures)}{worst}")
    return EXIT_OK


def cmd_repair(args: argparse.Namespace) -> int:
    import os

    from core.studies import repair

    scenario = _load(args.scenario)
    try:
        param_grid = dict(repair.parse_param(p, scenario.params) for p in args.param) if args.param else None
    except repair.RepairError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    for name, value in (("--budget", args.budget), ("--workers", args.workers), ("--keep", args.keep)):
        if value is not None and value <= 0:
            print(f"error: {name} must be positive, got {value:g}", file=sys.stderr)
            return EXIT_INVALID
    perturbation = None
    if args.robustness is not None or args.rank == "robustness":

        if args.robustness is None or args.robustness < 1:
            print("error: --rank robustness needs --robustness N (perturbed runs per fix, at least 1)"
                  if args.robustness is None else f"error: --robustness must be at least 1, got {args.robustness}",
                  file=sys.stderr)  # fmt: skip
            return EXIT_INVALID
        perturbation = _perturbation(args, scenario)
        if perturbation is None:
            return EXIT_INVALID
        if perturbation.is_zero:
            print("error: --robustness needs a perturbation: --placement, --sense-pos, --sense-vel, --actuation, "
                  "--delay or --dropout", file=sys.stderr)  # fmt: skip
            return EXIT_INVALID
    workers = args.workers or os.cpu_count() or 1
    where = f"on {args.dask}" if args.dask else f"in {workers} worker process(es)"
    print(f"repairing {args.scenario}: budget {args.budget:g} s, every candidate simulated in full {where}",
          file=sys.stderr)  # fmt: skip

    def on_result(item: repair.Tried, done: int, queued: int) -> None:
        print(f"[{done}/{queued}] {item.verdict.status:<7} cost {item.cost:.3g}: {item.candidate.describe()} "
              f"({item.verdict.wall_s:.1f} s)", file=sys.stderr, flush=True)  # fmt: skip

    try:
        report = repair.repair(
            scenario, budget=args.budget, workers=workers, dask=args.dask, fine=args.fine, keep=args.keep,
            levers=args.lever or repair.LEVERS, param_grid=param_grid, on_result=on_result,
        )  # fmt: skip
    except stepper.SimulationRefused as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_VIOLATION
    except repair.RepairError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_INVALID
    if perturbation is not None and report.fixes:
        from core.studies.robustness import perturbation_text

        n = min(args.keep, len(report.fixes))
        print(f"robustness of the {n} cheapest fix(es): {args.robustness} run(s) each, "
              f"{perturbation_text(perturbation.as_dict())}, seed {args.seed}", file=sys.stderr)  # fmt: skip

        def on_fix(item: repair.Tried, done: int, total: int) -> None:
            print(f"[{done}/{total}] {repair.robustness_line(item.robustness)}: {item.candidate.describe()}",
                  file=sys.stderr, flush=True)  # fmt: skip

        repair.rank_by_robustness(
            scenario, report, perturbation, runs=args.robustness, seed=args.seed, workers=workers, keep=args.keep,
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


def cmd_schema(args: argparse.Namespace) -> int:
    print(json.dumps(scenario_file.json_schema(args.version), indent=2))
    return EXIT_OK


def cmd_migrate(args: argparse.Namespace) -> int:
    scenario = _load(args.scenario)
    try:
        scenario_file.atomic_write_text(args.out, scenario_file.dumps(scenario_file.migrate(scenario), version=2))
    except OSError as err:
        print(f"error: cannot write {args.out}: {err.strerror or err}", file=sys.stderr)
        return EXIT_INVALID
    print(f"wrote {args.out} ({scenario_file.FORMAT_2}, {len(scenario.groups)} groups)")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="massgame", description="Choreography of robot swarms crossing in formation (Kobayashi et al. 2018)."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("check", help="static checks of a scenario (A1, A2, A4, connectivity)")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("simulate", help="simulate a scenario and write timeline.csv, summary.json, scenario.json")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--out", required=True, help="output folder (created if missing; its files are replaced)")
    p.add_argument("--duration", type=float, help="run length in s (default: the scenario's)")
    p.add_argument("--fine", type=int, metavar="N", help="fine mode: RK4 with N sub-steps per control period")
    p.add_argument("--settle-time", type=float, help="A6 window before the end, s (default: the scenario's)")
    p.add_argument("--controller", choices=("crossing", "orca"), help="override the scenario's controller")
    p.add_argument("--no-csv", action="store_true", help="skip timeline.csv (the record timeline.parquet/ is written)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", help="run the crossing controller and the ORCA baseline and compare them")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--out", required=True, help="output folder: crossing/, orca/, comparison.json, comparison.csv")
    p.add_argument("--duration", type=float, help="run length in s (default: the scenario's)")
    p.set_defaults(func=cmd_compare)

    from app import settings  # the defaults' one home

    p = sub.add_parser("serve", help="start the designer in the browser (and the REST API) on one URL")
    p.add_argument(
        "scenario", nargs="?", help=SCENARIO_HELP + " to open (default: the unsaved work, else an empty stage)"
    )
    p.add_argument("--host", default=settings.HOST,
                   help=f"address to listen on (default {settings.HOST}: this machine only)")  # fmt: skip
    p.add_argument("--port", type=int, default=settings.PORT,
                   help=f"port (default {settings.PORT}; 0 picks a free one)")  # fmt: skip
    p.add_argument("--data", help="data folder for saved scenarios and autosave (default ~/.local/share/massgame)")
    access = p.add_mutually_exclusive_group()
    access.add_argument("--token", help="the access token (default: $MASSGAME_TOKEN, else a random one per start)")
    access.add_argument("--token-file", metavar="PATH", help="read the access token from this file (kept out of ps)")
    access.add_argument("--no-token", action="store_true", help="no access token (refused with a non-loopback --host)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also accept this name in the Host header, e.g. a reverse proxy's (repeatable)")  # fmt: skip
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("export", help="export a run folder for robots: rosbag2 (MCAP), JSON show file, CSVs")
    p.add_argument("run_dir", help="a folder written by `massgame simulate`")
    p.add_argument("--format", required=True, choices=("rosbag", "show", "robot-csv", "csv"))
    p.add_argument("--stamped", action="store_true", help="rosbag: geometry_msgs/TwistStamped instead of Twist")
    p.add_argument("--out", help="output path (default: inside the run folder)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("report", help="an HTML report of a run folder: conditions, figures, flags, limits")
    p.add_argument("run_dir", help="a folder written by `massgame simulate`")
    p.add_argument("--out", help="output file (default: RUN_DIR/report.html)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("sweep", help="simulate every combination of parameter values; sweep.csv and sweep.png")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--vary", action="append", required=True, metavar="NAME=START:STOP:COUNT|A,B,C",
                   help="a parameter and its values (repeatable): any of the scenario's params")  # fmt: skip
    p.add_argument("--out", required=True, help="output folder (a rerun with the same folder skips what is done)")
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS", help="send the runs to this Dask distributed scheduler instead")
    p.add_argument("--duration", type=float, help="run length in s (default: the scenario's)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("robustness", help="N seeded perturbed runs: shares keeping (6), (7), (8), margins, worst run")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--runs", type=int, required=True, metavar="N", help="number of perturbed runs")
    p.add_argument("--seed", type=int, default=0, help="seed (default 0): the same seed gives the same runs")
    p.add_argument("--placement", type=float, default=0.0, metavar="M", help="placement error, m (std per axis)")
    p.add_argument("--sense-pos", type=float, default=0.0, metavar="M", help="noise on perceived positions, m")
    p.add_argument("--sense-vel", type=float, default=0.0, metavar="MS", help="noise on perceived velocities, m/s")
    p.add_argument("--actuation", type=float, default=0.0, metavar="A", help="noise on the applied input, m/s^2")
    p.add_argument("--delay", type=int, default=0, metavar="K", help="perception and D^sc delay, control periods")
    p.add_argument("--dropout", type=float, default=0.0, metavar="P", help="probability that a robot drops out")
    p.add_argument("--out", required=True, help="output folder: robustness.json, runs.csv, margin-*.png, worst-run/")
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS", help="send the runs to this Dask distributed scheduler instead")
    p.add_argument("--duration", type=float, help="run length in s (default: the scenario's)")
    p.set_defaults(func=cmd_robustness)

    p = sub.add_parser("repair", help="find changes that make a failing program hold, each verified by a full run")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--out", required=True, metavar="FIXED.json", help="where the cheapest verified fix is written")
    p.add_argument("--budget", type=float, default=300.0, help="wall-time budget of the search, s (default 300)")
    p.add_argument("--workers", type=int, help="local processes (default: one per core)")
    p.add_argument("--dask", metavar="ADDRESS", help="verify on this Dask distributed scheduler instead")
    p.add_argument("--fine", type=int, metavar="N", help="also verify every candidate in the fine mode, RK4 x N")
    p.add_argument("--param", action="append", default=[], metavar="NAME=LO:HI[:COUNT]",
                   help="bound a parameter lever, e.g. R_safe=0.3:0.6 (repeatable; default R_safe and R_sense)")
    p.add_argument("--lever", action="append", choices=("stagger", "staged", "rate", "params"),
                   help="use only these levers (repeatable; default all)")
    p.add_argument("--keep", type=int, default=5, help="stop after this many fixes once nothing cheaper is left")
    p.add_argument("--json", action="store_true", help="print the report as JSON (massgame.repair/1)")
    p.add_argument("--robustness", type=int, metavar="N",
                   help="give each of the --keep cheapest fixes N seeded perturbed runs (perturbations as robustness)")
    p.add_argument("--rank", choices=("cost", "robustness"), default="cost",
                   help="rank the fixes by cost (default) or by the share of perturbed runs that hold, then cost")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbed runs (default 0)")
    p.add_argument("--placement", type=float, default=0.0, metavar="M", help="placement error, m (std per axis)")
    p.add_argument("--sense-pos", type=float, default=0.0, metavar="M", help="noise on perceived positions, m")
    p.add_argument("--sense-vel", type=float, default=0.0, metavar="MS", help="noise on perceived velocities, m/s")
    p.add_argument("--actuation", type=float, default=0.0, metavar="A", help="noise on the applied input, m/s^2")
    p.add_argument("--delay", type=int, default=0, metavar="K", help="perception and D^sc delay, control periods")
    p.add_argument("--dropout", type=float, default=0.0, metavar="P", help="probability that a robot drops out")
    p.set_defaults(func=cmd_repair)

    p = sub.add_parser("schema", help="print the JSON Schema of the scenario file (formats 1 and 2)")
    p.add_argument("--version", type=int, choices=(1, 2), help="one format's schema alone (default: both)")
    p.set_defaults(func=cmd_schema)

    p = sub.add_parser("migrate", help="write a scenario as format 2 (massgame.scenario/2, the storyboard format)")
    p.add_argument("scenario", help=SCENARIO_HELP)
    p.add_argument("--out", required=True, help="the format-2 file to write")
    p.set_defaults(func=cmd_migrate)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "fine", None) is not None and args.fine < 1:
        parser.error(f"--fine needs at least 1 sub-step, got {args.fine}")
    return int(args.func(args))


if __name__ == "__main__":
    raise SystemExit(main())
