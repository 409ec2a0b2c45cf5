"""One runner for every study (sweep, robustness, repair): its runs in worker processes, in this process
or on a Dask cluster, handed back as they finish; a cancel ends the study's runs at once.

``Runner`` is one study's view of where its tasks run: ``LocalRunner`` (a ``core.studies.pool.WorkerPool``,
its own or one shared with other studies, such as the server's, with at most ``workers`` of the study's
tasks in flight), ``InlineRunner`` (this process, one at a time) or ``DaskRunner`` (an existing Dask
distributed scheduler). ``open_runner`` picks one.
"""

from __future__ import annotations

import collections
import os
from collections.abc import Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, wait
from typing import Any

from core.studies.pool import RemoteTraceback, StudyCancelled, Task, WorkerDied, WorkerPool


class RunnerError(ValueError):
    """A study cannot run where it was asked to (Dask asked for but not installed)."""


# ------------------------------------------------------------------------------------ a study's runner


class Runner:
    """Where one study's tasks run. ``window`` is how many of them are worth having in flight at once."""

    window: int = 1

    def submit(self, fn: Task, *args: Any) -> Any:
        """Start ``fn(*args)``; a future (``concurrent.futures.Future``, or Dask's)."""
        raise NotImplementedError

    def wait_any(self, futures: set[Any], timeout: float | None) -> set[Any]:
        """The futures of ``futures`` that are done, waiting up to ``timeout`` s for the first."""
        done, _ = wait(futures, timeout=timeout, return_when=FIRST_COMPLETED)
        return set(done)

    def cancel(self) -> None:
        """End this study's tasks now: the queued ones never start, the running ones are stopped."""

    def close(self) -> None:
        """Release what the runner holds (its own pool, its client); runs still going are cancelled."""

    def results(self, task: Task, document: Any, items: Iterable[Any], *, batch: int = 1) -> Iterator[Any]:
        """``task(document, item)`` for every item, as they finish, at most ``window`` in flight.

        With ``batch`` > 1, the items go in chunks of up to ``batch`` to ``task.batch(document, chunk)``
        (each chunk one task: its runs stepped as one swarm, ``core.sim.batch``), and the chunk's results
        come back one by one; chunks are made so that every worker gets one when there are fewer items.

        Closing the iterator early (a consumer that stops, Ctrl-C) cancels the tasks still going.
        """
        if batch > 1 and hasattr(task, "batch"):
            chunks = make_chunks(list(items), batch, self.window)
            for results in self.results(Batched(task), document, chunks):
                yield from results
            return
        todo = collections.deque(items)
        pending: set[Any] = set()
        finished = False
        try:
            while todo or pending:
                while todo and len(pending) < self.window:
                    pending.add(self.submit(task, document, todo.popleft()))
                for future in self.wait_any(pending, None):
                    pending.discard(future)
                    yield future.result()
            finished = True
        finally:
            if not finished:
                self.cancel()

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Batched:
    """A task's ``batch`` method as a picklable task of its own: ``Batched(task)(document, chunk)``."""

    def __init__(self, task: Any) -> None:
        self.task = task

    def __call__(self, document: Any, chunk: list[Any]) -> list[Any]:
        return self.task.batch(document, chunk)


def make_chunks(items: list[Any], batch: int, window: int) -> list[list[Any]]:
    """The items in chunks of at most ``batch``, as even as can be, at least ``window`` chunks when there are
    as many items (so that every worker has a batch)."""
    if not items:
        return []
    count = max(-(-len(items) // batch), min(window, len(items)))
    size = -(-len(items) // count)
    return [items[i : i + size] for i in range(0, len(items), size)]


class InlineRunner(Runner):
    """Every task in this process, when it is submitted (no parallelism; nothing to cancel)."""

    def submit(self, fn: Task, *args: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(fn(*args))
        except Exception as err:
            future.set_exception(err)
        return future


class LocalRunner(Runner):
    """Worker processes on this machine: a pool of ``workers`` of the study's own, or ``pool`` shared.

    Args:
        workers: the study's own pool's size; with ``pool``, the most of this study's tasks in flight at
            once (default: the pool's size).
        pool: a pool shared with other studies (the server's), left open by ``close``.
        context: the start method of the study's own pool (``WorkerPool``).
    """

    def __init__(self, workers: int | None = None, *, pool: WorkerPool | None = None, context: str | None = None):
        if pool is None:
            if workers is None:
                raise ValueError("a local runner needs a number of workers or a pool")
            self._pool, self._own = WorkerPool(workers, context=context), True
        else:
            self._pool, self._own = pool, False
        self.window = max(1, workers if workers is not None else self._pool.size)

    def submit(self, fn: Task, *args: Any) -> Future:
        return self._pool.submit(fn, *args, owner=self)

    def cancel(self) -> None:
        self._pool.cancel(self)

    def close(self) -> None:
        if self._own:
            self._pool.close()
        else:
            self._pool.cancel(self)


class DaskRunner(Runner):
    """An existing Dask distributed scheduler (``--dask ADDRESS``).

    A cancel releases the study's futures, so the scheduler drops what has not run; Dask cannot stop a
    task a worker has begun: it runs to its end there (each verifying run of repair stops at the budget's
    deadline).
    """

    def __init__(self, address: str) -> None:
        try:
            from dask.distributed import Client
        except ImportError as err:
            raise RunnerError("--dask needs dask[distributed]: pip install 'massgame[distributed]'") from err
        self.client = Client(address, timeout="10s")
        self.window = max(2 * sum(self.client.nthreads().values()), 1)
        self._futures: list[Any] = []

    def submit(self, fn: Task, *args: Any) -> Any:
        future = self.client.submit(fn, *args, pure=False)
        self._futures.append(future)
        return future

    def wait_any(self, futures: set[Any], timeout: float | None) -> set[Any]:
        from dask.distributed import wait as dask_wait

        try:
            done, _ = dask_wait(list(futures), timeout=timeout, return_when="FIRST_COMPLETED")
        except TimeoutError:
            return set()
        return set(done)

    def cancel(self) -> None:
        self.client.cancel([f for f in self._futures if not f.done()])

    def close(self) -> None:
        self.client.close()  # its futures are released, so the scheduler drops what has not run


def open_runner(workers: int = 1, *, pool: WorkerPool | None = None, dask: str | None = None) -> Runner:
    """The runner a study asked for: on ``dask`` if given, else on ``pool`` (at most ``workers`` tasks in
    flight), else in a pool of ``workers`` processes of its own; ``workers = 0`` without a pool: in this process."""
    if dask:
        return DaskRunner(dask)
    if pool is not None:
        return LocalRunner(workers if workers > 0 else None, pool=pool)
    if workers <= 0:
        return InlineRunner()
    return LocalRunner(workers)


def cpu_workers(asked: int | None = None) -> int:
    """``asked`` worker processes, or one per core when not asked."""
    return asked or os.cpu_count() or 1


__all__ = [
    "Batched", "DaskRunner", "InlineRunner", "LocalRunner", "RemoteTraceback", "Runner", "RunnerError",
    "StudyCancelled", "WorkerDied", "WorkerPool", "cpu_workers", "make_chunks", "open_runner",
]  # fmt: skip
