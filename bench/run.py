"""Whole runs end to end (issue 13's run-level targets), beside a bare RVO2 loop, in one call.

    python bench/run.py                        # short: 10,000 robots 10 s and 20 s, 1,000 robots 60 s
    python bench/run.py --big 60 --big 600 --four 600 --compare-upto 60   # the targets' full lengths

Each figure is one fresh process (``massgame simulate --no-csv``, or the baseline loop), its wall
time and its peak RSS (``wait4``). Cases:

- ``big``: the 10,000-robot crossing, two interpenetrating 0.8 m grids, R_sense 1.5 m, 10 Hz
  (``bench.common.crossing_swarms(10000, spacing=0.8)``; ``--write-big PATH`` saves it as JSON).
- ``four``: ``bench/crossing-1000x4.json``, 1,000 robots in four groups of 250 on a 40 m circle,
  crossing the centre one every 60 s, R_sense 1.5 m (no barrier stop over 300 s).
- ``rvo2``: the bare RVO2 loop on the big scenario: pyrvo stepping from the same preferred velocity
  as the ORCA baseline, positions and velocities written to the same record writer
  (``core.results.record.RecordWriter``), no checks, no metrics.
- ``csv``: timeline.csv written from the big run's record (pyarrow's CSV writer), against the
  simulation's own wall time.

``--compare-upto S`` runs the RVO2 loop and the CSV only for big runs of at most S seconds (a 600 s
CSV of 10,000 robots is some 20 GB; the RVO2 loop of 600 s takes as long again as our run).

Prints one line per figure: ``case=... robots=... duration_s=... wall_s=... real_time=... cpu_s=...
cpu_real_time=... rss_mb=...`` and the ratios the targets name. On a shared machine the CPU seconds
(every thread of the child, from ``wait4``) are the figure the other work does not inflate.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.common import crossing_swarms, machine_line  # noqa: E402

FOUR = ROOT / "bench" / "crossing-1000x4.json"


def big_scenario_document() -> dict:
    scenario, *_ = crossing_swarms(10_000, spacing=0.8, sense_radius=1.5)
    from core.files import scenario_file

    return json.loads(scenario_file.dumps(scenario))


CPU: dict[str, float] = {}
"""CPU seconds (user + system, every thread) of the last child of each kind, from ``wait4``."""


def measured(cmd: list[str]) -> tuple[float, float]:
    """(wall s, peak RSS MB) of one child process (its CPU seconds in ``CPU["last"]``)."""
    start = time.perf_counter()
    child = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(child.pid, 0)
    wall = time.perf_counter() - start
    child.returncode = os.waitstatus_to_exitcode(status)
    err = child.stderr.read().decode() if child.stderr else ""
    if child.returncode not in (0, 3):  # 3: a barrier stop (the run up to it is written)
        raise SystemExit(f"{' '.join(cmd)} failed ({child.returncode}):\n{err[-2000:]}")
    CPU["last"] = usage.ru_utime + usage.ru_stime
    return wall, usage.ru_maxrss / 1024


def simulate(path: Path, duration: float, out: Path) -> tuple[float, float]:
    return measured([sys.executable, "-m", "app.cli", "simulate", str(path), "--no-csv",
                     "--duration", f"{duration:g}", "--out", str(out)])  # fmt: skip


def baseline_child(path: str, duration: float, out: str) -> None:
    """The bare RVO2 loop (run in its own process by ``baseline``)."""
    import numpy as np
    import pyrvo

    from core.control.orca import preferred_velocity
    from core.files import scenario_file
    from core.geometry.desired import DesiredTrajectory
    from core.model.scenario import Swarm, initial_state
    from core.results.record import RecordWriter

    scenario = scenario_file.load_scenario(path)
    swarm = Swarm.from_scenario(scenario)
    desired = DesiredTrajectory(scenario, swarm)
    ts, o, n = scenario.params.control_period, scenario.orca, swarm.n_robots
    sim = pyrvo.RVOSimulator()
    sim.set_time_step(ts)
    sim.set_agent_defaults(o.neighbor_dist, o.max_neighbors, o.time_horizon, o.time_horizon,
                           scenario.params.robot_radius, o.max_speed)  # fmt: skip
    z, v = initial_state(scenario)
    for p, vel in zip(z, v, strict=True):
        agent = sim.add_agent((float(p[0]), float(p[1])))
        sim.set_agent_velocity(agent, (float(vel[0]), float(vel[1])))
    writer = RecordWriter(out, swarm, ts)
    for k in range(int(round(duration / ts))):
        t = k * ts
        z_d, v_d, u_d = desired(t)
        pref = preferred_velocity(z, z_d, v_d, kp=o.kp, max_speed=o.max_speed)
        for i, p in enumerate(pref):
            sim.set_agent_pref_velocity(i, (float(p[0]), float(p[1])))
        sim.do_step()
        z_next = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)]).reshape(n, 2)
        v_next = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)]).reshape(n, 2)
        writer.add_step(t, z, v, (v_next - v) / ts, z_d, v_d, u_d)
        z, v = z_next, v_next
    writer.flush()
    writer.wait()


def baseline(path: Path, duration: float, out: Path) -> tuple[float, float]:
    return measured([sys.executable, str(Path(__file__).resolve()), "--baseline-child", str(path),
                     f"{duration:g}", str(out)])  # fmt: skip


def csv_cost(path: Path, record: Path) -> float:
    """Wall s of writing timeline.csv from a record (in this process)."""
    from core.files import run_writer, scenario_file
    from core.model.scenario import Swarm

    swarm = Swarm.from_scenario(scenario_file.load_scenario(path))
    start = time.perf_counter()
    run_writer.write_record_csv(record, swarm.n_robots, swarm.group_names, record / "timeline.csv")
    return time.perf_counter() - start


def line(case: str, robots: int, duration: float, wall: float, rss: float) -> str:
    cpu = CPU.get("last", float("nan"))
    return (f"case={case} robots={robots} duration_s={duration:g} wall_s={wall:.1f} "
            f"real_time={wall / duration:.3f} cpu_s={cpu:.1f} cpu_real_time={cpu / duration:.3f} "
            f"rss_mb={rss:.0f}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--big", type=float, action="append", help="durations (s) of the 10,000-robot run")
    parser.add_argument("--four", type=float, action="append", help="durations (s) of the 1,000-robot run")
    parser.add_argument("--compare-upto", type=float, default=float("inf"), metavar="S",
                        help="the RVO2 loop and the CSV only for big runs of at most S seconds")  # fmt: skip
    parser.add_argument("--write-big", metavar="PATH", help="write the 10,000-robot scenario as JSON and exit")
    parser.add_argument("--baseline-child", nargs=3, metavar=("SCENARIO", "DURATION", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.baseline_child:
        baseline_child(args.baseline_child[0], float(args.baseline_child[1]), args.baseline_child[2])
        return
    if args.write_big:
        Path(args.write_big).write_text(json.dumps(big_scenario_document()) + "\n")
        print(f"wrote {args.write_big}")
        return
    print(machine_line())
    print(f"load: {_load()} (the machine is shared: figures vary with the other work on it)")
    with tempfile.TemporaryDirectory(prefix="massgame-bench-") as tmp:
        folder = Path(tmp)
        big = folder / "big.json"
        big.write_text(json.dumps(big_scenario_document()))
        rss: dict[float, float] = {}
        for duration in args.big or [10.0, 20.0]:
            out = folder / f"big-{duration:g}"
            wall, rss[duration] = simulate(big, duration, out)
            print(line("simulate --no-csv", 10_000, duration, wall, rss[duration]))
            if duration > args.compare_upto:
                per = _size(out / "timeline.parquet") / (10_000 * duration * 10)
                print(f"  disk per robot-step: timeline.parquet/ {per:.0f} B")
                shutil.rmtree(out)
                continue
            ours_cpu = CPU["last"]
            base_wall, base_rss = baseline(big, duration, folder / f"rvo2-{duration:g}")
            print(line("bare RVO2 loop", 10_000, duration, base_wall, base_rss))
            print(f"  ratio ours/RVO2 = {wall / base_wall:.2f} wall, {ours_cpu / CPU['last']:.2f} CPU (target <= 1.0)")
            csv_s = csv_cost(big, out)
            steps = 10_000 * duration * 10
            csv_b, parquet_b = (out / "timeline.csv").stat().st_size / steps, _size(out / "timeline.parquet") / steps
            print(f"  timeline.csv from the record: {csv_s:.1f} s = {csv_s / wall:.2f} x the run (target <= 1.5); "
                  f"disk per robot-step: timeline.csv {csv_b:.0f} B, timeline.parquet/ {parquet_b:.0f} B")  # fmt: skip
            shutil.rmtree(out)
            shutil.rmtree(folder / f"rvo2-{duration:g}", ignore_errors=True)
        if len(rss) > 1:
            lo, hi = min(rss), max(rss)
            print(f"  peak RSS {lo:g} s -> {hi:g} s: {rss[lo]:.0f} -> {rss[hi]:.0f} MB "
                  f"({100 * (rss[hi] / rss[lo] - 1):+.1f} %, target within 10 %, under 1500 MB)")  # fmt: skip
        for duration in args.four or [60.0]:
            wall, peak = simulate(FOUR, duration, folder / f"four-{duration:g}")
            print(line("simulate --no-csv", 1_000, duration, wall, peak) + " (target real_time < 0.05)")
    print(f"load after: {_load()}")


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"


def _size(path: Path) -> int:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


if __name__ == "__main__":
    main()
