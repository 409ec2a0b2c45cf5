"""Robustness: N seeded perturbed runs of the program on stage in the background (``core.studies.robustness``),
the share of runs keeping (6), (7), (8) with their 95 % Wilson intervals, a histogram per margin, and
a button that opens the worst run's placement on stage."""

from __future__ import annotations

import dataclasses

import numpy as np
import viser

from app.designer.panels.base import StudyPanel, Worker, begin_study, run_study
from app.designer.scene import notify
from app.designer.text import md_escape
from core.control.perception import Perturbation
from core.files import scenario_file
from core.studies import robustness, work

MAX_RUNS = 40
"""At most this many runs from the designer (the command line has no bound)."""

MAGNITUDES = (
    ("placement", "Placement (m)", 0.01, 0.001),
    ("sense_position", "Sensed position (m)", 0.0, 0.001),
    ("sense_velocity", "Sensed velocity (m/s)", 0.0, 0.001),
    ("actuation", "Actuation (m/s^2)", 0.0, 0.001),
    ("dropout", "Dropout (probability)", 0.0, 0.01),
)


class RobustnessPanel(StudyPanel):
    def __init__(self, server, session, stage) -> None:
        super().__init__(server, session, stage)
        gui = server.gui
        gui.add_markdown("Run the program N times with perturbations drawn from the seed; each of (6), (7), (8) "
                         "is judged on the true state.")  # fmt: skip
        self.inputs = {
            name: gui.add_number(
                label,
                initial,
                min=0.0,
                step=step,
                hint="standard deviation per axis" if name != "dropout" else "probability that a robot drops out",
            )  # fmt: skip
            for name, label, initial, step in MAGNITUDES
        }
        # No max on a field: viser's page clamps a larger value to it without a word; start() refuses in words.
        self.delay = gui.add_number("Delay (periods)", 0, min=0, step=1)
        self.runs = gui.add_number("Runs", 10, min=1, step=1)
        self.seed = gui.add_number("Seed", 0, min=0, step=1)
        self.run = gui.add_button("Run robustness", icon=viser.Icon.PLAYER_PLAY)
        self.cancel = gui.add_button("Cancel", icon=viser.Icon.PLAYER_STOP, disabled=True)
        self.status = gui.add_markdown("")
        blank = np.full((8, 8, 3), 255, np.uint8)
        self.images = {key: gui.add_image(blank, label=MARGIN_TITLES[key], visible=False) for key in robustness.MARGINS}
        self.open_worst = gui.add_button("Open the worst run's placement", disabled=True)
        self.rows: list[dict] = []
        self.batch = 1  # runs stepped as one swarm in the last study (core.studies.work.default_batch)
        self.summary: dict | None = None
        self._study: tuple | None = None
        self._worker = Worker("massgame-robustness")
        self._handle = None  # this panel's study in the server's pool (app.studies), while one runs
        self.run.on_click(lambda ev: self.start(ev.client))
        self.cancel.on_click(lambda ev: self.stop())
        self.open_worst.on_click(lambda ev: self.open(ev.client))

    def perturbation(self) -> Perturbation:
        return Perturbation(**{k: float(h.value) for k, h in self.inputs.items()}, delay=int(self.delay.value))

    def start(self, client: viser.ClientHandle | None) -> bool:
        """Start the study in the background; False (and a notification) if it cannot."""
        if self._worker.busy:
            notify(client, "A robustness study is running", "wait for it or cancel it", error=True)
            return False
        try:
            perturbation = self.perturbation()
        except ValueError as err:
            notify(client, "Cannot run", str(err), error=True)
            return False
        scenario = self.session.document.scenario
        if not any(g.size for g in scenario.groups):
            notify(client, "Cannot run", "the program has no robots", error=True)
            return False
        if perturbation.perceives and scenario.controller != "crossing":
            notify(client, "Cannot run", "sensing, actuation, delay and dropout model the crossing controller",
                   error=True)  # fmt: skip
            return False
        runs = int(self.runs.value) if perturbation.is_random else 1
        if not 1 <= runs <= MAX_RUNS:
            notify(client, "Cannot run", f"Runs = {runs:,}: 1 to {MAX_RUNS} here (the command line has no bound)",
                   error=True)  # fmt: skip
            return False
        seed = int(self.seed.value)
        handle = begin_study(self.session.studies, client, [scenario] * runs, "this robustness study",
                             self.status)  # fmt: skip
        if handle is None:
            return False
        self._handle = handle
        self._study = (scenario, perturbation, seed)
        self.rows, self.summary = [], None
        self.run.disabled, self.cancel.disabled, self.open_worst.disabled = True, False, True
        self.status.content = f"running 0 of {runs}..." + ("" if perturbation.is_random else
                                                          " (nothing random is perturbed: one run)")  # fmt: skip
        document = scenario_file.to_document(scenario)
        self._worker.start(self._work, document, runs, handle)
        return True

    def _work(self, document: dict, runs: int, handle) -> None:
        scenario, perturbation, seed = self._study
        task = robustness.RunTask(perturbation.as_dict(), seed)

        def each(row: dict) -> None:
            self.rows.append(row)
            self.status.content = f"running {len(self.rows)} of {runs}..."

        try:
            self.batch = work.default_batch(scenario, runs, handle.size)
            stopped = run_study(handle, task, document, range(runs), each, batch=self.batch)
        except Exception as err:  # a broken pool: say so in the panel
            self.status.content = f"the study failed: {md_escape(err)}"
            return
        finally:
            self._handle = None
            self.run.disabled, self.cancel.disabled = False, True
        if not self.rows:
            self.status.content = f"**{md_escape(stopped or 'cancelled')}** before any run finished."
            return
        self.summary = robustness.study_summary(scenario, perturbation, seed, self.rows)
        self.status.content = self.table(stopped)
        for key, image in self.images.items():
            image.image = histogram(self.summary, self.rows, key)
            image.visible = True
        self.open_worst.disabled = self.summary["worst_run"] is None

    def table(self, stopped: str | None = None) -> str:
        """The summary as markdown; ``stopped`` says why the study ended early ("cancelled", a limit)."""
        s = self.summary
        head = (f"**{s['started']} of {s['runs']} runs started** ({s['could_not_start']} broke A1 at t = 0)"
                + (f", {md_escape(stopped)}" if stopped else "") + ".\n")
        lines = [head, "| condition | held | share | 95 % Wilson |", "|---|---|---|---|"]
        for label, share in s["shares"].items():
            if share["runs"]:
                low, high = share["wilson_95"]
                lines.append(f"| {'all three' if label == 'all' else label} | {share['held']} of {share['runs']} | "
                             f"{100 * share['share']:.0f} % | {100 * low:.0f}-{100 * high:.0f} % |")  # fmt: skip
        if s["stops"]:
            lines.append("\nStopped at a barrier: " + ", ".join(f"{k} {v}" for k, v in s["stops"].items()) + ".")
        lines.append(f"\nBrakes: {s['brakes']} robot-periods in {s['runs_with_brakes']} runs; "
                     f"dropouts in {s['runs_with_dropout']} runs.")  # fmt: skip
        if s["worst_run"] is not None:
            lines.append(f"Worst run: {s['worst_run']}.")
        if self.batch > 1:
            lines.append(f"Up to {self.batch} runs stepped as one swarm a simulation (each run's numbers as alone).")
        return "\n".join(lines)

    def open(self, client: viser.ClientHandle | None) -> None:
        """Put the worst run's program on stage (its perturbed placement: one undoable load). The player
        replays it with the exact controller: sensing, delay, actuation and dropout are not replayed."""
        if self.summary is None or self.summary["worst_run"] is None or self._study is None:
            return
        scenario, perturbation, seed = self._study
        placed, _ = robustness.prepare(scenario, perturbation, seed, self.summary["worst_run"])
        placed = dataclasses.replace(placed, name=f"{scenario.name} (robustness run {self.summary['worst_run']})")
        self.session.load_document(scenario_file.to_document(placed), words="opened the worst run's placement")
        notify(client, "Opened the worst run", "its placement is on stage" + (
            "; the player runs the exact controller (sensing, delay, actuation, dropout are not replayed)"
            if perturbation.perceives else ""))  # fmt: skip


# The histograms' titles, as a person reads them (the keys are runs.csv's column names).
MARGIN_TITLES = {"max_mixup": "Max mix-up per run", "min_distance": "Min distance per run",
                 "tracking_worst_m": "Farthest robot from its place, final window, per run"}  # fmt: skip


def histogram(summary: dict, rows: list[dict], key: str) -> np.ndarray:
    """(H, W, 3) uint8 image of one margin's histogram with its bound (as the command's PNGs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bounds = summary["bounds"]
    label, bound, scale = {
        "max_mixup": ("max mix-up (m)", bounds["epsilon"], 1.0),
        "min_distance": ("min distance (m)", bounds["two_r"], 1.0),
        "tracking_worst_m": ("farthest robot from its place (m)", bounds["tracking_m"], 1.0),
    }[key]
    values = [scale * float(r[key]) for r in rows if r["started"] is True and r[key] not in ("", None)]
    fig, ax = plt.subplots(figsize=(3.6, 2.2), dpi=90)
    if values:
        ax.hist(values, bins=min(20, max(5, len(values) // 2)), color="#4c72b0")
    ax.axvline(bound, color="#d62728", linestyle="--")
    ax.set_xlabel(label, fontsize=8)
    ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return image
