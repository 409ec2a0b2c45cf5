"""Finished runs kept in memory by id, for the REST API, within a byte budget."""

from __future__ import annotations

import collections
import threading
import uuid
from typing import Any

import numpy as np

from core.checks.summary import summarize
from core.results.run import Run


def run_nbytes(run: Run) -> int:
    """Bytes a kept run costs: its record on disk (``timeline.parquet/`` and the rest, in a temporary
    folder removed when the run is dropped) plus the arrays it holds in memory (per-state measurements)
    and its swarm's."""
    total = run.record.disk_bytes() if run.record_path is not None else 0
    for obj in (run, run.swarm):
        for value in vars(obj).values():
            if isinstance(value, np.ndarray):
                total += value.nbytes
    lap = run.swarm.laplacian
    return total + sum(getattr(lap, a).nbytes for a in ("data", "indices", "indptr") if hasattr(lap, a))


class RunStore:
    """The newest runs whose arrays fit in ``max_bytes``, each with its summary; the oldest is dropped first.

    Args:
        max_bytes: budget of the kept runs (``run_nbytes``: their records on disk and their arrays in
            memory), bytes. A dropped run's temporary record is removed.
    """

    def __init__(self, max_bytes: int = 512 * 1024 * 1024) -> None:
        self.max_bytes = max_bytes
        self._runs: collections.OrderedDict[str, tuple[Run, dict[str, Any], int]] = collections.OrderedDict()
        self._bytes = 0
        self._lock = threading.Lock()

    @property
    def nbytes(self) -> int:
        """Bytes held by the kept runs."""
        return self._bytes

    def __len__(self) -> int:
        return len(self._runs)

    def add(self, run: Run, summary: dict[str, Any] | None = None, *, run_id: str | None = None) -> str | None:
        """Keep a run; its id, or None when it alone is larger than the whole budget (then nothing is dropped)."""
        size = run_nbytes(run)
        if size > self.max_bytes:
            return None
        run_id = run_id or uuid.uuid4().hex[:12]
        summary = summary if summary is not None else summarize(run)
        with self._lock:
            old = self._runs.pop(run_id, None)
            if old is not None:
                self._bytes -= old[2]
                if old[0] is not run:
                    old[0].close()
            while self._runs and self._bytes + size > self.max_bytes:
                _, (gone, _, dropped) = self._runs.popitem(last=False)
                self._bytes -= dropped
                gone.close()
            self._runs[run_id] = (run, summary, size)
            self._bytes += size
        return run_id

    def get(self, run_id: str) -> Run | None:
        with self._lock:
            item = self._runs.get(run_id)
        return item[0] if item else None

    def summary(self, run_id: str) -> dict[str, Any] | None:
        with self._lock:
            item = self._runs.get(run_id)
        return item[1] if item else None

    def too_large(self, run: Run) -> str:
        """The sentence for a run larger than the budget."""
        return (
            f"the run is not kept on the server: its record and arrays take {run_nbytes(run) / 2**20:.1f} MB, over the "
            f"{self.max_bytes / 2**20:.0f} MB kept for finished runs (the summary is in this answer; use the "
            "command line `massgame simulate` for its timeline)"
        )
