"""The designer: a viser server showing one Session, its panels, and the loop that keeps the view live.

Callbacks never draw: they change the session, which marks what is stale; one render thread redraws
at most 30 times a second from the newest state, so frames are skipped, never queued.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import viser

from app import storage
from app.designer.panels.autosave import AutosavePanel
from app.designer.panels.files import FilesPanel
from app.designer.panels.flags import FlagsPanel
from app.designer.panels.groups import GroupsPanel
from app.designer.panels.params import ParamsPanel
from app.designer.panels.path import PathPanel
from app.designer.panels.playback import PlaybackPanel
from app.designer.panels.plots import PlotsPanel
from app.designer.panels.tune import TunePanel
from app.designer.scene import Stage, notify
from app.designer.session import EditRefused, Session

FRAME_INTERVAL = 1.0 / 30.0


class Designer:
    """Wires a Session to a viser server.

    Args:
        server: the viser server (bound to loopback by the caller).
        session: the shared designer state.
        store: where "Save on server" writes.
        live: run the render thread (tests call ``render_now`` themselves instead).
    """

    def __init__(
        self, server: viser.ViserServer, session: Session, store: storage.ScenarioStore, *, live: bool = True
    ) -> None:
        self.server = server
        self.session = session
        server.gui.configure_theme(show_share_button=False, control_width="large", brand_color=(33, 90, 160))
        server.gui.set_panel_label("massgame designer")
        self.stage = Stage(server, session)
        self.flags = FlagsPanel(server, session, self.stage)  # its banner goes first
        self.autosave = AutosavePanel(server, session, self.stage)
        with server.gui.add_folder("Playback"):
            self.playback = PlaybackPanel(server, session, self.stage)
        tabs = server.gui.add_tab_group()
        with tabs.add_tab("Groups", viser.Icon.USERS):
            self.groups = GroupsPanel(server, session, self.stage)
        with tabs.add_tab("Path", viser.Icon.ROUTE):
            self.path = PathPanel(server, session, self.stage)
        with tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS):
            self.params = ParamsPanel(server, session, self.stage)
        with tabs.add_tab("Files", viser.Icon.FILE):
            self.files = FilesPanel(server, session, self.stage, store)
        with tabs.add_tab("Tune", viser.Icon.CHART_DOTS):
            self.tune = TunePanel(server, session, self.stage)
        self.flags.build_list()
        self.plots = PlotsPanel(server, session, self.stage)
        self.panels = [
            self.flags,
            self.autosave,
            self.playback,
            self.groups,
            self.path,
            self.params,
            self.files,
            self.plots,
        ]

        self._stale = {"scenario": True, "frame": True, "view": True}
        self._stale_lock = threading.Lock()
        self._wake = threading.Event()
        self._closed = threading.Event()
        session.on_change(self._mark)

        @server.scene.on_click()
        def _(event: viser.SceneClickEvent) -> None:
            self.ground_click(event.client, np.asarray(event.ray_origin), np.asarray(event.ray_direction))

        self._thread = threading.Thread(target=self._render_loop, name="massgame-render", daemon=True)
        if live:
            self._thread.start()

    def ground_click(self, client, origin: np.ndarray, direction: np.ndarray) -> None:
        if direction[2] >= 0:
            return  # the ray does not reach the ground
        hit = origin - origin[2] / direction[2] * direction
        try:
            what = self.session.ground_click((float(hit[0]), float(hit[1])))
        except EditRefused as err:
            notify(client, "Edit refused", str(err), error=True)
            return
        if what:
            notify(client, what, f"at ({hit[0]:.2f}, {hit[1]:.2f}) m")

    def _mark(self, kind: str) -> None:
        with self._stale_lock:
            self._stale[kind] = True
        self._wake.set()

    def render_now(self) -> None:
        """Redraw whatever is stale (the render thread calls this; tests may too)."""
        with self._stale_lock:
            stale, self._stale = self._stale, {"scenario": False, "frame": False, "view": False}
        if stale["scenario"]:
            self.stage.rebuild()
            for panel in self.panels:
                panel.refresh("scenario")
        elif stale["view"]:
            self.stage.rebuild_paths()
            self.stage.draw_frame()
            for panel in self.panels:
                panel.refresh("view")
        elif stale["frame"]:
            self.stage.draw_frame()
            for panel in (self.playback, self.flags, self.plots):
                panel.refresh("frame")

    def _render_loop(self) -> None:
        while not self._closed.is_set():
            self._wake.wait(0.5)
            self._wake.clear()
            start = time.monotonic()
            try:
                self.render_now()
            except Exception as err:  # keep the view alive; say what broke
                print(f"massgame designer: redraw failed: {err!r}", flush=True)
            time.sleep(max(0.0, FRAME_INTERVAL - (time.monotonic() - start)))

    def close(self) -> None:
        self._closed.set()
        self._wake.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.session.close()
