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

        @self.interpolation.on_update
        def _(ev) -> None:
            if s.selected_group is not None and not self.is_quiet:
                try:
                    note = s.edit("set_interpolation", s.selected_group, self.interpolation.value)
                except EditRefused as err:
                    notify(ev.client, "Edit refused", str(err), error=True)
                    s.mark("scenario")
                    return
                if note:
                    notify(ev.client, f"{self.interpolation.value.capitalize()} path", note)

        @self.waypoint.on_update
        def _(ev) -> None:
            if not self.is_quiet and self.waypoint.value.split(":")[0].isdigit():
                s.select(waypoint=int(self.waypoint.value.split(":")[0]))

        @self.time.on_update
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "set_waypoint_time", s.selected_group, s.selected_waypoint, float(self.time.value))

        @self.at.on_update
        def _(ev) -> None:
            if s.selected_group is not None:
                at = tuple(float(c) for c in self.at.value)
                self.edit(ev.client, "move_waypoint", s.selected_group, s.selected_waypoint, at)

        @self.delete.on_click
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "delete_waypoint", s.selected_group, s.selected_waypoint)

        self.refresh("scenario")

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        document = s.showing.document
        gi = s.index_in(document)
        with self.quiet():
            if gi is None:
                self.title.content = "No group: add one in the Groups tab."
                self.waypoint.options = ("0",)
                return
            g = document.doc["groups"][gi]
            path = g["path"]
            w = min(s.selected_waypoint, len(path["waypoints"]) - 1)
            self.title.content = f"Path of **{md_escape(g['name'])}** ({len(path['waypoints'])} waypoints)"
            labels = tuple(f"{k}: t = {wp['t']:g} s" for k, wp in enumerate(path["waypoints"]))
            self.waypoint.options = labels
            self.waypoint.value = labels[w]
            self.interpolation.value = path["interpolation"]
            self.meaning.content = WAYPOINT_TIME[path["interpolation"]]
            self.time.value = path["waypoints"][w]["t"]
            self.at.value = tuple(path["waypoints"][w]["at"])
