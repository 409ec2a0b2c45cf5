"""``massgame pass-through``: plan interleaved lanes for the groups whose pictures would meet.

The planner is ``core.studies.passthrough``: it predicts every group's motion from the program alone (no run),
finds the pairs whose robots come inside R_safe of each other, and inserts a lane key before each such
crossing and a key back to the picture after it, keeping every original key (time and shape) verbatim.
The planned program is written to ``--out``; ``massgame check`` then forecasts no crossing for it and
``massgame simulate`` shows whether it holds.

Exit codes: 0 every predicted crossing is planned (or there is none); 1 some crossing could not be planned
(too little time between keys, or still interacting: the report says which and by how much; the partial
plan is written when anything was planned); 2 bad input.
"""

from __future__ import annotations

import argparse
import json

from app.cli.common import EXIT_INVALID, EXIT_OK, EXIT_VIOLATION, error, load
from app.cli.options import out_file, scenario_parent


def _pair(text: str) -> tuple[str, str]:
    names = tuple(n.strip() for n in text.split(","))
    if len(names) != 2 or not all(names) or names[0] == names[1]:
        raise argparse.ArgumentTypeError(f"expected two different group names as A,B, got {text!r}")
    return names  # type: ignore[return-value]


def plan_document(plan) -> dict:
    """The plan as JSON (``massgame.passthrough/1``): crossings, inserted keys, shortfalls, what is left."""
    names = [g.name for g in plan.scenario.groups]
    return {
        "format": "massgame.passthrough/1",
        "crossings": [
            {"groups": list(c.groups), "direction": [float(x) for x in c.direction], "lane_spacing": c.lane_spacing,
             "along_spacing": c.along_spacing, "lanes": list(c.lanes), "clearance": c.clearance,
             "lanes_at": c.lanes_at, "clear_at": c.clear_at}
            for c in plan.crossings
        ],
        "inserted": [
            {"group": k.group, "key": k.key, "time": k.time, "morph": k.morph, "kind": k.kind, "transit": k.transit}
            for k in plan.inserted
        ],
        "retimed": [{"group": g, "key": k, "old_morph": old, "new_morph": new} for g, k, old, new in plan.retimed],
        "waits": list(plan.waits),
        "shortfalls": [
            {"group": s.group, "what": s.what, "needed": s.needed, "available": s.available, "short_by": s.short_by}
            for s in plan.shortfalls
        ],
        "problems": list(plan.problems),
        "remaining": [
            {"groups": [names[m.groups[0]], names[m.groups[1]]], "t_interact": float(m.contact.t_interact),
             "closest": float(m.contact.closest)}
            for m in plan.remaining
        ],
    }  # fmt: skip


def complete(plan) -> bool:
    """Whether every crossing that needed lanes got them (nothing short, nothing left inside R_safe)."""
    from core.studies import passthrough

    return not plan.shortfalls and not plan.problems and not any(passthrough.needs_lanes(m) for m in plan.remaining)


def cmd_passthrough(args: argparse.Namespace) -> int:
    from core.files import scenario_file
    from core.studies import passthrough

    scenario = load(args.scenario)
    names = {g.name for g in scenario.groups}
    if args.pair is not None and not set(args.pair) <= names:
        missing = ", ".join(sorted(set(args.pair) - names))
        error(f"--pair: no group named {missing} (groups: {', '.join(sorted(names))})")
        return EXIT_INVALID
    if scenario.controller != "crossing":
        error(f"pass-throughs are planned for the crossing controller, not {scenario.controller!r}")
        return EXIT_INVALID
    plan = passthrough.plan(scenario, pair=args.pair)
    written = None
    if plan.changed:
        try:
            scenario_file.save_scenario(plan.scenario, args.out)
        except OSError as err:
            error(f"cannot write {args.out}: {err.strerror or err}")
            return EXIT_INVALID
        written = str(args.out)
    if args.json:
        print(json.dumps({**plan_document(plan), "written": written}, indent=2))
    else:
        print(plan.report())
        print(f"wrote {written}: check it with `massgame check {written}`, run it with `massgame simulate {written}`"
              if written else f"{args.out} not written: nothing was planned")  # fmt: skip
    return EXIT_OK if complete(plan) else EXIT_VIOLATION


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pass-through", parents=[scenario_parent()],
        help="plan interleaved lanes for groups whose pictures would meet (keeps every key)",
    )  # fmt: skip
    p.add_argument("--out", required=True, type=out_file, metavar="PLANNED.json",
                   help="where the planned program is written")  # fmt: skip
    p.add_argument("--pair", type=_pair, metavar="A,B", help="plan only this pair of groups (default: every crossing)")
    p.add_argument("--json", action="store_true", help="print the plan as JSON (massgame.passthrough/1)")
    p.set_defaults(func=cmd_passthrough)
