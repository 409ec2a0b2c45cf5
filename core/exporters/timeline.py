"""Reading a run folder back: the timeline as arrays, the scenario as run, the summary."""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core import scenario_file
from core.export import TIMELINE_HEADER
from core.model import Scenario

Array = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class RunFolder:
    """A run as written by ``massgame simulate``.

    Attributes:
        path: the folder.
        scenario: ``scenario.json``.
        summary: ``summary.json``.
        ids: robot ids ``group/index`` in row order.
        groups, robots: group name and robot index of each id.
        t: (K,) times, s.
        z, v, u, cmd, z_d, v_d, u_d: (K, N, 2) the timeline's columns.
    """

    path: Path
    scenario: Scenario
    summary: dict[str, Any]
    ids: list[str]
    groups: list[str]
    robots: list[int]
    t: Array
    z: Array
    v: Array
    u: Array
    cmd: Array
    z_d: Array
    v_d: Array
    u_d: Array

    @property
    def control_period(self) -> float:
        return self.scenario.params.control_period


class RunFolderError(ValueError):
    """A run folder is missing a file or its timeline is malformed."""


def read_run_folder(path: str | Path) -> RunFolder:
    """Read a run folder; RunFolderError says what is missing or wrong."""
    path = Path(path)
    for name in ("timeline.csv", "scenario.json", "summary.json"):
        if not (path / name).is_file():
            raise RunFolderError(f"{path}: no {name} (is this a folder written by `massgame simulate`?)")
    scenario = scenario_file.load_scenario(path / "scenario.json")
    summary = json.loads((path / "summary.json").read_text())
    with open(path / "timeline.csv", newline="") as f:
        reader = csv.reader(f)
        header = next(reader, None)
        if header is None or ",".join(header) != TIMELINE_HEADER:
            raise RunFolderError(f"{path / 'timeline.csv'}: the header is not {TIMELINE_HEADER!r}")
        rows = list(reader)
    n = sum(g.size for g in scenario.groups)
    if n == 0 or len(rows) % n:
        raise RunFolderError(f"{path / 'timeline.csv'}: {len(rows)} rows is not a whole number of steps of {n} robots")
    k = len(rows) // n
    ids = [f"{r[1]}/{r[2]}" for r in rows[:n]]
    try:
        numbers = np.array([[float(x) for i, x in enumerate(r) if i not in (1, 2)] for r in rows]).reshape(k, n, 15)
    except ValueError as err:
        raise RunFolderError(f"{path / 'timeline.csv'}: {err}") from None
    cols = {
        name: numbers[..., 1 + 2 * i : 3 + 2 * i] for i, name in enumerate(("z", "v", "u", "cmd", "z_d", "v_d", "u_d"))
    }
    return RunFolder(
        path=path,
        scenario=scenario,
        summary=summary,
        ids=ids,
        groups=[r[1] for r in rows[:n]],
        robots=[int(r[2]) for r in rows[:n]],
        t=numbers[:, 0, 0],
        **cols,
    )
