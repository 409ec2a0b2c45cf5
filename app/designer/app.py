"""The designer: a viser server showing one Session, a View per person, and the render thread.

Callbacks never draw: they change the session (a command) or a person's state (a selection) and
mark what is stale. One render thread draws, at most 30 times a second, from one snapshot taken
under the session's lock per frame, so frames are skipped, never queued, and a draw never mixes
two revisions.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
import viser

from app import storage
from app.designer import framing
from app.designer.scene import Stage, notify
from app.designer.session import LOCAL, EditRefused, Session
from app.designer.view import Person, View, may_leave

FRAME_INTERVAL = 1.0 / 30.0
log = logging.getLogger("massgame.designer")


class Designer:
    """Wires a Session to a viser server.

    Args:
        server: the viser server (bound to loopback by the caller).
        session: the shared designer state.
        store: where "Save on server" writes.
        live: run the render thread, and give every browser its own panels. With False (tests),
            one set of panels on ``server.gui`` acts for Python callers (client id None) and the
            test calls ``render_now`` itself; its panels are this object's attributes
            (``designer.groups``, ...).
    """

    def __init__(
        self, server: viser.ViserServer, session: Session, store: storage.ScenarioStore, *, live: bool = True
    ) -> None:
        self.server = server
        self.session = session
        self.store = store
        server.gui.configure_theme(
            show_share_button=False, control_width=framing.CONTROL_WIDTH, brand_color=(33, 90, 160)
        )
        server.gui.set_panel_label("massgame designer")
        self._wake_event = threading.Event()
        self._closed = threading.Event()
        self._stale: set[str] = {"scenario", "frame", "view"}
        self._stale_lock = threading.Lock()
        self._views_lock = threading.Lock()
        self.views: dict[int | None, View] = {}
        self.stage = Stage(server, self.person)
        session.on_change(self._mark)
        session.player.checks_after_draw = live  # an edit's static checks start once it is drawn (_render)
        self.local: View | None = None
        if not live:
            self.local = View(self, None, server.gui, server.scene)
            self.views[LOCAL] = self.local
            for name in ("flags", "autosave", "edits", "playback", "groups", "path", "storyboard", "params", "files",
                         "tune", "robustness", "repair", "passthrough", "plots", "panels", "layer"):  # fmt: skip
                setattr(self, name, getattr(self.local, name))

        @server.on_client_connect
        def _(client: viser.ClientHandle) -> None:
            if self._closed.is_set() or client.client_id not in server.get_clients():
                return  # gone before its panels were built (a reload, a quick disconnect)
            with may_leave(client):  # a quick reload can close it while its panels are built
                view = View(self, client, client.gui, client.scene)
            with self._views_lock:
                if client.client_id in server.get_clients():
                    self.views[client.client_id] = view
            self.wake()

        @server.on_client_disconnect
        def _(client: viser.ClientHandle) -> None:
            with self._views_lock:
                view = self.views.pop(client.client_id, None)
            if view is not None and view.person.inbox is not None:
                view.person.inbox.close()
            session.forget(client.client_id)

        @server.scene.on_click()
        def _(event: viser.SceneClickEvent) -> None:
            self.ground_click(event.client, np.asarray(event.ray_origin), np.asarray(event.ray_direction),
                              event.client_id)  # fmt: skip

        self._thread = threading.Thread(target=self._render_loop, name="massgame-render", daemon=True)
        if live:
            self._thread.start()

    def person(self, client_id: int | None, client: viser.ClientHandle | None = None) -> Person:
        """The person behind a client id (their view's facade; a bare one if they have no view)."""
        with self._views_lock:
            view = self.views.get(client_id)
        if view is not None:
            return view.person
        return Person(self.session, client_id, self._mark)

    def ground_click(self, client, origin: np.ndarray, direction: np.ndarray, client_id: int | None = LOCAL) -> None:
        if direction[2] >= 0:
            return  # the ray does not reach the ground
        hit = origin - origin[2] / direction[2] * direction
        person = self.person(client_id)

        def click() -> None:
            try:
                what = person.ground_click((float(hit[0]), float(hit[1])))
            except EditRefused as err:
                notify(client, "Edit refused", str(err), error=True)
                return
            if what:
                notify(client, what, f"at ({hit[0]:.2f}, {hit[1]:.2f}) m")

        person.queue(click)

    def wake(self) -> None:
        self._wake_event.set()

    def _mark(self, kind: str) -> None:
        with self._stale_lock:
            self._stale.add(kind)
        self._wake_event.set()

    def render_now(self) -> None:
        """Redraw whatever is stale (tests call this; it first lets the autosave writer and the static
        checks finish)."""
        self.session.wait_autosaved(5.0)
        self.session.player.wait_checked()
        self._render()

    def _render(self) -> None:
        with self._stale_lock:
            stale, self._stale = self._stale, set()
        snap = self.session.snapshot()  # the one read of the shared state for this frame
        connected = self.server.get_clients()
        with self._views_lock:
            views = [v for k, v in self.views.items() if k is None or k in connected]
        # Every person's fields first, each in a batch of their own, then the scene: the page shows a
        # field at once, but holds scene nodes for its next 3D frame (View.refresh_panels).
        dirty = [view.refresh_panels(snap, stale) for view in views]
        if stale & {"scenario", "frame", "view"} or snap.revision != self.stage.revision or self.stage.forced:
            self.stage.draw(snap)
        for view, seen in zip(views, dirty, strict=True):
            if seen is not None:
                view.refresh_scene(snap, self.stage, seen)
        self.session.player.drawn(snap.revision)  # its static checks may have the CPU now

    def _render_loop(self) -> None:
        while not self._closed.is_set():
            self._wake_event.wait(0.5)
            self._wake_event.clear()
            start = time.monotonic()
            try:
                self._render()
            except Exception:  # keep the view alive; say what broke
                log.exception("massgame designer: redraw failed")
            time.sleep(max(0.0, FRAME_INTERVAL - (time.monotonic() - start)))

    def close(self) -> None:
        self._closed.set()
        with self._views_lock:
            inboxes = [v.person.inbox for v in self.views.values() if v.person.inbox is not None]
        for inbox in inboxes:
            inbox.close()
        self._wake_event.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.session.close()
