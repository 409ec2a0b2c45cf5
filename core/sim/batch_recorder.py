"""Recording a batch's runs at once: each run's ``core.sim.recorder.Recorder`` fed the whole batch's arrays
each step instead of a Python call per run.

``BatchRecorder`` takes every alive run's state (z, v, z_d, v_d, u_d), the batch's controller outputs (the
mix-up entries, the pairs of N^z and of the active cone, the closest pairs, the clipped robots) and, for
the period after it, the inputs, all as the batch's stacked arrays, and keeps for every run at once:

- the per-state measurements (``core.results.measures``: the mix-up per group and its robot, the closest
  pair, the tracking error) in (runs, states) arrays, each run's values those it gets alone (the same
  maxima, the same sum over its own robots in their order);
- the run checks (``core.checks.batch_checks.BatchChecks``: A3, A5, A6, (6), (7), (8), the pictures);
- the limit tracker (``BatchLimits``): every run's commanded speed, acceleration and jerk, their worst
  so far and the robots over a limit in a few array operations for the whole batch; only a run with
  something over a limit (or a clipped input) costs a Python call.

``finish`` settles a run's checker and tracker and hands its measurements to its ``Recorder``, so each
run's ``Run``, summary and flags are the ones it gets alone, to the bit: the same elementwise arithmetic,
the same first-largest robot, the same strict "worse than so far" (NaN never replaces a worst). A batch
that writes records (``record=True``, the tests) still writes each run's timeline run by run.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.checks.batch_checks import BatchChecks
from core.checks.limits import LIMIT_TOLERANCE, LimitTracker
from core.model.scenario import Scenario, Swarm
from core.results.run import Run, Stop
from core.sim.recorder import Recorder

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
        # Per limit (NAMES' order) and run: the worst value so far, its step, robot and time (NaN / -1 before
        # any), one (3, K) array each for the three limits at once; ``worst`` and the rest are its rows by name.
        self._threshold = np.stack([self.threshold[name] for name in NAMES])
        self._limited = [q for q in range(len(NAMES)) if not np.isnan(self._threshold[q]).all()]
        self._worst = np.full((len(NAMES), k), np.nan)
        self._worst_k = np.full((len(NAMES), k), -1, np.int64)
        self._worst_i = np.full((len(NAMES), k), -1, np.int64)
        self._worst_t = np.full((len(NAMES), k), np.nan)
        self._seen = np.zeros((len(NAMES), k), bool)
        self.worst = dict(zip(NAMES, self._worst, strict=True))
        self.worst_k = dict(zip(NAMES, self._worst_k, strict=True))
        self.worst_i = dict(zip(NAMES, self._worst_i, strict=True))
        self.worst_t = dict(zip(NAMES, self._worst_t, strict=True))
        self.seen = dict(zip(NAMES, self._seen, strict=True))
        self.steps = np.zeros(k, np.int64)
        self._u_prev: Array | None = None  # (len(self._prev_runs) n, 2)
        self._prev_runs = np.zeros(0, np.int64)
        self._prev_list: list[int] | None = None  # the runs of the last step, as given

    def add_step(self, k: int, t: float, runs: list[int], v: Array, u: Array, saturated: npt.NDArray[np.bool_]
                 ) -> None:  # fmt: skip
        """Control step k at t of the given runs (ascending): their velocities v and inputs u, (len(runs) n, 2),
        stacked in that order, and the robots whose input was clipped, (len(runs) n,) (``LimitTracker.add_step``
        for each run, at once)."""
        n, m = self.n, len(runs)
        same = runs == self._prev_list  # the runs of the last step (runs only leave, in order)
        idx = self._prev_runs if same else np.asarray(runs, dtype=np.int64)
        cmd = v + self.ts * u
        values = np.empty((len(NAMES), m, n))  # speed, accel, jerk of every robot of every run
        values[0] = np.hypot(cmd[:, 0], cmd[:, 1]).reshape(m, n)
        values[1] = np.hypot(u[:, 0], u[:, 1]).reshape(m, n)
        if self._u_prev is None:
            values[2] = 0.0
        elif same:  # the same rows
            du = (u - self._u_prev) / self.ts
            values[2] = np.hypot(du[:, 0], du[:, 1]).reshape(m, n)
        else:
            # Runs only leave a batch, in order: each run's previous input is at its place among the last runs.
            at = np.searchsorted(self._prev_runs, idx)
            fresh = (at >= len(self._prev_runs)) | (self._prev_runs[np.minimum(at, len(self._prev_runs) - 1)] != idx)
            if len(self._prev_runs) == m and not fresh.any():  # the same runs as the last step: the same rows
                du = (u - self._u_prev) / self.ts
            else:
                rows = (np.minimum(at, len(self._prev_runs) - 1)[:, None] * n + np.arange(n)).ravel()
                du = (u - self._u_prev[rows]) / self.ts
            values[2] = np.hypot(du[:, 0], du[:, 1]).reshape(m, n)
            if fresh.any():  # a run's first step (not reached in a batch: every run starts at step 0)
                values[2][fresh] = 0.0
        self._u_prev, self._prev_runs, self._prev_list = u, idx, list(runs)
        if n:
            i = values.argmax(axis=2)  # (3, m): each limit's first largest robot of each run
            best = values.max(axis=2)  # its value (NaN where the argmax is a NaN, as the value at it)
            worse = ~self._seen[:, idx] | (best > self._worst[:, idx])
            if worse.any():
                q, a = worse.nonzero()
                who = idx[a]
                self._worst[q, who] = best[q, a]
                self._worst_k[q, who] = k
                self._worst_i[q, who] = i[q, a]
                self._worst_t[q, who] = t
                self._seen[q, who] = True
            for q in self._limited:
                over = values[q] > self._threshold[q, idx][:, None]  # False where there is no limit (NaN)
                for a in over.any(axis=1).nonzero()[0].tolist():
                    self.trackers[runs[a]].over[NAMES[q]].add(k, t, over[a].nonzero()[0], float(values[q, a].max()))
        if saturated.any():
            clipped = saturated.reshape(m, n)
            for a in np.flatnonzero(clipped.any(axis=1)).tolist():
                self.trackers[runs[a]].saturated.add(k, t, np.flatnonzero(clipped[a]), 0.0)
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


class BatchRecorder:
    """The recorders of a batch's runs (one group layout, robots per run ``swarm.n_robots``), fed at once.

    Args:
        recorders: each run's own ``Recorder``, in the batch's run order, none fed yet.
        swarm: one run's robots (its groups: every run of a batch has the same).
        states: the most states any run records (its control steps + 1).
    """

    def __init__(self, recorders: list[Recorder], swarm: Swarm, states: int) -> None:
        self.recorders = recorders
        self.n = n = swarm.n_robots
        self.group_of = swarm.group_of
        self.groups = len(swarm.group_names)
        # Each group's first robot when no group is empty (its robots are a span): the mix-up of a group is then
        # the maximum over its span (``np.maximum.reduceat``), the same value as ``measures.mixup_per_group``'s
        # maximum from 0 (every |entry| is >= 0, a NaN stays a NaN).
        starts = np.asarray(swarm.group_start[:-1], np.int64)
        self._group_runs = starts if n and bool((np.diff(swarm.group_start) > 0).all()) else None
        self.limits = BatchLimits([r.limits for r in recorders], n)
        self.checks = BatchChecks([r.checker for r in recorders], swarm.group_of, states)
        self.writing = recorders[0].writer is not None
        k = len(recorders)
        self.mixup_robot = np.zeros((k, states), np.int64)
        self.min_distance = np.zeros((k, states))
        self.min_pair = np.zeros((k, states, 2), np.int64)
        self.tracking_error = np.zeros((k, states))
        self.mixup_per_group = np.zeros((k, states, self.groups))
        self.times: list[float] = []
        self.count = np.zeros(k, np.int64)
        self._saturated = np.zeros(0, bool)
        self._runs: list[int] = []
        self._idx = np.zeros(0, np.int64)

    def add_state(
        self, k: int, t: float, runs: list[int], *, z: Array, v: Array, z_d: Array, v_d: Array, u_d: Array,
        mix: Array, nz_pairs: IndexArray, nv_pairs: IndexArray, nearest: Array, saturated: npt.NDArray[np.bool_],
        mix_max: Array | None = None,
    ) -> None:
        """State k at t of the alive runs (ascending, each at its state k), their rows stacked run after run:
        z, v, z_d, v_d, u_d and the mix-up entries mix, (len(runs) n, 2); the pairs of N^z and of the active
        cone in those rows, (P, 2); each run's closest pair (distance, i, j), (len(runs), 3), i and j its own
        robots; the robots whose input is clipped, (len(runs) n,) (``Recorder.add_state`` for each run);
        ``mix_max``: each robot's largest |entry| of mix, if known (``np.abs(mix).max(axis=1)``)."""
        n, a = self.n, len(runs)
        if runs != self._runs:  # the runs' array kept while they are the same (the checks keep what they read of it)
            self._idx = np.asarray(runs, np.int64)
        idx = self._idx
        if len(self.times) == k:
            self.times.append(t)
        # The measurements (core.results.measures), each run's over its own robots.
        per_robot = (np.abs(mix).max(axis=1) if mix_max is None else mix_max).reshape(a, n)
        if self._group_runs is not None:  # every group has robots: each group's maximum of its span at once
            per_group = np.maximum.reduceat(per_robot, self._group_runs, axis=1)
        else:
            per_group = np.zeros(a * self.groups)
            np.maximum.at(per_group, self.group_of[None, :] + self.groups * np.arange(a)[:, None], per_robot)
        err = z - z_d
        pair = nearest[:, 1:].astype(np.int64)
        self.mixup_per_group[idx, k] = per_group.reshape(a, self.groups)
        self.mixup_robot[idx, k] = per_robot.argmax(axis=1)
        self.tracking_error[idx, k] = np.sqrt(np.sum((err * err).reshape(a, 2 * n), axis=1))
        self.min_distance[idx, k] = nearest[:, 0]
        self.min_pair[idx, k] = pair
        self.count[idx] = k + 1
        self.checks.add_state(k, t, idx, z=z, v=v, z_d=z_d, v_d=v_d, mix=mix, nz_pairs=nz_pairs, nv_pairs=nv_pairs,
                              min_distance=nearest[:, 0], min_pair=pair, mix_max=per_robot, gap=err)  # fmt: skip
        self._saturated, self._runs = saturated, list(runs)
        if self.writing:
            self._keep(k, t, runs, z, v, z_d, v_d, u_d, nz_pairs, nv_pairs, saturated)

    def _keep(self, k, t, runs, z, v, z_d, v_d, u_d, nz_pairs, nv_pairs, saturated) -> None:
        """Each run's events and row into its record (``Recorder.keep_state``): run by run, records only."""
        n = self.n
        nz_at = np.searchsorted(nz_pairs.reshape(-1, 2)[:, 0] // n, np.arange(len(runs) + 1))
        nv_at = np.searchsorted(nv_pairs.reshape(-1, 2)[:, 0] // n, np.arange(len(runs) + 1))
        for a, m in enumerate(runs):
            rows = slice(a * n, (a + 1) * n)
            row = (t, int(self.mixup_robot[m, k]), float(self.min_distance[m, k]), int(self.min_pair[m, k, 0]),
                   int(self.min_pair[m, k, 1]), float(self.tracking_error[m, k]),
                   *(float(x) for x in self.mixup_per_group[m, k]))  # fmt: skip  (core.results.record.state_columns)
            self.recorders[m].keep_state(
                t, z[rows], v[rows], z_d[rows], v_d[rows], u_d[rows],
                nz_pairs.reshape(-1, 2)[nz_at[a] : nz_at[a + 1]] - a * n,
                nv_pairs.reshape(-1, 2)[nv_at[a] : nv_at[a + 1]] - a * n, np.flatnonzero(saturated[rows]), row,
            )  # fmt: skip

    def add_input(self, k: int, t: float, applied: list[int], v: Array, u: Array) -> None:
        """The inputs applied over the period after state k (at t) by the runs ``applied`` (ascending, among the
        runs of that state): their velocities and inputs stacked, (len(applied) n, 2)."""
        if not applied:
            return
        n, runs = self.n, self._runs
        if len(applied) == len(runs):
            saturated = self._saturated
        else:
            where = {m: a for a, m in enumerate(runs)}
            rows = (np.array([where[m] for m in applied], np.int64)[:, None] * n + np.arange(n)).ravel()
            saturated = self._saturated[rows]
        self.limits.add_step(k, t, applied, v, u, saturated)
        if self.writing:
            for a, m in enumerate(applied):
                self.recorders[m].add_input(u[a * n : (a + 1) * n], limits=False)

    def finish(self, run: int, scenario: Scenario, stop: Stop | None) -> Run:
        """Run ``run``'s ``Run`` (call once, when it has ended): its checker and tracker settled, its measurements."""
        self.limits.settle(run)
        self.checks.settle(run)
        s = int(self.count[run])
        states = {
            "t": np.array(self.times[:s], dtype=np.float64),
            "mixup_robot": self.mixup_robot[run, :s].copy(),
            "min_distance": self.min_distance[run, :s].copy(),
            "min_i": self.min_pair[run, :s, 0].copy(),
            "min_j": self.min_pair[run, :s, 1].copy(),
            "tracking_error": self.tracking_error[run, :s].copy(),
        }
        for g in range(self.groups):
            states[f"mixup_{g}"] = self.mixup_per_group[run, :s, g].copy()
        return self.recorders[run].finish(scenario, stop, states)
