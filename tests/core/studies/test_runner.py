"""The study runner (core/studies/runner.py, pool.py): results as they finish, a cancel that kills the study's
workers at once (and only its own on a shared pool), workers that never outlive their parent."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from core.studies.pool import EARLY_TRIES
from core.studies.runner import (
    InlineRunner,
    LocalRunner,
    RemoteTraceback,
    StudyCancelled,
    WorkerDied,
    WorkerPool,
    open_runner,
)

ROOT = Path(__file__).resolve().parents[3]


def alive(pid: int) -> bool:
    """Whether a process of that id exists and is not a zombie (read from /proc)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def wait_until(condition, timeout: float = 10.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.05)
    return condition()


def test_every_result_comes_back_and_a_task_error_keeps_its_worker_traceback():
    with open_runner(2) as runner:
        assert isinstance(runner, LocalRunner)
        assert sorted(runner.results(pow, 3, range(7))) == [3**k for k in range(7)]
        with pytest.raises(ZeroDivisionError) as caught:
            runner.submit(divmod, 1, 0).result(timeout=30)
    assert isinstance(caught.value.__cause__, RemoteTraceback) and "in _serve" in str(caught.value.__cause__)
    assert isinstance(open_runner(0), InlineRunner) and open_runner(0).submit(divmod, 7, 2).result() == (3, 1)


def test_cancel_kills_the_running_workers_at_once_and_drops_the_queued_tasks():
    with WorkerPool(2) as pool:
        runner = LocalRunner(2, pool=pool)
        running = [runner.submit(time.sleep, 600) for _ in range(2)]
        queued = runner.submit(os.getpid)
        assert wait_until(lambda: len(pool.pids) == 2 and all(f.running() for f in running))
        pids = pool.pids
        assert pool.cancel(runner) == 2
        assert not any(alive(pid) for pid in pids), "a killed worker is still there when cancel returns"
        assert all(isinstance(f.exception(timeout=1), StudyCancelled) for f in running)
        assert queued.cancelled()
        assert LocalRunner(1, pool=pool).submit(divmod, 9, 4).result(timeout=30) == (2, 1)  # the pool goes on


def test_on_a_shared_pool_a_cancel_ends_only_that_studys_runs():
    with WorkerPool(3) as pool:
        mine, theirs = LocalRunner(2, pool=pool), LocalRunner(1, pool=pool)
        doomed = [mine.submit(time.sleep, 600) for _ in range(2)]
        survivor = theirs.submit(time.sleep, 1.5)
        assert wait_until(lambda: all(f.running() for f in [*doomed, survivor]))
        mine.cancel()
        assert survivor.result(timeout=30) is None and not survivor.cancelled()
        assert all(isinstance(f.exception(timeout=1), StudyCancelled) for f in doomed)


def test_closing_the_results_early_ends_the_runs_still_going():
    with WorkerPool(2) as pool:
        runner = LocalRunner(2, pool=pool)
        results = runner.results(_sleep_then, 0.0, [0.0, 600.0, 600.0])
        assert next(results) == 0.0
        # Both processes up and the 600 s run handed to one (not still queued: on a loaded machine it can be).
        assert wait_until(lambda: len(pool.pids) == 2 and pool.waiting == 0)
        pids = pool.pids
        results.close()  # the 600 s run is killed; the worker that has finished stays for the next study
        left = pool.pids
        assert len(left) == 1 and not any(alive(pid) for pid in set(pids) - set(left))


def _sleep_then(_: float, seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_a_worker_ignores_sigint_and_a_worker_that_dies_is_reported():
    with WorkerPool(1) as pool:
        runner = LocalRunner(1, pool=pool)
        slow = runner.submit(time.sleep, 1.0)
        assert wait_until(lambda: bool(pool.pids) and slow.running())
        os.kill(pool.pids[0], signal.SIGINT)  # Ctrl-C reaches the whole process group; the study answers it
        assert slow.result(timeout=30) is None
        with pytest.raises(WorkerDied, match=r"exit code 3\) before its task did"):  # once, not handed on
            runner.submit(os._exit, 3).result(timeout=30)
        assert runner.submit(divmod, 5, 5).result(timeout=30) == (1, 0)


@pytest.fixture
def ctrl_c_not_ignored():
    """SIGINT as a terminal's foreground job has it (Python's KeyboardInterrupt), for the workers this test
    starts: a background job of a non-interactive shell (a CI script's ``cmd &``) ignores SIGINT, and a worker
    born ignoring it is not the case tested (it cannot be killed by a Ctrl-C at all)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


def test_a_ctrl_c_that_reaches_a_worker_still_starting_costs_no_task(ctrl_c_not_ignored):
    # Right after submit the worker is still starting (spawn: a new interpreter), SIGINT not yet ignored:
    # the signal kills it, and its task goes to the next worker instead of failing (every try, before).
    for _ in range(3):
        with WorkerPool(1, context="spawn") as pool:
            task = pool.submit(os.getpid)
            first = pool.pids[0]
            os.kill(first, signal.SIGINT)
            assert task.result(timeout=30) != first
            assert pool.pids and first not in pool.pids


class _StillbornPool(WorkerPool):
    """Every worker killed as soon as it is started, before it can be ready (spawn: long before)."""

    started = 0

    def _start_worker(self):
        worker = super()._start_worker()
        worker.process.kill()
        self.started += 1
        return worker


def test_a_task_whose_workers_never_get_ready_fails_after_a_few_new_ones():
    with _StillbornPool(1, context="spawn") as pool:
        with pytest.raises(WorkerDied, match=f"before it was ready, {EARLY_TRIES + 1} times"):
            pool.submit(divmod, 7, 2).result(timeout=60)
        assert pool.started == EARLY_TRIES + 1


PARENT = textwrap.dedent(
    """
    import sys, time
    from core.studies.runner import LocalRunner
    runner = LocalRunner(2)
    futures = [runner.submit(time.sleep, 600) for _ in range(2)]
    while len(runner._pool.pids) < 2:
        time.sleep(0.05)
    print(" ".join(map(str, runner._pool.pids)), flush=True)
    time.sleep(600)
    """
)


def test_workers_end_when_their_parent_is_killed_outright():
    parent = subprocess.Popen([sys.executable, "-c", PARENT], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        pids = [int(x) for x in parent.stdout.readline().split()]
        assert len(pids) == 2 and all(alive(pid) for pid in pids)
        parent.kill()  # SIGKILL: no handler, no atexit, nothing of the parent runs
        parent.wait(10)
        assert wait_until(lambda: not any(alive(pid) for pid in pids), timeout=10.0), "an orphaned worker is left"
    finally:
        parent.kill()


LATE_PARENT = textwrap.dedent(
    """
    import os, time
    os.register_at_fork(after_in_child=lambda: time.sleep(1.0))  # a loaded machine: the worker gets going late
    from core.studies.runner import LocalRunner
    runner = LocalRunner(1, context="fork")
    runner.submit(time.sleep, 600)
    print(runner._pool.pids[0], flush=True)
    time.sleep(600)
    """
)


def test_a_worker_ends_when_its_parent_was_killed_before_the_worker_got_going():
    # A forked worker keeps the parent's end of its pipe open itself, so only its watch can end it; it
    # watches the pool's process, not whatever parent it finds (once orphaned, init: it stayed 600 s).
    parent = subprocess.Popen([sys.executable, "-c", LATE_PARENT], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        parent.kill()
        parent.wait(10)
        assert wait_until(lambda: not alive(pid), timeout=10.0), "an orphaned worker is left"
    finally:
        parent.kill()
        with contextlib.suppress(ProcessLookupError, ValueError, NameError):
            os.kill(pid, signal.SIGKILL)  # not left behind when the test fails


def test_waiting_counts_the_tasks_no_worker_has_yet():
    with WorkerPool(1) as pool:
        owner = object()
        futures = [pool.submit(time.sleep, 600, owner=owner) for _ in range(3)]
        assert wait_until(lambda: futures[0].running())  # handed to the one worker: the other two wait
        assert pool.waiting == 2
        pool.cancel(owner)
        assert pool.waiting == 0 and all(f.done() for f in futures)
