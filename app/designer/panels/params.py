"""The program's parameters: every controller parameter with its unit, duration, settle time,
integration mode; and view options."""

from __future__ import annotations

from app.designer.labels import PARAMS, SETTINGS
from app.designer.panels.base import Panel


class ParamsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        doc = session.document.doc
        self.numbers = {}
        for key, label, step in PARAMS:
            handle = gui.add_number(label, doc["params"][key], min=0.0, step=step)
            self.on_input(handle, lambda client, value, shown, key=key: self.edit(
                client, "set_param", key, float(value), base=shown))  # fmt: skip
            self.numbers[key] = handle
        self.duration = gui.add_number(SETTINGS["duration"], doc["duration"], min=0.1, step=1.0)
        self.settle = gui.add_number(SETTINGS["settle_time"], doc["settle_time"], min=0.0, step=1.0)
        self.method = gui.add_dropdown(SETTINGS["integration.method"], ("zoh", "rk4"),
            initial_value=doc["integration"]["method"],
            hint="zoh: input held over each period (a real 10 Hz robot); rk4: fine mode, sub-steps of Ts")  # fmt: skip
        self.substeps = gui.add_number(
            SETTINGS["integration.substeps"], doc["integration"]["substeps"], min=1, step=1
        )  # no max: the page would clamp to it unsaid; the program's rule (at most 1000) refuses in words
        for handle, name, convert in ((self.duration, "duration", float), (self.settle, "settle_time", float),
                                      (self.method, "integration.method", str),
                                      (self.substeps, "integration.substeps", int)):  # fmt: skip
            self.on_input(handle, lambda client, value, shown, name=name, convert=convert: self.edit(
                client, "set_setting", name, convert(value), base=shown))  # fmt: skip
        self.trails = gui.add_checkbox("Show trails", stage.show_trails)
        self.safe = gui.add_checkbox("Show R_safe circles", stage.show_safe_circles)

        def trails(client, value, shown) -> None:
            stage.show_trails = bool(value)  # a view option: the render thread draws it
            session.mark("frame")

        def safe(client, value, shown) -> None:
            stage.show_safe_circles = bool(value)
            stage.rebuild_soon()
            session.mark("view")

        self.on_input(self.trails, trails)
        self.on_input(self.safe, safe)

    def refresh(self, kind: str) -> None:
        if kind != "scenario":
            return
        snap = self.session.showing
        doc = snap.document.doc
        self.shown = snap.revision  # a settings edit is refused if another person changed them since
        for key, handle in self.numbers.items():
            self.show(handle, doc["params"][key])
        self.show(self.duration, doc["duration"])
        self.show(self.settle, doc["settle_time"])
        self.show(self.method, doc["integration"]["method"])
        self.show(self.substeps, doc["integration"]["substeps"])
