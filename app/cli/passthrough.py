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
import dataclasses
import json

from app.cli.common import EXIT_INVALID, EXIT_OK, EXIT_VIOLATION, error, load
from app.cli.options import number, out_file, scenario_parent

LANE_CLEARANCE_MAX = 10.0
"""x R_safe: the widest half lane ``core.studies.passthrough.Options`` takes."""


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
            {"group": s.group, "what": s.what, "needed": s.needed, "available": s.available, "short_by": s.short_by,
             "sentence": s.sentence()}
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

    return passthrough.complete(plan)


def faster_hint(scenario, args: argparse.Namespace, options) -> str:
    """When only morphs were short: the --morph-speed with which every crossing is planned (as repair's lever tries
    it), or "" (the user set --morph-speed, or faster morphs do not help)."""
    from core.studies import passthrough

    if args.morph_speed is not None:
        return ""
    for factor in passthrough.FASTER_MORPHS:
        speed = options.morph_speed * factor
        trial = passthrough.plan(scenario, pair=args.pair, options=dataclasses.replace(options, morph_speed=speed))
        if trial.crossings and complete(trial):
            return f"with faster morphs every crossing is planned: try --morph-speed {speed:g} (m/s)"
        if not trial.shortfalls:
            return ""
    return ""


def planner_options(args: argparse.Namespace, safe_radius: float):
    """The planner's ``Options`` from the command line (the defaults where an option is not given), or a
    sentence naming the option whose value the program's R_safe rules out."""
    from core.studies import passthrough

    given = {}
    if args.lane_spacing is not None:
        clearance = args.lane_spacing / (2.0 * safe_radius)
        if not 1.0 < clearance <= LANE_CLEARANCE_MAX:
            return (
                f"--lane-spacing {args.lane_spacing:g}: lanes must be more than 2 R_safe = {2 * safe_radius:g} m and "
                f"at most {2 * LANE_CLEARANCE_MAX:g} R_safe = {2 * LANE_CLEARANCE_MAX * safe_radius:g} m apart "
                "(a robot passes half a lane from the other group's robots, and must stay outside R_safe)"
            )
        given["lane_clearance"] = clearance
    for name in ("min_clearance", "along_spacing", "morph_speed", "min_morph", "margin"):
        if getattr(args, name) is not None:
            given[name] = getattr(args, name)
    try:
        return passthrough.Options(**given)
    except ValueError as err:  # the types above check every range: a bug if this is reached
        return f"pass-through options: {err}"


def cmd_passthrough(args: argparse.Namespace) -> int:
    from core.files import scenario_file
    from core.studies import passthrough

    scenario = load(args.scenario)
    options = planner_options(args, scenario.params.safe_radius)
    if isinstance(options, str):
        error(options)
        return EXIT_INVALID
    names = {g.name for g in scenario.groups}
    if args.pair is not None and not set(args.pair) <= names:
        missing = ", ".join(sorted(set(args.pair) - names))
        error(f"--pair: no group named {missing} (groups: {', '.join(sorted(names))})")
        return EXIT_INVALID
    if scenario.controller != "crossing":
        error(f"pass-throughs are planned for the crossing controller, not {scenario.controller!r}")
        return EXIT_INVALID
    plan = passthrough.plan(scenario, pair=args.pair, options=options)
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
        if plan.shortfalls and (hint := faster_hint(scenario, args, options)):
            print(hint)
    return EXIT_OK if complete(plan) else EXIT_VIOLATION


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "pass-through", parents=[scenario_parent()],
        help="plan interleaved lanes for groups whose pictures would meet (keeps every key)",
    )  # fmt: skip
    p.add_argument("--out", required=True, type=out_file, metavar="PLANNED.json",
                   help="where the planned program is written")  # fmt: skip
    which = p.add_mutually_exclusive_group()
    which.add_argument("--pair", type=_pair, metavar="A,B", help="plan only this pair of groups (default: --all)")
    which.add_argument("--all", action="store_true",
                       help="plan every crossing, one pair at a time (a third group through the same place waits); "
                       "the default")  # fmt: skip
    lanes = p.add_argument_group("the lanes (defaults: Table 1's R_safe = 0.36 m gives 0.9 m lanes, 0.612 m along)")
    lanes.add_argument("--lane-spacing", type=number(above=0.0, unit="m"), metavar="M",
                       help="m between neighbouring lanes of one group; more than 2 R_safe (a robot passes half a "
                       "lane from the other group's robots), default 2.5 R_safe")  # fmt: skip
    lanes.add_argument("--along-spacing", type=number(above=0.0, maximum=10.0, unit="m"), metavar="M",
                       help="m between robots of one lane, above 0 and at most 10; default 1.7 R_safe (above "
                       "sqrt(2) R_safe keeps A4 along the morphs; A4 is checked along every morph anyway)")  # fmt: skip
    lanes.add_argument("--min-clearance", type=number(above=1.0, maximum=10.0, unit="x R_safe"), metavar="X",
                       help="the predicted closest cross-group distance a plan must keep, in R_safe: above 1 and "
                       "at most 10, default 1.1 (else wider lanes are tried)")  # fmt: skip
    morphs = p.add_argument_group("the morphs into the lanes and back")
    morphs.add_argument("--morph-speed", type=number(above=0.0, maximum=10.0, unit="m/s"), metavar="M/S",
                        help="m/s: the fastest a robot's place moves in a morph, above 0 and at most 10, "
                        "default 0.5 (half the robots' max_speed when that is lower)")  # fmt: skip
    morphs.add_argument("--min-morph", type=number(above=0.0, maximum=600.0, unit="s"), metavar="S",
                        help="s: the shortest morph, above 0 and at most 600, default 4")  # fmt: skip
    morphs.add_argument("--margin", type=number(minimum=0.0, maximum=60.0, unit="s"), metavar="S",
                        help="s: between the end of the morph into the lanes and the pair sensing each other, and "
                        "between the pair being clear and the morph back; 0 to 60, default 1")  # fmt: skip
    p.add_argument("--json", action="store_true", help="print the plan as JSON (massgame.passthrough/1)")
    p.set_defaults(func=cmd_passthrough)
