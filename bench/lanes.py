"""Where two groups can cross: runs of two-group crossings built from scratch, and which of them hold (6), (7).

Each crossing is two groups of ``--robots`` robots whose paths cross at one point at an angle (head-on
is 180 degrees), both starting together so they meet there; each holds one shape through the crossing
(a picture, or a lane block: ``core.geometry.lanes``). Runs are ZOH at 10 Hz with Table 1 gains and
only as long as the crossing (until the groups' circles are 1 m apart again, from the prediction of
``core.geometry.crossings``). The studies vary one thing at a time about a base case:

- ``pictures``: letters, circles, discs, wedges, grids (0.6 m, 1.1 m) without lanes: the baseline.
- ``spacing``: the lane spacing w (lanes half a lane apart, the along-lane spacing s fixed).
- ``along``: the along-lane spacing s (w fixed).
- ``offset``: how far the two blocks are from interleaving by half a lane (0: lane on lane).
- ``turn``: the lanes turned away from the relative velocity, degrees.
- ``speed``: the groups' speed at the crossing (smooth paths of chosen duration).
- ``lanes``: the number of lanes of 40 robots.
- ``miss``: the groups' paths shifted apart across the relative velocity (meeting off centre).

Usage: ``python bench/lanes.py [--study NAME ...] [--jobs 1] [--csv out.csv]``. Prints a line per run
(holds or breaks, the worst mix-up, the closest pair, when it stopped) and per study the boundary: the
smallest value (or the range) for which every run of the study held.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import core  # noqa: E402
from bench.common import machine_line  # noqa: E402
from core.checks import forecast  # noqa: E402
from core.files import scenario_file  # noqa: E402
from core.geometry import crossings, shapes, storyboard  # noqa: E402
from core.geometry.lanes import lane_block  # noqa: E402
from core.model import graphs  # noqa: E402

R_SAFE = 0.36
ANGLES = (60.0, 90.0, 120.0, 180.0)


@dataclasses.dataclass(frozen=True)
class Case:
    """One crossing.

    Attributes:
        study: the study it belongs to.
        shape: ``lanes`` or a picture: ``letters``, ``circle``, ``disc``, ``wedge``, ``grid``.
        angle: degrees between the two directions of travel.
        lane_spacing: w, m (lanes); the picture's spacing otherwise.
        along: s, m (lanes).
        offset: the second block's shift across its lanes, in lanes (0.5: interleaved).
        turn: the lanes' direction turned from the relative velocity, degrees.
        lanes: lanes per block.
        leg: m from each start to the crossing point.
        speed: m/s at the crossing for a smooth path; 0: a step path (Table 1's response).
        miss: m: the second group's path shifted across the relative velocity.
        robots: robots per group.
        graph: ``picture``: lane blocks keep the graph of the letter they were made from (Delaunay on the
            letter, robots placed in the lanes by the storyboard's assignment), as a planned program does;
            a named graph on the shape itself otherwise.
    """

    study: str
    shape: str = "lanes"
    angle: float = 90.0
    lane_spacing: float = 1.0
    along: float = 0.6
    offset: float = 0.5
    turn: float = 0.0
    lanes: int = 5
    leg: float = 20.0
    speed: float = 0.0
    miss: float = 0.0
    robots: int = 40
    graph: str = "picture"


def unit(deg: float) -> np.ndarray:
    return np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])


def picture(kind: str, index: int, robots: int, spacing: float) -> np.ndarray:
    if kind == "letters":
        return np.asarray(shapes.text_points("MA"[index], spacing=spacing, count=robots))
    if kind == "grid":
        return np.asarray(shapes.template("grid", robots, spacing, rows=5))
    return np.asarray(shapes.template(kind, robots, spacing))


def document(case: Case) -> dict:
    """The crossing as a format-1 scenario document."""
    directions = (unit(0.0), unit(case.angle))
    relative = directions[0] - directions[1]
    e = relative / np.linalg.norm(relative)
    across = np.array([-e[1], e[0]])
    lane_dir = unit(math.degrees(math.atan2(e[1], e[0])) + case.turn)
    speed = case.speed
    travel = 2.0 * case.leg / speed * 1.875 if speed > 0 else 0.0  # quintic: peak speed 1.875 x mean
    groups = []
    for g, u in enumerate(directions):
        offset = across * (case.miss if g == 1 else 0.0)
        start, goal = -case.leg * u + offset, case.leg * u + offset
        graph: str | list = case.graph
        if case.shape == "lanes":
            formation = lane_block(case.robots, lanes=case.lanes, lane_spacing=case.lane_spacing,
                                   along_spacing=case.along, direction=lane_dir,
                                   shift=case.offset * case.lane_spacing if g == 1 else 0.0)  # fmt: skip
            if case.graph == "picture":
                letter = picture("letters", g, case.robots, 0.6)
                formation = formation[storyboard.assign(letter, formation)]
                graph = graphs.build_edges("delaunay", letter).tolist()
        else:
            formation = picture(case.shape, g, case.robots, case.lane_spacing)
            if case.graph == "picture":
                graph = "ring" if case.shape == "circle" else "delaunay"
        waypoints = (
            [{"t": 0.0, "at": goal.tolist()}]
            if speed <= 0
            else [{"t": 0.0, "at": start.tolist()}, {"t": travel, "at": goal.tolist()}]
        )
        groups.append({
            "name": "ab"[g], "formation": formation.tolist(), "graph": graph, "start": start.tolist(),
            "path": {"interpolation": "step" if speed <= 0 else "smooth", "waypoints": waypoints},
        })  # fmt: skip
    return {"format": "massgame.scenario/1", "name": f"crossing {case}", "duration": 400.0, "groups": groups}


def window(scenario: core.Scenario) -> float:
    """The run's length: until the groups' circles are 1 m apart again after their closest approach, s."""
    prediction = crossings.predict(scenario)
    swarm = prediction.swarm
    radius = [float(np.linalg.norm(g.formation - g.formation.mean(axis=0), axis=1).max()) for g in scenario.groups]
    centre = [prediction.reference[g] + scenario.groups[g].formation.mean(axis=0) for g in range(2)]
    gap = np.linalg.norm(centre[0] - centre[1], axis=1) - radius[0] - radius[1]
    k = int(np.argmin(gap))
    after = np.flatnonzero(gap[k:] > 1.0)
    del swarm
    end = prediction.t[k + after[0]] if after.size else prediction.t[-1]
    return float(min(end + 5.0, scenario.duration))


def run_case(case: Case) -> dict:
    scenario = scenario_file.scenario_from_data(document(case))
    duration = window(scenario)
    started = time.perf_counter()
    run = core.simulate(scenario, duration=duration, record=False)
    summary = core.summarize(run)
    c = summary["conditions"]
    prediction = crossings.predict(scenario, until=duration)
    closest = crossings.closest_approach(prediction, 0, 1)
    return {
        **dataclasses.asdict(case),
        "holds6": bool(c["mixup"]["holds"]),
        "holds7": bool(c["min_distance"]["holds"]),
        "mixup": float(c["mixup"]["worst"]),
        "min_distance": float(c["min_distance"]["worst"] or 0.0),
        "stop": summary["stop"]["condition"] if summary["stop"] else "",
        "t_stop": summary["stop"]["t"] if summary["stop"] else None,
        "predicted_min": closest,
        "duration": duration,
        "seconds": time.perf_counter() - started,
    }


LETTERS = "AMSWEHOXKN"
SHAPES = ("letters", "circle", "disc", "wedge", "grid", "lanes")


def random_document(seed: int) -> tuple[dict, dict]:
    """A generated two-group crossing for the forecast study: (document, what was drawn).

    Shapes (a letter, circle, disc, wedge, grid, or a lane block with a random lane spacing, registration and
    turn), robots per group, spacing, angle, leg, a step or a smooth path (speed), how far the paths miss
    each other across the relative velocity, and a delay of the second group.
    """
    rng = np.random.default_rng(seed)
    angle = float(rng.uniform(30.0, 180.0))
    leg = float(rng.choice([rng.uniform(3.0, 10.0), rng.uniform(10.0, 30.0)]))
    step = bool(rng.random() < 0.5)
    speed = float(rng.choice([rng.uniform(0.05, 0.3), rng.uniform(0.3, 1.2)]))
    miss = float(rng.choice([0.0, rng.uniform(0.0, 3.0), rng.uniform(0.0, 10.0)]))
    delay = float(rng.choice([0.0, rng.uniform(0.0, 20.0)]))
    drawn: dict = {"seed": seed, "angle": angle, "leg": leg, "step": step, "speed": 0.0 if step else speed,
                   "miss": miss, "delay": delay}  # fmt: skip
    directions = (unit(0.0), unit(angle))
    e = directions[0] - directions[1]
    e = e / np.linalg.norm(e)
    across = np.array([-e[1], e[0]])
    lane_w, lane_off, lane_turn = float(rng.uniform(0.6, 1.4)), float(rng.uniform(0.0, 0.5)), float(rng.uniform(0, 6))
    groups = []
    graph_kind = str(rng.choice(["delaunay", "path", "ring", "complete"]))
    drawn["graph"] = graph_kind
    for g, u in enumerate(directions):
        kind = str(rng.choice(SHAPES))
        robots = int(rng.choice([int(rng.integers(3, 13)), int(rng.integers(13, 41)), 40]))
        spacing = float(rng.uniform(0.45, 1.3))
        if kind == "letters":
            formation = np.asarray(shapes.text_points(str(rng.choice(list(LETTERS))), spacing=spacing, count=robots))
            graph: str | list = "delaunay"
        elif kind == "lanes":
            lane_dir = unit(math.degrees(math.atan2(e[1], e[0])) + lane_turn)
            formation = lane_block(robots, lanes=max(1, round(math.sqrt(robots / 2))), lane_spacing=lane_w,
                                   along_spacing=spacing, direction=lane_dir, shift=lane_off * lane_w * g)  # fmt: skip
            graph = "delaunay"
        elif kind == "grid":
            formation = np.asarray(shapes.template("grid", robots, spacing, heading=float(rng.uniform(0, 90))))
            graph = "delaunay"
        else:
            formation = np.asarray(shapes.template(kind, robots, spacing))
            graph = "ring" if kind == "circle" else "delaunay"
        graph = graph_kind if (graph_kind != "complete" or robots <= 12) else "delaunay"
        if graph == "delaunay" and kind == "circle":
            graph = "ring"  # Delaunay on a circle is a fan of degree m - 1: it breaks (6) alone (issue 22)
        shift = across * (miss if g == 1 else 0.0)
        start, goal = -leg * u + shift, leg * u + shift
        late = delay if g == 1 else 0.0
        if step:
            waypoints = [{"t": 0.0, "at": start.tolist()}, {"t": late, "at": goal.tolist()}] if late else [
                {"t": 0.0, "at": goal.tolist()}]  # fmt: skip
        else:
            travel = 2.0 * leg / speed * 1.875
            hold = [{"t": late, "at": start.tolist()}] if late else []
            waypoints = [{"t": 0.0, "at": start.tolist()}, *hold, {"t": late + travel, "at": goal.tolist()}]
        groups.append({
            "name": "ab"[g], "formation": formation.tolist(), "graph": graph, "start": start.tolist(),
            "path": {"interpolation": "step" if step else "smooth", "waypoints": waypoints},
        })  # fmt: skip
        drawn[f"shape_{'ab'[g]}"] = kind
        drawn[f"robots_{'ab'[g]}"] = robots
        drawn[f"spacing_{'ab'[g]}"] = spacing
    return {"format": "massgame.scenario/1", "name": f"forecast {seed}", "duration": 400.0, "groups": groups}, drawn


def starts_apart(doc: dict, gap: float = 0.5) -> bool:
    """Whether the two groups' start positions are more than ``gap`` m apart (else A1 refuses the run)."""
    a, b = (np.asarray(g["start"]) + np.asarray(g["formation"]) for g in doc["groups"])
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2))) > gap


def run_forecast_case(seed: int) -> dict:
    """One generated crossing: the forecast's features before the run, then the run's verdict. A drawing whose
    groups start on top of each other, or whose letter cannot hold its points, is drawn again (seed + 100000,
    and so on)."""
    while True:
        try:  # a letter of many points at a wide spacing may not fit its outline: drawn again
            doc, drawn = random_document(seed)
        except ValueError:
            doc = None
        if doc is not None and starts_apart(doc):
            break
        seed += 100_000
    scenario = scenario_file.scenario_from_data(doc)
    duration = window(scenario)
    scenario = dataclasses.replace(scenario, duration=duration)
    started = time.perf_counter()
    flags = forecast.crossing_flags(scenario)
    meetings = crossings.meetings(scenario)
    c = meetings[0].contact if meetings else None
    prediction = crossings.predict(scenario)
    rel_speed = 0.0
    if c is not None and np.isfinite(c.t_inside):
        k = int(np.searchsorted(prediction.t, c.t_inside - 1e-9))
        rel_speed = float(np.hypot(*(prediction.velocity[0, k] - prediction.velocity[1, k])))
    degree = [np.bincount(g.edges.ravel(), minlength=g.size).max() for g in scenario.groups]
    forecast_s = time.perf_counter() - started
    run = core.simulate(scenario, record=False)
    summary = core.summarize(run)
    cond = summary["conditions"]
    inside = c.inside if c is not None else np.zeros((0, 2), np.int64)
    return {
        **drawn,
        "warned": bool(flags),
        "predicted_min": c.closest if c is not None else float("inf"),
        "conflicts": int(len(inside)),
        "conflict_robots": int(len(np.unique(inside))) if len(inside) else 0,
        "cone_pairs": int(len(c.interacting)) if c is not None else 0,
        "rel_speed": rel_speed,
        "max_degree": int(max(degree)),
        "holds6": bool(cond["mixup"]["holds"]),
        "holds7": bool(cond["min_distance"]["holds"]),
        "mixup": float(cond["mixup"]["worst"]),
        "stop": summary["stop"]["condition"] if summary["stop"] else "",
        "duration": duration,
        "forecast_seconds": forecast_s,
        "run_seconds": time.perf_counter() - started - forecast_s,
    }


def confusion(rows: list[dict]) -> str:
    """The forecast's confusion table against the runs ((6) or (7) broken, or a barrier stop, counts as breaking)."""
    broke = [not (r["holds6"] and r["holds7"]) or bool(r["stop"]) for r in rows]
    warned = [r["warned"] for r in rows]
    tp = sum(b and w for b, w in zip(broke, warned, strict=True))
    fn = sum(b and not w for b, w in zip(broke, warned, strict=True))
    fp = sum(w and not b for b, w in zip(broke, warned, strict=True))
    tn = sum(not w and not b for b, w in zip(broke, warned, strict=True))
    lines = [
        "                 run breaks   run holds",
        f"  warned         {tp:10d}  {fp:10d}",
        f"  not warned     {fn:10d}  {tn:10d}",
        f"  breaking crossings warned: {tp}/{tp + fn} = {100 * tp / max(tp + fn, 1):.1f} %",
        f"  false alarms: {fp} of {fp + tn} holding crossings = {100 * fp / max(fp + tn, 1):.1f} %; "
        f"{fp} of {tp + fp} warnings = {100 * fp / max(tp + fp, 1):.1f} %",
    ]
    return "\n".join(lines)


def studies() -> dict[str, list[Case]]:
    found: dict[str, list[Case]] = {}
    found["pictures"] = [
        Case("pictures", shape=shape, lane_spacing=spacing, angle=angle)
        for shape, spacing in (("letters", 0.6), ("circle", 0.6), ("disc", 0.6), ("wedge", 0.6), ("grid", 0.6),
                               ("grid", 1.1))
        for angle in ANGLES
    ]  # fmt: skip
    found["spacing"] = [
        Case("spacing", lane_spacing=w, angle=angle)
        for w in (0.6, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95, 1.0, 1.1, 1.2)
        for angle in ANGLES
    ]
    found["along"] = [Case("along", along=s, angle=angle) for s in (0.4, 0.45, 0.5, 0.6, 0.8, 1.0) for angle in ANGLES]
    found["offset"] = [
        Case("offset", offset=f, angle=angle, lane_spacing=w)
        for w in (0.8, 1.0, 1.2)
        for f in (0.0, 0.1, 0.2, 0.3, 0.4)
        for angle in ANGLES
    ]
    found["turn"] = [
        Case("turn", turn=d, angle=angle, lane_spacing=w)
        for w in (0.8, 1.0, 1.2)
        for d in (1.0, 2.0, 4.0, 8.0)
        for angle in ANGLES
    ]
    found["speed"] = [Case("speed", speed=v, angle=angle) for v in (0.2, 0.4, 0.8, 1.2, 1.6) for angle in ANGLES]
    found["lanes"] = [Case("lanes", lanes=k, angle=angle) for k in (2, 3, 4, 8, 10) for angle in ANGLES]
    found["miss"] = [Case("miss", miss=p, angle=angle) for p in (0.25, 0.5, 1.0, 2.0, 4.0) for angle in ANGLES]
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--study", action="append", choices=sorted(studies()), help="default: all")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (the machine is shared)")
    parser.add_argument("--csv", type=Path, help="write every run's row here")
    parser.add_argument("--lane-spacing", type=float, help="the base case's w, m (default 1.0)")
    parser.add_argument("--forecast", type=int, metavar="N", help="the forecast study: N generated crossings")
    parser.add_argument("--seed", type=int, default=0, help="the forecast study's first seed")
    args = parser.parse_args(argv)
    if args.forecast:
        return forecast_study(args)
    chosen = args.study or list(studies())
    cases = [c for name in chosen for c in studies()[name]]
    if args.lane_spacing is not None:
        cases = [c if c.study in ("spacing", "pictures") else dataclasses.replace(c, lane_spacing=args.lane_spacing)
                 for c in cases]  # fmt: skip
    print(machine_line())
    print(
        f"{len(cases)} crossings, 2 x 40 robots, ZOH Ts 0.1 s, Table 1 gains; lanes keep their letter's Delaunay graph"
    )
    started = time.perf_counter()
    if args.jobs > 1:
        with multiprocessing.Pool(args.jobs) as pool:
            rows = pool.map(run_case, cases, chunksize=1)
    else:
        rows = [run_case(c) for c in cases]
    for row in rows:
        verdict = "holds" if row["holds6"] and row["holds7"] else "BREAKS"
        stop = f" stop {row['stop']} at {row['t_stop']:g} s" if row["stop"] else ""
        print(f"{row['study']:>8} {row['shape']:>7} angle {row['angle']:5.0f} w {row['lane_spacing']:4.2f} "
              f"s {row['along']:4.2f} off {row['offset']:3.1f} turn {row['turn']:4.1f} lanes {row['lanes']:2d} "
              f"v {row['speed']:3.1f} miss {row['miss']:4.2f}: {verdict:6} (6) {row['mixup']:.4f} "
              f"(7) {row['min_distance']:.3f} predicted {row['predicted_min']:.3f}{stop}")  # fmt: skip
    print(f"{len(rows)} runs in {time.perf_counter() - started:.0f} s")
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return 0


def forecast_study(args: argparse.Namespace) -> int:
    print(machine_line())
    print(f"forecast study: {args.forecast} generated crossings from seed {args.seed}, ZOH Ts 0.1 s, Table 1 gains")
    seeds = list(range(args.seed, args.seed + args.forecast))
    started = time.perf_counter()
    rows = []
    with multiprocessing.Pool(max(1, args.jobs)) as pool:
        for r in pool.imap(run_forecast_case, seeds):
            rows.append(r)
            broke = not (r["holds6"] and r["holds7"]) or bool(r["stop"])
            path = "step" if r["step"] else f"v {r['speed']:.1f}"
            print(f"{r['seed']:5d} {r['shape_a']:>7}/{r['robots_a']:<2} {r['shape_b']:>7}/{r['robots_b']:<2} "
                  f"angle {r['angle']:5.1f} miss {r['miss']:4.1f} delay {r['delay']:4.1f} "
                  f"{path:>6}: predicted {r['predicted_min']:7.3f} m, "
                  f"{r['conflicts']:4d} pairs inside R_safe; {'warned' if r['warned'] else '-':6} "
                  f"run {'BREAKS' if broke else 'holds'} (6) {r['mixup']:.3f} {r['stop']}")  # fmt: skip
    print(f"{len(rows)} runs in {time.perf_counter() - started:.0f} s; forecast "
          f"{sum(r['forecast_seconds'] for r in rows) / len(rows):.2f} s a crossing, run "
          f"{sum(r['run_seconds'] for r in rows) / len(rows):.2f} s")  # fmt: skip
    print(confusion(rows))
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
