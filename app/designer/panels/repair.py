"""Repair: "Find a fix" searches changes to the program on stage (``core.repair``) in the background,
lists the verified fixes, and applies one as one undoable edit."""

from __future__ import annotations

import os
import threading

import viser

from app.designer.panels.base import Panel
from app.designer.scene import notify
from app.designer.text import md_escape
from core import repair, scenario_file


class RepairPanel(Panel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        gui.add_markdown(
            "After a failing run: try staggered starts, staged approaches, a shorter control period and "
            "R_safe / R_sense, each verified by a full run."
        )
        self.budget = gui.add_number("Budget (s)", 120.0, min=5.0, max=3600.0, step=5.0)
        self.find = gui.add_button("Find a fix", icon=viser.Icon.TOOL)
        self.cancel_button = gui.add_button("Cancel", disabled=True)
        self.status = gui.add_markdown("")
        self.choice = gui.add_dropdown("Fix", ("(find a fix first)",))
        self.apply = gui.add_button("Apply fix", disabled=True)
        self.report: repair.Report | None = None
        self._revision = -1
        self._cancel = threading.Event()
        self._thread: threading.Thread | None = None
        self.find.on_click(lambda ev: self.start(ev.client))
        self.cancel_button.on_click(lambda ev: self._cancel.set())
        self.apply.on_click(lambda ev: self.apply_choice(ev.client))

    def start(self, client: viser.ClientHandle | None) -> bool:
        """Start the search in the background; False (and a notification) if it cannot."""
        if self._thread is not None and self._thread.is_alive():
            notify(client, "A search is running", "wait for it or press Cancel", error=True)
            return False
        scenario = self.session.document.scenario
        if not any(g.size for g in scenario.groups):
            notify(client, "Nothing to repair", "the stage has no robots", error=True)
            return False
        self._revision = self.session.revision
        self._cancel.clear()
        self.report = None
        self.apply.disabled = True
        self.find.disabled = True
        self.cancel_button.disabled = False
        self.status.content = "simulating the program as it is..."
        budget = float(self.budget.value)
        self._thread = threading.Thread(target=self._work, args=(scenario, budget), daemon=True, name="massgame-repair")
        self._thread.start()
        return True

    def wait(self, timeout: float = 300.0) -> bool:
        if self._thread is not None:
            self._thread.join(timeout)
            return not self._thread.is_alive()
        return True

    def _work(self, scenario, budget: float) -> None:
        fixes: list[repair.Tried] = []

        def progress(item: repair.Tried, done: int, queued: int) -> None:
            if item.verdict.fixed:
                fixes.append(item)
            self.status.content = (
                f"simulated {done} of {queued} candidates, {len(fixes)} fix(es) so far; last: "
                f"{md_escape(item.candidate.describe())} ({item.verdict.status})"
            )

        try:
            report = repair.repair(
                scenario, budget=budget, workers=max(1, min(2, os.cpu_count() or 1)), on_result=progress,
                cancelled=self._cancel.is_set,
            )  # fmt: skip
        except Exception as err:  # a broken pool: say so in the panel
            self.status.content = f"the search failed: {md_escape(err)}"
            return
        finally:
            self.find.disabled = False
            self.cancel_button.disabled = True
        self.report = report
        self.status.content = md_escape(repair.format_report(report)).replace("\n", "  \n")
        if report.fixes:
            labels = tuple(self.label(i, t) for i, t in enumerate(report.fixes, 1))
            self.choice.options = labels
            self.choice.value = labels[0]
            self.apply.disabled = False

    @staticmethod
    def label(i: int, tried: repair.Tried) -> str:
        return f"{i}. {tried.candidate.describe()}"

    def apply_choice(self, client: viser.ClientHandle | None) -> bool:
        """Apply the chosen fix to the program it was found for, as one undoable edit."""
        report = self.report
        if report is None:
            return False
        tried = next((t for i, t in enumerate(report.fixes, 1) if self.label(i, t) == self.choice.value), None)
        if tried is None:
            return False
        if self.session.revision != self._revision:
            notify(client, "Not applied", "the program changed since the search: press Find a fix again", error=True)
            return False
        fixed = tried.candidate.apply(self.session.document.scenario)
        self.session.load_document(scenario_file.to_document(fixed))
        notify(client, "Applied", tried.candidate.describe())
        return True
