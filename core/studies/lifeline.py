"""Worker processes that end with the process they work for, and leave Ctrl-C to it.

A pool's worker is set up by ``worker_init(owner)`` (a pool's ``initializer``), where ``owner`` is the
pid of the process that started the pool (the server, the command):

- Ctrl-C reaches every process of the terminal's foreground group, workers included: each printed a
  ``KeyboardInterrupt`` traceback from its queue. A worker ignores SIGINT; its owner cancels its work.
- A worker ends, at once, when its owner has ended, however it ended (SIGKILL included). Watching the
  *parent* is not enough: a forkserver's workers are the forkserver's children, and the forkserver
  waits for them (each holds its "alive" pipe), so after the owner's SIGKILL the forkserver, the
  resource tracker and the workers stayed for good. ``prctl(PR_SET_PDEATHSIG)`` is not used for the
  same reason, and because it fires when the *thread* that started a process ends (a pool warmed up
  from a short-lived thread would lose its workers). So the worker watches its owner itself: a
  ``pidfd`` (Linux 5.3 and later) becomes readable when the owner ends; elsewhere it is polled.
  Once the workers are gone, the forkserver and the resource tracker see their pipes close and end.
"""

from __future__ import annotations

import os
import select
import signal
import threading
import time

OWNER_GONE = 70
"""A worker's exit code when its owner ended first (EX_SOFTWARE: nobody reads it but the kernel)."""
POLL_S = 0.5
"""Seconds between looks at the owner where no pidfd exists."""


def worker_init(owner: int) -> None:
    """Set up this worker process: SIGINT ignored, and ended as soon as process ``owner`` ends."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    watch(owner)


def watch(owner: int) -> threading.Thread:
    """End this process (``os._exit(OWNER_GONE)``) when process ``owner`` ends; returns the watching
    (daemon) thread. Ends this process at once if ``owner`` has ended already."""
    fd = None
    try:
        fd = os.pidfd_open(owner)
    except ProcessLookupError:
        os._exit(OWNER_GONE)
    except (AttributeError, OSError):  # not Linux, or an old kernel: poll
        fd = None
    thread = threading.Thread(target=_wait, args=(owner, fd), daemon=True, name="massgame-lifeline")
    thread.start()
    return thread


def _wait(owner: int, fd: int | None) -> None:
    if fd is not None:
        select.select([fd], [], [])  # readable once the owner has ended
    else:
        while _alive(owner):
            time.sleep(POLL_S)
    os._exit(OWNER_GONE)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process took the pid: ours has ended
        return False
    return True
