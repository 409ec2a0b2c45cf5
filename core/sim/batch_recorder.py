"""Recording a batch's runs at once: the part of each run's ``core.sim.recorder.Recorder`` that is fed
the whole batch's arrays each step instead of a Python call per run.

So far the limit tracker (``core.checks.limits.LimitTracker``): ``BatchLimits.add_step`` takes the
velocities and inputs of every run still going, (K n, 2), and computes every run's commanded speed,
acceleration and jerk, their worst so far and the robots over a limit in a few array operations for
the whole batch; only a run with something over a limit (or a clipped input) costs a Python call.
``settle`` writes a run's aggregates into its own ``LimitTracker`` before its ``Run`` is made, so each
run's summary is the one its tracker gives alone, to the bit: the same elementwise arithmetic, the
same first-largest robot, the same strict "worse than so far" (NaN never replaces a worst). The
run checks (``core.checks.dynamic.RunChecker``) are still fed run by run.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.checks.limits import LIMIT_TOLERANCE, LimitTracker

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

NAMES = ("speed", "accel", "jerk")


class BatchLimits:
    """The limit trackers of a batch's runs (robots per run ``n``), fed for every run at once.

    Args:
        trackers: each run's own tracker (``Recorder.limits``), in the batch's run order; all with
            the same control period (each with its own limits), none fed yet.
        n: robots per run.
    """

    def __init__(self, trackers: list[LimitTracker], n: int) -> None:
        first = trackers[0]
        if any(t.ts != first.ts or t.n_steps for t in trackers):
            raise ValueError("BatchLimits: every run's tracker must share the control period and be unfed")
        self.trackers = trackers
        self.n = n
        self.ts = first.ts
        # Each run's threshold, limit x (1 + tolerance) as LimitTracker computes it; NaN (never exceeded) for no limit.
        self.threshold = {
            name: np.array([np.nan if x is None else x * (1 + LIMIT_TOLERANCE)
                            for x in (getattr(t.limits, f"max_{name}") for t in trackers)])
            for name in NAMES
        }  # fmt: skip
        k = len(trackers)
        # Per run and limit: the worst value so far, its step, robot and time (NaN / -1 before any).
        self.worst = {name: np.full(k, np.nan) for name in NAMES}
        self.worst_k = {name: np.full(k, -1, np.int64) for name in NAMES}
        self.worst_i = {name: np.full(k, -1, np.int64) for name in NAMES}
        self.worst_t = {name: np.full(k, np.nan) for name in NAMES}
        self.seen = {name: np.zeros(k, bool) for name in NAMES}
        self.steps = np.zeros(k, np.int64)
        self._u_prev: Array | None = None  # (len(self._prev_runs) n, 2)
        self._prev_runs = np.zeros(0, np.int64)

    def add_step(self, k: int, t: float, runs: list[int], v: Array, u: Array, saturated: list[IndexArray]) -> None:
        """Control step k at t of the given runs (ascending): their velocities v and inputs u, (len(runs) n, 2),
        stacked in that order, and the robots whose input was clipped, one array a run (``LimitTracker.add_step``
        for each run, at once)."""
        n, m = self.n, len(runs)
        idx = np.asarray(runs, dtype=np.int64)
        cmd = v + self.ts * u
        values = {"speed": np.hypot(cmd[:, 0], cmd[:, 1]).reshape(m, n),
                  "accel": np.hypot(u[:, 0], u[:, 1]).reshape(m, n)}  # fmt: skip
        if self._u_prev is None:
            jerk = np.zeros((m, n))
            fresh = np.ones(m, bool)
        else:
            # Runs only leave a batch, in order: each run's previous input is at its place among the last runs.
            at = np.searchsorted(self._prev_runs, idx)
            fresh = (at >= len(self._prev_runs)) | (self._prev_runs[np.minimum(at, len(self._prev_runs) - 1)] != idx)
            rows = (np.minimum(at, len(self._prev_runs) - 1)[:, None] * n + np.arange(n)).ravel()
            du = (u - self._u_prev[rows]) / self.ts
            jerk = np.hypot(du[:, 0], du[:, 1]).reshape(m, n)
            if fresh.any():  # a run's first step (not reached in a batch: every run starts at step 0)
                jerk[fresh] = 0.0
        values["jerk"] = jerk
        self._u_prev, self._prev_runs = u, idx
        whole = np.arange(m)
        for name in NAMES:
            vals = values[name]
            if not n:
                continue
            i = vals.argmax(axis=1)
            best = vals[whole, i]
            worse = ~self.seen[name][idx] | (best > self.worst[name][idx])
            if worse.any():
                who = idx[worse]
                self.worst[name][who] = best[worse]
                self.worst_k[name][who] = k
                self.worst_i[name][who] = i[worse]
                self.worst_t[name][who] = t
                self.seen[name][who] = True
            threshold = self.threshold[name][idx]
            if not np.isnan(threshold).all():
                over = vals > threshold[:, None]  # False where there is no limit (NaN)
                for a in over.any(axis=1).nonzero()[0].tolist():
                    self.trackers[runs[a]].over[name].add(k, t, over[a].nonzero()[0], float(vals[a].max()))
        for a, clipped in enumerate(saturated):
            clipped = np.asarray(clipped, dtype=np.int64).ravel()
            if clipped.size:
                self.trackers[runs[a]].saturated.add(k, t, clipped, 0.0)
        self.steps[idx] += 1

    def settle(self, run: int) -> LimitTracker:
        """Run ``run``'s tracker as ``LimitTracker.add_step`` alone would have left it (call before its ``Run``)."""
        tracker = self.trackers[run]
        for name in NAMES:
            if self.seen[name][run]:
                tracker.worst[name] = (float(self.worst[name][run]), int(self.worst_k[name][run]),
                                       int(self.worst_i[name][run]), float(self.worst_t[name][run]))  # fmt: skip
        tracker.n_steps = int(self.steps[run])
        at = int(np.searchsorted(self._prev_runs, run))
        if self._u_prev is not None and at < len(self._prev_runs) and self._prev_runs[at] == run:
            tracker._u_prev = self._u_prev[at * self.n : (at + 1) * self.n]
        return tracker
