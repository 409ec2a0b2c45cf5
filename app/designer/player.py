"""The live preview: the simulation steps on a worker thread while the view follows.

Play, pause, step, restart, a speed (x1 is real time: one control period of simulated time per Ts
of wall time; ``max`` as fast as it can go), and the computed frames kept so the time slider can
scrub back: the newest in memory up to ``history_budget_mb``, older ones read back from the run's
temporary record on disk (``app.designer.history``). The flags shown are the run's own checks (the
recorder's, ``core.StepInfo.checker``) as the states come in. Any edit invalidates the run, and a
dropped run's frames and record are freed.

Each run is a :class:`RunToken` of its own (its cancel and resume events, its frames): a worker only
ever writes into its own token, and a token that is no longer the player's current one is ignored,
so an old worker cannot add frames to a new run. Starting a run cancels the previous one and never
waits for it: nothing here joins a thread while holding a lock.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

import numpy as np
import numpy.typing as npt

import core
from app.designer.history import HISTORY_BUDGET_MB, Frame, FrameHistory, give_back_memory
from app.settings import RUN_TIME_LIMIT
from core.checks import forecast
from core.checks.static import Flag
from core.model.scenario import Scenario, Swarm
from core.results.record import TempRecord
from core.results.run import Run, Stop
from core.results.words import at_time

Array = npt.NDArray[np.float64]
TIME_LIMIT = RUN_TIME_LIMIT  # s of computing per run (Settings.run_time_limit when served)
SPEEDS: dict[str, float] = {"x1": 1.0, "x2": 2.0, "x5": 5.0, "x10": 10.0, "x50": 50.0, "max": math.inf}
CHECKS_AFTER_DRAW_S = 0.3
"""s: the longest the static checks of a load wait for its draw (``Player.drawn``), with ``checks_after_draw``."""


class RunToken:
    """One run's private state: only its own worker writes here, only while it is current.

    The run records to a temporary run record of its own (``core.results.record.TempRecord``), which the
    history reads older frames back from; ``release`` deletes it once the run is dropped and its
    worker has ended (whichever comes last).
    """

    def __init__(self, scenario: Scenario, swarm: Swarm, static_flags: list[Flag],
                 budget_mb: float = HISTORY_BUDGET_MB) -> None:  # fmt: skip
        self.cancel = threading.Event()
        self.resume = threading.Event()
        self.scenario = scenario
        self.swarm = swarm
        self.record: TempRecord | None = None  # made by the worker (no file is made under a lock)
        self.history = FrameHistory(swarm.n_robots, len(swarm.group_names), None, budget_mb)
        self.dropped = False  # no longer the player's run
        self.ended = False  # its worker has returned
        self.static_flags = static_flags
        self.checker = None  # the run's own checks (core.StepInfo.checker), from its first state on
        self.step_budget = 0
        self.computing = 0.0
        self.since = time.monotonic()
        self.timed_out = False
        self.thread: threading.Thread | None = None

    def release(self) -> None:
        """Free the frames and delete the temporary record (the run was dropped and its worker ended)."""
        self.history.close()
        if self.record is not None:
            self.record.close()
        give_back_memory()


class StaticChecks:
    """The static checks of one loaded scenario, made by the player's checking thread: an edit is
    drawn without waiting for them (on mass-game they take longer than the rest of the edit), and the
    flags appear when they are ready. Whoever needs them first (a run starting, a reader of
    ``Player.flags``) makes them in its own thread if the checking thread has not yet: nobody waits
    for another thread here, so holding the player's lock while asking cannot stall the checker."""

    def __init__(self, scenario: Scenario, revision: int | None = None) -> None:
        self.scenario = scenario
        self.revision = revision  # the designer's revision loaded (None: not said)
        self.flags: list[Flag] | None = None
        self.failure: BaseException | None = None
        self._lock = threading.Lock()  # held while checking: one maker, the other caller waits for it
        self._ready = threading.Event()

    def make(self, wanted: bool = True) -> None:
        """Check (or, when a later load made these stale, leave the flags empty) and say so; a second
        call finds them made."""
        with self._lock:
            if self._ready.is_set():
                return
            try:
                self.flags = forecast.checks_before_run(self.scenario) if wanted else []
            except Exception as err:  # said where the flags are read (the run's start)
                self.failure, self.flags = err, []
            self.scenario = None  # (the thread keeps no program alive)
            self._ready.set()

    def get(self) -> list[Flag]:
        """The flags (made here and now if they are not yet)."""
        self.make()
        if self.failure is not None:
            raise self.failure
        return list(self.flags or [])

    @property
    def ready(self) -> bool:
        return self._ready.is_set()


class Player:
    """Runs a scenario on a worker thread, frame by frame.

    Attributes:
        status: ``idle`` (nothing computed), ``playing``, ``paused``, ``finished`` (reached the end),
            ``stopped`` (a barrier stopped the run) or ``refused`` (cannot start: see ``message``).
        message: a sentence for the status line.
        time_limit: wall-clock bound of the computing of one run, s (the time spent paused or
            waiting for the chosen speed does not count); a run that reaches it stops there, the
            frames so far kept. None: no bound.
        history_budget_mb: MB of frames a run keeps in memory (``HISTORY_BUDGET_MB``), for the runs
            started after it is set.
    """

    def __init__(self, on_change: Callable[[], None] | None = None) -> None:
        self._lock = threading.RLock()
        self._on_change = on_change or (lambda: None)
        self._token: RunToken | None = None
        self._empty = FrameHistory()
        self._released: list[RunToken] = []  # dropped runs whose record is deleted once the lock is let go
        self.history_budget_mb = HISTORY_BUDGET_MB
        self._revision = -1
        self.scenario: Scenario | None = None
        self.swarm: Swarm | None = None
        self.speed = 1.0
        self.status = "idle"
        self.message = ""
        self._flags: list[Flag] = []
        self._static: StaticChecks | None = None  # the static checks of the scenario loaded last
        self._check_queue: list[StaticChecks] = []  # loads whose static checks are still to make
        self._check_wake = threading.Event()
        self._checker: threading.Thread | None = None
        # Guards the two above, never held while checking: a run's start waits for the checks holding
        # the player's lock, so the checking thread must not need that lock to reach them.
        self._check_lock = threading.Lock()
        self.run: Run | None = None
        self.summary: dict | None = None
        self._pace_wall = 0.0
        self._pace_sim = 0.0
        self.time_limit: float | None = TIME_LIMIT
        # With checks_after_draw (the live designer), the checking thread leaves the CPU to the draw of the
        # revision just loaded until it is drawn (``drawn``) or CHECKS_AFTER_DRAW_S have passed: on mass-game
        # the checks are 130 to 400 ms of Python, and made at once they slowed the edit's draw (the GIL, two
        # cores) and delayed its waypoint markers by 15 to 45 ms (bench/waypoint_trace.py --hold-background).
        self.checks_after_draw = False
        self._drawn = -1
        self._drawn_cond = threading.Condition()

    @property
    def flags(self) -> list[Flag]:
        """Every flag so far: the static checks' (waited for) and the run's."""
        static = self._static
        if static is not None and not static.ready:
            static.get()
            self._checked(static)
        return self._flags

    @property
    def flags_now(self) -> list[Flag]:
        """The flags as they stand, without waiting for the static checks (the render thread's)."""
        return self._flags

    @property
    def checking(self) -> bool:
        """The static checks of the scenario loaded are still being made (its flags are not in yet)."""
        static = self._static
        return static is not None and not static.ready

    @property
    def static_flags(self) -> list[Flag]:
        """The static checks' flags of the scenario loaded (waited for)."""
        return [] if self._static is None else self._static.get()

    def wait_checked(self) -> None:
        """Make the static checks of the scenario loaded if the checking thread has not yet (tests)."""
        static = self._static
        if static is not None and not static.ready:
            static.get()
            self._checked(static)

    def _check_loop(self) -> None:
        """Make the static checks of the newest load; the older ones waiting are stale (a burst of edits)."""
        while True:
            self._check_wake.wait(5.0)
            self._wait_drawn()
            with self._check_lock:
                self._check_wake.clear()
                queue, self._check_queue = self._check_queue, []
                current = self._static
            if not queue:
                with self._check_lock:
                    if not self._check_queue:
                        self._checker = None
                        return
                continue
            for static in queue:
                static.make(wanted=static is current)
            self._checked(current)

    def drawn(self, revision: int) -> None:
        """The designer has drawn this revision (its panels, stage and persons' nodes are sent): its static
        checks may take the CPU now (``checks_after_draw``)."""
        with self._drawn_cond:
            if revision > self._drawn:
                self._drawn = revision
                self._drawn_cond.notify_all()

    def _wait_drawn(self) -> None:
        """With ``checks_after_draw``: wait (at most CHECKS_AFTER_DRAW_S) until the newest load is drawn."""
        static = self._static
        if not self.checks_after_draw or static is None or static.revision is None or static.ready:
            return
        with self._drawn_cond:
            self._drawn_cond.wait_for(lambda: self._drawn >= static.revision, CHECKS_AFTER_DRAW_S)

    def _checked(self, static: StaticChecks | None) -> None:
        """The static checks are made: their flags go first in the flags, unless another load came."""
        if static is None:
            return
        with self._lock:
            if static is not self._static:
                return
            if self._token is not None:
                return  # a run started since: its start waited for these, and its flags hold them already
            self._flags = list(static.flags or [])
        self._on_change()

    @property
    def frames(self) -> FrameHistory:
        """The current run's frames (empty before a run starts)."""
        token = self._token
        return token.history if token is not None else self._empty

    # -- controls ----------------------------------------------------------------------------

    def load(self, scenario: Scenario, revision: int | None = None) -> bool:
        """Use this scenario from now on (an edit): the run so far is discarded. A load older than
        one already made (edits accepted in one order, loaded from threads in another) is ignored.
        Returns whether it was used."""
        swarm = Swarm.from_scenario(scenario)
        with self._lock:
            if revision is not None:
                if revision < self._revision:
                    return False
                self._revision = revision
            self._drop_run()
            self.scenario, self.swarm = scenario, swarm
            self._flags = []
            self._static = StaticChecks(scenario, revision)
            with self._check_lock:
                self._check_queue.append(self._static)
                if self._checker is None or not self._checker.is_alive():
                    self._checker = threading.Thread(target=self._check_loop, name="massgame-checks", daemon=True)
                    self._checker.start()
                self._check_wake.set()
            self.status, self.message = "idle", ""
        self._release()
        self._on_change()
        return True

    def invalidate(self) -> None:
        with self._lock:
            self._drop_run()
            static = self._static
            self._flags = list(static.flags or []) if static is not None and static.ready else []
            self.status, self.message = "idle", ""
        self._release()

    def _drop_run(self) -> None:
        token, self._token = self._token, None
        if token is not None:
            token.dropped = True
            token.cancel.set()
            token.resume.set()
            token.history.close()  # its frames go at once; its record once its worker has ended
            if token.ended:
                self._released.append(token)
        self.run, self.summary = None, None

    def _release(self) -> None:
        """Delete the records of the dropped runs whose worker has ended (called holding no lock)."""
        with self._lock:
            tokens, self._released = self._released, []
        for token in tokens:
            token.release()

    def play(self) -> None:
        with self._lock:
            if self.status == "paused" and self._token is not None:
                self.status = "playing"
                self._reset_pace()
                self._token.resume.set()
            elif self.status in ("idle", "finished", "stopped", "refused"):
                self._start(paused=False)
        self._release()
        self._on_change()

    def pause(self) -> None:
        with self._lock:
            if self.status == "playing" and self._token is not None:
                self.status = "paused"
                self._token.resume.clear()
        self._on_change()

    def step(self) -> None:
        """One control step forward (from idle: compute the first frame and pause)."""
        with self._lock:
            token = self._token
            if self.status == "playing" and token is not None:
                self.status = "paused"
                token.resume.clear()
            elif self.status == "paused" and token is not None:
                token.step_budget += 1
                token.resume.set()
            elif self.status in ("idle", "finished", "stopped", "refused"):
                self._start(paused=True)
        self._release()
        self._on_change()

    def restart(self) -> None:
        with self._lock:
            self._drop_run()
            self.status = "idle"
            self._start(paused=False)
        self._release()
        self._on_change()

    def set_speed(self, speed: float) -> None:
        with self._lock:
            self.speed = speed
            self._reset_pace()

    def close(self) -> None:
        """Cancel the run and wait (briefly, holding no lock) for its worker to end."""
        with self._lock:
            token = self._token
            self._drop_run()
        self._release()
        if token is not None and token.thread is not None:
            token.thread.join(5.0)

    def wait(self, timeout: float = 60.0) -> bool:
        """Wait for the current run's worker to end (tests and exports); True if it did."""
        token = self._token
        if token is not None and token.thread is not None:
            token.thread.join(timeout)
            return not token.thread.is_alive()
        return True

    # -- state for the view -------------------------------------------------------------------

    def frame(self, k: int | None = None) -> Frame | None:
        return self.frames.at(k)

    def pictures(self) -> tuple[dict, ...]:
        """Every storyboard picture's verdict so far (``summary.json``'s ``pictures`` entries), each with
        ``"final"``: its hold is over or the run has ended (before that it may still stand or break)."""
        summary, token = self.summary, self._token  # read as the snapshot reads the flags: no player lock under
        if summary is not None:  # the session's (the worker's callbacks take them the other way round)
            return tuple({**p, "final": True} for p in summary.get("pictures", ()))
        if token is None or token.checker is None:
            return ()
        return tuple({**w.as_dict(token.scenario, completed=False), "final": w.closed} for w in token.checker.pictures)

    def series(self) -> tuple[Array, Array, Array, Array]:
        """(t, mix-up per group (S, n), min distance, tracking error) of the computed frames."""
        n = len(self.swarm.group_names) if self.swarm else 0
        return self.frames.series(n)

    # -- the worker ----------------------------------------------------------------------------

    def _reset_pace(self) -> None:
        frames = self.frames
        self._pace_wall = time.monotonic()
        self._pace_sim = frames.t_end

    def _start(self, *, paused: bool) -> None:
        if self.scenario is None or self.swarm is None:
            self.status, self.message = "refused", "nothing to play: load or draw a scenario first"
            return
        self._drop_run()
        static = self.static_flags  # (made here if the checking thread has not made them yet)
        token = RunToken(self.scenario, self.swarm, static, self.history_budget_mb)
        self._token = token
        self._flags = list(static)
        self.status = "paused" if paused else "playing"
        self.message = ""
        if not paused:
            token.resume.set()
        self._reset_pace()
        token.thread = threading.Thread(target=self._work, args=(token,), name="massgame-player", daemon=True)
        token.thread.start()

    def _work(self, token: RunToken) -> None:
        try:
            self._simulate(token)
        finally:
            with self._lock:
                token.ended = True
                dropped = token.dropped
            if dropped:
                token.release()

    def _simulate(self, token: RunToken) -> None:
        try:
            token.record = TempRecord()
            token.history.record = token.record.path
            run = core.simulate(token.scenario, on_step=lambda info: self._on_step(token, info),
                                record=token.record.path)  # fmt: skip
            token.history.trim()  # every block is on disk now
        except core.SimulationRefused as err:
            with self._lock:
                if self._token is token:
                    self.status, self.message = "refused", str(err)
            self._on_change()
            return
        summary = core.summarize(run) if self._token is token else None
        if summary is None:
            return
        # The run keeps its record from now on: an export still reading it after the run is dropped
        # (another person's edit) finishes; the folder goes when the last reference does.
        owned = Run.from_record(run.scenario, run.swarm, run.record_path, stop=run.stop, owner=token.record)
        owned.aggregates = run.aggregates
        run = owned
        with self._lock:
            if self._token is not token:
                return  # (the token still owns the record: release deletes it)
            token.record = None
            self.run = run
            self.summary = summary
            self._flags = [Flag(**{**f, "robots": tuple(f["robots"])}) for f in _flag_dicts(summary)]
            if token.timed_out and run.stop is not None and run.stop.reason == "cancelled":
                t = run.stop.t
                message = f"stopped after the wall-clock limit of {self.time_limit:g} s, at {at_time(t)}"
                run.stop = Stop("time-limit", t, "", [], math.nan, message + "; the run so far is kept")
                self.status, self.message = "stopped", message + " (the frames so far are kept)"
            elif run.stop is not None and run.stop.reason == "barrier":
                self.status, self.message = "stopped", run.stop.message
            else:
                self.status, self.message = "finished", f"finished at {at_time(run.t[-1])}"
        self._on_change()

    def _on_step(self, token: RunToken, info: core.StepInfo) -> bool:
        if token.cancel.is_set():
            return False
        token.computing += time.monotonic() - token.since
        if self.time_limit is not None and token.computing > self.time_limit:
            token.timed_out = True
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
        token.checker = info.checker
        flags = list(token.static_flags) + info.checker.flags_so_far()  # the run's own checks, this state in
        with self._lock:
            if self._token is not token:
                return False
            token.history.append(frame)
            self._flags = flags
        self._on_change()
        self._wait_turn(token, info.t)
        token.since = time.monotonic()
        return not token.cancel.is_set()

    def _wait_turn(self, token: RunToken, t: float) -> None:
        """Pace the worker to the chosen speed, then hold it while paused."""
        while not token.cancel.is_set() and math.isfinite(self.speed) and self.status == "playing":
            delay = self._pace_wall + (t - self._pace_sim) / self.speed - time.monotonic()
            if delay <= 0:
                break
            time.sleep(min(delay, 0.05))
        while not token.cancel.is_set():
            with self._lock:
                if self._token is not token:
                    return
                if self.status == "playing":
                    return
                if token.step_budget > 0:
                    token.step_budget -= 1
                    return
                token.resume.clear()
            token.resume.wait(0.2)


def _flag_dicts(summary: dict) -> list[dict]:
    return [{k: f[k] if k != "value" or f[k] is not None else float("nan") for k in f} for f in summary["flags"]]
