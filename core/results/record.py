"""The run record on disk, written as the run goes: Apache Parquet through pyarrow.

A record is a folder::

    timeline.parquet/block-000000.parquet ...  the rows of timeline.csv, same columns, same order
    record/events.parquet/block-000000.parquet ...  per state: the pairs in N^z, in the active cone, the clipped robots
    record/state-blocks/block-000000.parquet ...  per state of the block's steps: t and the measurements
    record/states.parquet                      per state: t and the measurements (written at the end)
    record/last_state.parquet                  the last state (it has no input, so no timeline row)

Each block file holds whole control steps and is written to a temporary name, then renamed, so a
killed run (SIGKILL included) leaves only whole blocks: ``Record(path)`` reads them, and a record
without ``states.parquet`` is one whose run was cut short (``Record.cut_short``): its per-state
measurements come from the state blocks of the timeline blocks on disk. A block is handed to the
writer thread when it has ``BLOCK_ROWS`` rows or ``FLUSH_SECONDS`` after the last one, whichever
comes first, so a killed run loses at most the last few seconds of its work, however few robots
it has. The memory a run holds is the block being filled (about ``BLOCK_ROWS`` rows), whatever
its duration. Every file
carries ``massgame.format`` = ``RECORD_FORMAT`` in its Parquet metadata. pandas, polars and DuckDB
open ``timeline.parquet/`` as one table.

pyarrow is imported here only: the controller never imports this module.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import os
import shutil
import tempfile
import time
import weakref
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from core.model.scenario import Swarm

if TYPE_CHECKING:
    pass

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

RECORD_FORMAT = "massgame.record/1"
TIMELINE_COLUMNS = (
    "t", "group", "robot", "x", "y", "vx", "vy", "ux", "uy", "cmd_vx", "cmd_vy", "xd", "yd", "vxd", "vyd", "uxd", "uyd",
)  # fmt: skip
TIMELINE_HEADER = ",".join(TIMELINE_COLUMNS)
PAIRS = ("z", "v", "u", "cmd", "z_d", "v_d", "u_d")
"""The (x, y) column pairs of a timeline row after t, group and robot, in order."""
BLOCK_ROWS = 250_000
"""Rows (robot-steps) per block file: about 35 MB in memory while it fills."""
FLUSH_SECONDS = 2.0
"""Wall seconds after which the steps gathered so far are written as a block even if it is not full."""
EVENT_KINDS = ("nz", "nv", "sat")
TIMELINE_DIR, EVENTS_DIR = "timeline.parquet", "record/events.parquet"
STATES_FILE, LAST_FILE = "record/states.parquet", "record/last_state.parquet"
STATE_BLOCKS_DIR = "record/state-blocks"
STATE_COLUMNS = ("t", "mixup_robot", "min_distance", "min_i", "min_j", "tracking_error")
"""The per-state measurements (then ``mixup_0`` .. ``mixup_{n-1}``, one per group)."""
STOP_KEY = "massgame.stop"
"""Metadata of ``states.parquet``: how the run ended (JSON of ``core.results.run.Stop``, or ``null``)."""


def state_columns(n_groups: int) -> tuple[str, ...]:
    return (*STATE_COLUMNS, *(f"mixup_{g}" for g in range(n_groups)))


def state_dtype(name: str) -> type:
    return np.int64 if name in ("mixup_robot", "min_i", "min_j") else np.float64


def steps_per_block(n_robots: int, block_rows: int = BLOCK_ROWS) -> int:
    return max(1, block_rows // max(n_robots, 1))


def _meta(extra: dict[str, str] | None = None) -> dict[bytes, bytes]:
    return {k.encode(): v.encode() for k, v in {"massgame.format": RECORD_FORMAT, **(extra or {})}.items()}


DICTIONARY_BYTES = 128 * 1024
"""The least dictionary page a timeline column may fill before Parquet stores it plainly. Parquet's
dictionary encoding folds repeated values (t, still robots, z^d: 10-40 B a robot-step against 113 B
plain), but on a column of all-different float64s pyarrow fills a 1 MB dictionary before it gives up,
which made a block's write up to 6 x slower (324 ms against 52 ms for 250,000 rows). The writer allows
16 B a robot above this, so the positions of still robots still fit one dictionary."""


def _write_atomic(table: Any, path: Path, dictionary_bytes: int = 1024 * 1024) -> None:
    """Write a Parquet file under a temporary name, then rename it (a killed run leaves whole files only)."""
    import pyarrow.parquet as pq

    tmp = path.with_name(f".{path.name}.tmp")
    pq.write_table(table, tmp, compression="none", write_statistics=False, dictionary_pagesize_limit=dictionary_bytes)
    os.replace(tmp, path)


def timeline_schema(group_names: tuple[str, ...]) -> Any:
    import pyarrow as pa

    fields = [pa.field("t", pa.float64()), pa.field("group", pa.dictionary(pa.int32(), pa.string())),
              pa.field("robot", pa.int64())]  # fmt: skip
    fields += [pa.field(c, pa.float64()) for c in TIMELINE_COLUMNS[3:]]
    return pa.schema(fields, metadata=_meta({"massgame.groups": ",".join(map(repr, group_names))}))


class RecordWriter:
    """Writes a record block by block: timeline rows of whole control steps, and the per-state events.

    Args:
        path: the record folder (created; an old record in it is replaced).
        swarm: the robots (row order within a step).
        control_period: Ts, s (the command velocity is v + Ts u).
        block_rows: rows per block file.
    """

    def __init__(self, path: str | os.PathLike[str], swarm: Swarm, control_period: float,
                 block_rows: int | None = None) -> None:  # fmt: skip
        import pyarrow as pa

        self.path = Path(path)
        self.swarm = swarm
        self.ts = control_period
        self.steps = steps_per_block(swarm.n_robots, BLOCK_ROWS if block_rows is None else block_rows)
        for name in (TIMELINE_DIR, EVENTS_DIR, STATE_BLOCKS_DIR):
            if (self.path / name).exists():
                shutil.rmtree(self.path / name)
            (self.path / name).mkdir(parents=True)
        for name in (STATES_FILE, LAST_FILE):
            (self.path / name).unlink(missing_ok=True)
        n = swarm.n_robots
        self.schema = timeline_schema(swarm.group_names)
        self._dictionary = pa.array(list(swarm.group_names), pa.string())
        self._group = np.tile(swarm.group_of.astype(np.int32), self.steps)
        self._robot = np.tile(swarm.index_in_group.astype(np.int64), self.steps)
        # Two column-major buffers: one fills while the other is written by the writer thread.
        self._bufs = [np.empty((15, self.steps, n), dtype=np.float64) for _ in range(2)]
        self._cur = 0
        self._filled = 0
        self._events: list[tuple[int, int, IndexArray]] = []
        self._state_names = state_columns(len(swarm.group_names))
        self._states: list[tuple[float, ...]] = []
        self._since = time.monotonic()
        self._pool = concurrent.futures.ThreadPoolExecutor(1, thread_name_prefix="massgame-record")
        self._writing: concurrent.futures.Future | None = None
        self.n_steps = 0
        self.n_blocks = 0

    def add_step(self, t: float, z: Array, v: Array, u: Array, z_d: Array, v_d: Array, u_d: Array,
                 state: tuple[float, ...] | None = None) -> None:  # fmt: skip
        """One control step: the state at t and the input applied over [t, t + Ts), each (N, 2), and the
        state's measurements (``state_columns`` order), written to the state block beside the timeline's."""
        if state is not None:
            self._states.append(state)
        b, f = self._bufs[self._cur], self._filled
        b[0, f] = t
        for c, pair in enumerate((z, v, u)):
            b[1 + 2 * c, f], b[2 + 2 * c, f] = pair[:, 0], pair[:, 1]
        b[7, f] = v[:, 0] + self.ts * u[:, 0]  # as Run.command_velocity(): v + Ts u
        b[8, f] = v[:, 1] + self.ts * u[:, 1]
        for c, pair in enumerate((z_d, v_d, u_d)):
            b[9 + 2 * c, f], b[10 + 2 * c, f] = pair[:, 0], pair[:, 1]
        self._filled += 1
        self.n_steps += 1
        if self._filled == self.steps or time.monotonic() - self._since >= FLUSH_SECONDS:
            self.flush()

    def add_events(self, k: int, kind: str, values: npt.ArrayLike) -> None:
        """Entries of state k: pairs (M, 2) for ``nz``/``nv``, robots (M,) for ``sat``."""
        values = np.asarray(values, dtype=np.int64)
        if values.size:
            self._events.append((k, EVENT_KINDS.index(kind), values.reshape(len(values), -1)))

    def flush(self) -> None:
        """Hand the steps gathered so far to the writer thread as one block (and the events of those
        steps); at most one block is being written while the next fills."""
        import pyarrow as pa

        if not self._filled and not self._events:
            return
        self.wait()
        k, n = self._filled, self.swarm.n_robots
        b = self._bufs[self._cur]
        rows = k * n
        cols: list[Any] = [pa.array(b[0, :k].reshape(rows))]
        cols.append(pa.DictionaryArray.from_arrays(pa.array(self._group[:rows]), self._dictionary))
        cols.append(pa.array(self._robot[:rows]))
        cols += [pa.array(b[c, :k].reshape(rows)) for c in range(1, 15)]
        timeline = pa.Table.from_arrays(cols, schema=self.schema) if k else None
        events = None
        if self._events:
            steps = np.concatenate([np.full(len(v), kk) for kk, _, v in self._events])
            kinds = np.concatenate([np.full(len(v), kind, np.int8) for _, kind, v in self._events])
            i = np.concatenate([v[:, 0] for _, _, v in self._events])
            j = np.concatenate([v[:, 1] if v.shape[1] > 1 else np.full(len(v), -1) for _, _, v in self._events])
            events = pa.table({"step": steps.astype(np.int64), "kind": kinds, "i": i, "j": j.astype(np.int64)},
                              metadata=_meta())  # fmt: skip
        states = None
        if self._states:
            columns = list(zip(*self._states, strict=True))
            arrays = {c: pa.array(np.array(col, dtype=state_dtype(c)))
                      for c, col in zip(self._state_names, columns, strict=True)}  # fmt: skip
            states = pa.table(arrays, metadata=_meta())
        name = f"block-{self.n_blocks:06d}.parquet"
        self._writing = self._pool.submit(self._write, timeline, events, states, name)
        self._cur = 1 - self._cur
        self._filled = 0
        self._events = []
        self._states = []
        self._since = time.monotonic()
        self.n_blocks += 1

    def _write(self, timeline: Any, events: Any, states: Any, name: str) -> None:
        # the events and the states first: a timeline block's events and measurements are on disk when it is
        if events is not None:
            _write_atomic(events, self.path / EVENTS_DIR / name)
        if states is not None:
            (self.path / STATE_BLOCKS_DIR).mkdir(parents=True, exist_ok=True)
            _write_atomic(states, self.path / STATE_BLOCKS_DIR / name)
        if timeline is not None:
            _write_atomic(timeline, self.path / TIMELINE_DIR / name, max(DICTIONARY_BYTES, 16 * self.swarm.n_robots))

    def wait(self) -> None:
        """Until the block being written is on disk (its error, if any, is raised here)."""
        if self._writing is not None:
            writing, self._writing = self._writing, None
            writing.result()

    def finish(self, states: dict[str, Array], last: dict[str, Array] | None, stop: str = "null") -> None:
        """Write the last block, the per-state measurements (columns of equal length), how the run ended
        (``stop``: JSON, in the metadata of ``states.parquet``) and the last state."""
        import pyarrow as pa

        self.flush()
        self.wait()
        self._pool.shutdown()
        table = pa.table({k: pa.array(v) for k, v in states.items()}, metadata=_meta({STOP_KEY: stop}))
        _write_atomic(table, self.path / STATES_FILE)
        if last is not None:
            cols = {f"{name}_{axis}": np.ascontiguousarray(last[name][:, a])
                    for name in ("z", "v", "z_d", "v_d", "u_d") for a, axis in enumerate("xy")}  # fmt: skip
            _write_atomic(pa.table(cols, metadata=_meta()), self.path / LAST_FILE)


@dataclasses.dataclass(frozen=True)
class Block:
    """Control steps k0..k0+K-1 of a timeline: t (K,), and (K, N, 2) z, v, u, cmd, z_d, v_d, u_d."""

    k0: int
    t: Array
    z: Array
    v: Array
    u: Array
    cmd: Array
    z_d: Array
    v_d: Array
    u_d: Array


def _read_table(path: Path) -> Any:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    meta = table.schema.metadata or {}
    found = meta.get(b"massgame.format", b"").decode()
    if found != RECORD_FORMAT:
        raise RecordError(f"{path}: format {found or 'missing'!r}, expected {RECORD_FORMAT!r}")
    return table


class RecordError(ValueError):
    """A record folder is missing or not of this version."""


class Record:
    """Reads a record folder (a finished run's, or the whole blocks a killed run left).

    Args:
        path: the record folder.
        n_robots: robots per step.
    """

    def __init__(self, path: str | os.PathLike[str], n_robots: int) -> None:
        self.path = Path(path)
        self.n_robots = n_robots
        if not (self.path / TIMELINE_DIR).is_dir():
            raise RecordError(f"{self.path}: no {TIMELINE_DIR}/ (is this a run record?)")

    def block_files(self) -> list[Path]:
        return sorted((self.path / TIMELINE_DIR).glob("block-*.parquet"))

    def tables(self) -> Iterator[Any]:
        """The timeline blocks as pyarrow tables, in order."""
        for f in self.block_files():
            yield _read_table(f)

    def blocks(self) -> Iterator[Block]:
        """The timeline block by block (memory: one block)."""
        n, k0 = self.n_robots, 0
        for table in self.tables():
            k = table.num_rows // n
            cols = [table.column(c).to_numpy() for c in TIMELINE_COLUMNS[3:]]
            pairs = {name: np.stack([cols[2 * i], cols[2 * i + 1]], axis=-1).reshape(k, n, 2)
                     for i, name in enumerate(PAIRS)}  # fmt: skip
            yield Block(k0, table.column("t").to_numpy()[::n].copy(), **pairs)
            k0 += k

    @property
    def n_steps(self) -> int:
        import pyarrow.parquet as pq

        return sum(pq.ParquetFile(f).metadata.num_rows for f in self.block_files()) // max(self.n_robots, 1)

    def timeline(self) -> dict[str, Array]:
        """Whole arrays (for runs that fit in memory): t (K,), z, v, u, cmd, z_d, v_d, u_d (K, N, 2)."""
        blocks = list(self.blocks())
        n = self.n_robots
        out: dict[str, Array] = {"t": np.concatenate([b.t for b in blocks]) if blocks else np.zeros(0)}
        for name in PAIRS:
            out[name] = np.concatenate([getattr(b, name) for b in blocks]) if blocks else np.zeros((0, n, 2))
        return out

    def events(self) -> dict[str, tuple[IndexArray, IndexArray]]:
        """Per kind (nz, nv, sat): (state index, entries), entries (M, 2) pairs or (M,) robots."""
        import pyarrow as pa

        files = sorted((self.path / EVENTS_DIR).glob("block-*.parquet")) if (self.path / EVENTS_DIR).is_dir() else []
        tables = [_read_table(f) for f in files]
        out = {}
        table = pa.concat_tables(tables) if tables else None
        for code, kind in enumerate(EVENT_KINDS):
            if table is None:
                step, i, j = (np.zeros(0, np.int64),) * 3
            else:
                mask = table.column("kind").to_numpy() == code
                step, i, j = (table.column(c).to_numpy()[mask].astype(np.int64) for c in ("step", "i", "j"))
            out[kind] = (step, i if kind == "sat" else np.stack([i, j], axis=1).reshape(-1, 2))
        return out

    @property
    def cut_short(self) -> bool:
        """True when the run's process ended before the run did (a SIGKILL, a crash): no ``states.parquet``."""
        return not (self.path / STATES_FILE).is_file()

    def states(self) -> dict[str, Array]:
        """The per-state measurements: of every state for a finished run; for a cut-short one, of the
        states whose timeline rows are on disk (from the state blocks beside the timeline blocks)."""
        import pyarrow as pa

        if not self.cut_short:
            table = _read_table(self.path / STATES_FILE)
            return {name: col.to_numpy() for name, col in zip(*_columns(table), strict=True)}

        tables = []
        for f in self.block_files():
            part = self.path / STATE_BLOCKS_DIR / f.name
            if not part.is_file():
                raise RecordError(f"{self.path}: {STATE_BLOCKS_DIR}/{f.name} is missing (a record of an older version "
                                  "whose run was cut short: its measurements were not written as it went)")  # fmt: skip
            tables.append(_read_table(part))
        if not tables:
            return {}
        table = pa.concat_tables(tables)
        return {name: col.to_numpy() for name, col in zip(*_columns(table), strict=True)}

    def stop_json(self) -> str | None:
        """How the run ended, as the JSON its writer stored (``null``: it reached its end), or None when cut short."""
        import pyarrow.parquet as pq

        if self.cut_short:
            return None
        meta = pq.read_schema(self.path / STATES_FILE).metadata or {}
        found = meta.get(STOP_KEY.encode())
        return found.decode() if found is not None else None

    def last_state(self) -> dict[str, Array] | None:
        if not (self.path / LAST_FILE).is_file():
            return None
        table = _read_table(self.path / LAST_FILE)
        return {name: np.stack([table.column(f"{name}_x").to_numpy(), table.column(f"{name}_y").to_numpy()], axis=1)
                for name in ("z", "v", "z_d", "v_d", "u_d")}  # fmt: skip

    def disk_bytes(self) -> int:
        return sum(f.stat().st_size for f in self.path.rglob("*.parquet") if f.is_file())


def _columns(table: Any) -> tuple[list[str], list[Any]]:
    return table.column_names, table.columns


class TempRecord:
    """A record folder in the system's temporary directory, removed when the owner is dropped or closed."""

    def __init__(self) -> None:
        self.path = Path(tempfile.mkdtemp(prefix="massgame-run-"))
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(self.path), True)

    def close(self) -> None:
        self._finalizer()

    def __getstate__(self) -> dict[str, Any]:
        """Pickling hands the folder over to the copy (a worker process sends its run to the server)."""
        self._finalizer.detach()
        return {"path": str(self.path)}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.path = Path(state["path"])
        self._finalizer = weakref.finalize(self, shutil.rmtree, str(self.path), True)


def read_block(
    path: str | os.PathLike[str], n_robots: int, pairs: tuple[str, ...] = PAIRS
) -> tuple[Array, dict[str, Array]]:
    """One timeline block file, only the columns asked for (the designer's scrubbing reads back one block).

    Args:
        path: a ``block-*.parquet`` file of a record's ``timeline.parquet/``.
        n_robots: robots per step.
        pairs: which (x, y) pairs to read, names from ``PAIRS``.

    Returns:
        t (K,), s, and for each pair asked for a (K, N, 2) array.
    """
    import pyarrow.parquet as pq

    index = {name: i for i, name in enumerate(PAIRS)}
    columns = ["t"] + [TIMELINE_COLUMNS[3 + 2 * index[p] + a] for p in pairs for a in (0, 1)]
    table = pq.read_table(path, columns=columns)
    found = (table.schema.metadata or {}).get(b"massgame.format", b"").decode()
    if found != RECORD_FORMAT:
        raise RecordError(f"{path}: format {found or 'missing'!r}, expected {RECORD_FORMAT!r}")
    k = table.num_rows // max(n_robots, 1)
    out = {p: np.stack([table.column(columns[1 + 2 * i]).to_numpy(), table.column(columns[2 + 2 * i]).to_numpy()],
                       axis=-1).reshape(k, n_robots, 2) for i, p in enumerate(pairs)}  # fmt: skip
    return table.column("t").to_numpy()[::max(n_robots, 1)].copy(), out


def block_steps(path: str | os.PathLike[str], n_robots: int) -> int:
    """The control steps a timeline block file holds (from its Parquet footer, without reading the rows)."""
    import pyarrow.parquet as pq

    return pq.ParquetFile(path).metadata.num_rows // max(n_robots, 1)
