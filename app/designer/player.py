"""The live preview: the simulation steps on a worker thread while the view follows.

Play, pause, step, restart, a speed (x1 is real time: one control period of simulated time per Ts
of wall time; ``max`` as fast as it can go), and every computed frame kept so the time slider can
scrub back. Flags are checked as the states come in. Any edit invalidates the run: the worker is
cancelled and the next play starts from t = 0.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

import core
from core.checks import Flag
from core.model import Scenario, Swarm
from core.run import Run, Stop
from core.run_checks import RunChecker

Array = npt.NDArray[np.float64]
TIME_LIMIT = 120.0  # s of computing per run (Settings.run_time_limit when served)
SPEEDS: dict[str, float] = {"x1": 1.0, "x2": 2.0, "x5": 5.0, "x10": 10.0, "x50": 50.0, "max": math.inf}


@dataclasses.dataclass(frozen=True)
class Frame:
    """One computed state, as the view shows it."""

    k: int
    t: float
    z: Array
    v: Array
    z_d: Array
    mixup_per_group: Array
    min_distance: float
    tracking_error: float


class Player:
    """Runs a scenario on a worker thread, frame by frame.

    Attributes:
        status: ``idle`` (nothing computed), ``playing``, ``paused``, ``finished`` (reached the end),
            ``stopped`` (a barrier stopped the run) or ``refused`` (cannot start: see ``message``).
        message: a sentence for the status line.
        time_limit: wall-clock bound of the computing of one run, s (the time spent paused or
            waiting for the chosen speed does not count); a run that reaches it stops there, the
            frames so far kept. None: no bound.
    """

    def __init__(self, on_change: Callable[[], None] | None = None) -> None:
        self._lock = threading.RLock()
        self._on_change = on_change or (lambda: None)
        self._thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self._resume = threading.Event()
        self._step_budget = 0
        self.scenario: Scenario | None = None
        self.swarm: Swarm | None = None
        self.speed = 1.0
        self.status = "idle"
        self.message = ""
        self.frames: list[Frame] = []
        self.flags: list[Flag] = []
        self.static_flags: list[Flag] = []
        self.run: Run | None = None
        self.summary: dict | None = None
        self._checker: RunChecker | None = None
        self._pace_wall = 0.0
        self._pace_sim = 0.0
        self.time_limit: float | None = TIME_LIMIT
        self._computing = 0.0
        self._since = 0.0
        self._timed_out = False

    # -- controls ----------------------------------------------------------------------------

    def load(self, scenario: Scenario) -> None:
        """Use this scenario from now on (an edit): the run so far is discarded."""
        self.invalidate()
        with self._lock:
            self.scenario = scenario
            self.swarm = Swarm.from_scenario(scenario)
            self.static_flags = core.static_checks(scenario)
            self.flags = list(self.static_flags)
        self._on_change()

    def invalidate(self) -> None:
        self._stop_worker()
        with self._lock:
            self.frames, self.run, self.summary, self._checker = [], None, None, None
            self.flags = list(self.static_flags)
            self.status, self.message = "idle", ""

    def play(self) -> None:
        with self._lock:
            if self.status == "paused":
                self.status = "playing"
                self._reset_pace()
                self._resume.set()
            elif self.status in ("idle", "finished", "stopped", "refused"):
                self._start(paused=False)
        self._on_change()

    def pause(self) -> None:
        with self._lock:
            if self.status == "playing":
                self.status = "paused"
                self._resume.clear()
        self._on_change()

    def step(self) -> None:
        """One control step forward (from idle: compute the first frame and pause)."""
        with self._lock:
            if self.status == "playing":
                self.status = "paused"
                self._resume.clear()
            elif self.status == "paused":
                self._step_budget += 1
                self._resume.set()
            elif self.status in ("idle", "finished", "stopped", "refused"):
                self._start(paused=True)
        self._on_change()

    def restart(self) -> None:
        self.invalidate()
        self.play()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self.speed = speed
            self._reset_pace()

    def close(self) -> None:
        self._stop_worker()

    def wait(self, timeout: float = 60.0) -> bool:
        """Wait for the worker to end (tests and exports); True if it did."""
        thread = self._thread
        if thread is not None:
            thread.join(timeout)
            return not thread.is_alive()
        return True

    # -- state for the view -------------------------------------------------------------------

    def frame(self, k: int | None = None) -> Frame | None:
        with self._lock:
            if not self.frames:
                return None
            return self.frames[-1 if k is None else max(0, min(k, len(self.frames) - 1))]

    def series(self) -> tuple[Array, Array, Array, Array]:
        """(t, mix-up per group (S, n), min distance, tracking error) of the computed frames."""
        with self._lock:
            frames = list(self.frames)
        n = len(self.swarm.group_names) if self.swarm else 0
        if not frames:
            return np.zeros(0), np.zeros((0, n)), np.zeros(0), np.zeros(0)
        return (
            np.array([f.t for f in frames]),
            np.array([f.mixup_per_group for f in frames]).reshape(-1, n),
            np.array([f.min_distance for f in frames]),
            np.array([f.tracking_error for f in frames]),
        )

    # -- the worker ----------------------------------------------------------------------------

    def _reset_pace(self) -> None:
        self._pace_wall = time.monotonic()
        self._pace_sim = self.frames[-1].t if self.frames else 0.0

    def _start(self, *, paused: bool) -> None:
        if self.scenario is None:
            self.status, self.message = "refused", "nothing to play: load or draw a scenario first"
            return
        self._stop_worker()
        self.frames, self.run, self.summary = [], None, None
        self._checker = RunChecker(self.scenario, self.swarm)
        self.flags = list(self.static_flags)
        self.status = "paused" if paused else "playing"
        self.message = ""
        self._cancel.clear()
        self._step_budget = 0
        if paused:
            self._resume.clear()
        else:
            self._resume.set()
        self._reset_pace()
        self._computing, self._since, self._timed_out = 0.0, time.monotonic(), False
        scenario = self.scenario
        self._thread = threading.Thread(target=self._work, args=(scenario,), name="massgame-player", daemon=True)
        self._thread.start()

    def _stop_worker(self) -> None:
        thread = self._thread
        if thread is not None and thread.is_alive():
            self._cancel.set()
            self._resume.set()
            thread.join(10.0)
        self._thread = None

    def _work(self, scenario: Scenario) -> None:
        try:
            run = core.simulate(scenario, on_step=self._on_step)
        except core.SimulationRefused as err:
            with self._lock:
                if not self._cancel.is_set():
                    self.status, self.message = "refused", str(err)
            self._on_change()
            return
        with self._lock:
            if self._cancel.is_set():
                return
            self.run = run
            self.summary = core.summarize(run)
            self.flags = [Flag(**{**f, "robots": tuple(f["robots"])}) for f in _flag_dicts(self.summary)]
            if self._timed_out and run.stop is not None and run.stop.reason == "cancelled":
                t = run.stop.t
                message = f"stopped after the wall-clock limit of {self.time_limit:g} s, at t = {t:.6g} s"
                run.stop = Stop("time-limit", t, "", [], math.nan, message + "; the run so far is kept")
                self.status, self.message = "stopped", message + " (the frames so far are kept)"
            elif run.stop is not None and run.stop.reason == "barrier":
                self.status, self.message = "stopped", run.stop.message
            else:
                self.status, self.message = "finished", f"finished at t = {run.t[-1]:g} s"
        self._on_change()

    def _on_step(self, info: core.StepInfo) -> bool:
        if self._cancel.is_set():
            return False
        self._computing += time.monotonic() - self._since
        if self.time_limit is not None and self._computing > self.time_limit:
            self._timed_out = True
            return False
        frame = Frame(
            info.k,
            info.t,
            info.z,
            info.v,
            info.z_d,
            info.measurement.mixup_per_group,
            info.measurement.min_distance,
            info.measurement.tracking_error,
        )
        with self._lock:
            self.frames.append(frame)
            checker = self._checker
            if checker is not None:
                checker.add_state(
                    info.k,
                    info.t,
                    z=info.z,
                    v=info.v,
                    v_d=info.v_d,
                    mix=info.output.mixup,
                    nz_pairs=info.output.nz_pairs,
                    nv_pairs=info.output.nv_active_pairs,
                    min_distance=info.measurement.min_distance,
                    min_pair=info.measurement.min_pair,
                    tracking_error=info.measurement.tracking_error,
                )
                self.flags = list(self.static_flags) + checker.flags_so_far()
        self._on_change()
        self._wait_turn(info.t)
        self._since = time.monotonic()
        return not self._cancel.is_set()

    def _wait_turn(self, t: float) -> None:
        """Pace the worker to the chosen speed, then hold it while paused."""
        while not self._cancel.is_set() and math.isfinite(self.speed) and self.status == "playing":
            delay = self._pace_wall + (t - self._pace_sim) / self.speed - time.monotonic()
            if delay <= 0:
                break
            time.sleep(min(delay, 0.05))
        while not self._cancel.is_set():
            with self._lock:
                if self.status == "playing":
                    return
                if self._step_budget > 0:
                    self._step_budget -= 1
                    return
                self._resume.clear()
            self._resume.wait(0.2)


def _flag_dicts(summary: dict) -> list[dict]:
    return [{k: f[k] if k != "value" or f[k] is not None else float("nan") for k in f} for f in summary["flags"]]
