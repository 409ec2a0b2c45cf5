"""The test suite's own reader of ``timeline.csv``: columns by name into numpy arrays (csv and numpy only).

It shares no code with ``core`` (not ``core.files.run_folder``, not ``core.files.run_writer``), so the preset
checks built on it survive a change of how runs are recorded, and a bug in the recorder cannot hide
itself. The file's documented layout (docs/exports.md, "timeline.csv"): one row per robot per control
step, ordered by t, then group order, then robot index; the header names the columns.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
from pathlib import Path

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

NUMERIC = ("t", "x", "y", "vx", "vy", "ux", "uy", "cmd_vx", "cmd_vy", "xd", "yd", "vxd", "vyd", "uxd", "uyd")


@dataclasses.dataclass(frozen=True)
class Timeline:
    """A timeline read back.

    Attributes:
        ids: robot ids ``group/index`` in row order within a step (N).
        group: (N,) group name of each robot.
        t: (K,) times, s.
        columns: every numeric column by its header name, (K, N) each.
    """

    ids: list[str]
    group: list[str]
    t: Array
    columns: dict[str, Array]

    def pair(self, x: str, y: str) -> Array:
        """(K, N, 2) two columns side by side, e.g. ``pair("x", "y")``."""
        return np.stack([self.columns[x], self.columns[y]], axis=-1)

    @functools.cached_property
    def z(self) -> Array:
        return self.pair("x", "y")

    @functools.cached_property
    def v(self) -> Array:
        return self.pair("vx", "vy")

    @functools.cached_property
    def u(self) -> Array:
        return self.pair("ux", "uy")

    @functools.cached_property
    def z_d(self) -> Array:
        return self.pair("xd", "yd")

    def members(self, name: str) -> npt.NDArray[np.int64]:
        """Row indices (within a step) of the robots of group ``name``."""
        return np.array([i for i, g in enumerate(self.group) if g == name], dtype=np.int64)


def read_timeline(path: str | Path) -> Timeline:
    """Read ``timeline.csv`` into arrays by column name."""
    path = Path(path)
    with open(path, newline="") as f:
        header = next(csv.reader(f))
        index = {name: i for i, name in enumerate(header)}
        missing = [c for c in ("group", "robot", *NUMERIC) if c not in index]
        if missing:
            raise ValueError(f"{path}: missing columns {missing}")
        # The numbers: numpy's C parser, the text columns skipped (fast enough for 5 million rows).
        numbers = np.loadtxt(f, delimiter=",", usecols=[index[c] for c in NUMERIC], ndmin=2)
    with open(path, newline="") as f:
        reader = csv.reader(f)
        next(reader)
        first = next(reader)
        ids, groups = [], []
        row = first
        while row[index["t"]] == first[index["t"]]:
            ids.append(f"{row[index['group']]}/{row[index['robot']]}")
            groups.append(row[index["group"]])
            row = next(reader, None)
            if row is None:
                break
    n = len(ids)
    if numbers.shape[0] % n:
        raise ValueError(f"{path}: {numbers.shape[0]} rows is not a whole number of steps of {n} robots")
    k = numbers.shape[0] // n
    cols = {name: numbers[:, i].reshape(k, n) for i, name in enumerate(NUMERIC)}
    if not np.all(cols["t"] == cols["t"][:, :1]):
        raise ValueError(f"{path}: the rows of one step do not share a time")
    return Timeline(ids=ids, group=groups, t=cols["t"][:, 0].copy(), columns=cols)
