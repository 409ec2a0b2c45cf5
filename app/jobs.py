"""Runs for the REST API: bounded slots, worker processes, cancel flags, a wall-clock bound.

Every REST run (POST /api/simulate and POST /api/runs) holds one of ``max_concurrent_runs`` slots
while it computes, in a worker process by default (``Settings.run_workers``): two CPU-bound runs in
threads of the server would hold its interpreter and slow every other answer. Each slot has a
cancel flag in shared memory that the run's per-step callback reads, so a cancel (DELETE, a client
that went away, the wall-clock bound) ends the run at the next control step and the run so far is
sent back (pickled: the measurements, the running aggregates and the path of its record, a temporary
folder on disk handed over to the server with it, not its states). A slot is freed when its run
has ended.

The work of a run is counted before it starts (``core.studies.work``) and refused over the limit.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import math
import multiprocessing
import os
import threading
import time
import uuid
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import core
from app import workers as app_workers
from app.runs import RunStore
from core.model.scenario import Scenario
from core.results.run import Stop
from core.results.words import at_time
from core.studies import lifeline

STOP_GRACE = 3.0
"""Seconds the workers have to end their runs when the server stops, before they are terminated."""
@dataclasses.dataclass
class Outcome:
    """What a worker sends back: a run and its summary, or why there is none."""

    run: Any = None  # core.results.run.Run
    summary: dict[str, Any] | None = None
    refused: str | None = None  # SimulationRefused's message
    flags: list[dict[str, Any]] = dataclasses.field(default_factory=list)
    timed_out: bool = False


_SHARED: tuple[Any, Any] | None = None  # (cancel flags, progress) of this worker process


def _init_worker(cancel, progress, owner: int) -> None:
    global _SHARED
    _SHARED = (cancel, progress)
    lifeline.worker_init(owner)  # Ctrl-C is the server's; end with the server, however it ends


def time_limit_message(limit: float, t: float) -> str:
    return f"stopped after the wall-clock limit of {limit:g} s, at {at_time(t)}; the run so far is kept"


def execute(scenario: Scenario, slot: int, time_limit: float | None, shared=None) -> Outcome:
    """Run a scenario in a worker: ends at the next step when the slot's flag is set or time is up."""
    cancel, progress = shared if shared is not None else _SHARED
    start = time.monotonic()
    timed_out = False

    def on_step(info) -> bool:
        nonlocal timed_out
        progress[slot] = info.k
        if time_limit is not None and time.monotonic() - start > time_limit:
            timed_out = True
            return False
        return not cancel[slot]

    try:
        run = core.simulate(scenario, on_step=on_step)
    except core.SimulationRefused as err:
        return Outcome(refused=str(err), flags=[f.as_dict() for f in err.flags])
    if timed_out and run.stop is not None and run.stop.reason == "cancelled":
        t = run.stop.t
        run.stop = Stop("time-limit", t, "", [], math.nan, time_limit_message(time_limit, t))
    return Outcome(run=run, summary=core.summarize(run), timed_out=timed_out)


class RunPool:
    """``size`` run slots, each with a cancel flag and a progress counter, and the workers that run them.

    Args:
        size: runs at once.
        workers: ``"process"`` (a pool of ``size`` worker processes, started by forkserver: the
            server has threads, so plain fork is avoided) or ``"thread"``.
    """

    def __init__(self, size: int, workers: str = "process") -> None:
        if workers not in ("process", "thread"):
            raise ValueError(f"run_workers: expected 'process' or 'thread', got {workers!r}")
        self.size = size
        self.workers = workers
        self._ctx = app_workers.context() if workers == "process" else multiprocessing
        self._cancel = self._ctx.RawArray("b", size)
        self._progress = self._ctx.RawArray("q", size)
        self._free = list(range(size))
        self._current: dict[int, concurrent.futures.Future] = {}  # slot -> its run
        self._lock = threading.Lock()
        self._executor: concurrent.futures.Executor | None = None

    def _pool(self) -> concurrent.futures.Executor:
        if self._executor is None:
            if self.workers == "process":
                self._executor = concurrent.futures.ProcessPoolExecutor(
                    self.size, mp_context=self._ctx, initializer=_init_worker,
                    initargs=(self._cancel, self._progress, os.getpid()),
                )  # fmt: skip
            else:
                self._executor = concurrent.futures.ThreadPoolExecutor(self.size, thread_name_prefix="massgame-run")
        return self._executor

    def warm(self) -> None:
        """Start the workers now, in the background, so that the first run does not wait for them."""

        def start() -> None:
            with self._lock:
                pool = self._pool()
            with contextlib.suppress(RuntimeError):  # shut down meanwhile
                for _ in range(self.size):
                    pool.submit(int)

        threading.Thread(target=start, name="massgame-warm", daemon=True).start()

    def acquire(self) -> int | None:
        """A free slot, or None when all are busy."""
        with self._lock:
            return self._free.pop() if self._free else None

    def release(self, slot: int) -> None:
        with self._lock:
            if slot not in self._free:
                self._free.append(slot)

    @property
    def busy(self) -> int:
        with self._lock:
            return self.size - len(self._free)

    def submit(
        self,
        slot: int,
        scenario: Scenario,
        time_limit: float | None,
        on_done: Callable[[concurrent.futures.Future], None] | None = None,
    ) -> concurrent.futures.Future:
        """Start a run on an acquired slot; the slot is freed when it ends (after ``on_done``)."""
        self._cancel[slot] = 0
        self._progress[slot] = 0
        shared = (self._cancel, self._progress) if self.workers == "thread" else None
        try:
            with self._lock:
                pool = self._pool()
            try:
                future = pool.submit(execute, scenario, slot, time_limit, shared)
            except BrokenProcessPool:  # a worker died (killed, out of memory): start a new pool
                with self._lock:
                    self._executor = None
                    pool = self._pool()
                future = pool.submit(execute, scenario, slot, time_limit, shared)
        except BaseException:
            self.release(slot)
            raise

        def done(f: concurrent.futures.Future) -> None:
            try:
                if on_done is not None:
                    on_done(f)
            finally:
                with self._lock:
                    if self._current.get(slot) is f:
                        del self._current[slot]
                self.release(slot)

        with self._lock:
            self._current[slot] = future
        future.add_done_callback(done)
        return future

    def cancel(self, slot: int, future: concurrent.futures.Future) -> None:
        """Ask the run ``future`` on this slot to end at its next control step (nothing if it has ended:
        the slot may hold another run by then)."""
        with self._lock:
            if self._current.get(slot) is future:
                self._cancel[slot] = 1

    def progress(self, slot: int) -> int:
        return int(self._progress[slot])

    def shutdown(self, grace: float = STOP_GRACE) -> None:
        """Cancel every run and stop the workers: a run ends at its next control step, and a worker
        still there after ``grace`` s is terminated (a step is bounded, api_max_step_work, but a
        worker may be stuck elsewhere)."""
        for slot in range(self.size):
            self._cancel[slot] = 1
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is None:
            return
        # ProcessPoolExecutor has no public list of its processes before Python 3.14 (terminate_workers);
        # _processes (pid -> Process) has been there since 3.2. shutdown() drops it: read it first.
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        deadline = time.monotonic() + grace
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.terminate()
        for process in processes:
            process.join(1.0)


@dataclasses.dataclass
class Job:
    id: str
    slot: int
    future: concurrent.futures.Future | None = None
    pool: RunPool | None = None
    status: str = "running"  # running, finished, stopped (barrier), time-limit, cancelled, refused, failed
    step: int = 0
    steps: int = 0
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        step = self.pool.progress(self.slot) if self.status == "running" and self.pool is not None else self.step
        return {"run_id": self.id, "status": self.status, "step": step, "steps": self.steps, "message": self.message}


class Jobs:
    """Background runs by id; finished runs go to the RunStore under the same id."""

    max_records = 1000  # job statuses remembered

    def __init__(self, runs: RunStore, pool: RunPool, time_limit: float | None = None) -> None:
        self.runs = runs
        self.pool = pool
        self.time_limit = time_limit
        self._jobs: dict[str, Job] = {}
        self._lock = threading.Lock()

    def start(self, scenario: Scenario) -> Job | None:
        """Start a run in the background; None when every slot is busy."""
        slot = self.pool.acquire()
        if slot is None:
            return None
        job = Job(uuid.uuid4().hex[:12], slot, pool=self.pool, steps=scenario.n_steps)
        with self._lock:
            self._jobs[job.id] = job
            if len(self._jobs) > self.max_records:  # forget the oldest ended jobs (their runs may still be kept)
                ended = [k for k, j in self._jobs.items() if j.status != "running"]
                for old in ended[: len(self._jobs) - self.max_records]:
                    del self._jobs[old]
        job.future = self.pool.submit(slot, scenario, self.time_limit, on_done=lambda f: self._finish(job, f))
        return job

    def _finish(self, job: Job, future: concurrent.futures.Future) -> None:
        job.step = self.pool.progress(job.slot)
        try:
            outcome: Outcome = future.result()
        except BaseException as err:  # noqa: BLE001 - a worker that died or raised: say so in the status
            job.status, job.message = "failed", f"the run failed: {type(err).__name__}: {err}"
            return
        if outcome.refused is not None:
            job.status, job.message = "refused", outcome.refused
            return
        run = outcome.run
        job.step = run.n_states - 1
        kept = self.runs.add(run, outcome.summary, run_id=job.id)
        note = "" if kept else "; " + self.runs.too_large(run)
        if run.stop is None:
            job.status, job.message = "finished", f"finished at {at_time(run.t[-1])}{note}"
        elif run.stop.reason == "cancelled":
            job.status, job.message = "cancelled", run.stop.message + note
        elif run.stop.reason == "time-limit":
            job.status, job.message = "time-limit", run.stop.message + note
        else:
            job.status, job.message = "stopped", run.stop.message + note

    def get(self, job_id: str) -> Job | None:
        with self._lock:
            return self._jobs.get(job_id)

    def cancel(self, job_id: str) -> Job | None:
        """Set the job's cancel flag (does not wait: await ``job.future`` for the end)."""
        job = self.get(job_id)
        if job is None:
            return None
        if job.future is not None:
            self.pool.cancel(job.slot, job.future)
        return job
