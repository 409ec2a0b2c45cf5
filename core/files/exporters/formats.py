"""Plain exports: the long CSV, a JSON show file, a zip of one CSV per robot."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from collections.abc import Iterator
from pathlib import Path

from core.files.exporters.base import Exporter
from core.files.run_folder import RunFolder
from core.files.run_writer import TIMELINE_FORMAT

SHOW_FORMAT = "massgame.show/1"
ROBOT_CSV_FORMAT = "massgame.robot-csv/1"


def write_csv(run: RunFolder, out: Path, **_: object) -> Path:
    """The long CSV as simulated (a copy of timeline.csv, or written from the record when the run
    was simulated with --no-csv)."""
    source = run.path / "timeline.csv"
    if source.is_file():
        if out.resolve() != source.resolve():
            shutil.copyfile(source, out)
        return out
    from core.files.run_writer import write_record_csv

    write_record_csv(run.path, run.n_robots, run.groups, out)
    return out


def _show_robots(run: RunFolder) -> Iterator[dict]:
    for batch in run.robot_batches():
        t = batch.t.tolist()
        for j, i in enumerate(batch.robots):
            yield {
                "id": run.ids[i],
                "group": run.groups[i],
                "index": run.robots[i],
                "home": [float(batch.z[0, j, 0]), float(batch.z[0, j, 1])] if len(t) else None,
                "t": t,
                "position": batch.z[:, j].tolist(),
                "velocity_command": batch.cmd[:, j].tolist(),
            }


def _show_head(run: RunFolder) -> dict:
    return {
        "format": SHOW_FORMAT,
        "scenario": run.scenario.name,
        "control_period": run.control_period,
        "units": {"t": "s", "position": "m", "velocity_command": "m/s"},
    }


def show_document(run: RunFolder) -> dict:
    """The show file as one dict (for runs that fit in memory; ``write_show`` streams it)."""
    return {**_show_head(run), "robots": list(_show_robots(run))}


def write_show(run: RunFolder, out: Path, **_: object) -> Path:
    """Per robot: id, group, home, and arrays of t, position and velocity command; written robot by
    robot (memory: one batch of robots, one pass over the timeline per batch)."""
    tmp = out.with_name(out.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(json.dumps(_show_head(run))[:-1] + ', "robots": [')
        for n, robot in enumerate(_show_robots(run)):
            f.write((", " if n else "") + json.dumps(robot))
        f.write("]}\n")
    tmp.replace(out)
    return out


def robot_csv_name(rid: str) -> str:
    group, index = rid.rsplit("/", 1)
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in group)
    return f"{safe}_{index}.csv"


def write_robot_zip(run: RunFolder, out: Path, **_: object) -> Path:
    """A zip of one ``t,x,y,vx,vy`` CSV per robot (position and velocity at t), as show tools import;
    one pass over the timeline per batch of robots."""
    tmp = out.with_suffix(out.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("FORMAT", ROBOT_CSV_FORMAT + "\n")
        for batch in run.robot_batches():
            t = batch.t.tolist()
            for j, i in enumerate(batch.robots):
                text = io.StringIO()
                text.write("t,x,y,vx,vy\n")
                for tk, (x, y), (vx, vy) in zip(t, batch.z[:, j].tolist(), batch.v[:, j].tolist(), strict=True):
                    text.write(f"{tk!r},{x!r},{y!r},{vx!r},{vy!r}\n")  # repr: full precision
                zf.writestr(robot_csv_name(run.ids[i]), text.getvalue())
    tmp.replace(out)
    return out


CSV = Exporter("csv", TIMELINE_FORMAT, ".csv", write_csv, "the long timeline CSV")
SHOW = Exporter("show", SHOW_FORMAT, ".json", write_show, "JSON show file: per robot t, position, velocity command")
ROBOT_CSV = Exporter("robot-csv", ROBOT_CSV_FORMAT, ".zip", write_robot_zip, "zip of t,x,y,vx,vy CSVs, one per robot")
