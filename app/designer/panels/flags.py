"""The flags: every finding as it appears, in the order that explains a run (what kept it from
starting, what stopped it, the assumptions behind that, the conditions), each a button that jumps to
its start and rings the robots flagged there. A run that cannot start (A1/A2), a barrier stop, A3
and A6 also raise a red banner and a notification, so they cannot be missed."""

from __future__ import annotations

import html

import viser

from app.designer.panels.base import Panel
from app.designer.text import md_escape
from core.checks.dynamic import order_flags
from core.checks.static import Flag

LOUD = ("A3", "A6", "barrier")
MAX_BUTTONS = 40
EXPLAIN = {
    "A1": "conditions (6)/(7) fail at t = 0",
    "A2": "initial values not finite or bounded",
    "A3": "robots interact while their path moves",
    "A4": "same-group robots within R_safe in the formation (at a shape, or along a morph)",
    "A5": "same-group robots inside R_safe",
    "A6": "the crossing is not finished by the end",
    "graph": "disconnected graph, or edges a picture stretches",
    "stiffness": "a graph too stiff for the control period: a formation barrier stop is predicted",
    "radii": "2r < R_safe < R_sense does not hold",
    "(6)": "formation mix-up above eps",
    "(7)": "collision",
    "(8)": "a robot is not at its place over the final settle window",
    "barrier": "the run stopped at a barrier",
    "morph": "a zero-length morph jumps the formation mix-up",
    "picture": "a storyboard picture does not stand at its place on time and through its hold",
    "crossing": "two groups' pictures are predicted to meet without lanes: plan a pass-through (Repair tab)",
    "overlap": "a picture of one group lies over another group's place at the same time",
    "text": "a text picture has too few robots to read as letters",
}


def flag_label(flag: Flag) -> str:
    when = f"t = {flag.t_start:g} s" if flag.t_start == flag.t_end else f"t = {flag.t_start:g}-{flag.t_end:g} s"
    robots = ", ".join(flag.robots[:3]) + (f" +{len(flag.robots) - 3}" if len(flag.robots) > 3 else "")
    return f"{flag.check} · {when} · {robots or 'scenario'}"


class FlagsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        self.banner = server.gui.add_html("", visible=False)
        self.folder = None
        self.summary = None
        self._buttons: list[viser.GuiButtonHandle] = []
        self._shown: tuple = ()
        self._announced: set = set()  # checks (and ("refused", message)) already notified

    def build_list(self) -> None:
        """The folder of flag buttons, in the run view beside the stage (above the plots)."""
        from app.designer.panels.plots import run_view

        with run_view(self.server):
            self.folder = self.server.gui.add_folder("Flags")
        with self.folder:
            self.summary = self.server.gui.add_markdown("No flags.")

    def refresh(self, kind: str) -> None:
        if self.folder is None:
            return
        snap = self.session.showing
        flags = order_flags(list(snap.flags))
        loud = [f for f in flags if f.check in LOUD]
        refused = snap.message if snap.status == "refused" else ""
        if refused or loud:
            items = (f"<div><b>Cannot start</b>: {html.escape(refused)}</div>" if refused else "") + "".join(
                f"<div><b>{html.escape(f.check)}</b>: {html.escape(EXPLAIN.get(f.check, ''))} "
                f"({html.escape(flag_label(f).split(' · ', 1)[1])})</div>"
                for f in loud[:4]
            )
            self.banner.content = (
                '<div style="background:#c62828;color:white;padding:8px;border-radius:6px;font-size:14px">'
                f"&#9888; {items}</div>"
            )
            self.banner.visible = True
        else:
            self.banner.visible = False
        if refused and ("refused", refused) not in self._announced:
            self._announced.add(("refused", refused))
            for client in self.server.get_clients().values():
                client.add_notification(
                    "The run cannot start", refused, color="red", auto_close_seconds=None, with_close_button=True
                )
        for check in sorted({f.check for f in loud} - self._announced):
            self._announced.add(check)
            for client in self.server.get_clients().values():
                client.add_notification(
                    f"{check}: {EXPLAIN.get(check, '')}", "See the Flags panel; robots involved are ringed in red.",
                    color="red", auto_close_seconds=8.0,
                )  # fmt: skip
        if kind == "scenario" or not flags:
            self._announced &= {f.check for f in loud} | ({("refused", refused)} if refused else set())
        signature = tuple((f.check, f.t_start, f.t_end, f.robots) for f in flags[:MAX_BUTTONS])
        if signature == self._shown:
            return
        self._shown = signature
        for button in self._buttons:
            button.remove()
        self._buttons = []
        counts = {}
        for f in flags:
            counts[f.check] = counts.get(f.check, 0) + 1
        self.summary.content = (
            "No flags." if not flags else "**" + ", ".join(f"{md_escape(k)}: {v}" for k, v in counts.items()) + "**"
        )
        with self.folder:
            for f in flags[:MAX_BUTTONS]:
                button = self.server.gui.add_button(
                    flag_label(f), color="red" if f.check in LOUD else None, hint=f.detail[:400]
                )  # the sentence says what and how much: a newcomer sees it on hovering
                button.on_click(lambda ev, f=f: self.jump(f))
                self._buttons.append(button)

    def jump(self, flag: Flag) -> None:
        """Jump the time slider to the flag's start and ring the robots flagged there (not every robot
        the flag gathered over its whole interval)."""
        session = self.session
        player = session.player
        player.pause()
        ts = session.document.scenario.params.control_period
        session.show_frame(int(round(flag.t_start / ts)), highlight=flag.ringed)
