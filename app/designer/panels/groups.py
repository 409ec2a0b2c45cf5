"""Groups and formations: add from a template, rename, recolour, delete, graph, click mode."""

from __future__ import annotations

import viser

from app.designer.document import PALETTE
from app.designer.panels.base import Panel
from app.designer.scene import hex_rgb
from app.designer.session import CLICK_MODES
from app.designer.templates import TEMPLATES

GRAPHS = ("delaunay", "path", "ring", "complete", "edge list")


class GroupsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.group = gui.add_dropdown("Group", ("(none)",), hint="The group that edits and clicks apply to")
        self.click_mode = gui.add_dropdown("Click on ground", CLICK_MODES, initial_value=session.click_mode)
        with gui.add_folder("New formation", expand_by_default=False):
            self.template = gui.add_dropdown("Template", TEMPLATES, initial_value="grid")
            self.rows = gui.add_number("Rows", 3, min=1, max=200, step=1)
            self.cols = gui.add_number("Columns", 4, min=1, max=200, step=1)
            self.count = gui.add_number("Robots (line, circle, wedge)", 6, min=1, max=5000, step=1)
            self.spacing = gui.add_number("Spacing (m)", 1.0, min=0.05, max=100.0, step=0.05)
            self.heading = gui.add_number("Heading (deg)", 0.0, min=-360.0, max=360.0, step=5.0)
            self.add_button = gui.add_button("Add group", icon=viser.Icon.PLUS)
            self.apply_button = gui.add_button("Apply to selected group")
        with gui.add_folder("Selected group"):
            self.name = gui.add_text("Name", "")
            self.color = gui.add_rgb("Colour", (31, 119, 180))
            self.graph = gui.add_dropdown("Graph", GRAPHS, initial_value="delaunay")
            self.edge_a = gui.add_number("Edge from robot", 0, min=0, step=1)
            self.edge_b = gui.add_number("Edge to robot", 1, min=0, step=1)
            self.toggle_edge = gui.add_button("Add / remove edge")
            self.robot = gui.add_number("Robot", 0, min=0, step=1)
            self.delete_robot = gui.add_button("Delete robot")
            self.delete_group = gui.add_button("Delete group", color="red", icon=viser.Icon.TRASH)
        self._wire()
        self.refresh("scenario")

    def _shape(self) -> dict:
        return dict(
            rows=int(self.rows.value), cols=int(self.cols.value), count=int(self.count.value),
            spacing=float(self.spacing.value), heading=float(self.heading.value),
        )  # fmt: skip

    def _wire(self) -> None:
        s = self.session

        @self.group.on_update
        def _(ev) -> None:
            if not self.is_quiet and self.group.value in s.document.group_names:
                s.select(group=s.document.group_names.index(self.group.value))

        @self.click_mode.on_update
        def _(ev) -> None:
            if not self.is_quiet:
                s.select(mode=self.click_mode.value)

        @self.add_button.on_click
        def _(ev) -> None:
            centre = (0.0, 0.0)
            if self.edit(ev.client, "add_group", self.template.value, start=centre, **self._shape()):
                s.select(group=len(s.document.doc["groups"]) - 1)

        @self.apply_button.on_click
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "set_template", s.selected_group, self.template.value, **self._shape())

        @self.name.on_update
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "rename_group", s.selected_group, self.name.value)

        @self.color.on_update
        def _(ev) -> None:
            r, g, b = (int(c) for c in self.color.value)
            if s.document.doc["groups"]:
                self.edit(ev.client, "recolor_group", s.selected_group, f"#{r:02x}{g:02x}{b:02x}")

        @self.graph.on_update
        def _(ev) -> None:
            if s.document.doc["groups"] and self.graph.value != "edge list":
                self.edit(ev.client, "set_graph", s.selected_group, self.graph.value)

        @self.toggle_edge.on_click
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "toggle_edge", s.selected_group, int(self.edge_a.value), int(self.edge_b.value))

        @self.delete_robot.on_click
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "delete_robot", s.selected_group, int(self.robot.value))

        @self.delete_group.on_click
        def _(ev) -> None:
            if s.document.doc["groups"]:
                self.edit(ev.client, "delete_group", s.selected_group)

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        with s.lock:
            groups = s.document.doc["groups"]
            names = tuple(g["name"] for g in groups) or ("(none)",)
            with self.quiet():
                self.group.options = names
                self.click_mode.value = s.click_mode
                if groups:
                    g = groups[s.selected_group]
                    self.group.value = g["name"]
                    self.name.value = g["name"]
                    self.color.value = hex_rgb(g.get("color") or PALETTE[0])
                    self.graph.value = g["graph"] if isinstance(g["graph"], str) else "edge list"
                    self.robot.max = len(g["formation"]) - 1
                for handle in (
                    self.name,
                    self.color,
                    self.graph,
                    self.toggle_edge,
                    self.delete_robot,
                    self.delete_group,
                ):
                    handle.disabled = not groups
