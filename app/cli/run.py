"""The commands about one program: ``check``, ``simulate``, ``compare``."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from app.cli.common import (
    EXIT_BARRIER,
    EXIT_INVALID,
    EXIT_OK,
    EXIT_STRICT,
    EXIT_VIOLATION,
    error,
    load,
    progress,
    strict_exit,
    strict_failures,
    strict_parent,
    with_duration,
)  # fmt: skip
from app.cli.options import SUBSTEPS, duration_parent, number, out_folder, scenario_parent
from app.stopping import stop_requests

if TYPE_CHECKING:
    from core.checks import static


def format_flags(flags: list[static.Flag]) -> str:
    lines = []
    for f in flags:
        robots = ", ".join(f.robots[:8]) + (f" and {len(f.robots) - 8} more" if len(f.robots) > 8 else "")
        where = f" [{robots}]" if robots else ""
        lines.append(f"  {f.severity.upper():<9} {f.check}: {f.detail}{where}")
    return "\n".join(lines)


def cmd_check(args: argparse.Namespace) -> int:
    from core.checks import forecast  # the commands' imports, where they run: see app.cli

    scenario = load(args.scenario)
    flags = forecast.checks_before_run(scenario)
    n = sum(g.size for g in scenario.groups)
    print(f"{args.scenario}: {scenario.name!r}, {len(scenario.groups)} groups, {n} robots")
    if not flags:
        print("  static checks (A1, A2, A4, connectivity, stiffness, radii): all clear")
        return EXIT_OK
    print(format_flags(flags))
    if any(f.severity == "violation" for f in flags):
        return EXIT_VIOLATION
    warned = sorted({f.check for f in flags})
    return strict_exit([f"warnings: {', '.join(warned)}"], "the checks warn") if args.strict else EXIT_OK


def cmd_simulate(args: argparse.Namespace) -> int:
    from core.checks.summary import format_summary  # see app.cli
    from core.files import run_writer, scenario_file
    from core.files.atomic import atomic_write_text
    from core.model.scenario import Integration
    from core.results.words import at_time
    from core.sim import stepper

    scenario = load(args.scenario)
    if args.settle_time is not None:
        scenario = dataclasses.replace(scenario, settle_time=args.settle_time)
    if args.controller is not None:
        scenario = dataclasses.replace(scenario, controller=args.controller)
    scenario = with_duration(scenario, args.duration)  # scenario.json, written before the run, says what is run
    if args.fine is not None:
        scenario = dataclasses.replace(scenario, integration=Integration(method="rk4", substeps=args.fine))
    duration = scenario.duration
    out = Path(args.out)
    try:
        stepper.check_can_simulate(scenario)
    except stepper.SimulationRefused as err:
        error(str(err))
        return EXIT_VIOLATION
    needed = run_writer.disk_estimate(scenario, duration, csv=not args.no_csv)
    try:
        run_writer.check_disk(out, needed)
    except run_writer.DiskSpaceError as err:
        error(str(err))
        return EXIT_INVALID
    what = "timeline.parquet/" + ("" if args.no_csv else " and timeline.csv")
    print(f"writing {what} to {out}: about {needed / 1e6:.1f} MB", file=sys.stderr)
    bar, show_step = progress(int(round(duration / scenario.params.control_period)))
    with stop_requests() as stop:  # Ctrl-C or SIGTERM: the run ends at its next step, and is written

        def on_step(info: stepper.StepInfo) -> bool:
            show_step(info)
            return not stop.requested

        try:
            out.mkdir(parents=True, exist_ok=True)
            for stale in ("summary.json", "timeline.csv"):  # an earlier run's, which a killed run would seem to have
                (out / stale).unlink(missing_ok=True)
            atomic_write_text(out / "scenario.json", scenario_file.dumps(scenario, resolve_graphs=True))
            run = stepper.simulate(scenario, on_step=on_step, record=out)
            bar.close()
            summary = run_writer.write_run(run, out, csv=not args.no_csv)
        except stepper.SimulationRefused as err:
            error(str(err))
            return EXIT_VIOLATION
        except KeyboardInterrupt:  # a second stop while the run ended or was written
            error(f"stopped by {stop.name} twice: the outputs in {out} may be incomplete")
            return stop.exit_code
        finally:
            bar.close()
    if stop.requested:
        print(format_summary(summary))
        error(f"stopped by {stop.name} at {at_time(run.t[-1])}: the run so far is written to {out}")
        return stop.exit_code
    print(format_summary(summary))
    csv_note = "" if args.no_csv else f"{out / 'timeline.csv'}, "
    print(f"wrote {csv_note}{out / 'timeline.parquet'}/, summary.json, scenario.json")
    if run.stop is not None and run.stop.reason == "barrier":
        error(run.stop.message)
        return EXIT_BARRIER
    return strict_exit(strict_failures(summary), "the run reached its end") if args.strict else EXIT_OK


def cmd_compare(args: argparse.Namespace) -> int:
    from core.files import run_writer  # see app.cli
    from core.files.atomic import atomic_write_text
    from core.sim import stepper
    from core.studies import compare

    scenario = load(args.scenario)
    with_duration(scenario, args.duration)  # refused up front if it is too many steps
    try:
        crossing, orca, table = compare.compare(scenario, duration=args.duration)
    except stepper.SimulationRefused as err:
        error(str(err))
        return EXIT_VIOLATION
    out = Path(args.out)
    run_writer.write_run(crossing, out / "crossing")
    run_writer.write_run(orca, out / "orca")
    run_writer.write_json(out / "comparison.json", {k: v for k, v in table.items() if k != "summaries"})
    atomic_write_text(out / "comparison.csv", compare.comparison_csv(table))
    print(compare.format_comparison(table))
    print(f"wrote {out / 'crossing'}/, {out / 'orca'}/, comparison.json, comparison.csv")
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    program = scenario_parent()
    p = sub.add_parser("check", parents=[program], help="static checks of a scenario (A1, A2, A4, connectivity)")
    p.add_argument("--strict", action="store_true", help=f"exit {EXIT_STRICT} on warnings too (a violation is 1)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("simulate", parents=[program, duration_parent(), strict_parent()],
                       help="simulate a scenario and write timeline.csv, summary.json, scenario.json")  # fmt: skip
    p.add_argument("--out", required=True, type=out_folder,
                   help="output folder (created if missing; its files are replaced)")  # fmt: skip
    p.add_argument("--fine", type=SUBSTEPS, metavar="N", help="fine mode: RK4 with N sub-steps per control period")
    p.add_argument("--settle-time", type=number(minimum=0, unit="s"),
                   help="A6 window before the end, s (default: the scenario's)")  # fmt: skip
    p.add_argument("--controller", choices=("crossing", "orca"), help="override the scenario's controller")
    p.add_argument("--no-csv", action="store_true", help="skip timeline.csv (the record timeline.parquet/ is written)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("compare", parents=[program, duration_parent()],
                       help="run the crossing controller and the ORCA baseline and compare them")  # fmt: skip
    p.add_argument("--out", required=True, type=out_folder,
                   help="output folder: crossing/, orca/, comparison.json, comparison.csv")  # fmt: skip
    p.set_defaults(func=cmd_compare)
