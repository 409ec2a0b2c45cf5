"""One person's inputs, applied in the order they came, each with the value it brought.

viser runs a sync callback of a browser event on a pool of 32 threads: two inputs of one person can
run at once and in either order, and a callback that reads ``handle.value`` reads whatever the
handle holds by then, not what the event brought (the render thread may have put the document's
value back meanwhile). The lost edit of issue 24 was that: a number typed into "Reached at (s)"
read back as the old value, or applied to the group the person had just switched to.

So a panel's input is taken on viser's event loop, where updates arrive one at a time: an async
callback reads the value the event set and what the panel showed when it came (its group, key,
revision: the panel's ``shown``), and puts one entry here. One thread per person applies the
entries in order. A newer entry of an input replaces the one just before it in the queue if that is
of the same input (typing "100" sends "1", "10", "100": while "1" is applied, "10" waits and "100"
replaces it).

While an input has an entry waiting or running, or is the one the person is typing in (the last they
changed, less than ``TYPING_S`` ago, with no other input of theirs since), the render thread leaves
that field as the person typed it (``busy``): the server's answer to "3" (refused, say: the document
keeps 60) must not overwrite the "31" the person is typing, and on a loaded machine the browser's
key presses reach the server more than a second apart. Once the entry is applied and the person has
moved on (another input, or a pause of TYPING_S), their view is marked so the field shows what the
document kept (the old value after a refusal, "my" for a name typed "my ").

viser's page sends a typed field's value on every key press (Enter and leaving the field send nothing),
so typing "85" over 95 brings "8" first, and its refusal is no news to a person who is still typing.
A refusal of a typed field's value (a number, a text, an x, y) is held (``hold``): it is dropped when
the next value of that field comes (the person typed on), and said once the person has paused for
TYPING_S or changed another input, when the field shows the kept value again.
"""

from __future__ import annotations

import collections
import logging
import threading
import time
from collections.abc import Callable, Hashable

log = logging.getLogger("massgame.designer")

TYPING_S = 3.0
"""s: the field a person changed last, this recently, is being typed in; the render thread leaves it alone."""


class Inbox:
    """A person's queue of inputs and the thread that applies them.

    Args:
        name: the thread's name (``massgame-inputs-<client id>``).
        after: called (from the inbox's thread, holding no lock) after an entry was applied whose
            field a refresh left alone meanwhile, so the person's view shows the kept value.
    """

    def __init__(self, name: str, after: Callable[[], None]) -> None:
        self._after = after
        self._cond = threading.Condition()
        self._queue: collections.deque[tuple[Hashable | None, Callable[[], None]]] = collections.deque()
        self._busy: dict[Hashable | None, int] = {}  # input -> entries waiting or running
        self._running = False
        self._skipped = False
        self._closed = False
        self._typing: tuple[Hashable | None, float] = (None, 0.0)  # the input changed last, and when (monotonic s)
        self._timer: threading.Timer | None = None  # the refresh once the person paused typing
        self._typed: set[Hashable] = set()  # the inputs typed key by key (their refusals are held)
        self._applying: Hashable | None = None  # the input whose entry the inbox's thread is applying
        self._applied: tuple[Hashable | None, float] = (None, 0.0)  # the input applied last, and when it ended
        self._held: tuple[Hashable, Callable[[], None], threading.Timer] | None = None  # a refusal not said yet
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def put(self, key: Hashable | None, apply: Callable[[], None], *, typed: bool = False) -> None:
        """Queue ``apply`` for input ``key`` (None: a press, never replaced); it replaces the last entry
        waiting if that is of the same input. ``typed``: the input is typed key by key (a refusal of
        its value waits for the person's pause, ``hold``). Never blocks for longer than a list
        operation: viser's event loop calls it."""
        say = None
        with self._cond:
            if self._closed:
                return
            if typed:
                self._typed.add(key)
            if self._held is not None:  # the person typed on (dropped) or moved to another input (said now)
                held_key, held_say, timer = self._held
                self._held = None
                timer.cancel()
                say = held_say if held_key != key else None
            if key is not None and self._queue and self._queue[-1][0] == key:
                self._queue.pop()
                self._busy[key] -= 1
            self._queue.append((key, apply))
            self._busy[key] = self._busy.get(key, 0) + 1
            self._typing = (key, time.monotonic())
            self._cond.notify_all()
        if say is not None:
            say()

    def hold(self, say: Callable[[], None]) -> bool:
        """Hold the refusal ``say`` (a notification) of the typed input being applied now: it is said after
        a pause of TYPING_S, or when another input comes; dropped when the same input brings its next
        value. False (nothing held: say it now) outside the inbox's thread or for an input not typed."""
        with self._cond:
            key = self._applying
            if threading.current_thread() is not self._thread or key not in self._typed or self._closed:
                return False
            if self._held is not None:
                self._held[2].cancel()
            timer = threading.Timer(TYPING_S, lambda: self._say_held(timer))
            timer.daemon = True
            self._held = (key, say, timer)
            timer.start()
            return True

    def typing_on(self) -> bool:
        """Whether the entry being applied (on the inbox's thread) goes on typing into the input applied last:
        a typed input, the same as the entry before it, which ended less than TYPING_S ago (typing "rouge"
        over "red" applies "r", "ro", ...: one edit to undo, ``Session.submit``'s ``coalesce``)."""
        with self._cond:
            key, (last, ended) = self._applying, self._applied
            return (threading.current_thread() is self._thread and key in self._typed and key == last
                    and time.monotonic() - ended < TYPING_S)  # fmt: skip

    def _say_held(self, timer: threading.Timer) -> None:
        with self._cond:
            held = self._held
            if held is None or held[2] is not timer:  # dropped or replaced meanwhile: not this timer's to say
                return
            self._held = None
        held[1]()

    def pending(self, key: Hashable) -> bool:
        """Whether input ``key`` has an entry waiting or running (asking records that a refresh waits
        for it: the view is refreshed once it is applied)."""
        with self._cond:
            waiting = self._busy.get(key, 0) > 0
            self._skipped |= waiting
            return waiting

    def busy(self, key: Hashable) -> bool:
        """Whether input ``key`` has an entry waiting or running, or was changed less than TYPING_S ago
        (its field keeps what the person typed). Asking records that a refresh left the field alone, so
        the view is refreshed once the entry is applied and the person has paused."""
        with self._cond:
            waiting = self._busy.get(key, 0) > 0
            self._skipped |= waiting
            typing = self._typing[0] == key and time.monotonic() - self._typing[1] < TYPING_S
            if typing and not waiting and self._timer is None and not self._closed:
                self._timer = threading.Timer(TYPING_S, self._paused)
                self._timer.daemon = True
                self._timer.start()
            return waiting or typing

    def _paused(self) -> None:
        with self._cond:
            self._timer = None
        self._after()

    def wait(self, timeout: float = 30.0) -> bool:
        """Wait until every entry is applied (tests); True if they were."""
        with self._cond:
            return self._cond.wait_for(lambda: not self._queue and not self._running, timeout)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._queue.clear()
            timer, self._timer = self._timer, None
            held, self._held = self._held, None
            self._cond.notify_all()
        if timer is not None:
            timer.cancel()
        if held is not None:
            held[2].cancel()

    def _loop(self) -> None:
        while True:
            with self._cond:
                self._cond.wait_for(lambda: self._queue or self._closed)
                if self._closed:
                    return
                key, apply = self._queue.popleft()
                self._running = True
                self._applying = key
            try:
                apply()
            except Exception:  # a bug in a handler: said once, with its traceback; the person's next input still runs
                log.exception("massgame designer: an input could not be applied")
            finally:
                with self._cond:
                    self._busy[key] -= 1
                    if not self._busy[key]:
                        del self._busy[key]
                    self._running = False
                    self._applying = None
                    self._applied = (key, time.monotonic())
                    skipped, self._skipped = self._skipped, False
                    self._cond.notify_all()
            if skipped:
                self._after()
