"""The selected group's desired path: interpolation, waypoint times, deleting a waypoint.

Waypoints are appended by clicking on the ground (click mode "add waypoint") and moved with the
planar gizmo on the stage; the start position has a gizmo of its own.
"""

from __future__ import annotations

import viser

from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused


class PathPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.interpolation = gui.add_dropdown("Interpolation", ("step", "smooth"), initial_value="step",
            hint="step: hold each waypoint (v^d = 0, as in the paper); smooth: minimum-jerk blend")  # fmt: skip
        self.waypoint = gui.add_dropdown("Waypoint", ("0",))
        self.time = gui.add_number("Waypoint time (s)", 0.0, min=0.0, step=0.5)
        self.delete = gui.add_button("Delete waypoint", icon=viser.Icon.TRASH)
        s = session

        @self.interpolation.on_update
        def _(ev) -> None:
            if s.document.doc["groups"] and not self.is_quiet:
                try:
                    note = s.edit("set_interpolation", s.selected_group, self.interpolation.value)
                except EditRefused as err:
                    notify(ev.client, "Edit refused", str(err), error=True)
                    return
                if note:
                    notify(ev.client, "Smooth path", note)

        @self.waypoint.on_update
        def _(ev) -> None:
            if not self.is_quiet and self.waypoint.value.split(":")[0].isdigit():
                s.select(waypoint=int(self.waypoint.value.split(":")[0]))

        @self.time.on_update
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "set_waypoint_time", s.selected_group, s.selected_waypoint, float(self.time.value))

        @self.delete.on_click
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "delete_waypoint", s.selected_group, s.selected_waypoint)

        self.refresh("scenario")

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        with s.lock, self.quiet():
            groups = s.document.doc["groups"]
            if not groups:
                self.waypoint.options = ("0",)
                return
            path = groups[s.selected_group]["path"]
            labels = tuple(f"{w}: t = {wp['t']:g} s" for w, wp in enumerate(path["waypoints"]))
            self.waypoint.options = labels
            self.waypoint.value = labels[s.selected_waypoint]
            self.interpolation.value = path["interpolation"]
            self.time.value = path["waypoints"][s.selected_waypoint]["t"]
