"""Tune: a small sweep of the current program (two parameters), its result table, and a button
that applies a chosen combination."""

from __future__ import annotations

import viser

from app.designer.panels.base import StudyPanel, Worker, begin_study, run_study
from app.designer.scene import notify
from app.designer.text import md_escape
from core.files import scenario_file
from core.studies import sweep, work

MAX_COMBINATIONS = 36


class TunePanel(StudyPanel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        gui.add_markdown("Simulate every combination (at most 36) and see which keep (6), (7) and (8).")
        self.vary_a = gui.add_text("Vary", "safe_radius=0.30:0.45:4", hint="NAME=START:STOP:COUNT or NAME=A,B,C")
        self.vary_b = gui.add_text("and", "sense_radius=1,2,5", hint="leave empty to vary one parameter")
        self.run = gui.add_button("Run sweep", icon=viser.Icon.PLAYER_PLAY)
        self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, disabled=True)
        self.status = gui.add_markdown("")
        self.choice = gui.add_dropdown("Combination", ("(run a sweep first)",))
        self.apply = gui.add_button("Apply combination", disabled=True)
        self.rows: list[dict] = []
        self.batch = 1  # combinations stepped as one swarm in the last sweep (core.studies.work.default_batch)
        self._worker = Worker("massgame-tune")
        self._handle = None  # this panel's study in the server's pool (app.studies), while one runs
        self.run.on_click(lambda ev: self.start(ev.client))
        self.cancel.on_click(lambda ev: self.stop())
        self.apply.on_click(lambda ev: self.apply_choice(ev.client))

    def start(self, client: viser.ClientHandle | None) -> bool:
        """Start the sweep in the background; False (and a notification) if it cannot."""
        if self._worker.busy:
            notify(client, "A sweep is running", "wait for it or cancel it", error=True)
            return False
        try:
            varies = [sweep.parse_vary(t.value) for t in (self.vary_a, self.vary_b) if t.value.strip()]
            combos = sweep.combinations(varies)
        except sweep.SweepError as err:
            notify(client, "Cannot sweep", str(err), error=True)
            return False
        if not combos or len(combos) > MAX_COMBINATIONS:
            notify(client, "Cannot sweep", f"{len(combos)} combinations; at most {MAX_COMBINATIONS} here", error=True)
            return False
        scenario = self.session.document.scenario
        handle = begin_study(self.session.studies, client, [work.with_params(scenario, c) for c in combos],
                             "this sweep", self.status)  # fmt: skip
        if handle is None:
            return False
        self._handle = handle
        self.batch = work.default_batch(scenario, len(combos), handle.size)
        document = scenario_file.to_document(scenario)
        self.names = [n for n, _ in varies]
        self.rows = []
        self.apply.disabled = True
        self.run.disabled, self.cancel.disabled = True, False
        self.status.content = f"running 0 of {len(combos)}..."
        self._worker.start(self._work, document, combos, handle)
        return True

    def _work(self, document: dict, combos: list[dict], handle) -> None:
        def each(row: dict) -> None:
            self.rows.append(row)
            self.status.content = f"running {len(self.rows)} of {len(combos)}..."

        try:
            stopped = run_study(handle, sweep.TASK, document, combos, each, batch=self.batch)
        except Exception as err:  # a broken pool: say so in the panel
            self.status.content = f"the sweep failed: {md_escape(err)}"
            return
        finally:
            self._handle = None
            self.run.disabled, self.cancel.disabled = False, True
        if not self.rows:
            self.status.content = f"**{md_escape(stopped or 'cancelled')}** before any combination finished."
            return
        self.rows.sort(key=lambda r: tuple(r[n] for n in self.names))
        batched = f"\n\nUp to {self.batch} combinations stepped as one swarm a simulation (each run's numbers as " \
            "alone)." if self.batch > 1 else ""  # fmt: skip
        self.status.content = (f"**{md_escape(stopped)}** after {len(self.rows)} of {len(combos)}.\n\n"
                               if stopped else "") + self.table() + batched  # fmt: skip
        labels = tuple(self.label(r) for r in self.rows)
        self.choice.options = labels
        good = [r for r in self.rows if r["all_hold"] is True]
        self.choice.value = self.label(good[0]) if good else labels[0]
        self.apply.disabled = False

    def label(self, row: dict) -> str:
        mark = "ok" if row["all_hold"] is True else "fails"
        return ", ".join(f"{n}={row[n]:g}" for n in self.names) + f" ({mark})"

    def table(self) -> str:
        head = "| " + " | ".join(md_escape(n) for n in self.names) + " | max mix-up | min dist | (6)(7)(8) | flags |"
        sep = "|" + "---|" * (len(self.names) + 4)
        lines = [head, sep]
        for r in self.rows:
            mix = f"{r['max_mixup']:.3f}" if r["max_mixup"] != "" else "-"
            dist = f"{r['min_distance']:.3f}" if r["min_distance"] != "" else "-"
            ok = "hold" if r["all_hold"] is True else "**fail**"
            lines.append(
                "| "
                + " | ".join(f"{r[n]:g}" for n in self.names)
                + f" | {mix} | {dist} | {ok} | {md_escape(r['flags'])} |"
            )
        good = sum(1 for r in self.rows if r["all_hold"] is True)
        return f"**{good} of {len(self.rows)}** keep all three conditions.\n\n" + "\n".join(lines)

    def apply_choice(self, client: viser.ClientHandle | None) -> None:
        row = next((r for r in self.rows if self.label(r) == self.choice.value), None)
        if row is None:
            return
        for name in self.names:
            if not self.edit(client, "set_param", name, float(row[name])):
                return
        notify(client, "Applied", self.choice.value)

