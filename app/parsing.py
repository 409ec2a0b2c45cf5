"""Request bodies read as scenarios (and checked) in worker processes that can be stopped.

Reading a scenario can take long however its size is bounded (thousands of groups with Delaunay
graphs: 17 s for 4.6 MB; text shapes before their cost was counted: minutes), and a thread cannot be
stopped: two ``POST /api/check`` whose clients had gone on waiting kept burning CPU, left every route
with a body without an answer for 40 s and more, and held the server 140 s past Ctrl-C. So each body is
read in one of ``size`` worker processes (started by forkserver, like the run workers), and the server
only waits for the answer, looking at its client every POLL_S: a worker whose client has gone, whose
reading takes over ``time_limit``, or whose server is stopping is killed at once and replaced when next
needed. A body that finds every worker busy waits at most ``wait_limit`` for one, then is answered 429.
A worker idle for IDLE_S ends (so that apps built and dropped, as tests do, leave no process), and every
worker ends with the server, however it ends (``core.studies.lifeline``).
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import threading
import time
from collections.abc import Awaitable, Callable
from typing import Any

import anyio
import anyio.to_thread

from app import workers
from core.checks import forecast
from core.errors import ScenarioError
from core.files import scenario_file
from core.studies import lifeline

PARSE_WAIT = 5.0
"""Seconds a body waits for a free worker before it is answered 429 (retry)."""
POLL_S = 0.1
"""Seconds between looks at a waiting request's client."""
IDLE_S = 60.0
"""Seconds a worker waits for work before it ends."""


class ParseRefused(Exception):
    """The body was not read: ``status`` (413 too slow, 429 busy, 499 client gone) and a sentence."""

    def __init__(self, status: int, message: str, limit: str | None = None) -> None:
        super().__init__(message)
        self.status, self.message, self.limit = status, message, limit


def parse(body: bytes, source: str) -> Any:
    """The body as a ``Scenario`` (ScenarioError with the problems otherwise)."""
    return scenario_file.parse_scenario(body, source)


def parse_and_check(body: bytes, source: str) -> dict[str, Any]:
    """The body read and given the static checks and the crossing forecast
    (``core.checks.forecast.checks_before_run``): ``{"ok": no violation, "flags": [...]}``."""
    flags = forecast.checks_before_run(scenario_file.parse_scenario(body, source))
    return {"ok": not any(f.severity == "violation" for f in flags), "flags": [f.as_dict() for f in flags]}


def _serve(conn, owner: int) -> None:
    """A worker: read (task, args) from ``conn``, send back ("ok", result), ("invalid", problems, source)
    or ("failed", sentence), until the server closes the pipe or nothing comes for IDLE_S."""
    lifeline.worker_init(owner)
    try:
        while conn.poll(IDLE_S):
            task, args = conn.recv()
            try:
                answer: tuple = ("ok", task(*args))
            except ScenarioError as err:  # its own pickling would lose the problems: send their parts
                answer = ("invalid", err.problems, err.source)
            except Exception as err:  # noqa: BLE001 - a bug in reading: a 500 that says what, not a dead worker
                answer = ("failed", f"{type(err).__name__}: {err}")
            conn.send(answer)
    except (EOFError, OSError, KeyboardInterrupt):
        pass


class _Worker:
    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child, os.getpid()), daemon=True, name="massgame-parse")
        self.process.start()
        child.close()

    def kill(self) -> None:
        with contextlib.suppress(Exception):
            self.process.kill()
        with contextlib.suppress(Exception):
            self.conn.close()

    def reap(self) -> None:
        """Wait for the process to be gone (after kill or close), so it leaves no zombie."""
        with contextlib.suppress(Exception):
            self.process.join(5.0)


class ParsePool:
    """Scenario bodies read (and checked) in ``size`` stoppable worker processes.

    Args:
        size: bodies read at once (``Settings.parse_workers``). A body at MAX_FILE_BYTES takes about 1 s
            and 300 MB while it is decoded, so this bounds the memory of reading, not only its processes.
        workers: ``"process"`` (worker processes, the default) or ``"thread"`` (read in the server's
            threads: nothing can stop them; for comparisons only).
        time_limit: seconds a body may take, s (``Settings.parse_time_limit``; None: no bound); then its
            worker is killed and the answer is 413.
        wait_limit: seconds a body waits for a free worker, s.
    """

    def __init__(
        self,
        size: int,
        workers: str,
        time_limit: float | None,
        wait_limit: float = PARSE_WAIT,
    ) -> None:
        self.size, self.mode, self.time_limit, self.wait_limit = size, workers, time_limit, wait_limit
        self._idle: list[_Worker] = []
        self._busy: set[_Worker] = set()
        self._lock = threading.Lock()
        self._free: tuple[asyncio.AbstractEventLoop, asyncio.Semaphore] | None = None  # made on the first body
        self._limiter: anyio.CapacityLimiter | None = None  # the same, for thread mode
        self._stopped = False

    @property
    def busy(self) -> int:
        with self._lock:
            return len(self._busy)

    def processes(self) -> list[int]:
        """The pids of the worker processes alive now."""
        with self._lock:
            every = [*self._idle, *self._busy]
        return [w.process.pid for w in every if w.process.is_alive()]

    async def call(self, task: Callable[..., Any], *args: Any, gone: Callable[[], Awaitable[bool]]) -> Any:
        """``task(*args)`` in a worker; ``gone()`` says whether the client has left. Raises ParseRefused,
        ScenarioError (the body is invalid) or RuntimeError (the worker failed)."""
        if self.mode == "thread":
            if self._limiter is None:
                self._limiter = anyio.CapacityLimiter(self.size)
            return await anyio.to_thread.run_sync(task, *args, limiter=self._limiter)
        loop = asyncio.get_running_loop()
        if self._free is None or self._free[0] is not loop:  # one per event loop (a test client makes several)
            self._free = (loop, asyncio.Semaphore(self.size))
        free = self._free[1]
        try:
            await asyncio.wait_for(free.acquire(), self.wait_limit)
        except TimeoutError:
            raise ParseRefused(
                429, f"busy: {self.size} scenarios are being read (parse_workers); retry in a moment", "parse_workers"
            ) from None
        try:
            answer = await self._run(task, args, gone)
        finally:
            free.release()
        if answer[0] == "invalid":
            raise ScenarioError(answer[1], answer[2])
        if answer[0] == "failed":
            raise RuntimeError(answer[1])
        return answer[1]

    async def _run(self, task, args, gone) -> tuple:
        loop = asyncio.get_running_loop()
        for attempt in range(2):  # a worker that ended idle as the task came is replaced once
            worker = await loop.run_in_executor(None, self._take)  # starting one takes a moment: off the loop
            try:
                worker.conn.send((task, args))
                result = loop.run_in_executor(None, worker.conn.recv)
            except (OSError, EOFError, ValueError):
                self._drop(worker)
                continue
            start = time.monotonic()
            try:
                while True:
                    done, _ = await asyncio.wait({result}, timeout=POLL_S)
                    if done:
                        break
                    if self.time_limit is not None and time.monotonic() - start > self.time_limit:
                        raise ParseRefused(413, f"too much work: reading and checking the scenario took over "
                                           f"{self.time_limit:g} s, the limit parse_time_limit; fewer groups or "
                                           "robots, or the command line", "parse_time_limit")  # fmt: skip
                    if await gone():
                        raise ParseRefused(499, "the client went away; its scenario was not read")
            except BaseException:  # refused, cancelled (the server stops): the worker is killed, not waited for
                self._drop(worker)
                raise
            try:
                answer = result.result()
            except (EOFError, OSError):  # the worker died (killed, out of memory, idle end)
                self._drop(worker)
                if attempt == 0 and time.monotonic() - start < POLL_S * 5:
                    continue
                raise RuntimeError("the worker reading the scenario ended before it answered") from None
            self._give_back(worker)
            return answer
        raise RuntimeError("no worker could read the scenario")

    def _take(self) -> _Worker:
        """An idle worker, else a new one (in a thread of the server's: starting one blocks)."""
        with self._lock:
            while self._idle:
                worker = self._idle.pop()
                if worker.process.is_alive():
                    self._busy.add(worker)
                    return worker
                _reap_later(worker)
            if self._stopped:
                raise ParseRefused(503, "the server is stopping")
        worker = _Worker(workers.context())
        with self._lock:
            if self._stopped:
                worker.kill()
                raise ParseRefused(503, "the server is stopping")
            self._busy.add(worker)
        return worker

    def warm(self) -> None:
        """Start the workers now, in the background, so that the first body does not wait for them (at the
        app's start: after a ``shutdown``, as a test client's next start, bodies are read again)."""
        with self._lock:
            self._stopped = False

        def start() -> None:
            started = []
            with contextlib.suppress(ParseRefused):
                for _ in range(self.size):
                    started.append(self._take())
            for worker in started:
                self._give_back(worker)

        if self.mode == "process":
            threading.Thread(target=start, name="massgame-parse-warm", daemon=True).start()

    def _give_back(self, worker: _Worker) -> None:
        with self._lock:
            self._busy.discard(worker)
            if self._stopped:
                worker.kill()
            else:
                self._idle.append(worker)

    def _drop(self, worker: _Worker) -> None:
        worker.kill()
        with self._lock:
            self._busy.discard(worker)
        _reap_later(worker)

    def shutdown(self) -> None:
        """Kill every worker (a reading in progress ends at once with 503)."""
        with self._lock:
            self._stopped = True
            every, self._idle = [*self._idle, *self._busy], []
        for worker in every:
            worker.kill()
        for worker in every:
            worker.reap()


def _reap_later(worker: _Worker) -> None:
    threading.Thread(target=worker.reap, daemon=True, name="massgame-parse-reap").start()
