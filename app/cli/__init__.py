"""The ``massgame`` command line: one module per group of commands, the options several commands share
declared once (``options``: parent parsers and argument types).

- ``run``: ``check``, ``simulate``, ``compare``;
- ``studies``: ``sweep``, ``robustness``, ``repair``;
- ``files``: ``export``, ``report``, ``schema``, ``migrate``;
- ``serve``: ``serve``;
- ``passthrough``: ``pass-through``.

The parser imports nothing of ``core`` (nor numpy, scipy, pydantic): each command imports what it needs
inside its function, when it runs, so that ``massgame --help`` and a bad argument are answered in a tenth of a
second rather than after the simulation's second of imports (``tests/app/test_cli_imports.py``). The few
constants the parser shows (export formats, RK4 sub-steps, the delay's bound, the server's address) are
copies, each kept equal to its ``core`` or ``app.settings`` original by that test.

Exit codes: 0 success; 1 an assumption or condition is violated (``check``) or the scenario cannot
be simulated from its initial state (``simulate``); 2 the input is invalid (a bad argument: argparse's
one-line message after the usage); 3 the run stopped at a barrier (its outputs up to the stop are
written); 4 with ``--strict``, a condition (6), (7), (8) failed or a violation was flagged; 130 / 143
stopped by Ctrl-C / SIGTERM (``app.stopping``).
"""

from __future__ import annotations

import argparse

from app.cli import files, passthrough, run, serve, studies
from app.cli.common import EXIT_BARRIER, EXIT_INVALID, EXIT_OK, EXIT_STRICT, EXIT_VIOLATION, scenario_path
from app.cli.options import Parser


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="massgame", description="Choreography of robot swarms crossing in formation (Kobayashi et al. 2018)."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run.add_commands(sub)
    serve.add_commands(sub)
    files.add_commands(sub)
    studies.add_commands(sub)
    passthrough.add_commands(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; its exit code (argparse's 2 for a bad argument is returned, not raised)."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:  # --help (0) or a bad argument (2, after the usage and one line)
        return stop.code if isinstance(stop.code, int) else EXIT_INVALID
    return int(args.func(args))


__all__ = [
    "EXIT_BARRIER", "EXIT_INVALID", "EXIT_OK", "EXIT_STRICT", "EXIT_VIOLATION", "Parser", "build_parser", "main",
    "scenario_path",
]  # fmt: skip
