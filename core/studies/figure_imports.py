"""A study's figure imports begun on a core its runs leave free, not after its last run.

A study command draws its figures (``robustness.plot_margins``, ``sweep.plot``) once every run is in, and
importing matplotlib's ``Figure`` and Agg canvas is most of that (about 0.25 s of CPU against 0.1-0.25 s of
drawing). While the runs step, every core is busy with a worker; once fewer of the study's tasks are left
than it has workers, a core idles until the last ends: the import is done there, in a thread of the study's
process, instead of after the last run, when it would be serial. Importing while every worker still steps
gains nothing (measured, issue 25's stop 34: both cores were busy), so it does not begin before.
"""

from __future__ import annotations

import importlib
import threading
from collections.abc import Hashable, Sequence

from core.studies.runner import make_chunks

FIGURE_MODULES = ("matplotlib.figure", "matplotlib.backends.backend_agg")
"""What the figures import: ``Figure`` and the Agg canvas (no pyplot)."""


def import_figure_modules() -> None:
    """Import ``FIGURE_MODULES``; an error is left to the figure that imports them again (and reports it)."""
    for name in FIGURE_MODULES:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 - the plot's own import raises it where it can be reported
            return


class FigureImports:
    """Begins ``FIGURE_MODULES``' import in a thread once a worker of the study has no task left.

    The runner hands the runs out as chunks (``core.studies.runner.make_chunks``, one run each for
    ``batch`` 1), at most ``window`` in flight: a worker is idle for good once fewer than ``window`` chunks
    are unfinished. ``finished`` is told each run as its result comes.

    Args:
        keys: the runs' keys, in the order the runner is given them (hashable: a run's index, a combination's key).
        batch: the runs a chunk at most, as given to ``Runner.results`` (1: one run a task).
        window: the runner's tasks in flight at most (its workers).
        at_once: begin now (the runs step elsewhere: a Dask cluster), not when a worker is idle.
    """

    def __init__(self, keys: Sequence[Hashable], batch: int, window: int, *, at_once: bool = False) -> None:
        chunks = make_chunks(list(keys), batch, window) if batch > 1 else [[k] for k in keys]
        self._chunk_of = {key: i for i, chunk in enumerate(chunks) for key in chunk}
        self._left = [len(chunk) for chunk in chunks]
        self._unfinished = len(chunks)
        self._window = max(window, 1)
        self._thread: threading.Thread | None = None
        if at_once or self._unfinished < self._window:
            self.begin()

    @property
    def begun(self) -> bool:
        return self._thread is not None

    def finished(self, key: Hashable) -> None:
        """Run ``key``'s result has come; the import begins if a worker now has no task left."""
        i = self._chunk_of.get(key)
        if i is not None and self._left[i] > 0:
            self._left[i] -= 1
            self._unfinished -= self._left[i] == 0
        if self._unfinished < self._window:
            self.begin()

    def begin(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=import_figure_modules, name="massgame-figure-imports", daemon=True)
            self._thread.start()

    def wait(self) -> None:
        """Before drawing: the import begun, if any, is done (the figure's own import then finds the modules
        loaded; none of them is half-imported by two threads at once)."""
        if self._thread is not None:
            self._thread.join()
