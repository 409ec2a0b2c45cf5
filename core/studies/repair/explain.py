"""Why a repair found nothing, in plain words: what broke in a run (which condition, which robots, where and
when), the candidates that came closest, and what to try next.

``what_broke`` reads one run's summary (``core.checks.summary.summarize``) with the robots' positions, in
the verifying worker; ``shortfall`` turns what broke into one number (0 holds; the smaller, the closer);
``closest`` and ``advice`` read the report's verified candidates."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from core.checks.summary import picture_word
from core.results.words import at_time, span
from core.studies.repair.contacts import contacts_advice

SHOWN_BREAKS = 3
"""What broke, per run, at most (the earliest first)."""
SHOWN_CLOSEST = 3
"""Candidates the report shows as the closest at most."""
DETAIL_CHARS = 160
"""A flag's sentence is cut to this many characters in the report (summary.json has it whole)."""
SUBSUMED = ("(6)", "(7)", "(8)", "barrier", "picture")
"""Flags said by the conditions, the stop and the pictures already."""


def what_broke(
    summary: dict[str, Any], allowed: Sequence[str], repaired: Sequence[str], where: Callable[[float, list[str]], Any]
) -> list[dict[str, Any]]:
    """What made one run fail, earliest first: the barrier stop, conditions (6), (7), (8), the pictures,
    the first flag of each check a fix may not raise.

    Args:
        summary: the run's summary.
        allowed: checks the original program raised outside ``repaired`` (not a failure).
        repaired: the checks a fix raises none of (``REPAIRED_CHECKS``).
        where: ``(t, robot ids) -> (x, y)``: where those robots were at t (m), or None.

    Returns:
        Per failure ``{"check", "t", "robots", "where", "text"}``; ``text`` says what and by how much.
    """
    c = summary["conditions"]
    out: list[dict[str, Any]] = []

    def add(check: str, t: float | None, robots: list[str], text: str) -> None:
        robots = [r for r in robots if r]  # fmt: skip
        spot = where(t, robots) if t is not None and robots else None
        out.append({"check": check, "t": t, "robots": robots[:4], "where": spot, "text": text})

    stop = summary["stop"]
    if stop is not None:
        kind = {"collision": "two robots about to collide", "formation": "a formation about to mix up"}.get(
            stop.get("condition") or "", stop.get("condition") or stop.get("reason") or "a stop"
        )
        add("barrier", stop["t"], list(stop.get("robots") or []), f"a barrier stopped the run: {kind}")
    dist = c["min_distance"]
    if not dist["holds"] and dist["worst"] is not None:
        add("(7)", dist["t"], list(dist["robots"]),
            f"(7) broke: two robots {dist['worst']:.3g} m apart, closer than 2r = {dist['bound']:g} m")  # fmt: skip
    mix = c["mixup"]
    if not mix["holds"]:
        add("(6)", mix["t"], [mix["robot"]],
            f"(6) broke: formation {mix['group']} mixed up, index {mix['worst']:.3g} m above "
            f"eps = {mix['bound']:g} m")  # fmt: skip
    track = c["tracking"]
    if not track["holds"] and stop is None:  # a stopped run cannot hold (8): the stop says why
        add("(8)", track["t"], [track["robot"]],
            f"(8) broke: robots not at their places at the end, the farthest {track['worst_m']:.3g} m from its "
            f"place (tolerance {track['tolerance_m']:.3g} m) over {span(*track['window'])}")  # fmt: skip
    for p in summary.get("pictures", ()):
        if not p["holds"] and not p.get("transit") and stop is None:
            add("picture", float(p["time"]), [], f"picture {p['key']} of {p['group']} due at {at_time(p['time'])}: "
                f"{picture_word(p)}")  # fmt: skip
            break  # the first picture missed stands for the others
    seen: set[str] = set()
    for f in sorted(summary["flags"], key=lambda f: f["t_start"]):
        check = f["check"]
        if check in SUBSUMED or check in seen or (check not in repaired and check in allowed):
            continue
        seen.add(check)
        static = f["t_start"] == f.get("t_end") == 0  # a check of the program, before any run
        detail = f["detail"] if len(f["detail"]) <= DETAIL_CHARS else f["detail"][: DETAIL_CHARS - 3] + "..."
        add(check, None if static else f["t_start"], list(f["robots"]), f"{check}: {detail}")
    first = out[:1] if stop is not None else []  # the stop first: the rest follows from it
    rest = sorted(out[len(first) :], key=lambda b: math.inf if b["t"] is None else b["t"])
    return first + rest


def shortfall(summary: dict[str, Any], broke: Sequence[dict[str, Any]]) -> float:
    """How far one failing run is from holding: 0 when nothing broke; a run stopped by a barrier counts
    2 and more the earlier it stopped; else each condition counts its relative shortfall (at most 1) and
    each other check 0.5."""
    if not broke:
        return 0.0
    c = summary["conditions"]
    stop = summary["stop"]
    if stop is not None:
        return 2.0 + 1.0 - min(1.0, float(stop["t"]) / max(float(summary["duration"]), 1e-9))
    total = 0.0
    for b in broke:
        if b["check"] == "(7)":
            bound = c["min_distance"]["bound"]
            total += min(1.0, (bound - c["min_distance"]["worst"]) / bound)
        elif b["check"] == "(6)":
            eps = c["mixup"]["bound"]
            total += min(1.0, (c["mixup"]["worst"] - eps) / max(eps, 1e-9))
        elif b["check"] == "(8)":
            tol = c["tracking"]["tolerance_m"]
            total += min(1.0, (c["tracking"]["worst_m"] - tol) / max(tol, 1e-9))
        else:
            total += 0.5
    return max(total, 1e-6)


def break_text(b: dict[str, Any]) -> str:
    """One failure as a sentence: what, when, which robots, where."""
    text = b["text"]
    if b["t"] is not None and b["check"] not in ("(8)", "picture"):
        text += f" at {at_time(b['t'])}"
    if b["robots"]:
        text += f" ({', '.join(b['robots'])}"
        text += f" near x = {b['where'][0]:.1f}, y = {b['where'][1]:.1f} m)" if b.get("where") else ")"
    return text


def failing_mode(verdict) -> dict[str, Any] | None:
    """The mode in which a verdict's runs failed (the first: the others are not run), None if none did."""
    return next((m for m in verdict.modes if m.get("ok") is False), None)


def verdict_text(verdict) -> str:
    """What broke in a verdict's failing run, one sentence per failure, or how the runs ended."""
    mode = failing_mode(verdict)
    if mode is None or not mode.get("broke"):
        return verdict.explain()
    shown = [break_text(b) for b in mode["broke"][:SHOWN_BREAKS]]
    more = len(mode["broke"]) - SHOWN_BREAKS
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


def closest(tried: Sequence[Any], n: int = SHOWN_CLOSEST) -> list[Any]:
    """The failing candidates that came closest to holding (smallest ``shortfall``, then cheapest)."""
    failing = [t for t in tried if t.verdict.status == "fails" and failing_mode(t.verdict) is not None]
    return sorted(failing, key=lambda t: (failing_mode(t.verdict).get("shortfall", math.inf), t.cost))[:n]


def groups_of(robots: Sequence[str]) -> list[str]:
    names: list[str] = []
    for r in robots:
        name = r.rsplit("/", 1)[0]
        if name not in names:
            names.append(name)
    return names


def advice(report) -> list[str]:
    """What to try next, from what broke in the program and in the closest candidates and from what the
    search could not reach; first, groups the program itself puts inside R_safe (or, where the failure
    follows, closer than R_sense) of each other (``report.contacts``, ``core.studies.repair.contacts``)."""
    modes = [failing_mode(report.original)] + [failing_mode(t.verdict) for t in closest(report.tried)]
    broke = [b for m in modes if m for b in m.get("broke", ())]
    checks = {b["check"] for b in broke}
    out: list[str] = contacts_advice(report.contacts, broke)
    meets = [b for b in broke if b["check"] in ("(7)", "barrier") and len(groups_of(b["robots"])) > 1]
    if meets:
        b = meets[0]
        names = " and ".join(groups_of(b["robots"])[:2])
        at = f" near x = {b['where'][0]:.1f}, y = {b['where'][1]:.1f} m" if b.get("where") else ""
        out.append(f"{names} meet at {at_time(b['t'])}{at}: give one of them a later time for that move (a "
                   "later 'Reached at' or waypoint time), or move their pictures or paths apart there")  # fmt: skip
    elif checks & {"(7)", "barrier", "A5"}:
        out.append("robots of one group come too close: spread its formation (a larger spacing) or use fewer robots")
    if "(6)" in checks:
        out.append("a formation mixes up while it moves: give its moves more time or raise eps (Parameters)")
    if checks & {"(8)", "picture"}:
        out.append("robots do not reach their places in time: later times for the pictures, a longer program, "
                   "or pictures with room for every robot")  # fmt: skip
    if "A3" in checks:
        out.append("groups meet while they move (A3): let one hold still while the other passes (a stagger), "
                   "or route them apart")  # fmt: skip
    if "A6" in checks:
        out.append("robots still interact at the end (A6): a longer program or later final pictures")
    if report.notes:
        out.append("move the end pictures apart: the note above says no lever here can")
    reached = sum(report.untried.values())
    late = sum(1 for t in report.tried if t.verdict.status == "timeout")
    if reached or late:
        why = [f"{reached} candidate(s) were not reached"] if reached else []
        why += [f"{late} run(s) did not finish"] if late else []
        out.append(f"a larger budget (Budget (s), or --budget): {' and '.join(why)} within {report.budget_s:g} s")
    if "staged" in report.not_applicable and "step" in report.not_applicable["staged"]:
        out.append("step waypoints for the moves that meet, so that staged approaches can be tried")
    return out
