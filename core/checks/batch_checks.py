"""The run checks (``core.checks.dynamic.RunChecker``) of a batch's runs, fed the whole batch at each state.

``BatchChecks.add_state`` takes every alive run's state (z, v, z_d, v_d, the mix-up entries, the pairs of
N^z and of the active cone, the closest pair) as the batch's stacked arrays, (A n, 2) and (P, 2) in batch
rows, and checks A3, A5, (6), (7), (8) and the interactions (A6) for all of them in a few array operations:
the per-robot distances and their maxima, the interacting robots as masks, each run's flagged robots and
worst value, its intervals (``core.checks.intervals.BatchIntervals``). What stays per run, and only at the
state it happens: a run whose formation morphs at that state (A3's morph part follows its own sigma(t)),
a run's pictures, and writing a run's interval out when a new one starts. ``settle`` fills a run's own
``RunChecker`` as ``RunChecker.add_state`` alone would have left it, so its flags, verdicts and summary
are the alone run's to the bit: every value is the same elementwise arithmetic on the same numbers, every
maximum and minimum the same reduction (exact), every first index the same argmax.
"""

from __future__ import annotations

import collections
import dataclasses

import numpy as np
import numpy.typing as npt

from core.checks.conditions import COLLISION_TOLERANCE
from core.checks.dynamic import A3_SPEED_TOLERANCE, INTERACTION_SPEED_TOLERANCE, RunChecker, a3_findings
from core.checks.intervals import BatchIntervals

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True)
class _Runs:
    """The values of the alive runs, in their order: each one's final window's start (and the first of them),
    eps (as a column), 2r less the tolerance, static formation, and whether any has pictures."""

    window_start: Array
    window_from: float
    epsilon: Array
    too_close: Array
    static: npt.NDArray[np.bool_]
    pictured: bool


class BatchChecks:
    """The run checks of K runs of n robots each (one group layout), fed for every alive run at once.

    Args:
        checkers: each run's own checker, in the batch's run order, none fed yet.
        group_of: (n,) each robot's group (the same in every run of a batch).
        states: the most states any run records (its control steps + 1).
    """

    def __init__(self, checkers: list[RunChecker], group_of: IndexArray, states: int) -> None:
        self.checkers = checkers
        k, n = len(checkers), len(group_of)
        self.n = n
        self.group_of = np.asarray(group_of, np.int64)
        params = [c.scenario.params for c in checkers]
        self.epsilon = np.array([p.epsilon for p in params])
        self.too_close = np.array([p.collision_distance - COLLISION_TOLERANCE for p in params])
        self.window_start = np.array([c.tracking_watch.window_start for c in checkers])
        self.settle_time = [c.scenario.settle_time for c in checkers]
        self.static = np.array([c.formation.static for c in checkers], bool)
        self.pictured = np.array([bool(c.pictures) for c in checkers], bool)
        self.a3 = BatchIntervals([c.a3 for c in checkers], n)
        self.a3_morph = BatchIntervals([c.a3_morph for c in checkers], n)
        self.a5 = BatchIntervals([c.a5 for c in checkers], n)
        self.mixup = BatchIntervals([c.mixup for c in checkers], n)
        self.collision = BatchIntervals([c.collision for c in checkers], n)
        # (8): each state's farthest robot and its distance, each robot's farthest over the final window, the last.
        self.times: list[float] = []
        self.count = np.zeros(k, np.int64)
        self.worst = np.zeros((k, states))
        self.worst_robot = np.zeros((k, states), np.int64)
        self.window_max = np.zeros((k, n))
        self.last = np.zeros((k, n))
        # A6: each state's interacting robots (a mask), and the last time any interacted.
        self.interacting = np.zeros((k, states, n), bool)
        self.last_interaction = np.full(k, np.nan)
        self._runs: tuple[IndexArray, _Runs] | None = None

    def add_state(
        self, k: int, t: float, runs: IndexArray, *, z: Array, v: Array, z_d: Array, v_d: Array, mix: Array,
        nz_pairs: IndexArray, nv_pairs: IndexArray, min_distance: Array, min_pair: IndexArray,
        mix_max: Array | None = None, gap: Array | None = None,
    ) -> None:
        """State k (time t) of the alive runs ``runs`` (ascending; each at its state k): their rows stacked
        run after run, (len(runs) n, 2), the pairs (P, 2) in those rows, each run's closest pair's distance
        (len(runs),) and robots (len(runs), 2) in its own indices (``RunChecker.add_state`` for each run);
        if known, each robot's largest |entry| of mix (``np.abs(mix).max(axis=1)``, any shape) and z - z_d."""
        n, a = self.n, len(runs)
        if len(self.times) == k:
            self.times.append(t)
        of = self._of(runs)
        # (8): the distances of every robot from its desired position.
        gap = z - z_d if gap is None else gap
        errors = np.hypot(gap[:, 0], gap[:, 1]).reshape(a, n)
        j = errors.argmax(axis=1)
        self.worst[runs, k] = errors[np.arange(a), j]
        self.worst_robot[runs, k] = j
        self.count[runs] = k + 1
        self.last[runs] = errors
        if t >= of.window_from:  # some run's final window has begun
            window = t >= of.window_start
            w = runs[window]
            self.window_max[w] = np.maximum(self.window_max[w], errors[window])

        # A3 and A6: the robots of pairs in N^z or moving in the active cone.
        nv_pairs = nv_pairs.reshape(-1, 2)
        if len(nv_pairs):
            rel = v[nv_pairs[:, 0]] - v[nv_pairs[:, 1]]
            nv_pairs = nv_pairs[np.hypot(rel[:, 0], rel[:, 1]) > INTERACTION_SPEED_TOLERANCE]
        nz_pairs = nz_pairs.reshape(-1, 2)
        interacting = np.concatenate([nz_pairs, nv_pairs])
        if len(interacting):
            mask = np.zeros(a * n, bool)
            mask[interacting.ravel()] = True
            mask = mask.reshape(a, n)
            met = mask.any(axis=1)
            self.interacting[runs[met], k] = mask[met]
            self.last_interaction[runs[met]] = t
            morphing = np.zeros(a, bool)
            for r in (met & ~of.static).nonzero()[0].tolist():
                morphing[r] = self.checkers[runs[r]].formation.moving(t)
            speed = np.hypot(v_d[:, 0], v_d[:, 1]).reshape(a, n)
            moving = mask & (speed > A3_SPEED_TOLERANCE) & ~morphing[:, None]
            flagged = moving.any(axis=1)
            if flagged.any():
                worst = np.where(moving[flagged], speed[flagged], -np.inf).max(axis=1)
                self.a3.add(k, t, runs[flagged], moving[flagged], worst)
            for r in np.flatnonzero(morphing).tolist():  # the morph's A3 follows the run's own sigma(t)
                self._morphing(k, t, r, runs[r], interacting, v_d)

        # A5: robots of the same group inside R_safe.
        if len(nz_pairs):
            same = nz_pairs[self.group_of[nz_pairs[:, 0] % n] == self.group_of[nz_pairs[:, 1] % n]]
            if len(same):
                gap = z[same[:, 1]] - z[same[:, 0]]
                dist = np.hypot(gap[:, 0], gap[:, 1])
                closest = np.full(a, np.inf)
                np.minimum.at(closest, same[:, 0] // n, dist)
                robots = np.zeros(a * n, bool)
                robots[same.ravel()] = True
                robots = robots.reshape(a, n)
                hit = robots.any(axis=1)
                self.a5.add(k, t, runs[hit], robots[hit], closest[hit])

        # (6): mix-up entries over eps.
        per_robot = (np.abs(mix).max(axis=1) if mix_max is None else mix_max).reshape(a, n)
        over = per_robot > of.epsilon
        flagged = over.any(axis=1)
        if flagged.any():
            self.mixup.add(k, t, runs[flagged], over[flagged], per_robot[flagged].max(axis=1))

        # (7): the closest pair below 2r.
        close = min_distance < of.too_close
        if close.any():
            robots = np.zeros((int(close.sum()), n), bool)
            pair = min_pair[close]
            rows = np.arange(len(pair))
            robots[rows, pair[:, 0]] = True
            robots[rows, pair[:, 1]] = True
            self.collision.add(k, t, runs[close], robots, min_distance[close])

        if of.pictured:
            for r in np.flatnonzero(self.pictured[runs]).tolist():
                for picture in self.checkers[runs[r]].pictures:
                    picture.add(t, z[r * n : (r + 1) * n])

    def _of(self, runs: IndexArray) -> _Runs:
        """The alive runs' own values (``_Runs``), kept while the same runs array is given."""
        if self._runs is None or self._runs[0] is not runs:
            start = self.window_start[runs]
            first = float(np.fmin.reduce(start, initial=np.inf))  # the earliest (a NaN start is never reached)
            self._runs = (runs, _Runs(start, first, self.epsilon[runs][:, None], self.too_close[runs],
                                      self.static[runs], bool(self.pictured[runs].any())))  # fmt: skip
        return self._runs[1]

    def _morphing(self, k: int, t: float, r: int, run: int, interacting: IndexArray, v_d: Array) -> None:
        """A3 of alive run r (run ``run``) at a state where its formation morphs: ``a3_findings`` on its own rows."""
        n = self.n
        mine = interacting[interacting[:, 0] // n == r] - r * n
        members = np.bincount(mine.ravel(), minlength=n).nonzero()[0]
        moved, morphed = a3_findings(members, mine, v_d[r * n : (r + 1) * n], self.checkers[run].formation, t,
                                     self.group_of)  # fmt: skip
        one = np.array([run], np.int64)
        for found, intervals in ((morphed, self.a3_morph), (moved, self.a3)):
            if found is not None:
                robots = np.zeros((1, n), bool)
                robots[0, found[0]] = True
                intervals.add(k, t, one, robots, np.array([found[1]]))

    def raised(self, run: int) -> bool:
        """``RunChecker.raised`` of run ``run`` so far (its last interval kept here, or one written out)."""
        return any(b.has_last[run] or b.intervals[run].items
                   for b in (self.a3, self.a3_morph, self.a5, self.mixup, self.collision))  # fmt: skip

    def settle(self, run: int) -> RunChecker:
        """Run ``run``'s checker as ``RunChecker.add_state`` alone would have left it (call once, when it ends)."""
        c = self.checkers[run]
        states = int(self.count[run])
        for batch in (self.a3, self.a3_morph, self.a5, self.mixup, self.collision):
            batch.settle(run)
        c.tracking_watch.restore(self.times[:states], self.worst[run, :states].tolist(),
                                 self.worst_robot[run, :states].tolist(), self.window_max[run].copy(),
                                 self.last[run].copy())  # fmt: skip
        if not states:
            return c
        t = self.times[states - 1]
        since = t - self.settle_time[run]
        # The interactions of the run's last settle_time seconds (the alone checker's deque at its last state).
        recent = collections.deque(
            (self.times[s], np.flatnonzero(self.interacting[run, s]))
            for s in np.flatnonzero(self.interacting[run, :states].any(axis=1)).tolist()
            if not self.times[s] < since
        )
        last = None if np.isnan(self.last_interaction[run]) else float(self.last_interaction[run])
        c.restore_interactions(t, last, recent)
        return c
