"""The frames of one run for the time slider, in bounded memory: the newest in memory, older ones
read back from the run's record on disk (``core.results.record``, the same Parquet record ``massgame
simulate`` writes).

The positions, velocities and desired positions of a frame (48 bytes a robot) are kept in chunks
of ``CHUNK_BYTES`` (numpy arrays big enough that freeing one gives its pages back to the system);
once the chunks pass the budget, the oldest chunk whose frames all sit in a whole block on disk is
dropped. Scrubbing to a dropped frame reads its block back (one block is cached). The per-frame
measurements the plots draw (t, mix-up per group, minimum distance, tracking error: a few numbers
a frame) stay in memory for the whole run.
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt

from core.results import record as core_record

Array = npt.NDArray[np.float64]
HISTORY_BUDGET_MB = 64.0
"""MB of frames (positions, velocities, desired positions) a run keeps in memory; older frames are
read back from the run record. The newest chunk and the frames whose block is not on disk yet are
kept whatever the budget (a block is at most ``core.results.record.BLOCK_ROWS`` robot-steps)."""
CHUNK_BYTES = 4 << 20
"""Bytes per chunk of frames in memory (at least one frame)."""
_PAIRS = ("z", "v", "z_d")


@dataclasses.dataclass(frozen=True)
class Frame:
    """One computed state, as the view shows it."""

    k: int
    t: float
    z: Array
    v: Array
    z_d: Array
    mixup_per_group: Array
    min_distance: float
    tracking_error: float


class FrameHistory(Sequence[Frame]):
    """The frames of one run, in step order: ``len``, indexing, ``at`` and ``series``.

    Thread-safe: the run's worker appends while the render thread and the panels read.

    Args:
        n_robots: N, robots per frame.
        n_groups: groups (columns of the mix-up series).
        record: the run's record folder, where frames older than the budget are read back from
            (None: none yet, every frame stays in memory; the run's worker sets it when it starts).
        budget_mb: MB of frames kept in memory (``HISTORY_BUDGET_MB``).
    """

    def __init__(self, n_robots: int = 0, n_groups: int = 0, record: Path | None = None,
                 budget_mb: float = HISTORY_BUDGET_MB) -> None:  # fmt: skip
        self.n_robots = n_robots
        self.n_groups = n_groups
        self.record = Path(record) if record is not None else None
        self.budget_bytes = int(budget_mb * 1e6)
        self._lock = threading.Lock()
        self._frame_bytes = max(3 * n_robots * 2 * 8, 1)
        self._per_chunk = max(1, CHUNK_BYTES // self._frame_bytes)
        self._chunks: dict[int, Array] = {}  # chunk c -> (C, 3, N, 2): frames c C .. c C + C - 1
        self._t: list[float] = []
        self._mix: list[Array] = []
        self._dist: list[float] = []
        self._track: list[float] = []
        self._files: list[tuple[int, int, Path]] = []  # (first step, steps, block file) on disk
        self._on_disk = 0  # steps 0 .. _on_disk - 1 are in whole blocks on disk
        self._cache: tuple[int, Array] | None = None  # (first step, (K, 3, N, 2)) of the block read last
        self.disk_reads = 0
        self.closed = False

    # -- writing (the run's worker) -------------------------------------------------------------

    def append(self, frame: Frame) -> None:
        with self._lock:
            if self.closed:
                return
            k = len(self._t)
            if frame.k != k:
                raise ValueError(f"frame {frame.k} appended after {k} frames: frames come in step order")
            c, row = divmod(k, self._per_chunk)
            chunk = self._chunks.get(c)
            if chunk is None:
                chunk = self._chunks[c] = np.empty((self._per_chunk, 3, self.n_robots, 2))
            chunk[row, 0], chunk[row, 1], chunk[row, 2] = frame.z, frame.v, frame.z_d
            self._t.append(float(frame.t))
            self._mix.append(np.asarray(frame.mixup_per_group, dtype=np.float64))
            self._dist.append(float(frame.min_distance))
            self._track.append(float(frame.tracking_error))
            self._evict()

    def trim(self) -> None:
        """Drop what is over the budget now that more blocks may be on disk (the run has ended)."""
        with self._lock:
            if not self.closed:
                self._scan()
                self._evict()

    def _evict(self) -> None:
        if self.record is None:
            return
        while len(self._chunks) > 1 and len(self._chunks) * self._per_chunk * self._frame_bytes > self.budget_bytes:
            oldest = min(self._chunks)
            end = (oldest + 1) * self._per_chunk
            if end > self._on_disk:
                self._scan()
                if end > self._on_disk:
                    return  # its block is not written yet: keep it until it is
            del self._chunks[oldest]

    def _scan(self) -> None:
        """Take note of the block files written since the last look."""
        if self.record is None:
            return
        folder = self.record / core_record.TIMELINE_DIR
        files = sorted(folder.glob("block-*.parquet")) if folder.is_dir() else []
        for f in files[len(self._files) :]:
            steps = core_record.block_steps(f, self.n_robots)
            self._files.append((self._on_disk, steps, f))
            self._on_disk += steps

    # -- reading ----------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self._t)

    def __getitem__(self, k):  # type: ignore[override]
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        n = len(self)
        if k < 0:
            k += n
        if not 0 <= k < n:
            raise IndexError(f"frame {k} of {n}")
        frame = self._frame(k)
        if frame is None:
            raise IndexError(f"frame {k}: the history was closed")
        return frame

    def __iter__(self) -> Iterator[Frame]:
        for k in range(len(self)):
            frame = self._frame(k)
            if frame is None:
                return
            yield frame

    def at(self, k: int | None) -> Frame | None:
        """Frame k, clamped to what is computed (None: the newest); None when nothing is."""
        n = len(self)
        if not n:
            return None
        return self._frame(n - 1 if k is None else max(0, min(k, n - 1)))

    @property
    def t_end(self) -> float:
        """Time of the newest frame, s (0 when there is none)."""
        t = self._t
        return t[-1] if t else 0.0

    def series(self, n_groups: int) -> tuple[Array, Array, Array, Array]:
        """(t (S,), mix-up per group (S, n), min distance (S,), tracking error (S,)) of every frame."""
        with self._lock:
            n = len(self._t)
            if not n:
                return np.zeros(0), np.zeros((0, n_groups)), np.zeros(0), np.zeros(0)
            return (np.array(self._t), np.array(self._mix[:n]).reshape(-1, n_groups), np.array(self._dist[:n]),
                    np.array(self._track[:n]))  # fmt: skip

    def _frame(self, k: int) -> Frame | None:
        with self._lock:
            if self.closed or k >= len(self._t):
                return None
            c, row = divmod(k, self._per_chunk)
            chunk = self._chunks.get(c)
            if chunk is not None:
                data = chunk[row]
            else:
                data = self._from_disk(k)
                if data is None:
                    return None
            return Frame(k, self._t[k], data[0].copy(), data[1].copy(), data[2].copy(), self._mix[k], self._dist[k],
                         self._track[k])  # fmt: skip

    def _from_disk(self, k: int) -> Array | None:
        """(3, N, 2) z, v, z_d of frame k from its block on disk (the block is cached)."""
        if self._cache is not None and 0 <= k - self._cache[0] < len(self._cache[1]):
            return self._cache[1][k - self._cache[0]]
        if k >= self._on_disk:
            self._scan()
        for k0, steps, path in self._files:
            if k0 <= k < k0 + steps:
                self._cache = None
                _, pairs = core_record.read_block(path, self.n_robots, _PAIRS)
                self._cache = (k0, np.stack([pairs[p] for p in _PAIRS], axis=1))
                del pairs
                give_back_memory(trim=False)
                self.disk_reads += 1
                return self._cache[1][k - k0]
        return None

    # -- accounting ---------------------------------------------------------------------------------

    @property
    def memory_bytes(self) -> int:
        """Bytes of frames held in memory: the chunks and the cached block (the measurements, a few
        numbers a frame, not counted)."""
        with self._lock:
            cached = self._cache[1].nbytes if self._cache is not None else 0
            return sum(c.nbytes for c in self._chunks.values()) + cached

    @property
    def in_memory(self) -> int:
        """Frames whose positions are held in memory."""
        with self._lock:
            return min(len(self._chunks) * self._per_chunk, len(self._t))

    def close(self) -> None:
        """Free the frames (the run was dropped); the history reads as empty from now on."""
        with self._lock:
            self.closed = True
            self._chunks.clear()
            self._cache = None
            self._t, self._mix, self._dist, self._track = [], [], [], []
            self._files, self._on_disk = [], 0


def give_back_memory(*, trim: bool = True) -> None:
    """Hand freed memory back to the system: pyarrow's pool keeps what a block read used, and glibc
    keeps freed chunks below its (moving) mmap threshold in the heap until ``malloc_trim``."""
    import pyarrow as pa

    pa.default_memory_pool().release_unused()
    if trim:
        import ctypes
        import ctypes.util

        name = ctypes.util.find_library("c")
        libc = ctypes.CDLL(name) if name else None
        if libc is not None and hasattr(libc, "malloc_trim"):
            libc.malloc_trim(0)
