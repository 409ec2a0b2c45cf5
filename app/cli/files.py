"""The commands about files: ``export`` and ``report`` (a run folder), ``schema`` and ``migrate`` (the
scenario format)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.cli.common import EXIT_INVALID, EXIT_OK, error, load
from app.cli.options import out_file, scenario_parent

EXPORT_FORMATS = ("rosbag", "show", "robot-csv", "csv")
"""``core.files.exporters.EXPORT_FORMATS`` (a test keeps them equal): the exporters are imported by ``export`` only."""


def _export(run_dir: str, name: str, out: str | None, **options) -> int:
    from core.errors import ScenarioError  # the commands' imports, where they run: see app.cli
    from core.files.exporters import default_output, get_exporter, read_run_folder
    from core.files.run_folder import RunFolderError

    try:
        run = read_run_folder(run_dir)
    except (RunFolderError, ScenarioError) as err:
        error(str(err))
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


def cmd_schema(args: argparse.Namespace) -> int:
    from core.files import scenario_file  # see app.cli

    print(json.dumps(scenario_file.json_schema(args.version), indent=2))
    return EXIT_OK


def cmd_migrate(args: argparse.Namespace) -> int:
    from core.files import scenario_file  # see app.cli
    from core.files.atomic import atomic_write_text

    scenario = load(args.scenario)
    try:
        atomic_write_text(args.out, scenario_file.dumps(scenario_file.migrate(scenario), version=2))
    except OSError as err:
        error(f"cannot write {args.out}: {err.strerror or err}")
        return EXIT_INVALID
    print(f"wrote {args.out} ({scenario_file.FORMAT_2}, {len(scenario.groups)} groups)")
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="export a run folder for robots: rosbag2 (MCAP), JSON show file, CSVs")
    p.add_argument("run_dir", help="a folder written by `massgame simulate`")
    p.add_argument("--format", required=True, choices=EXPORT_FORMATS)
    p.add_argument("--stamped", action="store_true", help="rosbag: geometry_msgs/TwistStamped instead of Twist")
    p.add_argument("--out", help="output path (default: inside the run folder)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("report", help="an HTML report of a run folder: conditions, figures, flags, limits")
    p.add_argument("run_dir", help="a folder written by `massgame simulate`")
    p.add_argument("--out", help="output file (default: RUN_DIR/report.html)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("schema", help="print the JSON Schema of the scenario file (formats 1 and 2)")
    p.add_argument("--version", type=int, choices=(1, 2), help="one format's schema alone (default: both)")
    p.set_defaults(func=cmd_schema)

    p = sub.add_parser("migrate", parents=[scenario_parent()],
                       help="write a scenario as format 2 (massgame.scenario/2, the storyboard format)")  # fmt: skip
    p.add_argument("--out", required=True, type=out_file, help="the format-2 file to write")
    p.set_defaults(func=cmd_migrate)
