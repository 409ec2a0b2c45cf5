"""The summary of a run: the three conditions with their worst values, the flags, how it ended."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from core.checks import conditions, dynamic, limits, static
from core.results.run import Run
from core.results.words import at_time, span

SUMMARY_FORMAT = "massgame.summary/1"


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _conditions(run: Run, checker: dynamic.RunChecker) -> dict[str, dict[str, Any]]:
    """The summary's ``conditions``: (6) ``mixup``, (7) ``min_distance``, (8) ``tracking``, of a run (finished or
    stopped) and its checker, fed every state (``core.checks.dynamic.check_run``)."""
    return {
        "mixup": conditions.mixup_condition(run),
        "min_distance": conditions.distance_condition(run),
        "tracking": {"condition": "(8)", **checker.tracking(completed=run.completed).as_dict(run.swarm)},
    }


def _pictures(run: Run, checker: dynamic.RunChecker) -> list[dict[str, Any]]:
    """The summary's ``pictures``: one entry per storyboard key after the first, in group order."""
    return [w.as_dict(run.scenario, run.completed) for w in checker.pictures]


def summarize(run: Run) -> dict[str, Any]:
    """The JSON-ready summary of a run (``summary.json``)."""
    checker = dynamic.check_run(run)
    flags = dynamic.order_flags(
        static.static_checks(run.scenario) + dynamic.dynamic_checks(run, checker) + limits.limit_flags(run)
    )
    p = run.scenario.params
    last = checker.last_interaction
    return {
        "format": SUMMARY_FORMAT,
        "scenario": run.scenario.name,
        "controller": run.scenario.controller,
        "params": {f.name: getattr(p, f.name) for f in dataclasses.fields(p)},
        "integration": {"method": run.scenario.integration.method, "substeps": run.scenario.integration.substeps},
        "duration": run.scenario.duration,
        "settle_time": run.scenario.settle_time,
        "tracking_tolerance_m": run.scenario.tracking_tolerance_m,
        "picture_tolerance_m": run.scenario.picture_tolerance_m,
        "t_end": float(run.t[-1]),
        "n_robots": run.swarm.n_robots,
        "n_steps": run.n_inputs,
        "completed": run.completed,
        "stop": None
        if run.stop is None
        else {**dataclasses.asdict(run.stop), "value": _finite_or_none(run.stop.value)},
        "conditions": _conditions(run, checker),
        "pictures": _pictures(run, checker),
        "last_interaction_t": last,
        "limits": limits.limits_summary(run),
        "flags": [f.as_dict() for f in flags],
    }


def format_summary(summary: dict[str, Any]) -> str:
    """A short readable text of a summary, for the terminal."""
    c = summary["conditions"]
    mix, dist, track = c["mixup"], c["min_distance"], c["tracking"]

    def mark(ok: bool) -> str:
        return "holds" if ok else "VIOLATED"

    lines = [
        f"{summary['scenario']}: {summary['n_robots']} robots, t = 0..{summary['t_end']:g} s "
        f"({summary['n_steps']} steps, {_mode(summary)})",
        f"  (6) mix-up index   max {mix['worst']:.4g} m at {at_time(mix['t'])} ({mix['robot']}), "
        f"eps = {mix['bound']:g}: {mark(mix['holds'])}",
        f"  (7) min distance   {dist['worst']:.4g} m at {at_time(dist['t'])} ({' - '.join(dist['robots'])}), "
        f"2r = {dist['bound']:g}: {mark(dist['holds'])}",
        f"  (8) tracking       worst robot {track['worst_m']:.4g} m from its place over "
        f"{span(*track['window'])} ({track['robot']}), tolerance {track['tolerance_m']:.4g} m"
        + (f", within it from {at_time(track['settled_at'])}" if track["settled_at"] is not None else "")
        + f": {mark(track['holds'])}",
    ]
    lines += picture_lines(summary.get("pictures", []))
    last = summary["last_interaction_t"]
    lines.append(f"  last interaction at {at_time(last)}" if last is not None else "  no interactions")
    if summary["stop"]:
        lines.append(f"  STOPPED: {summary['stop']['message']}")
    flags = summary["flags"]
    if flags:
        lines.append(f"  flags ({len(flags)}):")
        for f in flags[:20]:
            robots = ", ".join(f["robots"][:6]) + (" ..." if len(f["robots"]) > 6 else "")
            lines.append(f"    {f['check']:<7} {span(f['t_start'], f['t_end'])}  [{robots}]  {f['detail']}")
        if len(flags) > 20:
            lines.append(f"    ... and {len(flags) - 20} more (see summary.json)")
    else:
        lines.append("  no flags")
    return "\n".join(lines)


SHOWN_PICTURES = 12
"""Pictures the terminal text lists one by one at most (summary.json has them all)."""


def picture_word(p: dict[str, Any]) -> str:
    """How one picture went: ``on time``, ``late by 57 s``, ``missed``, ``left its place``, ``not shown``."""
    if p["holds"]:
        return "on time"
    if p["stood_at"] is None:
        return "missed" if p["worst_m"] is not None else "not shown"
    return f"late by {p['late_s']:g} s" if p["late_s"] else "on time, then left its place"


def picture_lines(pictures: list[dict[str, Any]]) -> list[str]:
    """The storyboard's pictures as lines of the terminal text (none without a storyboard)."""
    if not pictures:
        return []
    held = sum(1 for p in pictures if p["holds"])
    tol = pictures[0]["tolerance_m"]
    lines = [f"  pictures: {held} of {len(pictures)} stand at their places on time and through their holds "
             f"(every robot within {tol:.4g} m)"]  # fmt: skip
    for p in pictures[:SHOWN_PICTURES]:
        at = "" if p["worst_m"] is None else f", farthest robot {p['worst_m']:.3g} m from its place then"
        lines.append(f"    {p['group']} {p['key']} due at {at_time(p['time'])}: {picture_word(p)}{at}")
    if len(pictures) > SHOWN_PICTURES:
        lines.append(f"    ... and {len(pictures) - SHOWN_PICTURES} more (see summary.json)")
    return lines


def _mode(summary: dict[str, Any]) -> str:
    if summary.get("controller") == "orca":
        return "ORCA baseline"
    method = summary["integration"]
    return "ZOH" if method["method"] == "zoh" else f"RK4 x{method['substeps']}"


def outcome(summary: dict[str, Any]) -> str:
    """One line of what a run shows, as the presets' descriptions state it.

    ``(6) holds, (7) holds, (8) holds; stop: none; flags: none`` (flags: the distinct checks raised).
    """
    c = summary["conditions"]

    def word(ok: bool) -> str:
        return "holds" if ok else "violated"

    stop = summary["stop"]["condition"] or summary["stop"]["reason"] if summary["stop"] else "none"
    checks_raised = sorted({f["check"] for f in summary["flags"]})
    return (
        f"(6) {word(c['mixup']['holds'])}, (7) {word(c['min_distance']['holds'])}, (8) {word(c['tracking']['holds'])}; "
        f"stop: {stop}; flags: {', '.join(checks_raised) if checks_raised else 'none'}"
    )
