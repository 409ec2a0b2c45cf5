"""The crossing controller against the ORCA baseline on the same choreography, column by column."""

from __future__ import annotations

import csv
import dataclasses
import io
from typing import Any

from core.checks.summary import summarize
from core.model.scenario import Scenario
from core.results.run import Run
from core.sim.stepper import simulate

COMPARISON_FORMAT = "massgame.comparison/1"
METRICS = (
    ("max_mixup", "max mix-up index (m)"),
    ("min_distance", "min distance (m)"),
    ("tracking_worst_m", "(8) farthest robot, final window (m)"),
    ("crossing_finished_t", "crossing finished at (s)"),
    ("tracking_settled_t", "(8) every robot settled from (s)"),
    ("collision_intervals", "collision intervals (7)"),
)


def metrics(run: Run, summary: dict[str, Any]) -> dict[str, Any]:
    """The comparison's columns for one run, read from its summary (``summarize(run)``): the checks
    are not run again. (8)'s columns: the farthest any robot is from its desired position over the
    final window, and when every robot came within the tolerance for good (None: not by the end)."""
    c = summary["conditions"]
    return {
        "max_mixup": float(run.mixup.max()),
        "min_distance": float(run.min_distance.min()),
        "tracking_worst_m": c["tracking"]["worst_m"],
        "crossing_finished_t": summary["last_interaction_t"],
        "tracking_settled_t": c["tracking"]["settled_at"],
        "collision_intervals": sum(1 for f in summary["flags"] if f["check"] == "(7)"),
        "completed": run.completed,
    }


def compare(scenario: Scenario, **kwargs: Any) -> tuple[Run, Run, dict[str, Any]]:
    """Run both controllers; returns (crossing run, ORCA run, comparison)."""
    crossing = simulate(dataclasses.replace(scenario, controller="crossing"), **kwargs)
    orca = simulate(dataclasses.replace(scenario, controller="orca"), **kwargs)
    summaries = {"crossing": summarize(crossing), "orca": summarize(orca)}
    a, b = metrics(crossing, summaries["crossing"]), metrics(orca, summaries["orca"])
    ratio = b["max_mixup"] / a["max_mixup"] if a["max_mixup"] > 0 else None
    table = {
        "format": COMPARISON_FORMAT,
        "scenario": scenario.name,
        "crossing": a,
        "orca": b,
        "mixup_ratio_orca_to_crossing": ratio,
        "summaries": summaries,
    }
    return crossing, orca, table


def comparison_csv(table: dict[str, Any]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["metric", "crossing", "orca"])
    for key, _ in METRICS:
        writer.writerow([key, table["crossing"][key], table["orca"][key]])
    return out.getvalue()


def format_comparison(table: dict[str, Any]) -> str:
    def cell(value: Any) -> str:
        if value is None:
            return "-"
        return f"{value:.4g}" if isinstance(value, float) else str(value)

    lines = [f"{table['scenario']}: crossing controller vs ORCA", f"  {'':<32}{'crossing':>12}{'ORCA':>12}"]
    for key, label in METRICS:
        lines.append(f"  {label:<32}{cell(table['crossing'][key]):>12}{cell(table['orca'][key]):>12}")
    ratio = table["mixup_ratio_orca_to_crossing"]
    if ratio is not None:
        lines.append(f"  ORCA's max mix-up is {ratio:.2f} x the crossing controller's")
    return "\n".join(lines)
