"""Reading a run folder back: the timeline block by block (or as whole arrays), the scenario, the summary.

A folder written by this version has the record ``timeline.parquet/``; one written before it has
``timeline.csv`` only, which is read the same way (streamed, whole control steps at a time).
"""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from core.files import scenario_file
from core.model.scenario import Scenario
from core.results.record import PAIRS, TIMELINE_COLUMNS, TIMELINE_DIR, TIMELINE_HEADER, Block, Record

Array = npt.NDArray[np.float64]

BATCH_VALUES = 4_000_000
"""The per-robot exporters hold (steps x robots of a batch) positions and commands: about this many
numbers per array, so a batch of robots takes some 100 MB whatever the run's length (each batch is
one pass over the timeline)."""


@dataclasses.dataclass(frozen=True)
class RobotBatch:
    """The whole timeline of some robots: ``robots`` (B,) their indices; t (K,); z, v, cmd, z_d (K, B, 2)."""

    robots: list[int]
    t: Array
    z: Array
    v: Array
    cmd: Array
    z_d: Array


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
        z, v, u, cmd, z_d, v_d, u_d: (K, N, 2) the timeline's columns, read whole on first use (for runs
            that fit in memory); ``blocks()`` and ``robot_batches()`` read them with bounded memory.
    """

    path: Path
    scenario: Scenario
    summary: dict[str, Any]
    ids: list[str]
    groups: list[str]
    robots: list[int]
    rebuilt: str | None = None
    """Why ``summary`` was rebuilt from the record (no summary.json: the run was cut short), else None."""

    @property
    def control_period(self) -> float:
        return self.scenario.params.control_period

    @property
    def n_robots(self) -> int:
        return len(self.ids)

    @property
    def has_record(self) -> bool:
        return (self.path / TIMELINE_DIR).is_dir()

    def blocks(self) -> Iterator[Block]:
        """The timeline in blocks of whole control steps, from the record or else from timeline.csv."""
        if self.has_record:
            yield from Record(self.path, self.n_robots).blocks()
        else:
            yield from _csv_blocks(self.path / "timeline.csv", self.n_robots)

    def robot_batches(self, values: int = BATCH_VALUES) -> Iterator[RobotBatch]:
        """Batches of robots with their whole timeline; one pass over the timeline per batch."""
        steps = self.n_steps
        size = max(1, values // max(steps, 1))
        for first in range(0, self.n_robots, size):
            sel = slice(first, min(first + size, self.n_robots))
            parts: dict[str, list[Array]] = {k: [] for k in ("t", "z", "v", "cmd", "z_d")}
            for block in self.blocks():
                parts["t"].append(block.t)
                for name in ("z", "v", "cmd", "z_d"):
                    parts[name].append(getattr(block, name)[:, sel].copy())
            b = sel.stop - sel.start
            arrays = {k: np.concatenate(v) if v else np.zeros((0, b, 2)) for k, v in parts.items()}
            if not parts["t"]:
                arrays["t"] = np.zeros(0)
            yield RobotBatch(list(range(sel.start, sel.stop)), **arrays)

    @functools.cached_property
    def n_steps(self) -> int:
        if self.has_record:
            return Record(self.path, self.n_robots).n_steps
        return sum(len(b.t) for b in self.blocks())

    @functools.cached_property
    def _whole(self) -> dict[str, Array]:
        blocks = list(self.blocks())
        n = self.n_robots
        out = {"t": np.concatenate([b.t for b in blocks]) if blocks else np.zeros(0)}
        for name in PAIRS:
            out[name] = np.concatenate([getattr(b, name) for b in blocks]) if blocks else np.zeros((0, n, 2))
        return out

    def __getattr__(self, name: str) -> Any:
        if name in ("t", *PAIRS):
            return self._whole[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


class RunFolderError(ValueError):
    """A run folder is missing a file or its timeline is malformed."""


def _csv_blocks(path: Path, n: int, block_rows: int = 250_000) -> Iterator[Block]:
    """Blocks of whole steps from a timeline.csv, streamed (pyarrow's reader: exact float64s)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    with open(path, newline="") as f:
        header = f.readline().rstrip("\r\n")
    if header != TIMELINE_HEADER:
        raise RunFolderError(f"{path}: the header is not {TIMELINE_HEADER!r}")
    types = {c: pa.float64() for c in TIMELINE_COLUMNS}
    types.update(group=pa.string(), robot=pa.int64())
    try:
        reader = pcsv.open_csv(
            path,
            read_options=pcsv.ReadOptions(block_size=1 << 24),
            convert_options=pcsv.ConvertOptions(column_types=types),
        )
    except pa.ArrowInvalid as err:
        raise RunFolderError(f"{path}: {err}") from None
    steps = max(1, block_rows // n)
    pending: list[Any] = []
    rows = 0
    k0 = 0

    def emit(table: Any) -> Block:
        k = table.num_rows // n
        cols = [table.column(c).to_numpy() for c in TIMELINE_COLUMNS[3:]]
        pairs = {
            name: np.stack([cols[2 * i], cols[2 * i + 1]], axis=-1).reshape(k, n, 2) for i, name in enumerate(PAIRS)
        }
        return Block(k0, table.column("t").to_numpy()[::n].copy(), **pairs)

    try:
        for batch in reader:
            pending.append(batch)
            rows += batch.num_rows
            while rows >= steps * n:
                table = pa.Table.from_batches(pending)
                head, rest = table.slice(0, steps * n), table.slice(steps * n)
                yield emit(head)
                k0 += steps
                pending, rows = rest.to_batches(), rest.num_rows
    except pa.ArrowInvalid as err:
        raise RunFolderError(f"{path}: {err}") from None
    if rows % n:
        raise RunFolderError(f"{path}: the last {rows % n} rows are not a whole step of {n} robots")
    if rows:
        yield emit(pa.Table.from_batches(pending))


def read_run_folder(path: str | Path) -> RunFolder:
    """Read a run folder (the timeline is read when asked for); RunFolderError says what is missing or wrong."""
    path = Path(path)
    if not path.is_dir():  # said first: "no timeline.csv" of a folder that is not there reads as a broken run
        what = "not a folder" if path.exists() else "no such folder"
        raise RunFolderError(f"{path}: {what} (a run folder is the --out of `massgame simulate`)")
    if not (path / TIMELINE_DIR).is_dir() and not (path / "timeline.csv").is_file():
        raise RunFolderError(
            f"{path}: no timeline.csv nor {TIMELINE_DIR}/ (is this a folder written by `massgame simulate`?)"
        )
    names = ("scenario.json",) if (path / TIMELINE_DIR).is_dir() else ("scenario.json", "summary.json")
    for name in names:
        if not (path / name).is_file():
            raise RunFolderError(f"{path}: no {name} (is this a folder written by `massgame simulate`?)")
    scenario = scenario_file.load_scenario(path / "scenario.json")
    rebuilt = None
    if (path / "summary.json").is_file():
        summary = json.loads((path / "summary.json").read_text())
    else:
        summary, rebuilt = rebuilt_summary(path, scenario)
    groups, robots = [], []
    for g in scenario.groups:
        groups += [g.name] * g.size
        robots += list(range(g.size))
    if not groups:
        raise RunFolderError(f"{path / 'scenario.json'}: no robots")
    folder = RunFolder(
        path, scenario, summary, [f"{g}/{r}" for g, r in zip(groups, robots, strict=True)], groups, robots, rebuilt
    )
    if not folder.has_record:  # an old folder: check its header and first step now, not mid-export
        with open(path / "timeline.csv", newline="") as f:
            header = f.readline().rstrip("\r\n")
            if header != TIMELINE_HEADER:
                raise RunFolderError(f"{path / 'timeline.csv'}: the header is not {TIMELINE_HEADER!r}")
    return folder


def rebuilt_summary(path: Path, scenario: Scenario) -> tuple[dict[str, Any], str]:
    """The summary of a run folder that has its record but no summary.json (its run was cut short, or
    killed while writing it), rebuilt from the record's blocks on disk (one pass), and a sentence
    saying so. Nothing is written into the folder."""
    from core.checks.summary import summarize
    from core.model.scenario import Swarm
    from core.results.record import Record, RecordError
    from core.results.run import Run, recorded_stop

    swarm = Swarm.from_scenario(scenario)
    try:
        record = Record(path, swarm.n_robots)
        if not record.block_files():
            raise RunFolderError(f"{path}: no summary.json and no whole block in {TIMELINE_DIR}/: the run was cut "
                                 "short before its first block was written, so there is nothing to read")  # fmt: skip
        stop = recorded_stop(record)
        run = Run.from_record(scenario, swarm, path, stop=stop)
    except RecordError as err:
        raise RunFolderError(str(err)) from None
    summary = summarize(run)
    why = stop.message if stop is not None and stop.reason == "cut short" else "the run's summary.json is missing"
    return summary, f"{path}: no summary.json; rebuilt from the record ({why})"
