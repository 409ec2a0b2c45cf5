"""``massgame serve``: the designer in the browser and the REST API on one URL."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli.common import EXIT_INVALID, EXIT_OK, error, load, scenario_path
from app.cli.options import SCENARIO_HELP, regular_file, whole

HOST, PORT = "127.0.0.1", 8080
"""``app.settings.HOST`` and ``PORT`` (a test keeps them equal): the settings (and the scenario file's limits
they import) are imported by ``serve`` only."""


def cmd_serve(args: argparse.Namespace) -> int:
    from app.server import ServeError, choose_token, serve
    from app.settings import Settings, default_data_dir

    if args.scenario is not None:
        args.scenario = scenario_path(args.scenario)
        load(args.scenario)  # exit 2 with the problems before anything starts
    try:
        token = choose_token(token=args.token, token_file=args.token_file, no_token=args.no_token, host=args.host)
        settings = Settings(
            host=args.host, port=args.port, data_dir=Path(args.data) if args.data else default_data_dir(),
            token=token, allowed_hosts=tuple(args.allow_host),
        )  # fmt: skip
        serve(args.scenario, settings)
    except ServeError as err:
        error(str(err))
        return EXIT_INVALID
    except KeyboardInterrupt:
        pass
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("serve", help="start the designer in the browser (and the REST API) on one URL")
    p.add_argument(
        "scenario", nargs="?", help=SCENARIO_HELP + " to open (default: the unsaved work, else an empty stage)"
    )
    p.add_argument("--host", default=HOST,
                   help=f"address to listen on (default {HOST}: this machine only)")  # fmt: skip
    p.add_argument("--port", type=whole(minimum=0, maximum=65535), default=PORT,
                   help=f"port (default {PORT}; 0 picks a free one)")  # fmt: skip
    p.add_argument("--data", help="data folder for saved scenarios and autosave (default ~/.local/share/massgame)")
    access = p.add_mutually_exclusive_group()
    access.add_argument("--token", help="the access token (default: $MASSGAME_TOKEN, else a random one per start)")
    access.add_argument("--token-file", type=regular_file, metavar="PATH",
                        help="read the access token from this file (kept out of ps)")  # fmt: skip
    access.add_argument("--no-token", action="store_true", help="no access token (refused with a non-loopback --host)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME",
                   help="also accept this name in the Host header, e.g. a reverse proxy's (repeatable)")  # fmt: skip
    p.set_defaults(func=cmd_serve)
