"""The flags: every finding as it appears, in the order that explains a run (what kept it from
starting, what stopped it, the assumptions behind that, the conditions), each a button that jumps to
its start and rings the robots flagged there. A run that cannot start (A1/A2), a barrier stop, A3
and A6 also raise a red banner and a notification, so they cannot be missed."""

from __future__ import annotations

import html
import time

import viser

from app.designer.panels.base import Panel
from app.designer.text import md_escape
from core.checks.dynamic import order_flags
from core.checks.static import Flag
from core.results.words import at_time, span

LOUD = ("A3", "A6", "barrier")
MAX_BUTTONS = 40
EXPLAIN = {
    "A1": "conditions (6)/(7) fail at t = 0",
    "A2": "initial values not finite or bounded",
    "A3": "robots inside R_safe (of any group) or in another group's velocity cone while their path moves",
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

ADVICE = {
    "A1": "The program breaks (6) or (7) at its start, so the run cannot start: move the robots or the groups apart.",
    "A2": "A start position or velocity is not a finite number: check the scenario file's numbers.",
    "A3": (
        "Robots of two groups meet (inside R_safe or the velocity cone) while a path still moves them, outside the "
        "paper's proof: hold the paths still while the groups meet, or plan a pass-through (Repair tab)."
    ),
    "A4": (
        "Two robots of one group are within R_safe in its formation: widen the spacing or lower R_safe "
        "(Parameters tab)."
    ),
    "A5": "Two robots of one group came within R_safe during the run: widen the spacing or slow the path.",
    "A6": (
        "The groups still meet at the end, so the crossing does not finish: give it more time (a longer "
        "duration, Parameters tab) or end the paths farther apart."
    ),
    "graph": (
        "A group's communication graph falls apart, or a later picture stretches its edges to over 3 times "
        "their first length: pick a connected graph (Groups tab: Graph, e.g. mesh) or a picture closer to the"
        " first shape."
    ),
    "stiffness": (
        "A group's graph is too stiff for the control period, so a formation barrier stop is predicted: pick "
        "a graph with fewer edges per robot (Groups tab: Graph, mesh)."
    ),
    "radii": "The radii are out of order (2r < R_safe < R_sense): set them in that order (Parameters tab).",
    "(6)": (
        "A group's robots mixed up their formation (mix-up above eps): give the crossing more time, or try "
        "Find a fix or a pass-through (Repair tab)."
    ),
    "(7)": (
        "Two robots came closer than 2r, a collision: slow the paths where they meet, or try Find a fix (Repair tab)."
    ),
    "(8)": (
        "A robot was not at its place (within the tracking tolerance) over the final settle window: give the "
        "groups more time to arrive (an earlier last waypoint or a longer duration, Parameters tab)."
    ),
    "barrier": (
        "The run stopped at a barrier (two robots at 2r or a mix-up at eps): try Find a fix (Repair tab) or "
        "slow the crossing."
    ),
    "morph": "A morph of 0 s makes the formation jump: give the morph some seconds (Storyboard tab: Morph).",
    "picture": (
        "A storyboard picture was not at its place on time or left it during its hold: give its morph more "
        "time or reach it later (Storyboard tab)."
    ),
    "crossing": "Two groups' pictures are predicted to meet without lanes: plan a pass-through (Repair tab).",
    "overlap": "A picture of one group lies over another group's place at the same time: move or retime one of them.",
    "text": 'A text picture has too few robots to read as letters: press "Use N robots" (Storyboard tab).',
}
"""What each flag means in plain words, what broke and what to do (the Flags panel shows it under the list;
docs/checks.md says the same words)."""


A3_OWN = (
    "Robots of {groups} are inside R_safe = {safe:g} m of robots of their own group (none inside R_safe or the "
    "velocity cone of another group's) while their path moves them, outside the paper's proof (A3 counts every "
    "robot within R_safe): widen the spacing of the picture to over R_safe, or lower R_safe (Parameters tab)."
)
"""A3's line when each A3 flag lists robots of one group only: the other groups' robots were never near them
(a pair of two groups would list a robot of each), the pairs were within the group (docs/checks.md)."""


def group_of_robot(robot_id: str) -> str:
    """'group1' of the robot id 'group1/3'."""
    return robot_id.rsplit("/", 1)[0]


def a3_advice(flags: list[Flag], safe_radius: float) -> str:
    """A3's line for the A3 flags listed: own-group robots inside R_safe (``A3_OWN``), robots of two groups
    meeting (``ADVICE["A3"]``), or both lines when the flags are of both kinds."""
    own = sorted({group_of_robot(f.robots[0]) for f in flags
                  if f.robots and len({group_of_robot(r) for r in f.robots}) == 1})  # fmt: skip
    met = [f for f in flags if len({group_of_robot(r) for r in f.robots}) > 1]
    lines = []
    if own:
        names = ", ".join(own[:-1]) + (" and " if len(own) > 1 else "") + own[-1]
        lines.append(A3_OWN.format(groups=names, safe=safe_radius))
    if met or not own:
        lines.append(ADVICE["A3"])
    return " ".join(lines)


GRAPH_STRETCH = (
    "Later pictures of {groups} stretch graph edges to up to {most:.3g} x their length in the first shape ({where}). "
    "A warning, not a fault of this run: each group keeps the graph made for its first shape for the whole program, "
    "and the controller holds the formation over it whatever its edges' lengths; on real robots, two robots an "
    "edge joins must still reach each other across the picture. Expected where a group morphs between unlike "
    "pictures (letters into circles, as the presets mass-game and three-through-one-point do); to be rid of it, "
    "make the later pictures closer to the first shape."
)
"""The graph line when every graph flag listed is a stretch warning (docs/checks.md says the same words)."""


def graph_advice(flags: list[Flag]) -> str:
    """The graph line for the graph flags listed: the stretch warnings' own (``GRAPH_STRETCH``, with this
    program's groups and its longest stretch), ``ADVICE["graph"]`` for a disconnected graph, or both."""
    stretched = [f for f in flags if f.severity == "warning"]
    lines = [] if len(stretched) == len(flags) else [ADVICE["graph"]]
    if stretched:
        own = list(dict.fromkeys(group_of_robot(f.robots[0]) for f in stretched if f.robots))
        names = ", ".join(own[:-1]) + (" and " if len(own) > 1 else "") + (own[-1] if own else "a group")
        worst = max(stretched, key=lambda f: f.value)
        where = f"{group_of_robot(worst.robots[0]) if worst.robots else 'a group'} at {at_time(worst.t_start)}"
        lines.append(GRAPH_STRETCH.format(groups=names, most=worst.value, where=where))
    return " ".join(lines)


AFTER_STOP = ("A6", "(8)", "picture")
"""The flags of the program's end (its last moments, its pictures due): a run that stopped early raises them
at its stop, whatever the program's length."""
EARLY_STOP = (
    "The run stopped at t = {t:.1f} s of {duration:g} s (Playback's status says why), before the program's end: this "
    "flag comes from the stop, not from the program's length. Deal with the stop first."
)
"""The line of an AFTER_STOP flag of a run that stopped early (docs/checks.md says the same words)."""


def explain(check: str, stopped: bool = False) -> str:
    """A check's short meaning (``EXPLAIN``), as a notification names it; of a run that stopped early, an
    end-of-program check (``AFTER_STOP``) says it comes from the stop."""
    if stopped and check in AFTER_STOP:
        return f"{EXPLAIN.get(check, check)} (raised by the stop: the run ended early, not at the program's end)"
    return EXPLAIN.get(check, "")


NOTICE_SECONDS = 8.0
"""How long the flags' notification stays on a page (a flag listed stays in the Flags panel)."""


def advice(check: str, stopped_at: tuple[float, float] | None = None) -> str:
    """The plain-words line for a flag's check (its short meaning when no line is written for it);
    ``stopped_at``: (t, duration) s of a run that stopped early, whose end-of-program flags the stop explains."""
    if stopped_at is not None and check in AFTER_STOP:
        return EARLY_STOP.format(t=stopped_at[0], duration=stopped_at[1])
    if check in ADVICE:
        return ADVICE[check]
    if check.startswith("limit:"):
        return "A command went beyond the robots' limits: slow the paths or raise the limits (scenario file)."
    return EXPLAIN.get(check, "")


def flag_label(flag: Flag) -> str:
    """A flag's button: its check, when (``core.results.words``: "t = 0.1..10.5 s", as every time the designer
    writes) and its robots, the set the stage rings on a click and a barrier stop's cause counts
    (``Flag.listed``: "29 robots at t = 0.1 s: group1/4, group1/5, group1/6 +26")."""
    return f"{flag.check} · {span(flag.t_start, flag.t_end)} · {flag.listed(3, ' +{}') or 'scenario'}"


class FlagsPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        self.banner = server.gui.add_html("", visible=False)
        self.folder = None
        self.summary = None
        self._buttons: list[viser.GuiButtonHandle] = []  # the buttons shown, one per flag listed
        self._pool: list[viser.GuiButtonHandle] = []  # every button made: the shown first, then hidden ones
        self._listed: list[Flag] = []  # the flag of each shown button
        self._shown: tuple = ()
        self._announced: set = set()  # checks (and ("refused", message)) already notified
        self._notice: list[viser.NotificationHandle] = []  # the flags' one notification, on each page
        self._noticed: tuple[str, ...] = ()  # the checks it names
        self._noticed_at = 0.0  # time.monotonic() when it was put up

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
            # one line, so that it does not push Playback down: the whole of each message is in its
            # notification, the Flags panel's list and the line's hover text
            said = [("Cannot start", refused, "")] if refused else []
            said += [(f.check, flag_label(f).split(" · ", 1)[1], explain(f.check, snap.status == "stopped"))
                     for f in loud[:4]]  # fmt: skip
            line = " · ".join(f"<b>{html.escape(what)}</b>: {html.escape(detail)}" for what, detail, _ in said)
            whole = "; ".join(f"{what}: {explain + ' ' if explain else ''}{detail}" for what, detail, explain in said)
            self.banner.content = (
                f'<div title="{html.escape(whole)}" style="background:#c62828;color:white;padding:4px 8px;'
                'border-radius:6px;font-size:13px;white-space:nowrap;overflow:hidden;text-overflow:ellipsis">'
                f"&#9888; {line}</div>"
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
        checks = tuple(c for c in LOUD if any(f.check == c for f in loud))
        stopped = snap.status == "stopped"
        if set(checks) - self._announced:
            self._announced |= set(checks)
            self.notice(checks, stopped)
        elif not snap.checking and checks != self._noticed:
            # a notice names only flags listed (not while the checks come back): fewer, or gone
            on_screen = time.monotonic() - self._noticed_at < NOTICE_SECONDS
            if checks and on_screen:
                self.notice(checks, stopped)
            else:
                self.withdraw()
        if kind == "scenario" or not flags:
            self._announced &= {f.check for f in loud} | ({("refused", refused)} if refused else set())
        listed = ((f.check, f.t_start, f.t_end, f.robots) for f in flags[:MAX_BUTTONS])
        signature = (snap.status, snap.checking, refused, *listed)
        if signature == self._shown:
            return
        self._shown = signature
        counts = {}
        for f in flags:
            counts[f.check] = counts.get(f.check, 0) + 1
        # what each flag listed means, in words, where the flags are listed (the buttons' hints give the numbers)
        duration = snap.document.scenario.duration
        run = self.session.player.run
        stop = run.stop if run is not None and snap.status == "stopped" else None
        # the stop's own time (a barrier's state, one step after the last kept), as its flag and sentence say it
        t_stop = stop.t if stop is not None else snap.computed
        stopped_at = (t_stop, duration) if snap.status == "stopped" and t_stop < duration else None
        safe = snap.document.scenario.params.safe_radius
        said = {k: a3_advice([f for f in flags if f.check == "A3"], safe) if k == "A3" else advice(k, stopped_at)
                for k in counts}  # fmt: skip
        if "graph" in said:  # a stretch warning says what it means for this program
            said["graph"] = graph_advice([f for f in flags if f.check == "graph"])
        lines = "".join(f"\n- **{md_escape(k)}**: {md_escape(said[k])}" for k in counts if said[k])
        total = ", ".join(f"{md_escape(k)}: {v}" for k, v in counts.items())
        cannot = f"**Not started**: {md_escape(refused)}\n\n" if refused else ""
        idle = "Checking the program..." if snap.checking else "No flags."
        self.summary.content = cannot + (f"**{total}**\n{lines}" if flags else idle if not refused else "")
        self._list(flags[:MAX_BUTTONS])

    def _list(self, flags: list[Flag]) -> None:
        """One button per flag, in order. The buttons are kept and written over: every edit empties the
        list until its checks come back (most often with the same flags), and a button removed and added
        again costs the page two renders of the panel where a changed label or a hidden button costs little."""
        self._listed = list(flags)
        for i, f in enumerate(flags):
            label, color, hint = flag_label(f), "red" if f.check in LOUD else None, f.detail[:400]
            if i == len(self._pool):
                with self.folder:
                    button = self.server.gui.add_button(label, color=color, hint=hint)
                # the sentence says what and how much: a newcomer sees it on hovering
                button.on_click(lambda ev, i=i: i < len(self._listed) and self.jump(self._listed[i]))
                self._pool.append(button)
                continue
            button = self._pool[i]
            for prop, value in (("label", label), ("color", color), ("hint", hint), ("visible", True)):
                if getattr(button, prop) != value:
                    setattr(button, prop, value)
        for button in self._pool[len(flags) :]:
            if button.visible:
                button.visible = False
        self._buttons = self._pool[: len(flags)]

    def notice(self, checks: tuple[str, ...], stopped: bool) -> None:
        """The flags' one red notification on every page, naming every loud check listed (A3, A6 and a
        barrier stop in one: three at once covered the stage), in place of the one on screen: the same
        checks again (they come back after every edit) replace it instead of stacking under it."""
        self.withdraw()
        lines = [f"{check}: {explain(check, stopped)}" for check in checks]
        title = lines[0] if len(lines) == 1 else f"{len(lines)} flags: {', '.join(checks)}"
        body = "".join(f"{line}. " for line in lines) if len(lines) > 1 else ""
        body += "See the Flags panel; robots involved are ringed in red."
        for client in self.server.get_clients().values():
            self._notice.append(
                client.add_notification(title, body, color="red", auto_close_seconds=NOTICE_SECONDS)
            )
        self._noticed, self._noticed_at = checks, time.monotonic()

    def withdraw(self) -> None:
        """Take the flags' notification off every page."""
        for handle in self._notice:
            handle.remove()
        self._notice, self._noticed = [], ()

    def jump(self, flag: Flag) -> None:
        """Jump the time slider to the flag's start and ring the robots flagged there (not every robot
        the flag gathered over its whole interval)."""
        session = self.session
        player = session.player
        player.pause()
        ts = session.document.scenario.params.control_period
        session.show_frame(int(round(flag.t_start / ts)), highlight=flag.ringed)
