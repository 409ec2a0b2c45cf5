"""The selected group's desired path: which group it is, interpolation, each waypoint's time and
x/y, adding and deleting a waypoint.

Waypoints are appended by clicking on the ground (click mode "add waypoint") or with "Add waypoint"
here (the path's last step once more: ``next_waypoint``), and moved with the planar gizmo on the stage
or the x/y fields here; the start position has a gizmo of its own.
"""

from __future__ import annotations

import viser

from app.designer.document import DEFAULT_SEGMENT_TIME, SMOOTH_SPEED
from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused
from app.designer.text import md_escape
from core.results.words import at_time

INTERPOLATIONS = ("timed", "smooth", "step")
WAYPOINT_TIME = {
    "timed": "A waypoint's time is when the group **passes** it, without stopping (at rest at the first and last).",
    "smooth": "A waypoint's time is when the group **arrives** there and stops (it sets off again for the next one).",
    "step": "A waypoint's time is when the group's target **jumps** there; the group then moves to it at its own pace.",
}
"""What a waypoint's time means in each interpolation: the line under the Path tab's dropdown."""


def next_waypoint(waypoints: list[dict], start: tuple[float, float]) -> tuple[tuple[float, float], float]:
    """Where and when "Add waypoint" puts the next waypoint (m, s): the path's last step once more, as far
    and as long as it (a straight walk goes on at its pace); after a hold (a step that stays put) or on a
    one-waypoint path, a DEFAULT_SEGMENT_TIME walk at SMOOTH_SPEED east, from the last waypoint (or the
    group's start). Waypoints are the document's ``{"t": s, "at": [x, y]}``."""
    if not waypoints:
        return (float(start[0]), float(start[1])), 0.0
    last = waypoints[-1]
    x, y = (float(c) for c in last["at"])
    if len(waypoints) >= 2:
        before = waypoints[-2]
        dx, dy = x - float(before["at"][0]), y - float(before["at"][1])
        dt = float(last["t"]) - float(before["t"])
        if (dx * dx + dy * dy) ** 0.5 > 1e-6 and dt > 0:
            return (round(x + dx, 6), round(y + dy, 6)), float(last["t"]) + dt
    step = SMOOTH_SPEED * DEFAULT_SEGMENT_TIME
    return (round(x + step, 6), y), float(last["t"]) + DEFAULT_SEGMENT_TIME


class PathPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.title = gui.add_markdown("No group: add one in the Groups tab.")
        self.interpolation = gui.add_dropdown("Interpolation", INTERPOLATIONS, initial_value="timed",
            hint="timed: pass each waypoint at its time; smooth: stop at each; step: jump (v^d = 0)")  # fmt: skip
        self.meaning = gui.add_markdown(WAYPOINT_TIME["timed"])
        self.waypoint = gui.add_dropdown("Waypoint", ("0",))
        self.time = gui.add_number("Waypoint time (s)", 0.0, min=0.0, step=0.5)
        self.at = gui.add_vector2("Waypoint x, y (m)", (0.0, 0.0), step=0.05)
        self.add = gui.add_button(
            "Add waypoint", icon=viser.Icon.PLUS, hint="After the last waypoint: its last step once more (Undo: back)"
        )
        self.delete = gui.add_button("Delete waypoint", icon=viser.Icon.TRASH)
        s = session

        def interpolation(client, value, shown) -> None:
            if shown is None:
                return
            gid, _w, revision = shown
            try:
                note = s.edit("set_interpolation", gid, value, base=revision)
            except EditRefused as err:
                notify(client, "Edit refused", str(err), error=True)
                s.mark("scenario")
                return
            if note:
                notify(client, f"{value.capitalize()} path", note)

        def pick(client, value, shown) -> None:
            if value.split(":")[0].isdigit():
                s.select(waypoint=int(value.split(":")[0]))

        def waypoint_edit(op: str, convert):
            def apply(client, value, shown) -> None:
                if shown is not None:
                    gid, w, revision = shown
                    self.edit(client, op, gid, w, convert(value), base=revision)

            return apply

        self.on_input(self.interpolation, interpolation)
        self.on_input(self.waypoint, pick)
        self.on_input(self.time, waypoint_edit("set_waypoint_time", float))
        self.on_input(self.at, waypoint_edit("move_waypoint", lambda v: tuple(float(c) for c in v)))

        def add(client) -> None:
            if self.shown is None:
                return
            gid, _w, revision = self.shown
            g = s.document.group(gid) if gid in s.document.ids else None
            if g is None:
                return
            at, t = next_waypoint(g["path"]["waypoints"], tuple(g["start"]))
            try:
                w = s.edit("append_waypoint", gid, at, t, base=revision)
            except EditRefused as err:
                notify(client, "Edit refused", str(err), error=True)
                s.mark("scenario")
                return
            s.select(waypoint=int(w))
            notify(client, f"waypoint {w} added to {g['name']}", f"at ({at[0]:.2f}, {at[1]:.2f}) m, t = {t:g} s")
            duration = s.document.scenario.duration
            if t > duration:
                ends = f"it is reached at {t:g} s; the program ends at {duration:g} s (Parameters tab: duration)"
                notify(client, "Waypoint after the end", ends)

        self.on_press(self.add, add)
        self.on_press(self.delete, lambda client: self.shown is not None and self.edit(
            client, "delete_waypoint", self.shown[0], self.shown[1], base=self.shown[2]))  # fmt: skip

        self.refresh("scenario")

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        snap = s.showing
        document = snap.document
        gi = s.index_in(document)
        with self.quiet():
            for handle in (self.interpolation, self.waypoint, self.time, self.at, self.add, self.delete):
                if handle.disabled != (gi is None):
                    handle.disabled = gi is None
            if gi is None:  # no group (a new program): empty fields, not the last group's values greyed
                self.shown = None
                self.title.content = "No group: add one in the Groups tab."
                if self.waypoint.options != ("0",):
                    self.waypoint.options = ("0",)
                self.show(self.time, 0.0)
                self.show(self.at, (0.0, 0.0))
                return
            g = document.doc["groups"][gi]
            path = g["path"]
            w = min(s.selected_waypoint, len(path["waypoints"]) - 1)
            self.shown = (document.ids[gi], w, snap.revision)
            self.title.content = f"Path of **{md_escape(g['name'])}** ({len(path['waypoints'])} waypoints)"
            labels = tuple(f"{k}: {at_time(wp['t'])}" for k, wp in enumerate(path["waypoints"]))
            if self.waypoint.options != labels:
                self.waypoint.options = labels
            self.show(self.waypoint, labels[w])
            self.show(self.interpolation, path["interpolation"])
            self.meaning.content = WAYPOINT_TIME[path["interpolation"]]
            self.show(self.time, path["waypoints"][w]["t"])
            self.show(self.at, tuple(path["waypoints"][w]["at"]))
