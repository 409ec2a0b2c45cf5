"""Plan pass-through (in the Repair tab): the pass-through planner (``core.studies.passthrough``) for every
crossing of the program on stage, or for one pair of groups, in the background; the plan's report, the lane
formations previewed as ghosts on this person's stage with their key times, and "Apply" as one undoable edit.

The ghosts are each inserted key's robots at their places zbar^d(t_k) + P_k[j] (the planned program's own
desired path and shape), with a label "<group> lanes t = 20.6 s". The plan is for the program it was made for:
after another edit the preview goes and Apply refuses (plan again); its report stays, marked as for the program
before, until a load, New program or an undo past the plan clears it. Only the render thread draws
(``draw_preview``, from ``View.refresh``)."""

from __future__ import annotations

import numpy as np
import viser

from app.designer.panels.base import Panel, Worker, fresh_preview
from app.designer.panels.repair import report_markdown
from app.designer.scene import group_color, hex_rgb, notify
from app.designer.text import md_escape
from core.files import scenario_file
from core.geometry import storyboard
from core.results.words import at_time
from core.studies import passthrough

STALE = "*The program changed since this plan: press Plan pass-through to plan again.*"
"""What the plan's status says once an edit came after it (its report stays below, for reading)."""
ALL = "all crossings"
"""The pair choice that plans every crossing (sequencing a third group through the same point)."""


def advice(plan: passthrough.Plan) -> str:
    """What to change, by the fields' labels, for the morphs that did not fit ("" when every morph fit)."""
    lines = []
    params = plan.scenario.params
    if any(s.sensing for s in plan.shortfalls):
        lines.append(
            f"What to change: groups sense each other from **R_sense (m)** (Parameters tab, now "
            f"{params.sense_radius:g}), and the morph into lanes must be over before they do: start the groups "
            f"farther apart than {params.sense_radius:g} m (Groups tab, **Start x, y (m)**), or make them meet "
            "later (Path tab, a later **Waypoint time (s)**)."
        )
    if any(not s.sensing and "back into" in s.what for s in plan.shortfalls):
        lines.append(
            "What to change: the morph back out of the lanes starts once the pair is clear: give the next "
            "picture more time (Storyboard tab, a later **Reached at (s)**), or a longer **Duration (s)** "
            "(Parameters tab) when there is no next picture."
        )
    return "  \n".join(lines)


class PassThroughPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        gui.add_markdown(
            "Pictures that would meet cross in interleaved lanes instead: every original shape keeps its time."
        )
        self.pair = gui.add_dropdown("Pass-through for", (ALL,), hint="every crossing, or one pair of groups")
        self.plan_button = gui.add_button("Plan pass-through", icon=viser.Icon.ARROWS_CROSS)
        self.plan_status = gui.add_markdown("")
        self.preview_toggle = gui.add_checkbox("Preview lanes", True, disabled=True,
                                               hint="ghosts of the lane formations at their key times")  # fmt: skip
        self.apply_button = gui.add_button("Apply pass-through", disabled=True)
        self.plan: passthrough.Plan | None = None
        self.preview: tuple[int, passthrough.Plan] | None = None  # (revision, plan), drawn by the render thread
        self.preview_nodes: list = []
        self._drawn: tuple | None = None
        self._revision = -1
        self._worker = Worker("massgame-passthrough")
        self.plan_button.on_click(lambda ev: self.start(ev.client))
        self.apply_button.on_click(lambda ev: self.apply(ev.client))
        self.preview_toggle.on_update(lambda ev: self.set_preview())

    def refresh(self, kind: str) -> None:
        if kind == "frame":
            return
        names = tuple(g.name for g in self.session.document.scenario.groups)
        pairs = (ALL, *(f"{a} + {b}" for i, a in enumerate(names) for b in names[i + 1 :]))
        if pairs != tuple(self.pair.options):
            with self.quiet():
                value = self.pair.value if self.pair.value in pairs else ALL
                self.pair.options = pairs
                self.pair.value = value
        if self.session.showing.revision > self._revision and not self._worker.busy:
            if self.plan is not None:
                self.plan = None
                self.preview = None
                self.apply_button.disabled = True
                self.preview_toggle.disabled = True
            status = self.plan_status.content
            if status and (status.startswith("applied: ") or self.session.replaced_since(self._revision)):
                # a load, New program or an undo past the plan: its groups may be gone, its words say nothing
                self.plan_status.content = ""
            elif status and not status.startswith(STALE):
                self.plan_status.content = STALE + "  \n" + status

    def start(self, client: viser.ClientHandle | None) -> bool:
        """Plan in the background; False (and a notification) when it cannot start."""
        if self._worker.busy:
            notify(client, "Planning", "a plan is being made: wait for it", error=True)
            return False
        scenario = self.session.document.scenario
        if len(scenario.groups) < 2:
            notify(client, "Nothing to plan", "a pass-through needs two groups", error=True)
            return False
        pair = None if self.pair.value == ALL else tuple(self.pair.value.split(" + "))
        self._revision = self.session.revision
        self.plan = None
        self.apply_button.disabled = True
        self.preview_toggle.disabled = True
        self.set_preview()
        self.plan_button.disabled = True
        self.plan_status.content = "predicting the crossings..."
        self._worker.start(self._work, scenario, pair)
        return True

    def wait(self, timeout: float = 120.0) -> bool:
        return self._worker.wait(timeout)

    def _work(self, scenario, pair) -> None:
        try:
            plan = passthrough.plan(scenario, pair=pair)
        except Exception as err:  # a program the planner cannot read: say so in the panel
            self.plan_status.content = f"the plan failed: {md_escape(err)}"
            return
        finally:
            self.plan_button.disabled = False
        self.plan = plan
        self.plan_status.content = report_markdown(plan.report())
        if hint := advice(plan):
            self.plan_status.content += "  \n" + hint
        if plan.changed:
            self.apply_button.disabled = False
            self.preview_toggle.disabled = False
        self.set_preview()

    def set_preview(self) -> None:
        plan = self.plan
        on = plan is not None and plan.changed and self.preview_toggle.value and not self.preview_toggle.disabled
        self.preview = (self._revision, plan) if on and self.session.revision == self._revision else None
        self.session.mark("view")

    def draw_preview(self, scene: viser.SceneApi, snap) -> None:
        """The inserted keys' ghosts (render thread only); nothing once the program on stage is another."""
        shown = fresh_preview(self, snap)
        if shown is None:
            return
        planned = shown[1].scenario
        by_name = {g.name: (gi, g) for gi, g in enumerate(planned.groups)}
        for n, ins in enumerate(shown[1].inserted):
            gi, g = by_name[ins.group]
            places = g.path.evaluate(ins.time)[0] + storyboard.composed_offsets(g)[ins.key]
            light = tuple(int(c + (255 - c) * 0.55) for c in hex_rgb(group_color(planned, gi)))
            pts = np.concatenate([places, np.full((len(places), 1), 0.05)], axis=1).astype(np.float32)
            self.preview_nodes.append(scene.add_point_cloud(
                f"/passthrough-preview/{gi}/{n}", pts, colors=light, point_size=0.18, point_shape="circle",
            ))  # fmt: skip
            what = "lanes" if ins.kind == "lanes" else "back"
            top = places[np.argmax(places[:, 1])]
            self.preview_nodes.append(scene.add_label(
                f"/passthrough-preview/{gi}/{n}-label", f"{g.name} {what} {at_time(ins.time)}",
                position=(top[0], top[1] + 0.5, 0.6), font_screen_scale=0.7,
            ))  # fmt: skip

    def apply(self, client: viser.ClientHandle | None) -> bool:
        """The plan applied to the program it was made for, as one undoable edit."""
        plan = self.plan
        if plan is None or not plan.changed:
            return False
        if self.session.revision != self._revision:
            notify(client, "Not applied", "the program changed since the plan: press Plan pass-through again",
                   error=True)  # fmt: skip
            return False
        done = f"{len(plan.crossings)} pass-through(s), {len(plan.inserted)} key(s) inserted"
        self.session.load_document(scenario_file.to_document(plan.scenario), words=f"applied the pass-through ({done})")
        self._revision = self.session.revision  # the "applied" line holds until the next edit
        notify(client, "Applied", done)
        self.plan_status.content = f"applied: {done}; Undo takes it back"
        self.plan = None
        self.apply_button.disabled = True
        self.preview_toggle.disabled = True
        self.set_preview()
        return True
