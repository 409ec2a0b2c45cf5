"""Python's cycle collector paused while a document is decoded and validated (counted, for nested and
concurrent loads)."""

from __future__ import annotations

import contextlib
import gc
import threading
from collections.abc import Iterator

_gc_lock = threading.Lock()
_gc_pausers = 0
_gc_was_enabled = False


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Pause Python's cycle collector while a document is decoded and validated.

    Decoding builds up to millions of small lists and dicts, none of them in a cycle; the collector
    would walk them over and over (a 17 MB document: 5.6 s with it, 0.9 s without). Nested and
    concurrent pauses are counted: the collector comes back, if it was on, when the last one ends.
    """
    global _gc_pausers, _gc_was_enabled
    with _gc_lock:
        if _gc_pausers == 0:
            _gc_was_enabled = gc.isenabled()
            gc.disable()
        _gc_pausers += 1
    try:
        yield
    finally:
        with _gc_lock:
            _gc_pausers -= 1
            if _gc_pausers == 0 and _gc_was_enabled:
                gc.enable()
