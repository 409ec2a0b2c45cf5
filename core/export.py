"""Writing a run to disk: ``timeline.csv``, ``summary.json`` and ``scenario.json``."""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from core import scenario_file
from core.run import Run
from core.summary import summarize

TIMELINE_HEADER = "t,group,robot,x,y,vx,vy,ux,uy,cmd_vx,cmd_vy,xd,yd,vxd,vyd,uxd,uyd"
TIMELINE_FORMAT = "massgame.timeline/1"


def timeline_rows(run: Run, start: int = 0, stop: int | None = None) -> np.ndarray:
    """The numeric columns of the timeline for control steps start..stop-1 (default: all),
    ((stop - start) * N, 15), in row order (t, then group, then robot).

    Columns: t, x, y, vx, vy, ux, uy, cmd_vx, cmd_vy, xd, yd, vxd, vyd, uxd, uyd.
    """
    k_all, n = run.u.shape[0], run.swarm.n_robots
    stop = k_all if stop is None else min(stop, k_all)
    start = min(start, stop)
    k = stop - start
    s = slice(start, stop)
    t = np.repeat(run.t[s], n)[:, None]
    cmd = run.v[s] + run.scenario.params.control_period * run.u[s]  # run.command_velocity() of these steps
    blocks = [run.z[s], run.v[s], run.u[s], cmd, run.z_d[s], run.v_d[s], run.u_d[s]]
    return np.hstack([t] + [b.reshape(k * n, 2) for b in blocks])


TIMELINE_ROWS_PER_CHUNK = 20_000


def iter_timeline_csv(run: Run, rows_per_chunk: int = TIMELINE_ROWS_PER_CHUNK) -> Iterator[str]:
    """``timeline.csv`` in pieces of about ``rows_per_chunk`` rows (whole control steps; the header
    comes first, on its own), floats at full precision. Memory stays that of one piece: the source
    of streamed downloads (a later on-disk run record can stand behind the same interface).
    """
    n = run.swarm.n_robots
    group = [run.swarm.group_names[g] for g in run.swarm.group_of]
    robot = [str(int(j)) for j in run.swarm.index_in_group]
    yield TIMELINE_HEADER + "\n"
    steps = max(1, rows_per_chunk // max(n, 1))
    k_all = run.u.shape[0]
    for k0 in range(0, k_all, steps):
        lines = []
        for r, row in enumerate(timeline_rows(run, k0, k0 + steps).tolist()):
            i = r % n
            values = [repr(x) for x in row]
            lines.append(",".join([values[0], group[i], robot[i], *values[1:]]) + "\n")
        yield "".join(lines)


def timeline_lines(run: Run) -> Iterator[str]:
    """The lines of ``timeline.csv`` (header first), each ending in a newline; floats at full precision."""
    for chunk in iter_timeline_csv(run):
        *lines, rest = chunk.split("\n")
        yield from (line + "\n" for line in lines)


def timeline_csv(run: Run) -> str:
    """``timeline.csv`` as text."""
    return "".join(iter_timeline_csv(run))


def write_timeline(run: Run, path: str | os.PathLike[str]) -> None:
    """Write ``timeline.csv`` (atomically): one row per robot per control step."""
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.writelines(iter_timeline_csv(run))
    os.replace(tmp, path)


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    scenario_file.atomic_write_text(path, json.dumps(data, indent=2, allow_nan=False) + "\n")


def write_run(run: Run, out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Write ``timeline.csv``, ``summary.json`` and ``scenario.json`` (graphs resolved) into out_dir.

    Returns:
        The summary that was written.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_timeline(run, out / "timeline.csv")
    summary = summarize(run)
    write_json(out / "summary.json", summary)
    scenario_file.atomic_write_text(out / "scenario.json", scenario_file.dumps(run.scenario, resolve_graphs=True))
    return summary
