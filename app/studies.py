"""The designer's studies (Robustness, Tune, Repair) in one pool of worker processes for the whole server.

Before, every panel of every browser tab made a pool of its own (two tabs of Robustness ran 4 workers
at full CPU on 2 cores), a study's work was not counted, its runs had no wall-clock bound, and Cancel
waited for the runs under way. Now:

- ``StudyPool`` holds one ``core.studies.pool.WorkerPool`` of ``Settings.study_workers`` processes
  (started by the server's forkserver, ``app.workers``), which every study of every tab shares.
- A study counts its work before it starts (``StudyPool.refusal``, ``core.studies.work``: each run
  within ``api_max_work`` and ``api_max_step_work``, all of them within ``study_max_work``).
- Each study gets a ``Study``: its view of the pool, handed to ``core.studies.runner.open_runner`` (or
  ``repair``) as ``pool``. ``Study.cancel`` kills the processes running its tasks at once and drops its
  queued ones; the other studies go on.
- Each task runs under ``run_time_limit`` (``Bounded``): a task that reaches it raises
  ``RunTimeLimit`` in the worker, and the study stops saying so.
- A worker ends with the server, however the server ends (``core.studies.lifeline``), and ignores
  Ctrl-C (the pool's own rule).
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Sequence
from concurrent.futures import Future
from typing import Any

from app import workers
from app.settings import RUN_TIME_LIMIT, Settings
from core.model.scenario import Scenario
from core.studies import lifeline, work
from core.studies.pool import StudyCancelled, WorkerPool
from core.studies.runner import Batched


class RunTimeLimit(Exception):
    """A task of a study ran longer than ``run_time_limit``: it was stopped in its worker."""


class StudyRefused(Exception):
    """The study cannot start: too much work (``refusal`` names the limit) or the server is stopping."""

    def __init__(self, message: str, refusal: work.Refusal | None = None) -> None:
        super().__init__(message)
        self.refusal = refusal


_WATCHED: int | None = None  # the owner this worker process watches (one lifeline per process)


def _over_time(signum, frame) -> None:
    raise RunTimeLimit(_LIMIT_MESSAGE)


_LIMIT_MESSAGE = ""


class Bounded:
    """A study's task as the server's pool runs it: within ``time_limit`` s, in a worker that ends with
    process ``owner``. Picklable (a module-level class holding a picklable task)."""

    def __init__(self, task: Any, owner: int, time_limit: float | None) -> None:
        self.task, self.owner, self.time_limit = task, owner, time_limit

    def __call__(self, *args: Any) -> Any:
        global _WATCHED, _LIMIT_MESSAGE
        if _WATCHED != self.owner:
            lifeline.watch(self.owner)
            _WATCHED = self.owner
        if not self.time_limit:
            return self.task(*args)
        # SIGALRM in the worker's main thread, which runs the task: the run stops between two bytecodes.
        # A batch (``core.studies.runner.Batched``: its runs stepped as one swarm) has the bound of its runs.
        runs = len(args[1]) if isinstance(self.task, Batched) and len(args) > 1 else 1
        what = "a run" if runs == 1 else f"a batch of {runs} runs"
        _LIMIT_MESSAGE = f"{what} of the study took over {runs * self.time_limit:g} s (run_time_limit) and was stopped"
        previous = signal.signal(signal.SIGALRM, _over_time)
        signal.setitimer(signal.ITIMER_REAL, runs * self.time_limit)
        try:
            return self.task(*args)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
            signal.signal(signal.SIGALRM, previous)


class Study:
    """One study's view of the server's pool: what ``core.studies.runner.LocalRunner`` needs of a
    ``WorkerPool`` (``size``, ``submit``, ``cancel``), every task tagged as this study's and bounded."""

    def __init__(self, pool: WorkerPool, time_limit: float | None, on_end) -> None:
        self._pool, self._time_limit, self._on_end = pool, time_limit, on_end
        self.size = pool.size
        self.cancelled = threading.Event()

    def submit(self, fn: Any, *args: Any, owner: object = None) -> Future:
        if self.cancelled.is_set():  # a runner that goes on submitting after Cancel starts nothing more
            raise StudyCancelled("the study was cancelled")
        return self._pool.submit(Bounded(fn, os.getpid(), self._time_limit), *args, owner=self)

    def cancel(self, owner: object = None) -> int:
        """Kill this study's running workers now and drop its queued tasks; the number killed."""
        return self._pool.cancel(self)

    def stop(self) -> int:
        """Cancel asked for by the person (or the server's stop): ``cancelled`` set, then ``cancel``."""
        self.cancelled.set()
        return self.cancel()

    def close(self) -> None:
        """The study has ended: what is left of it cancelled, and it is no longer one of the pool's."""
        self.cancel()
        self._on_end(self)


class StudyPool:
    """The server's one pool for the designer's studies, and the limits they are held to.

    Args:
        size: worker processes (``Settings.study_workers``).
        limits: the work limits (``Settings.work_limits``).
        time_limit: wall-clock bound of each run of a study, s (``Settings.run_time_limit``; None: none).
        context: the start method; default the server's forkserver (``app.workers``).
    """

    def __init__(
        self, size: int, limits: work.WorkLimits, time_limit: float | None, context: str | None = None
    ) -> None:
        self.size, self.limits, self.time_limit = size, limits, time_limit
        self._context = context
        self._pool: WorkerPool | None = None
        self._studies: set[Study] = set()
        self._lock = threading.Lock()
        self._closed = False

    @classmethod
    def from_settings(cls, settings: Settings) -> StudyPool:
        return cls(settings.study_workers, settings.work_limits, settings.run_time_limit)

    def refusal(self, runs: Sequence[Scenario], what: str) -> work.Refusal | None:
        """Why a study of these runs (one program per run) may not start, or None."""
        return work.check_study(runs, self.limits, what)

    def study(self) -> Study:
        """A new study's handle (StudyRefused once the server is stopping)."""
        with self._lock:
            if self._closed:
                raise StudyRefused("the server is stopping")
            if self._pool is None:
                if self._context is None:
                    workers.context()  # the forkserver with the server's preload set
                self._pool = WorkerPool(self.size, context=self._context or "forkserver")
            study = Study(self._pool, self.time_limit, self._ended)
            self._studies.add(study)
        return study

    def _ended(self, study: Study) -> None:
        with self._lock:
            self._studies.discard(study)

    @property
    def pids(self) -> list[int]:
        """The worker processes alive now."""
        pool = self._pool
        return [] if pool is None else pool.pids

    def close(self) -> None:
        """Stop every study (its workers killed now) and the pool's idle workers (a second call does nothing)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            studies, pool = list(self._studies), self._pool
        for study in studies:
            study.stop()
        if pool is not None:
            pool.close()


def default_pool() -> StudyPool:
    """A pool with the default settings (a designer made without a server, as some tests do)."""
    settings = Settings()
    return StudyPool(settings.study_workers, settings.work_limits, RUN_TIME_LIMIT)
