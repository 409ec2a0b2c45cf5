"""The program's parameters: every controller parameter with its unit, duration, settle time,
integration mode; and view options."""

from __future__ import annotations

from app.designer.panels.base import Panel

PARAMS = (
    ("robot_radius", "r, robot radius (m)", 0.01),
    ("safe_radius", "R_safe (m)", 0.01),
    ("sense_radius", "R_sense (m)", 0.1),
    ("epsilon", "eps, mix-up bound (m)", 0.01),
    ("c1z", "c1z, formation position", 0.001),
    ("c1v", "c1v, formation velocity", 0.01),
    ("c2z", "c2z, collision position", 1e-7),
    ("c2v", "c2v, collision velocity", 1e-5),
    ("c3z", "c3z, tracking position", 0.0005),
    ("c3v", "c3v, tracking velocity", 0.01),
    ("control_period", "Ts, control period (s)", 0.01),
)


class ParamsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        doc = session.document.doc
        self.numbers = {}
        for key, label, step in PARAMS:
            handle = gui.add_number(label, doc["params"][key], min=0.0, step=step)
            handle.on_update(lambda ev, key=key, h=handle: self.edit(ev.client, "set_param", key, float(h.value)))
            self.numbers[key] = handle
        self.duration = gui.add_number("Duration (s)", doc["duration"], min=0.1, step=1.0)
        self.settle = gui.add_number("Settle time for A6 (s)", doc["settle_time"], min=0.0, step=1.0)
        self.method = gui.add_dropdown("Integration", ("zoh", "rk4"), initial_value=doc["integration"]["method"],
            hint="zoh: input held over each period (a real 10 Hz robot); rk4: fine mode, sub-steps of Ts")  # fmt: skip
        self.substeps = gui.add_number("RK4 sub-steps", doc["integration"]["substeps"], min=1, max=1000, step=1)
        self.duration.on_update(lambda ev: self.edit(ev.client, "set_setting", "duration", float(self.duration.value)))
        self.settle.on_update(lambda ev: self.edit(ev.client, "set_setting", "settle_time", float(self.settle.value)))
        self.method.on_update(lambda ev: self.edit(ev.client, "set_setting", "integration.method", self.method.value))
        self.substeps.on_update(
            lambda ev: self.edit(ev.client, "set_setting", "integration.substeps", int(self.substeps.value))
        )
        self.trails = gui.add_checkbox("Show trails", stage.show_trails)
        self.safe = gui.add_checkbox("Show R_safe circles", stage.show_safe_circles)

        @self.trails.on_update
        def _(ev) -> None:
            stage.show_trails = bool(self.trails.value)  # a view option: the render thread draws it
            session.mark("frame")

        @self.safe.on_update
        def _(ev) -> None:
            stage.show_safe_circles = bool(self.safe.value)
            stage.rebuild_soon()
            session.mark("view")

    def refresh(self, kind: str) -> None:
        if kind != "scenario":
            return
        doc = self.session.showing.document.doc
        with self.quiet():
            for key, handle in self.numbers.items():
                handle.value = doc["params"][key]
            self.duration.value = doc["duration"]
            self.settle.value = doc["settle_time"]
            self.method.value = doc["integration"]["method"]
            self.substeps.value = doc["integration"]["substeps"]
