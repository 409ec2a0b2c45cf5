"""The selected group's desired path: which group it is, interpolation, each waypoint's time and
x/y, deleting a waypoint.

Waypoints are appended by clicking on the ground (click mode "add waypoint") and moved with the
planar gizmo on the stage or the x/y fields here; the start position has a gizmo of its own.
"""

from __future__ import annotations

import viser

from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused
from app.designer.text import md_escape

INTERPOLATIONS = ("timed", "smooth", "step")
WAYPOINT_TIME = {
    "timed": "A waypoint's time is when the group **passes** it, without stopping (at rest at the first and last).",
    "smooth": "A waypoint's time is when the group **arrives** there and stops (it sets off again for the next one).",
    "step": "A waypoint's time is when the group's target **jumps** there; the group then moves to it at its own pace.",
}
"""What a waypoint's time means in each interpolation: the line under the Path tab's dropdown."""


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
            for handle in (self.interpolation, self.waypoint, self.time, self.at, self.delete):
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
            labels = tuple(f"{k}: t = {round(wp['t'], 1):g} s" for k, wp in enumerate(path["waypoints"]))
            if self.waypoint.options != labels:
                self.waypoint.options = labels
            self.show(self.waypoint, labels[w])
            self.show(self.interpolation, path["interpolation"])
            self.meaning.content = WAYPOINT_TIME[path["interpolation"]]
            self.show(self.time, path["waypoints"][w]["t"])
            self.show(self.at, tuple(path["waypoints"][w]["at"]))
