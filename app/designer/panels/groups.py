"""Groups and formations: add from a template, rename, recolour, delete (after asking), graph,
click mode, the start and the selected robot as numbers. Every edit names its group by id."""

from __future__ import annotations

import viser

from app.designer.document import PALETTE
from app.designer.panels.base import Panel
from app.designer.scene import hex_rgb, notify
from app.designer.session import CLICK_MODES, EditRefused
from app.designer.templates import TEMPLATES

GRAPHS = ("mesh", "delaunay", "path", "ring", "complete", "edge list")


class GroupsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.group = gui.add_dropdown("Group", ("(none)",), hint="The group that your edits and clicks apply to")
        self.click_mode = gui.add_dropdown("Click on ground", CLICK_MODES, initial_value=session.click_mode)
        with gui.add_folder("New formation", expand_by_default=False):
            self.template = gui.add_dropdown("Template", TEMPLATES, initial_value="grid")
            self.rows = gui.add_number("Rows", 3, min=1, max=200, step=1)
            self.cols = gui.add_number("Columns", 4, min=1, max=200, step=1)
            self.count = gui.add_number("Robots (line, circle, wedge)", 6, min=1, max=5000, step=1)
            self.spacing = gui.add_number("Spacing (m)", 1.0, min=0.05, max=100.0, step=0.05)
            self.heading = gui.add_number("Heading (deg)", 0.0, min=-360.0, max=360.0, step=5.0)
            self.add_button = gui.add_button("Add group", icon=viser.Icon.PLUS,
                                             hint="Placed clear of the other groups and their paths")  # fmt: skip
            self.apply_button = gui.add_button("Apply to selected group")
        with gui.add_folder("Selected group"):
            self.name = gui.add_text("Name", "")
            self.color = gui.add_rgb("Colour", (31, 119, 180))
            self.start = gui.add_vector2("Start x, y (m)", (0.0, 0.0), step=0.05)
            self.graph = gui.add_dropdown("Graph", GRAPHS, initial_value="mesh")
            self.edge_a = gui.add_number("Edge from robot", 0, min=0, step=1)
            self.edge_b = gui.add_number("Edge to robot", 1, min=0, step=1)
            self.toggle_edge = gui.add_button("Add / remove edge")
            self.robot = gui.add_number("Robot", 0, min=0, step=1)
            self.robot_at = gui.add_vector2("Robot x, y at t = 0 (m)", (0.0, 0.0), step=0.05)
            self.delete_robot = gui.add_button("Delete robot")
            self.delete_group = gui.add_button("Delete group", color="red", icon=viser.Icon.TRASH)
        self.confirm = None  # the "delete group?" modal while it is open
        self.confirm_delete: viser.GuiButtonHandle | None = None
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
            gid = s.document.id_named(self.group.value)
            if not self.is_quiet and gid is not None:
                s.select(group=gid)

        @self.click_mode.on_update
        def _(ev) -> None:
            if not self.is_quiet:
                s.select(mode=self.click_mode.value)

        @self.add_button.on_click
        def _(ev) -> None:
            try:
                gid = s.edit("add_group", self.template.value, start=None, **self._shape())
            except EditRefused as err:
                notify(ev.client, "Edit refused", str(err), error=True)
                return
            s.select(group=gid)

        @self.apply_button.on_click
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "set_template", s.selected_group, self.template.value, **self._shape())

        @self.name.on_update
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "rename_group", s.selected_group, self.name.value)

        @self.color.on_update
        def _(ev) -> None:
            r, g, b = (int(c) for c in self.color.value)
            if s.selected_group is not None:
                self.edit(ev.client, "recolor_group", s.selected_group, f"#{r:02x}{g:02x}{b:02x}")

        @self.start.on_update
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "set_start", s.selected_group, tuple(float(c) for c in self.start.value))

        @self.graph.on_update
        def _(ev) -> None:
            if s.selected_group is not None and self.graph.value != "edge list":
                self.edit(ev.client, "set_graph", s.selected_group, self.graph.value)

        @self.toggle_edge.on_click
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "toggle_edge", s.selected_group, int(self.edge_a.value), int(self.edge_b.value))

        @self.robot.on_update
        def _(ev) -> None:
            if not self.is_quiet:
                s.select(robot=int(self.robot.value))

        @self.robot_at.on_update
        def _(ev) -> None:
            if s.selected_group is not None:
                at = tuple(float(c) for c in self.robot_at.value)
                self.edit(ev.client, "move_robot", s.selected_group, int(self.robot.value), at)

        @self.delete_robot.on_click
        def _(ev) -> None:
            if s.selected_group is not None:
                self.edit(ev.client, "delete_robot", s.selected_group, int(self.robot.value))

        @self.delete_group.on_click
        def _(ev) -> None:
            self.ask_delete(ev.client)

    def ask_delete(self, client) -> None:
        """Ask before deleting: a modal names the group and its robots; Delete removes that group
        (by id, so it is the one named even if others changed meanwhile)."""
        s = self.session
        gid = s.selected_group
        if gid is None or self.is_quiet:
            return
        g = s.document.group(gid)
        gui = self.server.gui
        self.confirm = modal = gui.add_modal(f"Delete group {g['name']}?")
        with modal:
            m = s.document.scenario.groups[s.document.index_of(gid)].size
            gui.add_markdown(f"Its {m} robots and its path go. Undo brings them back.")
            self.confirm_delete = yes = gui.add_button("Delete", color="red")
            no = gui.add_button("Cancel")

        @yes.on_click
        def _(ev) -> None:
            modal.close()
            self.confirm = self.confirm_delete = None
            self.edit(ev.client, "delete_group", gid)

        @no.on_click
        def _(ev) -> None:
            modal.close()
            self.confirm = self.confirm_delete = None

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        document = s.showing.document
        groups = document.doc["groups"]
        names = tuple(g["name"] for g in groups) or ("(none)",)
        gi = s.index_in(document)
        with self.quiet():
            self.group.options = names
            self.click_mode.value = s.click_mode
            if gi is not None:
                g = groups[gi]
                self.group.value = g["name"]
                self.name.value = g["name"]
                self.color.value = hex_rgb(g.get("color") or PALETTE[0])
                self.start.value = tuple(g["start"])
                self.graph.value = g["graph"] if isinstance(g["graph"], str) else "edge list"
                formation = document.scenario.groups[gi].formation  # either format: its first shape
                self.robot.max = len(formation) - 1
                j = min(int(s.state.robot), len(formation) - 1)
                if int(self.robot.value) != j:
                    self.robot.value = j
                off = formation[j]
                self.robot_at.value = (round(g["start"][0] + float(off[0]), 6), round(g["start"][1] + float(off[1]), 6))
            for handle in (self.name, self.color, self.start, self.graph, self.toggle_edge, self.robot_at,
                           self.delete_robot, self.delete_group):  # fmt: skip
                handle.disabled = gi is None
