"""Writing a run to disk: ``timeline.csv``, ``summary.json`` and ``scenario.json``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from core import scenario_file
from core.run import Run
from core.summary import summarize

TIMELINE_HEADER = "t,group,robot,x,y,vx,vy,ux,uy,cmd_vx,cmd_vy,xd,yd,vxd,vyd,uxd,uyd"
TIMELINE_FORMAT = "massgame.timeline/1"


def timeline_rows(run: Run) -> np.ndarray:
    """The numeric columns of the timeline, (K * N, 15), in row order (t, then group, then robot).

    Columns: t, x, y, vx, vy, ux, uy, cmd_vx, cmd_vy, xd, yd, vxd, vyd, uxd, uyd.
    """
    k, n = run.u.shape[0], run.swarm.n_robots
    t = np.repeat(run.t[:k], n)[:, None]
    cmd = run.command_velocity()
    blocks = [run.z[:k], run.v[:k], run.u, cmd, run.z_d[:k], run.v_d[:k], run.u_d[:k]]
    return np.hstack([t] + [b.reshape(k * n, 2) for b in blocks])


def timeline_lines(run: Run):
    """The lines of ``timeline.csv`` (header first), each ending in a newline; floats at full precision."""
    rows = timeline_rows(run)
    n = run.swarm.n_robots
    group = [run.swarm.group_names[g] for g in run.swarm.group_of]
    robot = [str(int(j)) for j in run.swarm.index_in_group]
    yield TIMELINE_HEADER + "\n"
    for r, row in enumerate(rows.tolist()):
        i = r % n
        values = [repr(x) for x in row]
        yield ",".join([values[0], group[i], robot[i], *values[1:]]) + "\n"


def timeline_csv(run: Run) -> str:
    """``timeline.csv`` as text."""
    return "".join(timeline_lines(run))


def write_timeline(run: Run, path: str | os.PathLike[str]) -> None:
    """Write ``timeline.csv`` (atomically): one row per robot per control step."""
    tmp = Path(str(path) + ".tmp")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.writelines(timeline_lines(run))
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
