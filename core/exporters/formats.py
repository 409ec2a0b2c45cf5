"""Plain exports: the long CSV, a JSON show file, a zip of one CSV per robot."""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from pathlib import Path

from core.export import TIMELINE_FORMAT
from core.exporters.base import Exporter, register
from core.exporters.timeline import RunFolder
from core.scenario_file import atomic_write_text

SHOW_FORMAT = "massgame.show/1"
ROBOT_CSV_FORMAT = "massgame.robot-csv/1"


def write_csv(run: RunFolder, out: Path, **_: object) -> Path:
    """The long CSV as simulated (a copy of timeline.csv)."""
    if out.resolve() != (run.path / "timeline.csv").resolve():
        shutil.copyfile(run.path / "timeline.csv", out)
    return out


def show_document(run: RunFolder) -> dict:
    robots = []
    for i, rid in enumerate(run.ids):
        robots.append(
            {
                "id": rid,
                "group": run.groups[i],
                "index": run.robots[i],
                "home": [float(run.z[0, i, 0]), float(run.z[0, i, 1])],
                "t": [float(x) for x in run.t],
                "position": run.z[:, i].tolist(),
                "velocity_command": run.cmd[:, i].tolist(),
            }
        )
    return {
        "format": SHOW_FORMAT,
        "scenario": run.scenario.name,
        "control_period": run.control_period,
        "units": {"t": "s", "position": "m", "velocity_command": "m/s"},
        "robots": robots,
    }


def write_show(run: RunFolder, out: Path, **_: object) -> Path:
    """Per robot: id, group, home, and arrays of t, position and velocity command."""
    atomic_write_text(out, json.dumps(show_document(run)) + "\n")
    return out


def robot_csv_name(rid: str) -> str:
    group, index = rid.rsplit("/", 1)
    safe = "".join(c if c.isalnum() or c in "-_" else "_" for c in group)
    return f"{safe}_{index}.csv"


def write_robot_zip(run: RunFolder, out: Path, **_: object) -> Path:
    """A zip of one ``t,x,y,vx,vy`` CSV per robot (position and velocity at t), as show tools import."""
    tmp = out.with_suffix(out.suffix + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("FORMAT", ROBOT_CSV_FORMAT + "\n")
        for i, rid in enumerate(run.ids):
            text = io.StringIO()
            text.write("t,x,y,vx,vy\n")
            for t, (x, y), (vx, vy) in zip(run.t.tolist(), run.z[:, i].tolist(), run.v[:, i].tolist(), strict=True):
                text.write(f"{t!r},{x!r},{y!r},{vx!r},{vy!r}\n")  # repr: full precision
            zf.writestr(robot_csv_name(rid), text.getvalue())
    tmp.replace(out)
    return out


register(Exporter("csv", TIMELINE_FORMAT, ".csv", write_csv, "the long timeline CSV"))
register(Exporter("show", SHOW_FORMAT, ".json", write_show, "JSON show file: per robot t, position, velocity command"))
register(Exporter("robot-csv", ROBOT_CSV_FORMAT, ".zip", write_robot_zip, "zip of t,x,y,vx,vy CSVs, one per robot"))
