"""Repair: "Find a fix" searches changes to the program on stage (``core.studies.repair``) in the background,
lists the verified fixes, previews the chosen one as ghost paths on this person's stage, and applies
one as one undoable edit.

The preview draws what the fix changes in the program, not a run: each changed group's desired path
(its start, then its waypoints, a staging point among them) as a light ghost line with the new
waypoint times, and the changes that have no place on the stage (control period, parameters, more time
at the end) as one label. The fix was verified by the search's full runs; the preview is the program those runs ran.
Only the render thread draws it (``draw_preview``, from ``View.refresh``); the toggle and the choice
only set ``preview`` and mark the view."""

from __future__ import annotations

import dataclasses
import textwrap
import threading
from concurrent.futures import CancelledError

import numpy as np
import viser

from app.designer import placing
from app.designer.framing import program_box
from app.designer.panels.base import Panel, Worker, begin_study, fresh_preview
from app.designer.scene import (
    MERGE_LABEL_M,
    WAYPOINT_LABEL_SCALE,
    WaypointPlaces,
    group_color,
    hex_rgb,
    notify,
)
from app.designer.text import md_escape
from core.files import scenario_file
from core.model.scenario import Integration, Swarm
from core.results import words
from core.studies import repair
from core.studies.runner import StudyCancelled

CANCEL_GRACE = 1.0
"""Seconds Cancel leaves the search to end itself with the fixes so far (it looks every 0.25 s) before
its workers are killed (a search that waits for the first run of the program does not look)."""

MAX_BUDGET = 3600.0
"""The longest search the Repair tab starts, s (the command line's ``--budget`` has no bound)."""


def report_markdown(text: str) -> str:
    """The search's report as markdown, one line of the report a line (md_escape turns line breaks
    into spaces, so each line is escaped on its own and the lines are joined by hard breaks)."""
    return "  \n".join(md_escape(line.strip()) for line in text.splitlines() if line.strip())


def intro_text() -> str:
    """What the search tries: every lever it has, and pairs of them (the report says which gave no candidate)."""
    words = list(repair.LEVER_WORDS.values())
    return (f"After a failing run: tries {', '.join(words[:-1])} and {words[-1]}, then pairs of them, each "
            "verified by a full run; when nothing holds, the report says what broke, where and when, and what "
            "to try.")  # fmt: skip


def batch_line(report: repair.Report) -> str:
    """How the candidates were verified, in plain words: N at a time in one simulation, or one each."""
    most = report.largest_batch
    if most <= 1:
        return "  \nEach candidate was checked by a simulation of its own."
    return (f"  \nCandidates were simulated up to {most} at a time, side by side in one run (each on its own: the "
            "same candidates and fixes as one at a time).")


def same_margins_line(report: repair.Report) -> str:
    """A line for fixes that show the same margins (the same worst mix-up, distance and settle time, as the
    report prints them): each is its own run's worst, and the same values come from what those fixes share."""
    shown: dict[tuple, list[int]] = {}
    for i, t in enumerate(report.fixes, 1):
        m = t.verdict.margins()
        if m:
            shown.setdefault((f"{m['max_mixup']:.4g}", f"{m['min_distance']:.4g}", m["converged_t"]), []).append(i)
    same = [ids for ids in shown.values() if len(ids) > 1]
    if not same:
        return ""
    named = "; ".join(", ".join(str(i) for i in ids[:-1]) + f" and {ids[-1]}" for ids in same)
    return (f"  \nFixes {named} show the same margins. Each fix's margins are the worst of its own run; the same "
            "values come from what those fixes share (the pictures and morphs every fix keeps, within a group), "
            "not from the crossing they change.")


SEARCHING_ON = (
    "  \n*The fixes so far are listed: choose one to preview or apply it now (that stops the search), or let the "
    "search go on for cheaper ones (Cancel keeps the fixes so far).*"
)
"""What the status adds while a search that has found a fix goes on (its fixes listed as they are verified)."""

NO_FIX = "(find a fix first)"
"""What the fix list shows while no search has found one."""
PREVIEW_LINE = 44
"""Characters a line of the stage's "preview of the fix: ..." text holds: at 0.9 x 12 px a line is at most about
300 px wide, inside the 616 px a 1400 px window leaves between the panels (``app.designer.framing``)."""


class RepairPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        gui.add_markdown(intro_text())
        self.budget = gui.add_number("Budget (s)", 120.0, min=5.0, step=5.0)  # no max: the page clamps unsaid
        self.find = gui.add_button("Find a fix", icon=viser.Icon.TOOL)
        self.cancel_button = gui.add_button("Cancel", disabled=True)
        self.status = gui.add_markdown("")
        self.choice = gui.add_dropdown("Fix", (NO_FIX,))
        self.preview_toggle = gui.add_checkbox(
            "Preview fix", False, disabled=True, hint="ghost paths of the chosen fix on the stage (Apply to keep it)"
        )
        self.apply = gui.add_button("Apply fix", disabled=True)
        # (revision, fix, fixed scenario), set by the callbacks; drawn by the render thread
        self.preview: tuple[int, repair.Tried, object] | None = None
        self.preview_nodes: list = []  # the handles drawn (render thread only)
        self._drawn: tuple | None = None
        self.report: repair.Report | None = None
        self.listed: list[repair.Tried] = []  # the fixes of the search in progress, as they are verified
        self.search_options: dict = {}  # more keywords of ``core.studies.repair.repair`` (a test narrows the search)
        self._revision = -1
        self._cancel = threading.Event()
        self._handle = None  # this panel's study in the server's pool (app.studies), while one runs
        self._worker = Worker("massgame-repair")
        self.find.on_click(lambda ev: self.start(ev.client))
        self.cancel_button.on_click(lambda ev: self.stop())
        self.apply.on_click(lambda ev: self.apply_choice(ev.client))
        self.preview_toggle.on_update(lambda ev: self.set_preview())
        self.choice.on_update(lambda ev: self.set_preview())

    STALE = (
        "*The program changed since this search: its fixes were for the program before. Press Find a fix "
        "to search again.*"
    )
    """What the status says once an edit came after a search's report (the report stays below it, for reading)."""

    def refresh(self, kind: str) -> None:
        """After any edit (render thread): an "applied" line goes, and a finished search's report is marked
        stale, its fixes gone from the list (they were for the program before)."""
        if kind == "frame" or self._worker.busy or self.session.showing.revision <= self._revision:
            return
        status = self.status.content
        if status.startswith("applied: "):
            self.status.content = ""
        elif self.report is not None and not status.startswith(self.STALE):
            self.status.content = self.STALE + "  \n" + status
        if self.report is not None:
            self.report = None
            self.choice.options = (NO_FIX,)
            self.choice.value = NO_FIX
            self.apply.disabled = True
            self.preview_toggle.disabled = True
            self.set_preview()

    def start(self, client: viser.ClientHandle | None) -> bool:
        """Start the search in the background; False (and a notification) if it cannot."""
        if self._worker.busy:
            notify(client, "A search is running", "wait for it or press Cancel", error=True)
            return False
        scenario = self.session.document.scenario
        if not any(g.size for g in scenario.groups):
            notify(client, "Nothing to repair", "the stage has no robots", error=True)
            return False
        if float(self.budget.value) > MAX_BUDGET:
            notify(client, "Cannot search", f"Budget (s) = {float(self.budget.value):,g}: at most {MAX_BUDGET:,g} s "
                   "(an hour) here; `massgame repair --budget` takes more", error=True)  # fmt: skip
            return False
        fine = self.search_options.get("fine")
        modes = [dataclasses.replace(scenario, integration=Integration(**m))
                 for m in repair.verification_modes(scenario, fine)]  # fmt: skip
        handle = begin_study(self.session.studies, client, modes, "a verifying run of the search", self.status)
        if handle is None:
            return False
        self._handle = handle
        self._revision = self.session.revision
        self._cancel.clear()
        self.report = None
        self.listed = []
        self.choice.options = (NO_FIX,)
        self.choice.value = NO_FIX
        self.apply.disabled = True
        self.preview_toggle.disabled = True
        self.set_preview()
        self.find.disabled = True
        self.cancel_button.disabled = False
        self.status.content = "simulating the program as it is..."
        budget = float(self.budget.value)
        self._worker.start(self._work, scenario, budget, handle)
        return True

    def stop(self) -> None:
        """Cancel: the search ends with the fixes so far, its workers killed (within CANCEL_GRACE s)."""
        handle = self._handle
        if handle is None:
            return
        self.cancel_button.disabled = True
        self.status.content = "cancelling..."
        self._cancel.set()
        timer = threading.Timer(CANCEL_GRACE, lambda: self._worker.busy and handle.stop())
        timer.daemon = True
        timer.start()

    def wait(self, timeout: float = 300.0) -> bool:
        return self._worker.wait(timeout)

    def _work(self, scenario, budget: float, handle) -> None:
        fixes: list[repair.Tried] = []
        revision = self._revision

        tried: list[repair.Tried] = []

        def progress(item: repair.Tried, done: int, total: int) -> None:
            tried.append(item)
            if self._revision != revision:  # a fix was applied: the search is stopping, the tab says so already
                return
            if item.verdict.fixed:
                fixes.append(item)
                self.show_fixes(sorted(fixes, key=lambda t: t.cost))  # cheapest first, as the report lists them
            self.status.content = (
                f"simulated {done} of {total} candidates, {len(fixes)} fix(es) so far; last: "
                f"{md_escape(item.candidate.describe())} ({item.verdict.status})" + (SEARCHING_ON if fixes else "")
            )

        try:
            report = repair.repair(
                scenario, budget=budget, workers=handle.size, pool=handle, on_result=progress,
                cancelled=self._cancel.is_set, **self.search_options,
            )  # fmt: skip
        except (StudyCancelled, CancelledError):  # killed while it waited for a run (CANCEL_GRACE)
            if self._revision != revision:  # stopped by an Apply: the tab says so already
                return
            self.listed = []
            self.status.content = (f"cancelled after {len(tried)} candidates simulated ({len(fixes)} fixes), its "
                                   "runs stopped; press Find a fix again for fixes to apply")  # fmt: skip
            self.choice.options = (NO_FIX,)
            self.choice.value = NO_FIX
            return
        except Exception as err:  # a run over run_time_limit, a broken pool: say so in the panel
            self.status.content = f"the search failed: {md_escape(err)}"
            return
        finally:
            handle.close()
            self._handle = None
            self.find.disabled = False
            self.cancel_button.disabled = True
        if self._revision != revision:  # a fix was applied during the search: it stopped, its list went
            return
        self.report = report
        self.listed = []
        self.status.content = (report_markdown(repair.format_report(report)) + same_margins_line(report)
                               + batch_line(report))  # fmt: skip
        if not report.fixes:  # no stale list from an earlier search
            self.choice.options = (NO_FIX,)
            self.choice.value = NO_FIX
        if report.fixes:
            self.show_fixes(report.fixes)

    def show_fixes(self, fixes: list[repair.Tried]) -> None:
        """List these fixes (cheapest first), Apply and Preview on; the chosen one stays chosen."""
        was = self.chosen()
        labels = tuple(self.label(i, t) for i, t in enumerate(fixes, 1))
        if self.report is None:
            self.listed = list(fixes)
        self.choice.options = labels
        keep = next((lab for lab, t in zip(labels, fixes, strict=True) if t is was), labels[0])
        self.choice.value = keep
        self.apply.disabled = False
        self.preview_toggle.disabled = False
        self.set_preview()

    @staticmethod
    def label(i: int, tried: repair.Tried) -> str:
        return f"{i}. {tried.candidate.describe()}"

    def chosen(self) -> repair.Tried | None:
        """The fix chosen in the list: of the finished search's report, or of those listed so far."""
        fixes = self.report.fixes if self.report is not None else self.listed
        return next((t for i, t in enumerate(fixes, 1) if self.label(i, t) == self.choice.value), None)

    def set_preview(self) -> None:
        """What the stage should preview (callbacks only: the render thread draws it)."""
        tried = self.chosen() if self.preview_toggle.value and not self.preview_toggle.disabled else None
        if tried is None or self.session.revision != self._revision:
            self.preview = None
        else:
            self.preview = (self._revision, tried, tried.candidate.apply(self.session.document.scenario))
        self.session.mark("view")

    def draw_preview(self, scene: viser.SceneApi, snap) -> None:
        """Draw the chosen fix's ghost paths into this person's scene (render thread only); nothing
        once the program on stage is not the one the fix was found for."""
        shown = fresh_preview(self, snap)
        if shown is None:
            return
        _revision, tried, fixed = shown
        original = {g.name: g for g in snap.document.scenario.groups}
        places = WaypointPlaces(fixed, Swarm.from_scenario(fixed))
        z = 0.08  # above the stage's own paths (0.02) and waypoints
        for gi, g in enumerate(fixed.groups):
            before = original.get(g.name)
            if before is not None and _same_path(before.path, g.path):
                continue
            light = tuple(int(c + (255 - c) * 0.55) for c in hex_rgb(group_color(fixed, gi)))
            pts = np.concatenate([g.start[None], g.path.points])
            pts3 = np.concatenate([pts, np.full((len(pts), 1), z)], axis=1)
            if len(pts3) > 1:
                segs = np.stack([pts3[:-1], pts3[1:]], axis=1)
                self.preview_nodes.append(scene.add_line_segments(
                    f"/repair-preview/{gi}/path", segs, colors=light, thickness=4.0, thickness_units="screen"
                ))  # fmt: skip
            # one label per place whose times the fix changes, in the stage's own words ("red: t = 0.0 s -> waits
            # here to 5.0 s"), just outside the stage's own label there ("red t = 0.0 s"), beside the group's robots
            for w, (text, p, times) in enumerate(change_labels(before, g)):
                spot = places.spot_of(self.stage, g.name, p)  # the stage's own label there (None: a new stop)
                if spot is None:
                    spot = places.at_place(gi, p, times, f"{g.name} {words.times(times)}")
                spot = spot.further(placing.label_size(text, WAYPOINT_LABEL_SCALE, places.m_per_px), places.margin)
                self.preview_nodes.append(scene.add_label(
                    f"/repair-preview/{gi}/t{w}", text, position=spot.position, font_screen_scale=WAYPOINT_LABEL_SCALE,
                    anchor=spot.anchor,
                ))  # fmt: skip
        # what the fix changes, in words, under the program: a hold or a retimed path draws its ghost line over
        # the path on stage (the same place), and the control period or a parameter has no place at all. It hangs
        # from the middle of the bottom of the program's box, which the framing centres in the visible stage
        # between the panels, in lines short enough for that stage (PREVIEW_LINE characters).
        drawn = bool(self.preview_nodes)
        lo, hi = program_box(snap.document.scenario)
        what = "preview of the fix: " + tried.candidate.describe() + ("" if drawn else " (no path moves)")
        self.preview_nodes.append(scene.add_label(
            "/repair-preview/other", "\n".join(textwrap.wrap(what, PREVIEW_LINE)),
            position=((lo[0] + hi[0]) / 2, lo[1] - 2 * places.margin, 0.0), font_screen_scale=0.9, anchor="top-center",
        ))  # fmt: skip

    def apply_choice(self, client: viser.ClientHandle | None) -> bool:
        """Apply the chosen fix to the program it was found for, as one undoable edit."""
        tried = self.chosen()
        if tried is None:
            return False
        if self.session.revision != self._revision:
            notify(client, "Not applied", "the program changed since the search: press Find a fix again", error=True)
            return False
        searching = self._worker.busy
        fixed = tried.candidate.apply(self.session.document.scenario)
        listed = self.report.fixes if self.report is not None else self.listed  # the list the person chose from
        number = next(i for i, t in enumerate(listed, 1) if t is tried)
        self.session.load_document(scenario_file.to_document(fixed),
                                   words=f"applied fix {number} ({tried.candidate.describe()})")  # fmt: skip
        self._revision = self.session.revision  # the "applied" line holds until the next edit
        if searching:  # its cheaper fixes, if any, would be for the program before: it stops
            self.stop()
        notify(client, "Applied", tried.candidate.describe())
        self.report = None  # its fixes were found for the program before: the list goes with it
        self.listed = []
        self.choice.options = (NO_FIX,)
        self.choice.value = NO_FIX
        self.apply.disabled = True
        self.preview_toggle.value = False
        self.preview_toggle.disabled = True
        stopped = "the search stopped; " if searching else ""
        self.status.content = (f"applied: {md_escape(tried.candidate.describe())}; {stopped}"
                               "press Find a fix to search again")  # fmt: skip
        self.set_preview()  # the program changed: the preview goes
        return True


def _places(group) -> list[tuple[np.ndarray, list[float]]]:
    """A group's places on the stage and the times it is due at each (its start at t = 0, then its waypoints;
    waypoints within ``MERGE_LABEL_M`` of an earlier place join it, as the stage's labels do)."""
    places: list[tuple[np.ndarray, list[float]]] = [(np.asarray(group.start, dtype=float), [0.0])]
    for t, p in zip(group.path.times, group.path.points, strict=True):
        here = next((pl for pl in places if np.hypot(*(pl[0] - p)) < MERGE_LABEL_M), None)
        if here is None:
            places.append((np.asarray(p, dtype=float), [float(t)]))
        elif float(t) not in here[1]:
            here[1].append(float(t))
    return places


def change_labels(before, after) -> list[tuple[str, np.ndarray, list[float]]]:
    """What a fix changes in a group's times, a label per place where they change, in the words of the stage's
    own labels ("red t = 0.0 s"): "red: t = 0.0 s -> waits here to 5.0 s" (a hold added where the group was),
    "red: t = 30.0 s -> 35.0 s" (a later time), "red: new stop t = 12.0, 22.0 s" (a staging point). Places whose
    times stay get none. Each comes as (text, place, the times the group is due there after the fix)."""
    old = _places(before) if before is not None else []
    out = []
    for p, times in _places(after):
        was = next((ts for q, ts in old if np.hypot(*(q - p)) < MERGE_LABEL_M), [])
        new, was = sorted(times), sorted(was)
        if [round(t, 1) for t in new] == [round(t, 1) for t in was]:
            continue
        if not was:
            text = f"{after.name}: new stop {words.times(new)}"
        elif new[: len(was)] == was:
            text = f"{after.name}: {words.times(was)} -> waits here to {words.seconds(new[-1])}"
        else:
            text = f"{after.name}: {words.times(was)} -> {words.seconds_list(new)}"
        out.append((text, p, new))
    return out


def _same_path(a, b) -> bool:
    same = a.interpolation == b.interpolation and np.array_equal(a.times, b.times)
    return same and np.array_equal(a.points, b.points)
