"""Finished runs kept in memory by id, for the REST API and the designer's downloads."""

from __future__ import annotations

import collections
import threading
import uuid
from typing import Any

from core import export
from core.run import Run
from core.summary import summarize


class RunStore:
    """The newest runs (at most ``capacity``), each with its summary; the timeline is built on demand.

    Args:
        capacity: how many runs to keep; the oldest is dropped first.
    """

    def __init__(self, capacity: int = 16) -> None:
        self.capacity = capacity
        self._runs: collections.OrderedDict[str, tuple[Run, dict[str, Any]]] = collections.OrderedDict()
        self._lock = threading.Lock()

    def add(self, run: Run, summary: dict[str, Any] | None = None, *, run_id: str | None = None) -> str:
        run_id = run_id or uuid.uuid4().hex[:12]
        summary = summary if summary is not None else summarize(run)
        with self._lock:
            self._runs[run_id] = (run, summary)
            while len(self._runs) > self.capacity:
                self._runs.popitem(last=False)
        return run_id

    def summary(self, run_id: str) -> dict[str, Any] | None:
        with self._lock:
            item = self._runs.get(run_id)
        return item[1] if item else None

    def timeline(self, run_id: str) -> str | None:
        with self._lock:
            item = self._runs.get(run_id)
        return export.timeline_csv(item[0]) if item else None
