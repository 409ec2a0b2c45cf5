"""The selected group's storyboard: its shapes (keys) in time order, each with its shape, the time
it is reached and the duration of the morph into it; add a shape (a template, text, the robots'
current positions, or explicit points), change a shape's time, morph or shape, move it earlier or
later, delete it. Every change is a command, undoable like the others.

The stage options here (the next shape's ghosts, the morph's assignment lines) are the shared
stage's, drawn by the render thread (``scene.Stage``)."""

from __future__ import annotations

import json

import numpy as np
import viser

from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.session import EditRefused
from app.designer.text import md_escape
from core.geometry import shapes

KINDS: tuple[str, ...] = (*shapes.TEMPLATES, "text", "capture current positions", "points")
"""What a new shape is made from (the templates, then text, a capture and explicit points)."""


def describe_key(key: dict) -> str:
    """A few words for a key's shape ("circle 1 m", "text 'A'", "6 points")."""
    if "template" in key:
        spec = key["template"]
        return f"{spec['kind']} {spec['spacing']:g} m" + (f", {spec['heading']:g} deg" if spec.get("heading") else "")
    if "text" in key:
        return f"text {key['text']['text']!r}"
    if "captured" in key:
        return f"captured ({len(key['captured'])} robots)"
    return f"{len(key.get('points', []))} points"


LEGEND = (
    "**On the stage**: ball = a robot (its group's colour); round ring = its desired position now; "
    "pale hollow diamond = its place in the group's **next picture** (Show next shape); thin line = which "
    "robot goes to which place (Show assignment lines)"
)
"""What each mark of the stage is (the Storyboard tab, under the stage options)."""

SHOWN_PICTURES = 40
"""Rows of the pictures table at most (the report lists them all)."""


def picture_state(p: dict) -> str:
    """How a picture went, or is going: ``on time``, ``late by 57 s``, ``missed``, ``left its place``,
    ``not shown``; while its hold goes on, ``stood at 62 s`` or ``due``."""
    if p["final"]:
        if p["holds"]:
            return "on time"
        if p["stood_at"] is None:
            return "**missed**" if p["worst_m"] is not None else "not shown"
        return f"**late by {p['late_s']:g} s**" if p["late_s"] else "**left its place**"
    if p["stood_at"] is not None:
        return f"stood at {p['stood_at']:g} s" + (f" (**{p['late_s']:g} s late**)" if p["late_s"] else "")
    return "due" if p["worst_m"] is None else "not yet at its place"


def pictures_table(pictures: tuple[dict, ...]) -> str:
    """Every group's pictures (the run's verdicts, at their absolute places): planned time, when it stood,
    how late or missed, and how far the farthest robot was from its place when it was due."""
    if not pictures:
        return ""
    rows = [
        f"| {md_escape(p['group'])} | {p['key']} | {p['time']:g} | "
        f"{'-' if p['stood_at'] is None else format(p['stood_at'], 'g')} | {picture_state(p)} | "
        f"{'-' if p['worst_m'] is None else format(p['worst_m'], '.3g')} |"
        for p in pictures[:SHOWN_PICTURES]
    ]
    more = f"\n\n... and {len(pictures) - SHOWN_PICTURES} more (the report lists them all)" if len(
        pictures) > SHOWN_PICTURES else ""  # fmt: skip
    tol = pictures[0]["tolerance_m"]
    return (
        f"**Pictures**: each stands when every robot is within {tol:.3g} m of its place (the stage's ghosts: "
        "where the picture should be)\n\n| group | shape | due (s) | stood at (s) | | farthest at due (m) |\n"
        "|---|---|---|---|---|---|\n" + "\n".join(rows) + more
    )


def storyboard_of(group: dict) -> list[dict]:
    """A group's keys in the file form of either format (format 1: its formation, at 0 s)."""
    return group.get("shapes") or [{"time": 0.0, "morph": 0.0, "points": group.get("formation", [])}]


class StoryboardPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.selected = 1  # this person's selected shape (a panel belongs to one person)
        self.title = gui.add_markdown("No group: add one in the Groups tab.")
        self.table = gui.add_markdown("")
        self.pictures = gui.add_markdown("")
        self._pictures_shown = ""
        self._pictures_of: tuple | None = None  # the pictures the table was made from (a run's frames refresh it)
        self.key = gui.add_dropdown("Shape", ("0",), hint="The shape that the fields below edit")
        self.time = gui.add_number("Reached at (s)", 0.0, min=0.0, step=0.5, hint="t_k: the picture is reached then")
        self.morph = gui.add_number("Morph (s)", 0.0, min=0.0, step=0.5,
                                    hint="d_k: the morph into it takes [t_k - d_k, t_k]")  # fmt: skip
        self.order = gui.add_button_group("Move shape", ("Earlier", "Later"))
        self.delete = gui.add_button("Delete shape", icon=viser.Icon.TRASH)
        with gui.add_folder("New shape"):
            self.kind = gui.add_dropdown("Made from", KINDS, initial_value="circle")
            self.spacing = gui.add_number("Shape spacing (m)", 1.0, min=0.05, step=0.05)
            self.heading = gui.add_number("Shape heading (deg)", 0.0, step=5.0)
            self.cols = gui.add_number("Grid columns", 3, min=1, step=1)  # no max: viser's page clamps to it unsaid
            self.text = gui.add_text("Text", "A")
            self.guide = gui.add_markdown("")
            self.use_count = gui.add_button("Use robots", visible=False,
                                            hint="Give the group as many robots as the text needs to read")  # fmt: skip
            self.points = gui.add_text("Points [[x, y], ...] (m)", "")
            self.at = gui.add_number("New shape at (s)", 0.0, min=0.0, step=0.5,
                                     hint="0: 20 s after the group's last shape")  # fmt: skip
            self.new_morph = gui.add_number("New shape's morph (s)", 10.0, min=0.0, step=0.5)
            self.add = gui.add_button("Add shape", icon=viser.Icon.PLUS)
            self.replace = gui.add_button("Replace selected shape")
        self.ghosts = gui.add_checkbox("Show next shape", stage.show_next_shape,
                                       hint="Ghosts where the group's next picture will be")  # fmt: skip
        self.lines = gui.add_checkbox("Show assignment lines", stage.show_assignment,
                                      hint="Which robot goes to which place of the next picture")  # fmt: skip
        self.legend = gui.add_markdown(LEGEND)
        self._wire()
        self.refresh("scenario")

    # -- guidance for a text picture ----------------------------------------------------------------

    def text_guidance(self) -> tuple[str, int | None]:
        """What the "New shape" fields' text needs: (a sentence, the robot count to offer, or None when the
        group has enough or the kind is not text)."""
        if self.kind.value != "text":
            return "", None
        gi = self.session.selected_index
        if gi is None:
            return "", None
        text, spacing = self.text.value, float(self.spacing.value)
        try:
            needed = shapes.robots_to_read(text, spacing=spacing)
        except ValueError as err:
            return f"Text: {md_escape(err)}", None
        group = self.session.document.scenario.groups[gi]
        says = (f"**{md_escape(text)}** needs about **{needed} robots** to read as letters (its strokes' length "
                f"divided by the spacing); {md_escape(group.name)} has {group.size}")  # fmt: skip
        if group.size >= needed:
            return says + ".", None
        return says + ": with fewer the letters break into dots.", needed

    def show_guidance(self) -> None:
        says, offer = self.text_guidance()
        self.guide.content = says
        if offer is not None:
            self.use_count.label = f"Use {offer} robots"
        self.use_count.visible = offer is not None

    def start_with(self, gid: int, count: int) -> dict:
        """The group's start picture (shape 0) for ``count`` robots, as ``set_key_shape`` takes it: its
        template or its text with that count, else a grid at its closest spacing (the spacing stays: a resampled start
        would squeeze the robots)."""
        first = storyboard_of(self.session.document.group(gid))[0]
        if "template" in first:
            spec = {k: v for k, v in first["template"].items() if k not in ("count", "rows")}
            return {"template": {**spec, "count": count}}
        if "text" in first:  # a text start stays that text, on more robots
            return {"text": {**{k: v for k, v in first["text"].items() if k != "count"}, "count": count}}
        gi = self.session.document.index_of(gid)
        spacing = shapes.min_spacing(self.session.document.scenario.groups[gi].formation)[0]
        spacing = float(self.spacing.value) if not np.isfinite(spacing) else round(float(spacing), 6)
        return {"template": {"kind": "grid", "spacing": spacing, "count": count}}

    # -- reading the fields ----------------------------------------------------------------------

    def shape(self) -> dict:
        """The shape the "New shape" fields describe, as a command carries it (capture: the positions on view)."""
        kind = self.kind.value
        spacing = float(self.spacing.value)
        if kind in shapes.TEMPLATES:
            spec: dict = {"kind": kind, "spacing": spacing}
            if float(self.heading.value):
                spec["heading"] = float(self.heading.value)
            if kind == "grid":
                spec["cols"] = int(self.cols.value)
            return {"template": spec}
        if kind == "text":
            return {"text": {"text": self.text.value, "spacing": spacing}}
        if kind == "points":
            return {"points": json.loads(self.points.value or "[]")}
        return {"captured": self.captured().tolist()}

    def captured(self) -> np.ndarray:
        """The selected group's robots on view (the frame shown, or the start), as offsets from their mean."""
        s = self.session
        gi = s.selected_index
        document = s.document
        frame = s.player.frame(s.view_frame)
        group = document.scenario.groups[gi]
        first = sum(g.size for g in document.scenario.groups[:gi])
        if frame is not None and frame.z.shape[0] == sum(g.size for g in document.scenario.groups):
            z = frame.z[first : first + group.size]
        else:
            z = group.initial_positions if group.initial_positions is not None else group.start + group.formation
        return np.round(shapes.capture(z), 6)

    # -- callbacks (they only edit or select) ------------------------------------------------

    def _wire(self) -> None:
        s = self.session

        def pick(client, value, shown) -> None:
            if value.split(":")[0].isdigit():
                self.selected = int(value.split(":")[0])
                s.mark("view")

        def key_edit(op: str):
            def apply(client, value, shown) -> None:
                if shown is not None:  # the group and shape the fields showed when the person typed
                    gid, k, revision = shown
                    self.edit(client, op, gid, k, float(value), base=revision)

            return apply

        def reorder(client) -> None:
            shown = self.shown
            if shown is None:
                return
            gid, k, revision = shown
            to = k + (-1 if self.order.value == "Earlier" else 1)
            if self.edit(client, "move_key", gid, k, to, base=revision):
                self.selected = to
                s.mark("view")

        def delete(client) -> None:
            shown = self.shown
            if shown is not None and self.edit(client, "delete_key", shown[0], shown[1], base=shown[2]):
                self.selected = max(shown[1] - 1, 1)
                s.mark("view")

        def add(client) -> None:
            shape = self.checked_shape(client)
            shown = self.shown
            if shape is None or shown is None:
                return
            gid = shown[0]
            at = float(self.at.value)
            try:
                k = s.edit("add_key", gid, shape, at if at > 0 else None, float(self.new_morph.value), base=shown[2])
            except EditRefused as err:
                notify(client, "Edit refused", str(err), error=True)
                s.mark("scenario")
                return
            self.selected = int(k)
            s.mark("view")
            says, offer = self.text_guidance() if "text" in shape else ("", None)
            if offer is not None:
                notify(client, "Too few robots to read", says.replace("**", "") + f' (press "Use {offer} robots")')
            duration = s.document.scenario.duration
            t = storyboard_of(s.document.group(gid))[k]["time"]
            if t > duration:
                ends = f"it is reached at {t:g} s; the program ends at {duration:g} s (Parameters tab: duration)"
                notify(client, "Shape after the end", ends)

        def use_count(client) -> None:
            _says, offer = self.text_guidance()
            shown = self.shown
            if offer is not None and shown is not None:
                if self.edit(client, "set_key_shape", shown[0], 0, self.start_with(shown[0], offer), base=shown[2]):
                    notify(client, "Robots for the text", f"the group starts with {offer} robots now (Undo: back)")
                    s.frame_all()  # a bigger group, maybe past the view: framed with the program, as Add group does
            self.show_guidance()

        def guidance(client, value, shown) -> None:
            self.show_guidance()

        def replace(client) -> None:
            shape = self.checked_shape(client)
            shown = self.shown
            if shape is not None and shown is not None:
                self.edit(client, "set_key_shape", shown[0], shown[1], shape, base=shown[2])

        def ghosts(client, value, shown) -> None:
            self.stage.show_next_shape = bool(value)  # a view option: the render thread draws it
            s.mark("frame")

        def lines(client, value, shown) -> None:
            self.stage.show_assignment = bool(value)
            s.mark("frame")

        self.on_input(self.key, pick)
        self.on_input(self.time, key_edit("set_key_time"))
        self.on_input(self.morph, key_edit("set_key_morph"))
        self.on_press(self.order, reorder)
        self.on_press(self.delete, delete)
        self.on_press(self.add, add)
        self.on_press(self.replace, replace)
        self.on_press(self.use_count, use_count)
        for handle in (self.kind, self.text, self.spacing):
            self.on_input(handle, guidance)
        self.on_input(self.ghosts, ghosts)
        self.on_input(self.lines, lines)

    def checked_shape(self, client) -> dict | None:
        try:
            return self.shape()
        except (ValueError, TypeError) as err:  # points that are not JSON
            notify(client, "Edit refused", f"points: expected JSON [[x, y], ...] in metres ({err})", error=True)
            return None

    # -- the render thread ---------------------------------------------------------------------

    def refresh(self, kind: str) -> None:
        pictures = self.session.showing.pictures
        table = self._pictures_shown if pictures is self._pictures_of else pictures_table(pictures)
        self._pictures_of = pictures
        if table != self._pictures_shown:  # while the run goes: once a picture stands, is late, or breaks
            self._pictures_shown = table
            self.pictures.content = table
        if kind == "frame":
            return
        s = self.session
        snap = s.showing
        gi = s.index_in(snap.document)
        with self.quiet():
            for handle in (self.key, self.time, self.morph, self.delete, self.add, self.replace):
                handle.disabled = gi is None
            if gi is None:
                self.shown = None
                self.title.content = "No group: add one in the Groups tab."
                self.table.content = ""
                if self.key.options != ("0",):
                    self.key.options = ("0",)
                self.show(self.time, 0.0)  # not the last group's values, greyed
                self.show(self.morph, 0.0)
                return
            g = snap.document.doc["groups"][gi]
            keys = storyboard_of(g)
            self.selected = min(max(self.selected, 0), len(keys) - 1)
            k = self.selected
            self.shown = (snap.document.ids[gi], k, snap.revision)
            self.title.content = (
                f"Storyboard of **{md_escape(g['name'])}**: {len(keys)} shape{'s' * (len(keys) != 1)}"
                + ("" if len(keys) > 1 else " (add one below: the group morphs into it)")
            )
            rows = [f"| {i} | {md_escape(describe_key(key))} | {key['time']:g} | {key['morph']:g} |"
                    for i, key in enumerate(keys)]  # fmt: skip
            self.table.content = "| # | shape | reached at (s) | morph (s) |\n|---|---|---|---|\n" + "\n".join(rows)
            labels = tuple(f"{i}: {describe_key(key)} at {key['time']:g} s" for i, key in enumerate(keys))
            if self.key.options != labels:
                self.key.options = labels
            self.show(self.key, labels[k])
            self.show(self.time, keys[k]["time"])
            self.show(self.morph, keys[k]["morph"])
            for handle in (self.time, self.morph, self.delete):
                handle.disabled = k == 0  # the start: time 0, no morph
        if self.kind.value == "text":  # the group or its robot count may have changed
            self.show_guidance()
