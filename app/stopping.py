"""Ctrl-C and SIGTERM for the commands: a stop asked for, what is finished kept, exit 130 or 143.

A long command (``simulate``, the studies) stops the same way for Ctrl-C (SIGINT) and ``kill``
(SIGTERM): SIGTERM's default action killed the process at once, before anything was written, and
Ctrl-C printed a traceback. Within ``stop_requests()``, the first of the two either sets
``Stop.requested`` (the command looks at it at its next safe point: a run's next control step) or,
with ``raise_at_once``, raises ``KeyboardInterrupt`` where the command waits; a second one always
raises ``KeyboardInterrupt``. ``Stop.exit_code`` is the shell's code for the first: 128 + its number.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Stop:
    """Whether a stop was asked for, and by which signal."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self.event = threading.Event()

    @property
    def requested(self) -> bool:
        return self.event.is_set()

    @property
    def exit_code(self) -> int:
        """130 after Ctrl-C, 143 after SIGTERM (128 + the signal's number); 130 when none came (an
        interrupt raised some other way)."""
        return 128 + (self.signal or signal.SIGINT)

    @property
    def name(self) -> str:
        return "SIGTERM" if self.signal == signal.SIGTERM else "Ctrl-C"


@contextlib.contextmanager
def stop_requests(*, raise_at_once: bool = False) -> Iterator[Stop]:
    """SIGINT and SIGTERM as stop requests while in this block (main thread only: elsewhere the
    handlers are left alone). Yields the Stop; the previous handlers come back on leaving."""
    stop = Stop()

    def handler(signum, frame) -> None:
        first = not stop.requested
        if first:
            stop.signal = signum
            stop.event.set()
        if raise_at_once or not first:
            raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield stop
        return
    previous = {s: signal.signal(s, handler) for s in SIGNALS}
    try:
        yield stop
    finally:
        for s, old in previous.items():
            signal.signal(s, old)
