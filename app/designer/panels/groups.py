"""Groups and formations: add from a template, rename, recolour, delete (after asking), graph,
click mode, the start and the selected robot as numbers. Every edit names its group by id."""

from __future__ import annotations

import viser

from app.designer.panels.base import Panel
from app.designer.scene import default_color, hex_rgb, notify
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
            # (no max: the page would clamp a larger number without a word; templates.formation refuses it)
            self.rows = gui.add_number("Rows", 3, min=1, step=1)
            self.cols = gui.add_number("Columns", 4, min=1, step=1)
            self.count = gui.add_number("Robots (line, circle, wedge)", 6, min=1, step=1)
            self.spacing = gui.add_number("Spacing (m)", 1.0, min=0.05, step=0.05)  # no max: the page clamps unsaid
            self.heading = gui.add_number("Heading (deg)", 0.0, step=5.0)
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

        def on_group(edit):
            """An input that edits the group the panel showed when it came (``shown``: its id and revision)."""
            return lambda client, value, shown: shown is not None and edit(client, value, shown)

        def group_edit(client, op: str, shown, *args) -> bool:
            gid, revision = shown
            return self.edit(client, op, gid, *args, base=revision)

        def pick(client, value, shown) -> None:
            gid = s.document.id_named(value)
            if gid is not None:
                s.select(group=gid)

        self.on_input(self.group, pick)
        self.on_input(self.click_mode, lambda client, value, shown: s.select(mode=value))

        def add(client) -> None:
            try:
                gid = s.edit("add_group", self.template.value, start=None, **self._shape())
            except EditRefused as err:
                notify(client, "Edit refused", str(err), error=True)
                return
            s.select(group=gid)
            s.frame_all()  # it is placed clear of the others, maybe off the view (under the main panel)

        self.on_press(self.add_button, add)
        self.on_press(self.apply_button, lambda client: self.shown is not None and group_edit(
            client, "set_template", self.shown, self.template.value, **self._shape()))  # fmt: skip
        self.on_input(self.name, on_group(lambda c, v, shown: group_edit(c, "rename_group", shown, v)))

        def recolor(client, value, shown) -> None:
            r, g, b = (int(c) for c in value)
            group_edit(client, "recolor_group", shown, f"#{r:02x}{g:02x}{b:02x}")

        self.on_input(self.color, on_group(recolor))
        self.on_input(self.start, on_group(
            lambda c, v, shown: group_edit(c, "set_start", shown, tuple(float(x) for x in v))))  # fmt: skip
        self.on_input(self.graph, on_group(
            lambda c, v, shown: v != "edge list" and group_edit(c, "set_graph", shown, v)))  # fmt: skip
        self.on_press(self.toggle_edge, lambda client: self.shown is not None and group_edit(
            client, "toggle_edge", self.shown, int(self.edge_a.value), int(self.edge_b.value)))  # fmt: skip
        self.on_input(self.robot, lambda client, value, shown: s.select(robot=int(value)))
        self.on_input(self.robot_at, on_group(lambda c, v, shown: group_edit(
            c, "move_robot", shown, int(self.robot.value), tuple(float(x) for x in v))))  # fmt: skip
        self.on_press(self.delete_robot, lambda client: self.shown is not None and group_edit(
            client, "delete_robot", self.shown, int(self.robot.value)))  # fmt: skip
        self.on_press(self.delete_group, self.ask_delete)

    def ask_delete(self, client) -> None:
        """Ask before deleting: a modal names the group and its robots; Delete removes that group
        (by id, so it is the one named even if others changed meanwhile)."""
        s = self.session
        gid = s.selected_group
        if gid is None:
            return
        g = s.document.group(gid)
        gui = self.server.gui
        self.confirm = modal = gui.add_modal(f"Delete group {g['name']}?")
        with modal:
            m = s.document.scenario.groups[s.document.index_of(gid)].size
            gui.add_markdown(f"Its {m} robots and its path go. Undo brings them back.")
            self.confirm_delete = yes = gui.add_button("Delete", color="red")
            no = gui.add_button("Cancel")

        def delete(client) -> None:
            modal.close()
            self.confirm = self.confirm_delete = None
            self.edit(client, "delete_group", gid)

        def keep(client) -> None:
            modal.close()
            self.confirm = self.confirm_delete = None

        self.on_press(yes, delete)
        self.on_press(no, keep)

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        s = self.session
        snap = s.showing
        document = snap.document
        groups = document.doc["groups"]
        names = tuple(g["name"] for g in groups) or ("(none)",)
        gi = s.index_in(document)
        self.shown = None if gi is None else (document.ids[gi], snap.revision)
        with self.quiet():
            if self.group.options != names:
                self.group.options = names
            self.show(self.click_mode, s.click_mode)
            if gi is not None:
                g = groups[gi]
                self.show(self.group, g["name"])
                self.show(self.name, g["name"])
                self.show(self.color, hex_rgb(g.get("color") or default_color(g["name"], gi)))
                self.show(self.start, tuple(g["start"]))
                self.show(self.graph, g["graph"] if isinstance(g["graph"], str) else "edge list")
                formation = document.scenario.groups[gi].formation  # either format: its first shape
                if self.robot.max != len(formation) - 1:
                    self.robot.max = len(formation) - 1
                j = min(int(s.state.robot), len(formation) - 1)
                self.show(self.robot, j)
                off = formation[j]
                self.show(self.robot_at, (round(g["start"][0] + float(off[0]), 6),
                                          round(g["start"][1] + float(off[1]), 6)))  # fmt: skip
            if gi is None:  # no group (a new program): empty fields, not the last group's values greyed
                self.show(self.name, "")
                self.show(self.start, (0.0, 0.0))
                self.show(self.robot, 0)
                self.show(self.robot_at, (0.0, 0.0))
            for handle in (self.name, self.color, self.start, self.graph, self.toggle_edge, self.robot_at,
                           self.delete_robot, self.delete_group):  # fmt: skip
                if handle.disabled != (gi is None):
                    handle.disabled = gi is None
