"""Play, pause, step, restart, speed, and the time slider over what has been computed (marked at the
times the groups reach their storyboard's shapes)."""

from __future__ import annotations

from typing import Any

from app import viser_compat
from app.designer.panels.base import Panel
from app.designer.player import SPEEDS
from app.designer.text import md_escape
from core.results import words

SLIDER_PX = 194.0
"""px: the time slider's track in the main panel (its 24 em less the label column; 194 px measured in Chromium)."""
LABEL_CHAR_PX = 5.0
"""px: about one character of a mark's label (viser's small slider text: "170 s" measured 22 px, 4.4 a character)."""
LABEL_GAP_PX = 4.0
"""px: the least room between two labels."""


def spaced(labels: list[tuple[float, str | None]], duration: float, keep: set[float] = frozenset(),
           then: set[float] = frozenset()) -> list:  # fmt: skip
    """The marks with the labels that fit: a label is kept only where it overlaps no label kept before it
    (the times in ``keep`` first: a late or missed picture's word; then those in ``then``: the slider's ends;
    then the others in time order), so close key times share one number instead of printing over each other."""
    span = max(float(duration), 1e-9)
    kept: list[tuple[float, float]] = []  # (centre px, half width px) of the labels kept

    def fits(t: float, text: str) -> bool:
        x, half = t / span * SLIDER_PX, len(text) * LABEL_CHAR_PX / 2
        if all(abs(x - cx) >= half + ch + LABEL_GAP_PX for cx, ch in kept):
            kept.append((x, half))
            return True
        return False

    shown: dict[float, str] = {}
    for tier in (0, 1, 2):
        for t, text in labels:
            if text is not None and (0 if t in keep else 1 if t in then else 2) == tier and fits(t, text):
                shown[t] = text
    return [(t, shown.get(t)) for t, _ in labels]


def key_times(scenario, pictures: tuple[dict, ...] = ()) -> tuple[list[float], dict[float, str]]:
    """(every time a group reaches a storyboard key within the duration, sorted; the word of each time whose
    picture, any group's, stood late or was missed: ``late +57 s``, ``missed``)."""
    times = sorted({float(key.time) for g in scenario.groups for key in g.keys[1:] if key.time <= scenario.duration})
    late: dict[float, str] = {}
    for p in pictures:
        if p.get("final") and not p["holds"] and p["worst_m"] is not None:
            word = "missed" if p["stood_at"] is None else f"late +{p['late_s']:g} s" if p["late_s"] else "broke"
            if late.get(float(p["time"])) != "missed":  # of several groups' pictures at one time, the worst
                late[float(p["time"])] = word
    return times, late


def pictures_line(scenario, pictures: tuple[dict, ...] = ()) -> str:
    """Every key time in words under the slider, where a mark's label may have no room (mass-game's 220 s, too
    close to the end's 240 s): "Pictures at t = 35.7, 36.1, 170.0, 220.0 s" (a late or missed one says so:
    "220.0 s late +57 s"); empty without a storyboard."""
    times, late = key_times(scenario, pictures)
    if not times:
        return ""
    if not late:
        return "Pictures at " + words.times(times)
    return "Pictures at t = " + ", ".join(words.seconds(t) + (f" {late[t]}" if t in late else "") for t in times)


def key_marks(scenario, pictures: tuple[dict, ...] = ()) -> tuple[Any, ...] | None:
    """The time slider's marks: its ends (0 and the duration) and every time a group reaches a storyboard key
    (None: no storyboard); a time whose picture (any group's) stood late or was missed says so (``late +57 s``,
    ``missed``), labelled first, the ends next; a label that would print over another is left out (``spaced``:
    ``pictures_line`` lists them all in words)."""
    times, late = key_times(scenario, pictures)
    if not times:
        return None
    ends = {0.0, float(scenario.duration)}  # the slider's own range, labelled: where it starts and ends
    labels = [(t, f"{t:g} s {late[t]}" if t in late else f"{t:g} s") for t in sorted(set(times) | ends)]
    return viser_compat.slider_marks(spaced(labels, scenario.duration, set(late), ends))


class PlaybackPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        self.status = gui.add_markdown("**t = 0 s** · idle")
        self.buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Restart"))
        self.speed = gui.add_dropdown("Speed", tuple(SPEEDS), initial_value="x1")
        self.time = gui.add_slider("Time (s)", 0.0, 1.0, 0.1, 0.0, hint="Scrub back through what has been computed")
        self._shown_marks: tuple[Any, ...] | None = ()
        self.pictures = gui.add_markdown("", visible=False)  # every key time in words (not every mark has a label)
        self._shown_pictures = ""
        self.compare = gui.add_checkbox(
            "Compare with ORCA",
            False,
            hint="Run the RVO2 baseline on the same program: translucent ghosts, curves in the plots",
        )
        self.on_input(self.compare, lambda client, value, shown: session.set_compare_orca(value))
        player = session.player

        def scrub(client, value, shown) -> None:
            if not player.frames:
                return
            player.pause()
            ts = session.document.scenario.params.control_period
            session.show_frame(int(round(float(value) / ts)))

        self.on_press(self.buttons, lambda client, label: self.press(label), which=True)
        self.on_input(self.speed, lambda client, value, shown: player.set_speed(SPEEDS[value]))
        self.on_input(self.time, scrub)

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
            marks = key_marks(scenario, snap.pictures)
            if marks != self._shown_marks:  # the program's key times, then a picture's verdict as it comes
                self._shown_marks = marks
                viser_compat.set_slider_marks(self.time, marks)  # viser 1.1.1: a private prop
            line = pictures_line(scenario, snap.pictures)
            if line != self._shown_pictures:
                self._shown_pictures = line
                self.pictures.content = md_escape(line)
                self.pictures.visible = bool(line)
            frame = snap.frames.at(s.view_frame)
            t = frame.t if frame is not None else 0.0
            if abs(self.time.value - t) > 1e-9:
                self.show(self.time, t)
        computed = snap.computed
        message = snap.message
        if snap.status == "stopped":  # the barrier flag's sentence names the cause (A3) where there is one
            message = next((f.detail for f in snap.flags if f.check == "barrier"), message)
        status = snap.status
        if message and snap.status != "finished":  # "stopped at t = 21.7 s ...", not "stopped: stopped at ..."
            status = message if message.startswith(f"{snap.status} ") else f"{status}: {message}"
        self.status.content = (
            f"**t = {t:.1f} s** of {scenario.duration:g} s · computed to {computed:.1f} s · {md_escape(status)}"
        )
