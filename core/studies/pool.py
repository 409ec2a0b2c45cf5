"""Worker processes that one study owns or several share, each running one task at a time.

A study's cancel kills the processes that run its tasks, at once (a task keeps nothing but its result,
so nothing is lost that would have been kept) and drops its queued tasks; the pool starts new processes
when it needs them, and the other studies' runs go on. Workers ignore SIGINT: Ctrl-C reaches the whole
process group, and the study (not each worker) answers it, by cancelling. A worker says it is ready once it
ignores SIGINT; one that ends before (a Ctrl-C that reached it while it was starting) is replaced and
its task handed to the new one (``EARLY_TRIES`` times at most), while one that ends after is reported
(``WorkerDied``). A worker watches the process that started it (``core.studies.lifeline``, whatever the
start method) and ends when that process has gone (killed outright, even by SIGKILL, even before the
worker got going): no worker outlives its study or server.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import threading
import traceback
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from core.studies import lifeline

Task = Callable[..., Any]
"""A picklable callable (a module-level function or an instance of a module-level class)."""
KILL_WAIT_S = 5.0
"""How long a cancel waits for a killed worker to be gone, s (SIGKILL: milliseconds in practice)."""
EARLY_TRIES = 3
"""How many times a task goes to a new worker when its worker ended before it was ready (then ``WorkerDied``)."""
READY = b"ready"
"""A worker's first message: SIGINT is ignored from now on (a pickled answer never equals it)."""


class StudyCancelled(Exception):
    """The task's study was cancelled while the task ran: its worker was killed."""


class WorkerDied(RuntimeError):
    """The worker process running the task ended without an answer (killed from outside, out of memory)."""


class RemoteTraceback(Exception):
    """The traceback of an exception raised in a worker (the ``__cause__`` of the exception handed back)."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        self.text = text

    def __str__(self) -> str:
        return self.text


# ------------------------------------------------------------------------------------ the worker side


def _serve(conn: multiprocessing.connection.Connection, owner: int) -> None:
    """A worker of the pool in process ``owner``: send ``READY``, then run each task sent on ``conn`` and send
    back ``("ok", result, "")`` or ``("error", exception, its traceback)``; an empty message or a closed pipe
    ends it, and so does the end of ``owner``.

    The owner's pid, not ``os.getppid()`` here: a forked worker slow to get here may find its parent gone
    already (and itself re-parented), and a forkserver's worker is the forkserver's child.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a forked worker must not run its parent's handler
    lifeline.watch(owner)  # ends this process at once if the owner has ended already
    try:
        conn.send_bytes(READY)  # a SIGINT from now on is ignored; one before has ended this process
    except (BrokenPipeError, OSError):
        return
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not payload:
            return
        try:
            fn, args = pickle.loads(payload)
            answer: tuple[str, Any, str] = ("ok", fn(*args), "")
        except BaseException as err:  # handed back, raised where the result is read
            answer = ("error", err, "".join(traceback.format_exception(err)))
        try:
            data = pickle.dumps(answer, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception as err:  # an unpicklable result or exception: say so, not hang
            text = f"the task's {'result' if answer[0] == 'ok' else 'exception'} cannot be sent back: {err!r}"
            data = pickle.dumps(("error", RuntimeError(text), answer[2]))
        try:
            conn.send_bytes(data)
        except (BrokenPipeError, OSError):
            return


# ------------------------------------------------------------------------------------ the pool


@dataclasses.dataclass
class _Job:
    future: Future
    payload: bytes
    owner: object
    early: int = 0  # how many of its workers ended before they were ready (its future is running since the first)


@dataclasses.dataclass
class _Worker:
    process: Any  # multiprocessing.Process
    conn: multiprocessing.connection.Connection
    job: _Job | None = None
    ready: bool = False  # its READY has been read: SIGINT is ignored, an end from now on is the task's


class WorkerPool:
    """Worker processes shared by the studies that submit to it.

    Processes are started when queued tasks need them, up to ``size``, by the thread that submits (or
    cancels: the killed are replaced when tasks wait), never by the pool's own dispatcher thread, so a
    fork happens where a process pool's would. The dispatcher hands tasks to idle workers and reads
    their answers.

    Args:
        size: worker processes at most, >= 1.
        context: a ``multiprocessing`` start method (``"fork"``, ``"forkserver"``, ``"spawn"``) or None
            for the platform's default.
    """

    def __init__(self, size: int, *, context: str | None = None) -> None:
        if isinstance(size, bool) or not isinstance(size, int) or size < 1:
            raise ValueError(f"a worker pool needs at least 1 process, got {size!r}")
        self.size = size
        self._ctx = multiprocessing.get_context(context)
        self._lock = threading.Lock()
        self._queue: collections.deque[_Job] = collections.deque()
        self._workers: list[_Worker] = []
        self._starting = 0  # processes being started outside the lock
        self._dead: list[_Worker] = []  # killed by a cancel: their pipes are closed by the dispatcher
        self._wake_r, self._wake_w = multiprocessing.Pipe(duplex=False)
        self._thread: threading.Thread | None = None
        self._closed = False

    # -- what studies call

    def submit(self, fn: Task, *args: Any, owner: object = None) -> Future:
        """Queue ``fn(*args)`` for a worker; its future resolves to the result (or raises the task's exception).

        Raises:
            RuntimeError: the pool is closed.
            pickle.PicklingError, TypeError, AttributeError: ``fn`` or an argument cannot be sent.
        """
        payload = pickle.dumps((fn, args), protocol=pickle.HIGHEST_PROTOCOL)
        future: Future = Future()
        with self._lock:
            if self._closed:
                raise RuntimeError("the worker pool is closed")
            self._queue.append(_Job(future, payload, owner))
            if self._thread is None:
                self._thread = threading.Thread(target=self._dispatch_loop, name="massgame-study-pool", daemon=True)
                self._thread.start()
        self._grow()
        self._wake()
        return future

    def cancel(self, owner: object) -> int:
        """Drop ``owner``'s queued tasks and kill the workers running its tasks, now; the number killed.

        Returns once the killed processes are gone. Their futures raise ``StudyCancelled``.
        """
        killed: list[_Worker] = []
        with self._lock:
            dropped = [job for job in self._queue if job.owner is owner]
            self._queue = collections.deque(job for job in self._queue if job.owner is not owner)
            for w in self._workers:
                if w.job is not None and w.job.owner is owner:
                    w.process.kill()
                    killed.append(w)
            self._workers = [w for w in self._workers if w not in killed]
        for job in dropped:  # a task back in the queue after an early end is running: it is told instead
            if not job.future.cancel() and not job.future.done():
                job.future.set_exception(StudyCancelled("the study was cancelled: its task was waiting for a worker"))
        for w in killed:
            w.process.join(KILL_WAIT_S)
            job, w.job = w.job, None
            if job is not None and not job.future.done():
                job.future.set_exception(StudyCancelled("the study was cancelled: its worker was killed"))
        with self._lock:
            self._dead += killed
        self._grow()  # the other studies' queued tasks get workers again
        self._wake()
        return len(killed)

    def close(self) -> None:
        """Cancel everything queued, kill the workers still running a task, stop the idle ones."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            owners = {id(job.owner): job.owner for job in self._queue}
            owners |= {id(w.job.owner): w.job.owner for w in self._workers if w.job is not None}
        for owner in owners.values():
            self.cancel(owner)
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(KILL_WAIT_S)
        with self._lock:
            left = self._workers + self._dead
            self._workers, self._dead = [], []
        for w in left:  # the dispatcher has stopped (or never started): no one else touches them
            if w.process.is_alive():
                with contextlib.suppress(OSError):
                    w.conn.send_bytes(b"")
                w.process.join(1.0)
                if w.process.is_alive():
                    w.process.kill()
                    w.process.join(KILL_WAIT_S)
            w.conn.close()
        self._wake_r.close()
        self._wake_w.close()

    @property
    def pids(self) -> list[int]:
        """The process ids of the workers alive now."""
        with self._lock:
            return [w.process.pid for w in self._workers if w.process.pid is not None]

    @property
    def waiting(self) -> int:
        """How many submitted tasks wait for a worker now (those handed to a worker not counted)."""
        with self._lock:
            return len(self._queue)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- starting workers, in the thread that submits or cancels

    def _grow(self) -> None:
        """Start as many workers as the queued tasks need, up to ``size``."""
        with self._lock:
            idle = sum(1 for w in self._workers if w.job is None)
            wanted = min(len(self._queue) - idle - self._starting, self.size - len(self._workers) - self._starting)
            wanted = 0 if self._closed else max(wanted, 0)
            self._starting += wanted
        for _ in range(wanted):
            try:
                worker = self._start_worker()
            except Exception as err:  # no process can be started (a limit of the system)
                with self._lock:
                    self._starting -= 1
                    stuck = [] if self._workers or self._starting else list(self._queue)
                    if stuck:
                        self._queue.clear()
                for job in stuck:  # nothing would ever run them
                    if job.early or job.future.set_running_or_notify_cancel():  # (early: running already)
                        job.future.set_exception(WorkerDied(f"no worker process could be started: {err!r}"))
                return
            with self._lock:
                self._starting -= 1
                self._workers.append(worker)

    def _start_worker(self) -> _Worker:
        parent, child = self._ctx.Pipe(duplex=True)
        process = self._ctx.Process(target=_serve, args=(child, os.getpid()), name="massgame-study-worker", daemon=True)
        process.start()
        child.close()
        return _Worker(process, parent)

    # -- the dispatcher thread

    def _wake(self) -> None:
        with contextlib.suppress(OSError):
            self._wake_w.send_bytes(b"!")

    def _hand_out(self) -> list[tuple[Future, BaseException]]:
        """Give queued tasks to idle workers; the tasks that could not be sent. Under the lock."""
        failed: list[tuple[Future, BaseException]] = []
        while self._queue:
            idle = next((w for w in self._workers if w.job is None), None)
            if idle is None:
                break
            job = self._queue.popleft()
            if job.early == 0 and not job.future.set_running_or_notify_cancel():
                continue  # cancelled by its study before it ran
            try:
                idle.conn.send_bytes(job.payload)
                idle.job = job
            except OSError as err:  # the worker has just died: its sentinel says so next
                idle.job = _Job(Future(), b"", None)  # busy until then, so it gets no other task
                if not idle.ready and job.early < EARLY_TRIES:
                    job.early += 1  # ended while starting: the task waits for the next worker
                    self._queue.appendleft(job)
                else:
                    failed.append((job.future, WorkerDied(f"a worker process could not take the task: {err!r}")))
        return failed

    def _dispatch_loop(self) -> None:
        while True:
            with self._lock:
                for w in self._dead:
                    w.conn.close()
                self._dead = []
                settle = self._hand_out()
                if self._closed and not self._queue and all(w.job is None for w in self._workers):
                    return
                by_conn = {w.conn: w for w in self._workers if w.job is not None or not w.ready}
                by_sentinel = {w.process.sentinel: w for w in self._workers}
            self._settle(settle)
            ready = multiprocessing.connection.wait([self._wake_r, *by_conn, *by_sentinel])
            settle = []
            crashed = False
            with self._lock:
                if self._wake_r in ready:
                    while self._wake_r.poll():
                        self._wake_r.recv_bytes()
                seen = {id(w): w for obj in ready if (w := by_conn.get(obj) or by_sentinel.get(obj)) is not None}
                for w in seen.values():
                    if w not in self._workers:
                        continue  # killed by a cancel meanwhile
                    answer = self._read(w)
                    if answer is None and w.process.is_alive():
                        continue  # woken before its answer is whole, or by its end of pipe just before it exits
                    job, w.job = w.job, None
                    if answer is not None:
                        if job is not None:
                            settle.append((job.future, answer))
                        continue
                    self._workers.remove(w)  # the process ended without an answer
                    w.process.join(KILL_WAIT_S)
                    w.conn.close()
                    crashed = True
                    if job is None or not job.payload:
                        continue  # idle, or the stand-in of a task that could not be sent (already told)
                    code = w.process.exitcode
                    if w.ready:
                        settle.append((job.future, WorkerDied(f"a worker process ended (exit code {code}) "
                                                              "before its task did")))  # fmt: skip
                    elif job.early < EARLY_TRIES:
                        job.early += 1  # a Ctrl-C while it was starting: the next worker takes the task
                        self._queue.appendleft(job)
                    else:
                        settle.append((job.future, WorkerDied(f"a worker process ended (exit code {code}) before "
                                                              f"it was ready, {job.early + 1} times")))  # fmt: skip
            self._settle(settle)
            if crashed:
                self._grow()  # the only fork from this thread: a worker died of itself and tasks wait

    @staticmethod
    def _read(w: _Worker) -> Any:
        """The answer waiting on ``w``'s pipe or None; a ``READY`` on the way marks ``w`` ready. Under the lock."""
        with contextlib.suppress(EOFError, OSError):
            while w.conn.poll():
                data = w.conn.recv_bytes()
                if data == READY:
                    w.ready = True
                elif w.job is not None:
                    return pickle.loads(data)
        return None

    @staticmethod
    def _settle(settle: list[tuple[Future, Any]]) -> None:
        """Resolve futures outside the lock (their callbacks may submit again)."""
        for future, answer in settle:
            if isinstance(answer, BaseException):
                future.set_exception(answer)
            elif answer[0] == "ok":
                future.set_result(answer[1])
            else:
                error = answer[1]
                if answer[2]:  # pickling keeps no traceback: the worker's, as text, is the cause
                    error.__cause__ = RemoteTraceback(answer[2])
                future.set_exception(error)
