"""Imported first by the server's forkserver (``app.workers.PRELOAD``): the forkserver's workers are born
ignoring SIGINT.

Ctrl-C reaches every process of the terminal's group, a worker still starting included. A worker ignores
SIGINT once it is set up (``core.studies.lifeline.worker_init``), but a SIGINT before that ended it, and
its task with it (``python dev/early_sigint.py --pool run``: 7 of 10 runs lost; ``--pool parse``: 4 of 10
bodies). The forkserver gives each worker it forks the signal handlers the forkserver had after its
preload imports (``multiprocessing.forkserver.main``: ``old_handlers``); setting SIGINT to SIG_IGN here,
during those imports, makes that SIG_IGN, so there is no window. Nothing happens when this module is
imported anywhere but in the forkserver's ``main`` (the server keeps its Ctrl-C).
"""

from __future__ import annotations

import multiprocessing.forkserver
import signal
import sys


def in_forkserver_main() -> bool:
    """Whether this import is made by ``multiprocessing.forkserver.main`` (its preload)."""
    frame = sys._getframe(1)
    while frame is not None:
        code = frame.f_code
        if code.co_name == "main" and code.co_filename == multiprocessing.forkserver.__file__:
            return True
        frame = frame.f_back
    return False


if in_forkserver_main():
    signal.signal(signal.SIGINT, signal.SIG_IGN)
