"""What every panel shares: inputs taken in order with the value they brought, and a guard so that
values set from Python do not fire edits.

A panel is built for one person: ``server`` is their surface (their ``gui`` and their client),
``session`` their :class:`~app.designer.view.Person` (the shared state plus their selection and
their :class:`~app.designer.inbox.Inbox`). Callbacks only edit or select; ``refresh`` runs on the
render thread, and writes a field with ``show`` (which leaves alone a field whose input is still
being applied)."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import CancelledError
from typing import Any

import viser

from app.designer.scene import Stage, notify
from app.designer.session import EditRefused
from app.designer.text import md_escape
from app.studies import RunTimeLimit, Study, StudyPool, StudyRefused
from core.model.scenario import Scenario
from core.studies.runner import StudyCancelled, open_runner

TYPED = (viser.GuiNumberHandle, viser.GuiTextHandle, viser.GuiVector2Handle, viser.GuiVector3Handle)
"""The inputs a person types key by key (viser's page sends their value on every key press)."""


def fresh_preview(panel: Any, snap: Any) -> tuple | None:
    """The preview a panel should draw now (render thread only), its old ghosts removed; None when there
    is nothing new to draw (the same preview is on stage already, or none is for the program on stage).

    The panel keeps ``preview`` = (revision, found, ...) or None (what it found: a fix, a pass-through's
    lanes), ``preview_nodes`` (the handles drawn) and ``_drawn`` (the preview they show)."""
    preview = panel.preview
    shown = preview if preview is not None and preview[0] == snap.revision else None
    key = None if shown is None else (shown[0], id(shown[1]))
    if key == panel._drawn:
        return None
    panel._drawn = key
    for handle in panel.preview_nodes:
        handle.remove()
    panel.preview_nodes = []
    return shown


class Panel:
    """A GUI panel wired to the session. Subclasses build handles in ``__init__`` and update them in
    ``refresh(kind)``; their callbacks call ``self.edit(...)``."""

    def __init__(self, server, session, stage: Stage) -> None:
        self.server = server
        self.session = session
        self.stage = stage
        self._quiet = threading.local()
        self.shown: Any = None  # what the panel's fields showed at its last refresh (a group id, a revision...)
        self._inputs: list[int] = []  # the keys of its inputs in the person's inbox

    @contextlib.contextmanager
    def quiet(self):
        """Set handle values without their callbacks editing anything (viser runs them inline)."""
        was = getattr(self._quiet, "on", False)
        self._quiet.on = True
        try:
            yield
        finally:
            self._quiet.on = was

    @property
    def is_quiet(self) -> bool:
        return getattr(self._quiet, "on", False)

    # -- inputs ---------------------------------------------------------------------------------

    @property
    def inbox(self):
        """The person's inbox (None: a bare person, whose inputs run where they come)."""
        return getattr(self.session, "inbox", None)

    def on_input(self, handle, apply: Callable[[viser.ClientHandle | None, Any, Any], None]) -> None:
        """Call ``apply(client, value, shown)`` for every change a person makes to ``handle``: the value
        the change brought and what the panel showed then (``self.shown``), in the order the person
        made them (through their inbox). A value set from Python (a test, a script) applies at once in
        the calling thread, as viser runs its callbacks; one set by ``show`` or under ``quiet`` none."""
        key = id(handle)
        self._inputs.append(key)
        typed = isinstance(handle, TYPED)

        def direct(event) -> None:
            if event.client is None and not self.is_quiet:
                apply(None, handle.value, self.shown)

        async def arrived(event) -> None:  # on viser's event loop, right after it applied the update
            if event.client is None:
                return
            client, value, shown = event.client, handle.value, self.shown
            self.queue(key, lambda: apply(client, value, shown), typed=typed)

        handle.on_update(direct)
        handle.on_update(arrived)

    def on_press(self, button, apply: Callable[..., None], *, which: bool = False) -> None:
        """Call ``apply(client)`` for every press of ``button``, in order with the person's other inputs
        (``which``: ``apply(client, label)``, the label of the button of a button group that was pressed)."""

        def direct(event) -> None:
            if event.client is None and not self.is_quiet:
                apply(None, button.value) if which else apply(None)

        async def arrived(event) -> None:
            if event.client is not None:
                client, value = event.client, button.value
                self.queue(None, (lambda: apply(client, value)) if which else (lambda: apply(client)))

        button.on_click(direct)
        button.on_click(arrived)

    def queue(self, key, apply: Callable[[], None], *, typed: bool = False) -> None:
        """Run ``apply`` in the person's order (at once when they have no inbox; ``typed``: see ``Inbox.put``)."""
        inbox = self.inbox
        if inbox is None:
            apply()
        else:
            inbox.put(key, apply, typed=typed)

    def holding(self) -> bool:
        """Whether one of this panel's inputs is still waiting or being applied: then the panel is not
        refreshed at all (its title would name a group whose values its fields do not show yet, and the
        person would type into a field about to change); the inbox marks the view once it is through."""
        inbox = self.inbox
        return inbox is not None and any([inbox.pending(key) for key in self._inputs])

    def show(self, handle, value: Any) -> None:
        """Write a field from the document (render thread, quietly), unless the person's input to it is
        still being applied: their typing is not overwritten by the value it is about to replace."""
        inbox = self.inbox
        if inbox is not None and inbox.busy(id(handle)):
            return
        with self.quiet():
            handle.value = value

    def edit(self, client: viser.ClientHandle | None, method: str, *args, **kwargs) -> bool:
        """Apply a session edit; a refusal becomes a notification for the client who asked."""
        if self.is_quiet:
            return False
        inbox = self.inbox
        if inbox is not None and inbox.typing_on():  # the next key press of a value typed: one edit to undo
            kwargs["coalesce"] = True
        try:
            self.session.edit(method, *args, **kwargs)
        except EditRefused as err:
            self.refused(client, str(err))
            self.session.mark("scenario")  # the render thread puts the kept value back
            return False
        return True

    def refused(self, client: viser.ClientHandle | None, message: str) -> None:
        """Say an edit's refusal, or hold it while the person is still typing the value refused (``Inbox.hold``)."""
        inbox = self.inbox

        def say() -> None:
            notify(client, "Edit refused", message, error=True)

        if inbox is None or not inbox.hold(say):
            say()

    def refresh(self, kind: str) -> None:  # pragma: no cover - overridden
        pass


class StudyPanel(Panel):
    """A panel that runs one study at a time in the server's pool (Tune, Robustness): its Cancel and its wait,
    written once. The subclass makes ``self.cancel`` (the Cancel button), ``self.status`` (a markdown),
    ``self._worker`` (a ``Worker``) and sets ``self._handle`` to its study while one runs."""

    _handle: Any = None
    """This panel's study in the server's pool (``app.studies``) while one runs, else None."""

    def stop(self) -> None:
        """Cancel: the study's workers are killed now; the panel says so when its thread has ended."""
        handle = self._handle
        if handle is not None:
            self.cancel.disabled = True
            self.status.content = "cancelling..."
            handle.stop()

    def wait(self, timeout: float = 300.0) -> bool:
        """Wait for the study's thread; True when none runs (any more)."""
        return self._worker.wait(timeout)


class Worker:
    """A panel's one background job at a time (a sweep, a repair search, a robustness study): the thread
    that waits for the study's results (the runs themselves are in the server's pool: ``app.studies``).

    Args:
        name: the thread's name (``massgame-tune``...), as the server's thread list shows it.
    """

    def __init__(self, name: str) -> None:
        self.name = name
        self._thread: threading.Thread | None = None

    @property
    def busy(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, target, *args) -> None:
        """Run ``target(*args)`` on a daemon thread (the UI stays live)."""
        self._thread = threading.Thread(target=target, args=args, daemon=True, name=self.name)
        self._thread.start()

    def wait(self, timeout: float = 300.0) -> bool:
        """Wait for the job; True when none is running (any more)."""
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return True


def begin_study(
    studies: StudyPool, client: viser.ClientHandle | None, runs: Sequence[Scenario], what: str, status
) -> Study | None:
    """A new study in the server's pool, or None (a notification and ``status`` say why): its work
    counted first, each run and the whole held to the REST limits (``core.studies.work``)."""
    refusal = studies.refusal(runs, what)
    if refusal is not None:
        notify(client, "Too much work", refusal.message, error=True)
        status.content = md_escape(refusal.message)
        return None
    try:
        return studies.study()
    except StudyRefused as err:
        notify(client, "Cannot start", str(err), error=True)
        return None


def run_study(
    study: Study, task: Any, document: dict, items: Iterable[Any], each: Callable[[Any], None], *, batch: int = 1
) -> str | None:
    """``task(document, item)`` for every item on the study's share of the pool, each result handed to
    ``each`` as it comes; the study closed at the end. None when every item finished, else why not:
    ``"cancelled"`` (Cancel or the server's stop: the workers were killed) or the run_time_limit sentence.
    ``batch`` > 1: up to that many items a task, stepped as one swarm (``core.studies.runner.Runner.results``)."""
    try:
        with open_runner(study.size, pool=study) as runner:
            for result in runner.results(task, document, items, batch=batch):
                each(result)
    except (StudyCancelled, CancelledError):
        return "cancelled"
    except RunTimeLimit as err:
        return str(err)
    finally:
        study.close()
    return "cancelled" if study.cancelled.is_set() else None
