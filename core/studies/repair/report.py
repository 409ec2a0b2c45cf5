"""What a repair found: every verified candidate (``Tried``), the report, and the report as text and JSON."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from core.model.scenario import Scenario
from core.results.words import at_time
from core.studies.repair.changes import LEVERS, Candidate, is_rate, lever_of
from core.studies.repair.explain import advice, closest, verdict_text
from core.studies.repair.verify import Verdict
from core.studies.robustness import perturbation_text


@dataclasses.dataclass(frozen=True)
class Tried:
    """One verified candidate: the changes, their cost and what the runs showed."""

    candidate: Candidate
    cost: float
    verdict: Verdict
    robustness: dict[str, Any] | None = None
    """The fix's perturbed runs (``rank_by_robustness``): runs started, could not start, the share of
    started runs in which all of (6)-(8) held and its 95 % Wilson interval, per condition too."""

    def as_dict(self) -> dict[str, Any]:
        out = {
            "changes": [c.as_dict() for c in self.candidate.changes],
            "text": self.candidate.describe(),
            "levers": list(self.candidate.levers),
            "cost": self.cost,
            "status": self.verdict.status,
            "margins": self.verdict.margins(),
            "modes": [{k: v for k, v in m.items() if k != "flags"} for m in self.verdict.modes],
            "wall_s": self.verdict.wall_s,
        }
        if self.robustness is not None:
            out["robustness"] = self.robustness
        return out


@dataclasses.dataclass
class Report:
    """What a repair found.

    Attributes:
        original: the verdict on the program as it is.
        fixes: the verified fixes, cheapest first.
        tried: every candidate verified, in the search's order (cost order, singles then pairs: the same for
            every batch size, ``core.studies.repair.batching``).
        untried: candidates generated but not verified (the budget ran out), by lever.
        best: the cheapest fix as a scenario, or None.
        elapsed_s: wall time of the whole search, s.
        budget_s: the time budget, s.
        modes: the modes every candidate was verified in.
        notes: what the program itself rules out (desired end positions of two groups closer than 2r).
        cancelled: the search was cancelled before it ended.
        not_proposed: on a storyboard, the staggers and staging holds not proposed and why (a wait that cannot be
            caught up before the group's next picture moves a key).
        levers: the levers the search used.
        not_applicable: per lever of ``levers`` that gave no candidate for this program, why.
        skipped: candidates not simulated because they cost more than the fixes kept (``keep``).
        batch: per stage run (the singles, then the pairs), the most candidates to verify in one simulation.
        largest_batch: the most candidates that did share one simulation (candidates share one only when their
            programs share a ``core.sim.batch.share_key``).
        contacts: groups the program itself puts inside R_safe / R_sense of each other (said first in "what to try").
    """

    original: Verdict
    fixes: list[Tried]
    tried: list[Tried]
    untried: dict[str, int]
    best: Scenario | None
    elapsed_s: float
    budget_s: float
    modes: list[str]
    notes: list[str] = dataclasses.field(default_factory=list)
    cancelled: bool = False
    not_proposed: list[str] = dataclasses.field(default_factory=list)
    rank: str = "cost"
    robustness: dict[str, Any] | None = None
    """The robustness study every ranked fix got: perturbation, runs, seed (``rank_by_robustness``)."""
    levers: tuple[str, ...] = LEVERS
    not_applicable: dict[str, str] = dataclasses.field(default_factory=dict)
    skipped: int = 0
    batch: tuple[int, ...] = ()
    largest_batch: int = 0
    contacts: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    """Pairs of groups the program puts inside R_safe or closer than R_sense of each other at t = 0 or at a
    picture's time (``core.studies.repair.contacts.contacts``)."""

    @property
    def needed(self) -> bool:
        return not self.original.fixed

    def summary_of_tried(self) -> str:
        """What was tried, lever by lever (for "nothing found"); every lever of the search is named, one
        that gave no candidate with the reason."""
        lines = []
        for lever in LEVERS + ("combinations",):
            mine = [t for t in self.tried if lever_of(t.candidate) == lever]
            if not mine and not self.untried.get(lever):
                if lever in self.not_applicable:
                    lines.append(f"  {lever}: not tried: {self.not_applicable[lever]}")
                elif lever in self.levers:
                    lines.append(f"  {lever}: none simulated")
                continue
            counts = {s: sum(1 for t in mine if t.verdict.status == s) for s in ("fix", "fails", "timeout", "refused")}
            what = ", ".join(f"{n} {s}" for s, n in counts.items() if n)
            amounts = _amounts(lever, mine)
            untried = self.untried.get(lever, 0)
            lines.append(
                f"  {lever}: {len(mine)} simulated ({what or 'none'})" + (f" [{amounts}]" if amounts else "")
                + (f"; {untried} not reached within the budget" if untried else "")
            )  # fmt: skip
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        return {
            "format": "massgame.repair/1",
            "needed": self.needed,
            "original": {
                "status": self.original.status,
                "modes": [{k: v for k, v in m.items() if k != "flags"} for m in self.original.modes],
            },  # fmt: skip
            "modes": self.modes,
            "fixes": [t.as_dict() for t in self.fixes],
            "tried": len(self.tried),
            "untried": self.untried,
            "batch": list(self.batch),
            "largest_batch": self.largest_batch,
            "elapsed_s": round(self.elapsed_s, 3),
            "budget_s": self.budget_s,
            "notes": self.notes,
            "not_proposed": self.not_proposed,
            "rate": rate_line(self),
            "rank": self.rank,
            "robustness": self.robustness,
            "levers": list(self.levers),
            "not_applicable": self.not_applicable,
            "skipped": self.skipped,
            "contacts": self.contacts,
            "closest": [{"text": t.candidate.describe(), "cost": t.cost, "broke": verdict_text(t.verdict)}
                        for t in closest(self.tried)] if self.needed and not self.fixes else [],
            "advice": advice(self) if self.needed and not self.fixes and self.original.status == "fails" else [],
        }  # fmt: skip


def _amounts(lever: str, tried: list[Tried]) -> str:
    if lever == "stagger":
        values = sorted({c.amount for t in tried for c in t.candidate.changes})
        groups = sorted({c.group for t in tried for c in t.candidate.changes if c.group})
        return f"groups {', '.join(groups)}; delays {', '.join(f'{v:g}' for v in values)} s" if tried else ""
    if lever == "staged":
        holds = sorted({c.amount for t in tried for c in t.candidate.changes})
        return f"holds {', '.join(f'{v:g}' for v in holds)} s" if tried else ""
    if lever == "rate":
        return ", ".join(f"Ts {t.candidate.changes[0].amount:g} s: {t.verdict.status}" for t in tried)
    if lever == "params":
        return ", ".join(f"{c.name}={c.amount:.4g}" for t in tried for c in t.candidate.changes)
    return ""


def metres(x: float) -> str:
    """A margin in metres to 4 digits; a rounding error's size (under a nanometre: 3.4e-14 m of a mix-up
    that never happened) as 0."""
    return "0" if abs(x) < 1e-9 else f"{x:.4g}"


def rate_line(report: Report) -> str | None:
    """What the control-rate lever found: every Ts on the grid tried, and the largest that holds."""
    rates = sorted(
        ((t.candidate.changes[0].amount, t.verdict.status) for t in report.tried if is_rate(t.candidate)), reverse=True
    )
    if not rates:
        return None
    holds = [ts for ts, status in rates if status == "fix"]
    found = f"the largest that holds: Ts = {holds[0]:g} s ({1 / holds[0]:g} Hz)" if holds else "none holds"
    return "control rate alone: " + ", ".join(f"Ts {ts:g} s {status}" for ts, status in rates) + f"; {found}"


def best_scenario(scenario: Scenario, fixes: Sequence[Tried]) -> Scenario | None:
    """The first fix applied to the scenario, its description saying what was changed; None without fixes."""
    if not fixes:
        return None
    best = fixes[0].candidate.apply(scenario)
    note = f"Repaired by massgame repair: {fixes[0].candidate.describe()}."
    return dataclasses.replace(best, description=(best.description + " " + note).strip())


def robustness_line(facts: dict[str, Any]) -> str:
    """One fix's perturbed runs as a line of the report."""
    if not facts["started"]:
        return f"robustness: none of {facts['runs']} perturbed runs could start (A1 at t = 0)"
    low, high = facts["wilson_95"]
    cns = f", {facts['could_not_start']} could not start" if facts["could_not_start"] else ""
    return (
        f"robustness: all of (6)-(8) held in {facts['held']} of {facts['started']} perturbed runs, "
        f"{100 * facts['share']:.0f} % (95 % Wilson {100 * low:.0f}-{100 * high:.0f} %){cns}"
    )


def format_report(report: Report) -> str:
    """The report as text for the terminal."""
    lines = [f"original: {report.original.explain()}"]
    if not report.needed:
        lines.append("nothing to repair: (6), (7) and (8) hold and no check is flagged")
        return "\n".join(lines)
    if report.original.status == "timeout":
        lines.append(f"cannot repair: the program as it is did not finish within the budget of {report.budget_s:g} s")
    elif report.original.status != "fails":
        lines.append(f"cannot repair: the program as it is cannot start: {report.original.explain()}")
        return "\n".join(lines)
    rates = rate_line(report)
    if rates is not None:
        lines.append(rates)
    lines += [f"  {n}" for n in report.not_proposed]
    if report.fixes:
        order = "cheapest first"
        if report.robustness is not None:
            r = report.robustness
            order = (("most robust first, then cheapest" if report.rank == "robustness" else "cheapest first")
                     + f"; the first {r['studied']} each in {r['runs']} perturbed run(s), "
                     f"{perturbation_text(r['perturbation'])}, seed {r['seed']}")  # fmt: skip
        skipped = f"; {report.skipped} more not simulated, costlier than these" if report.skipped else ""
        lines.append(f"{len(report.fixes)} verified fix(es), {order} ({len(report.tried)} candidates simulated "
                     f"in {report.elapsed_s:.1f} s{skipped}):")  # fmt: skip
        for i, t in enumerate(report.fixes, 1):
            m = t.verdict.margins()
            settled = m["converged_t"]
            held = "not within it at the end" if settled is None else f"within it from {at_time(settled)}"
            lines.append(f"  {i}. [cost {t.cost:.3g}] {t.candidate.describe()}")
            lines.append(
                f"     max mix-up {metres(m['max_mixup'])} m (eps {m['epsilon']:g}), min distance "
                f"{metres(m['min_distance'])} m (2r {m['collision_distance']:g}), (8) tolerance: {held}"
            )
            if t.robustness is not None:
                lines.append("     " + robustness_line(t.robustness))
        lines.append("Tried, lever by lever:")  # every lever the search names, as when nothing is found
        lines.append(report.summary_of_tried())
        if report.cancelled:  # the fixes above were verified before the search was stopped
            lines.append(f"cancelled after {len(report.tried)} candidates simulated; cheaper fixes may be untried")
    elif report.cancelled:
        lines.append(f"cancelled after {len(report.tried)} candidates simulated, no fix among them. Tried:")
        lines.append(report.summary_of_tried())
        lines += why_lines(report)
    else:
        lines.append(
            f"nothing found within the budget of {report.budget_s:g} s: no change tried makes (6), (7), (8) hold "
            f"with no flag ({len(report.tried)} candidates simulated in {report.elapsed_s:.1f} s). Tried:"
        )
        lines.append(report.summary_of_tried())
        lines += [f"  note: {n}" for n in report.notes]
        lines += why_lines(report)
    return "\n".join(lines)


def why_lines(report: Report) -> list[str]:
    """Why nothing worked, in plain words: what broke in the program, what still broke in the candidates
    that came closest, and what to try."""
    lines = []
    if report.original.status == "fails":
        lines.append(f"why: the program as it is: {verdict_text(report.original)}")
    near = closest(report.tried)
    if near:
        lines.append("the closest candidates, and what still broke in them:")
        lines += [f"  {i}. {t.candidate.describe()}: {verdict_text(t.verdict)}" for i, t in enumerate(near, 1)]
    tips = advice(report) if report.original.status == "fails" else []
    if tips:
        lines.append("what to try:")
        lines += [f"  - {tip}" for tip in tips]
    return lines
