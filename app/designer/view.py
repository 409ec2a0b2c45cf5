"""One person's designer: their panels (on their own ``client.gui``), gizmos (in their own
``client.scene``), camera, and the :class:`Person` facade their callbacks edit through.

A callback only changes state (a command, a selection) and marks the view stale; the render
thread draws. Every command a person makes carries the revision their view last showed, so an
edit made against a stale view of a group that someone else changed is refused, not misapplied.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import viser

from app import viser_compat
from app.designer.framing import DEFAULT_VIEWPORT, Viewport, framing, framing_box, group_box, shows, stage_points
from app.designer.inbox import Inbox
from app.designer.layer import FrameLayer
from app.designer.scene import SelectionNodes, notify
from app.designer.session import ClientState, EditRefused, Session

LOOP_WAIT_S = 30.0
"""s: the longest a refresh waits for viser's event loop to run the panels' part."""
SEND_WAIT_S = 0.05
"""s: the longest a refresh waits for its panels' batch to leave before it draws the scene."""
REFRAME_AFTER_LAYOUT_S = 5.0
"""s: a canvas resize this soon after a framing frames again, whatever the camera's pose (the page's
panels settle after the first framing was sent, maybe before the browser applied it)."""


def may_leave(client: viser.ClientHandle | None):
    """A scope of writes to a client that may close at any moment (building or refreshing its view):
    viser drops what is queued once it has gone, and its "closed connection" warning is expected
    here, not a sign of a handle kept past the disconnect (the view is forgotten then)."""
    return viser_compat.dead_writes_allowed(client)


class Person:
    """What one client's panels see as "the session": the shared state, plus their own selection,
    click mode, undo and redo. Group arguments are stable group ids."""

    def __init__(self, session: Session, client_id: int | None, mark) -> None:
        self.shared = session
        self.client_id = client_id
        self.state: ClientState = session.client(client_id)
        self._mark = mark
        self.seen = session.revision  # the revision this person's panels last showed
        self.shown = None  # the snapshot their view draws (the render thread sets it before a refresh)
        self.inbox: Inbox | None = None  # their inputs in order (a browser's view has one)

    # the shared parts, as panels read them
    document = property(lambda self: self.shared.document)
    player = property(lambda self: self.shared.player)
    baseline = property(lambda self: self.shared.baseline)
    lock = property(lambda self: self.shared.lock)
    revision = property(lambda self: self.shared.revision)
    compare_orca = property(lambda self: self.shared.compare_orca)
    autosave_error = property(lambda self: self.shared.autosave_error)
    studies = property(lambda self: self.shared.studies)

    def set_compare_orca(self, on: bool) -> None:
        self.shared.set_compare_orca(on)

    # this person's own

    @property
    def view_frame(self) -> int | None:
        """The frame this person's time slider shows (None: the newest)."""
        return self.state.view_frame

    @property
    def highlight(self) -> tuple[str, ...]:
        """The robots of the flag this person clicked."""
        return self.state.highlight

    def show_frame(self, k: int | None, highlight: tuple[str, ...] | None = None) -> None:
        """Move this person's time slider (and stage) to frame k, optionally highlighting robots."""
        self.shared.show_frame(k, highlight, client=self.client_id)
        self.mark("view")

    @property
    def showing(self):
        """The snapshot this person's panels draw from (one source for a whole refresh); a fresh one
        before the first draw."""
        return self.shown if self.shown is not None else self.shared.snapshot()

    def index_in(self, document) -> int | None:
        """The selected group's index in ``document`` (None: it has no such group)."""
        gid = self.state.group
        return document.ids.index(gid) if gid in document.ids else None

    @property
    def selected_group(self) -> int | None:
        """The selected group's id (None: no group)."""
        gid = self.state.group
        return gid if gid in self.shared.document.ids else None

    @property
    def selected_index(self) -> int | None:
        gid = self.selected_group
        return None if gid is None else self.shared.document.ids.index(gid)

    @property
    def selected_waypoint(self) -> int:
        return self.state.waypoint

    @property
    def click_mode(self) -> str:
        return self.state.click_mode

    def mark(self, kind: str = "view") -> None:
        self._mark(kind)

    def queue(self, apply) -> None:
        """Run ``apply()`` in order with this person's other inputs (at once without an inbox)."""
        if self.inbox is None:
            apply()
        else:
            self.inbox.put(None, apply)

    def select(self, group: int | None = None, waypoint: int | None = None, mode: str | None = None,
               robot: int | None = None) -> None:  # fmt: skip
        with self.shared.lock:
            if group is not None and group != self.state.group:  # each group keeps its selected waypoint
                if self.state.group is not None:
                    self.state.waypoints[self.state.group] = self.state.waypoint
                self.state.group = group
                self.state.waypoint = self._waypoint_of(group, self.state.waypoints.pop(group, 0))
            if waypoint is not None:
                self.state.waypoint = waypoint
            if mode is not None:
                self.state.click_mode = mode
            if robot is not None:
                self.state.robot = robot
        self.mark("view")

    def _waypoint_of(self, gid: int, w: int) -> int:
        """Waypoint w of group gid, clamped to the waypoints it has now."""
        document = self.shared.document
        count = len(document.group(gid)["path"]["waypoints"]) if gid in document.ids else 1
        return max(0, min(int(w), count - 1))

    def edit(self, op: str, *args: Any, base: int | None = -1, **kwargs: Any) -> Any:
        """One command as this person (base -1: the revision their view shows)."""
        return self.shared.edit(op, *args, client=self.client_id, base=self.seen if base == -1 else base, **kwargs)

    def try_edit(self, client, op: str, *args: Any, **kwargs: Any) -> bool:
        try:
            self.edit(op, *args, **kwargs)
        except EditRefused as err:
            notify(client, "Edit refused", str(err), error=True)
            self.mark("scenario")
            return False
        return True

    def undo(self) -> str:
        return self.shared.undo(self.client_id)

    def redo(self) -> str:
        return self.shared.redo(self.client_id)

    def new_program(self) -> None:
        self.shared.new_program(client=self.client_id)

    def load_document(self, doc: dict, words: str | None = None) -> None:
        self.shared.load_document(doc, client=self.client_id, words=words)

    def replaced_since(self, revision: int) -> bool:
        return self.shared.replaced_since(revision)

    def load_text(self, text: str | bytes, source: str) -> None:
        self.shared.load_text(text, source, client=self.client_id)

    def load_file(self, path: Path, words: str | None = None) -> None:
        self.shared.load_file(path, client=self.client_id, words=words)

    def frame_all(self, group: bool = False) -> None:
        """Frame the whole program (``group``: only the selected group's robots, as they stand on view)."""
        with self.shared.lock:
            self.state.frame_asked += 1
            self.state.frame_group = group
        self.mark("view")

    def ground_click(self, at: tuple[float, float]) -> str:
        """A click on the ground, by click mode. Returns what happened (for a notification)."""
        document = self.shared.document
        if not document.ids:
            return "add a group first"
        if self.click_mode == "select":
            return ""
        gid = self.selected_group
        if gid is None:
            return "select a group first"
        name = document.group(gid)["name"]
        if self.click_mode == "add waypoint":
            w = self.edit("append_waypoint", gid, at)
            with self.shared.lock:
                if self.state.group == gid:
                    self.state.waypoint = w
            self.mark("view")
            return f"waypoint {w} added to {name}"
        self.edit("add_robot", gid, at)
        return f"robot added to {name}"


def refresh_kind(dirty: set[str]) -> str | None:
    """What a refresh brings its panels, of what is stale: "scenario" (an edit), "view" (a selection),
    "frame" (a run's frame) or None."""
    return next((k for k in ("scenario", "view", "frame") if k in dirty), None)


class Surface:
    """What a panel sees as "the server": one GUI (the person's) and one client to notify."""

    def __init__(self, gui: viser.GuiApi, client: viser.ClientHandle | None, server: viser.ViserServer) -> None:
        self.gui = gui
        self.client = client
        self._server = server

    def atomic(self):
        return (self.client or self._server).atomic()

    def get_clients(self) -> dict[int, viser.ClientHandle]:
        return {} if self.client is None else {self.client.client_id: self.client}

    @property
    def viser_server(self) -> viser.ViserServer:
        """The viser server itself (for ``app.viser_compat``'s hooks that only a server has)."""
        return self._server


class View:
    """One person's panels, gizmos and camera; the render thread refreshes it from a snapshot."""

    def __init__(self, designer, client: viser.ClientHandle | None, gui: viser.GuiApi, scene: viser.SceneApi) -> None:
        from app.designer.panels.autosave import AutosavePanel
        from app.designer.panels.edit import EditPanel
        from app.designer.panels.files import FilesPanel
        from app.designer.panels.flags import FlagsPanel
        from app.designer.panels.groups import GroupsPanel
        from app.designer.panels.params import ParamsPanel
        from app.designer.panels.passthrough import PassThroughPanel
        from app.designer.panels.path import PathPanel
        from app.designer.panels.playback import PlaybackPanel
        from app.designer.panels.plots import PlotsPanel
        from app.designer.panels.repair import RepairPanel
        from app.designer.panels.robustness import RobustnessPanel
        from app.designer.panels.storyboard import StoryboardPanel
        from app.designer.panels.tune import TunePanel

        self.client = client
        self.scene = scene
        self.client_id = None if client is None else client.client_id
        self.dirty: set[str] = {"scenario"}
        self.lock = threading.Lock()
        self.person = Person(designer.session, self.client_id, self.mark)
        self._loop = designer.server.get_event_loop()
        if client is not None:
            self.person.inbox = Inbox(f"massgame-inputs-{client.client_id}", lambda: self.mark("scenario"))
        self._wake = designer.wake
        self._shared_mark = designer._mark
        self.selection = SelectionNodes()  # their selected group's thick path and gizmos
        self.layer = FrameLayer(scene, (client or designer.server).atomic, designer.stage)
        self.framed = 0 if client is None else -1
        self._framed: tuple[tuple[int, int], np.ndarray, float] | None = None  # (canvas size, position, when)
        self._reframe = False
        self._stage_points: np.ndarray | None = None  # the program's points (framing.stage_points) last drawn
        if client is not None:
            client.camera.on_update(self._camera_moved)
        self._shown_revision = -1
        surface = Surface(gui, client, designer.server)
        person, stage = self.person, designer.stage
        self.flags = FlagsPanel(surface, person, stage)  # its banner goes first
        self.autosave = AutosavePanel(surface, person, stage)
        self.edits = EditPanel(surface, person, stage)
        with gui.add_folder("Playback"):
            self.playback = PlaybackPanel(surface, person, stage)
        tabs = gui.add_tab_group()
        with tabs.add_tab("Groups", viser.Icon.USERS):
            self.groups = GroupsPanel(surface, person, stage)
        with tabs.add_tab("Path", viser.Icon.ROUTE):
            self.path = PathPanel(surface, person, stage)
        with tabs.add_tab("Storyboard", viser.Icon.MOVIE):
            self.storyboard = StoryboardPanel(surface, person, stage)
        with tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS):
            self.params = ParamsPanel(surface, person, stage)
        with tabs.add_tab("Files", viser.Icon.FILE):
            self.files = FilesPanel(surface, person, stage, designer.store)
        with tabs.add_tab("Tune", viser.Icon.CHART_DOTS):
            self.tune = TunePanel(surface, person, stage)
        with tabs.add_tab("Repair", viser.Icon.TOOL):
            self.repair = RepairPanel(surface, person, stage)
            with gui.add_folder("Pass-through"):
                self.passthrough = PassThroughPanel(surface, person, stage)
        with tabs.add_tab("Robustness", viser.Icon.SHIELD_CHECK):
            self.robustness = RobustnessPanel(surface, person, stage)
        self.flags.build_list()
        self.plots = PlotsPanel(surface, person, stage)
        self.panels = [self.flags, self.autosave, self.edits, self.playback, self.groups, self.path, self.storyboard,
                       self.params, self.files, self.plots, self.repair, self.passthrough]  # fmt: skip
        # a run's frames refresh these (the storyboard for its pictures table, which the run fills in; the
        # files for the line over the run's downloads, which changes when the run ends)
        self.run_panels = [self.playback, self.flags, self.plots, self.storyboard, self.files]

    def mark(self, kind: str) -> None:
        with self.lock:
            self.dirty.add(kind)
        if kind == "frame":  # a view option of the shared stage
            self._shared_mark(kind)
        self._wake()

    def gone(self) -> bool:
        """Their browser has closed (viser's message buffer for it is done): nothing more is drawn."""
        return viser_compat.is_gone(self.client)

    def refresh(self, snap, stage, shared: set[str]) -> None:
        """Bring this person's panels, gizmos and camera up to the snapshot (render thread only): the
        panels first, then the scene (``refresh_panels``, ``refresh_scene``).

        A browser can close at any moment, also between the render thread's look at who is
        connected and the end of this refresh: a view whose browser is gone is not refreshed, and
        the writes of a refresh under way when it goes are dropped by viser without its "closed
        connection" warning (expected here: the view is forgotten on the disconnect). Writes to a
        gone client from anywhere else still warn."""
        dirty = self.refresh_panels(snap, shared)
        if dirty is not None:
            self.refresh_scene(snap, stage, dirty)

    def refresh_panels(self, snap, shared: set[str]) -> set[str] | None:
        """The panels' part of a refresh, sent to the browser before anything of the scene.

        viser's page applies a batch of GUI messages at once, but holds a batch that touches the
        scene until its next 3D frame, and a frame of software WebGL takes a few hundred ms (the
        page's main thread waits for it): a field sent in one batch with scene nodes, or after
        them, shows that much later. So the fields go alone, and the scene follows. Returns what
        was stale (for ``refresh_scene``), None when the browser has gone."""
        if self.gone():
            return None
        with may_leave(self.client):
            with self.lock:
                dirty, self.dirty = self.dirty | shared, set()
            if snap.revision != self._shown_revision:
                dirty.add("scenario")
            self.person.seen = snap.revision
            self.person.shown = snap
            kind = refresh_kind(dirty)
            panels = [] if kind is None else self.panels if kind != "frame" else self.run_panels
            if kind != "frame":  # the plots follow with the scene (refresh_scene): a new plot is slow to build
                panels = [panel for panel in panels if panel is not self.plots]
            if panels or "autosave" in dirty:

                def refresh_panels() -> None:
                    for panel in panels:
                        if kind == "frame" or not panel.holding():
                            panel.refresh(kind)
                    if "autosave" in dirty:
                        self.autosave.refresh("autosave")

                self.between_inputs(refresh_panels, send=kind in ("scenario", "view"))
        return dirty

    def refresh_scene(self, snap, stage, dirty: set[str]) -> None:
        """The scene's part of a refresh (after ``refresh_panels`` and the stage's draw): this
        person's selection gizmos, moving layer, previews and camera."""
        if self.gone():
            return
        with may_leave(self.client):
            self._refresh_scene(snap, stage, dirty)

    def _refresh_scene(self, snap, stage, dirty: set[str]) -> None:
        if "scenario" in dirty or "view" in dirty:
            stage.draw_selection(self.scene, self.person, snap, self.selection)
            if not self.plots.holding():
                self.between_inputs(lambda: self.plots.refresh(refresh_kind(dirty)))
        state = self.person.state
        frame = snap.frame(state.view_frame)  # this person's frame, read outside the session's lock
        ghost = snap.ghost(frame.k if frame is not None else 0) if snap.compare_orca else None
        self.layer.draw(snap, frame, ghost, state.highlight)
        self.repair.draw_preview(self.scene, snap)  # the chosen fix's ghost paths, while its preview is on
        self.passthrough.draw_preview(self.scene, snap)  # the planned lanes' ghosts, while their preview is on
        if snap.revision != self._shown_revision:
            self._follow_edit(snap.document.scenario)
        self._shown_revision = snap.revision
        asked = self.person.state.frame_asked
        if self.client is not None and (asked != self.framed or self._reframe):
            self.framed, self._reframe = asked, False
            self.frame(snap.document.scenario, group_box(snap, frame, self.person) if state.frame_group else None)

    def _follow_edit(self, scenario) -> None:
        """After an edit: frame again when the program no longer fits this person's stage but did before it
        (a group moved far away, a bigger picture): an edit inside the view keeps the camera, and a person
        who had zoomed in on part of the program is not pulled back out by every edit."""
        before, self._stage_points = self._stage_points, stage_points(scenario)
        if self.client is None or self._framed is None or before is None:
            return
        camera = self.client.camera
        size = (camera.image_width or DEFAULT_VIEWPORT[0], camera.image_height or DEFAULT_VIEWPORT[1])
        view = Viewport.between_panels(*size, float(camera.fov))
        pose = (camera.position, camera.look_at, camera.up_direction)
        if not shows(self._stage_points, *pose, view) and shows(before, *pose, view):
            self._reframe = True

    def between_inputs(self, work, *, send: bool = False) -> None:
        """Run ``work`` (the panels' refresh) on viser's event loop and wait for it, so that it never runs
        between viser applying a person's update to a field and the panel taking that value (both happen
        in one step of the loop): a refresh cannot put the old value into a field in that gap. ``send``:
        wait also until what it wrote is on its way to the browser, in a batch of its own."""
        if self.client is None:
            work()
            return
        client = self.client

        async def run() -> None:
            work()
            if send:
                await viser_compat.sent(client, SEND_WAIT_S)

        try:
            asyncio.run_coroutine_threadsafe(run(), self._loop).result(LOOP_WAIT_S)
        except (RuntimeError, concurrent.futures.TimeoutError, concurrent.futures.CancelledError):
            pass  # the server is stopping (its loop is gone) or stalled: the next refresh tries again

    def frame(self, scenario, box: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        """Point this person's camera at the whole program (``box``: at that ground box, m), inside the stage
        their panels leave visible.

        viser's ``camera.position`` setter moves ``look_at`` along with it (it keeps the orientation), so
        the position goes first and ``look_at`` after it: the other order aims past the program."""
        camera = self.client.camera
        size = (camera.image_width or DEFAULT_VIEWPORT[0], camera.image_height or DEFAULT_VIEWPORT[1])
        view = Viewport.between_panels(*size, float(camera.fov))
        position, look_at = framing(scenario, view) if box is None else framing_box(*box, view)
        with self.client.atomic():
            camera.up_direction = (0.0, 0.0, 1.0)
            camera.position = position
            camera.look_at = look_at
        self._framed = (size, np.array(position), time.monotonic())

    async def _camera_moved(self, camera: viser.CameraHandle) -> None:
        """The browser's camera message: a canvas that changed size frames again, if the person has not
        moved the camera since it was framed (the page lays its panels out after its first camera
        message: the docked run panel narrows the canvas then; a window resize does the same)."""
        framed = self._framed
        if framed is None or (camera.image_width, camera.image_height) == framed[0]:
            return
        untouched = np.allclose(camera.position, framed[1], atol=1e-3 * (1.0 + float(np.linalg.norm(framed[1]))))
        if untouched or time.monotonic() - framed[2] < REFRAME_AFTER_LAYOUT_S:
            self._reframe = True
            self.mark("view")
