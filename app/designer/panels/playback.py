"""Play, pause, step, restart, speed, and the time slider over what has been computed (marked at the
times the groups reach their storyboard's shapes)."""

from __future__ import annotations

from typing import Any

from app import viser_compat
from app.designer.panels.base import Panel
from app.designer.player import SPEEDS
from app.designer.text import md_escape

MAX_LABELLED_MARKS = 8
"""Above this many key times the slider's marks carry no numbers (they would overlap)."""


def key_marks(scenario) -> tuple[Any, ...] | None:
    """The time slider's marks: every time a group reaches a storyboard key (None: no storyboard)."""
    times = sorted({float(key.time) for g in scenario.groups for key in g.keys[1:] if key.time <= scenario.duration})
    if not times:
        return None
    label = len(times) <= MAX_LABELLED_MARKS
    return viser_compat.slider_marks([(t, f"{t:g} s" if label else None) for t in times])


class PlaybackPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.status = gui.add_markdown("**t = 0 s** · idle")
        self.buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Restart"))
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="x1")
        self.time = gui.add_slider("Time (s)", 0.0, 1.0, 0.1, 0.0, hint="Scrub back through what has been computed")
        self.compare = gui.add_checkbox(
            "Compare with ORCA",
            False,
            hint="Run the RVO2 baseline on the same program: translucent ghosts, curves in the plots",
        )
        self.compare.on_update(lambda ev: None if self.is_quiet else session.set_compare_orca(self.compare.value))
        player = session.player

        @self.buttons.on_click
        def _(ev) -> None:
            self.press(self.buttons.value)

        @self.speed.on_update
        def _(ev) -> None:
            player.set_speed(SPEEDS[self.speed.value])

        @self.time.on_update
        def _(ev) -> None:
            if self.is_quiet:
                return
            frames = player.frames
            if not frames:
                return
            player.pause()
            ts = session.document.scenario.params.control_period
            session.show_frame(int(round(float(self.time.value) / ts)))

        self.refresh("scenario")

    def press(self, button: str) -> None:
        """Play, Pause, Step or Restart."""
        player = self.session.player
        if button != "Pause":
            self.session.show_frame(None)  # follow the newest frame again
        {"Play": player.play, "Pause": player.pause, "Step": player.step, "Restart": player.restart}[button]()

    def refresh(self, kind: str) -> None:
        s = self.session
        snap = s.showing
        scenario = snap.document.scenario
        ts = scenario.params.control_period
        with self.quiet():
            if kind == "scenario":
                self.time.max = max(scenario.duration, ts)
                self.time.step = ts
                viser_compat.set_slider_marks(self.time, key_marks(scenario))  # viser 1.1.1: a private prop
            frame = snap.frames.at(s.view_frame)
            t = frame.t if frame is not None else 0.0
            if abs(self.time.value - t) > 1e-9:
                self.time.value = t
        computed = snap.computed
        message = snap.message
        if snap.status == "stopped":  # the barrier flag's sentence names the cause (A3) where there is one
            message = next((f.detail for f in snap.flags if f.check == "barrier"), message)
        status = snap.status + (f": {message}" if message and snap.status != "finished" else "")
        self.status.content = (
            f"**t = {t:.1f} s** of {scenario.duration:g} s · computed to {computed:.1f} s · {md_escape(status)}"
        )
