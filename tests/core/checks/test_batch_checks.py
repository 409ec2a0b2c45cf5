"""The run checks of a batch (core/checks/batch_checks.py, core/checks/intervals.py's BatchIntervals): fed the
whole batch's stacked arrays at once, every run's checker ends as the run's own checker fed state by state
(RunChecker.add_state), whatever states the runs see, whichever runs leave when."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.checks.batch_checks import BatchChecks
from core.checks.dynamic import RunChecker
from core.checks.intervals import BatchIntervals, Intervals
from core.files import scenario_file
from core.model.scenario import Swarm
from core.results.run import Stop


@pytest.mark.parametrize("worst", ["max", "min"])
def test_batch_intervals_equal_each_runs_intervals(worst):
    """Random flagged states of 7 runs (gaps, runs of steps, NaN values, repeated robots) give each run the
    intervals ``Intervals.add`` gives it call by call."""
    rng = np.random.default_rng(3)
    runs, n, steps = 7, 5, 120
    alone = [Intervals(worst) for _ in range(runs)]
    batch = BatchIntervals([Intervals(worst) for _ in range(runs)], n)
    for k in range(steps):
        flagged = np.flatnonzero(rng.random(runs) < 0.6)
        masks = rng.random((flagged.size, n)) < 0.4
        values = rng.normal(size=flagged.size)
        values[rng.random(flagged.size) < 0.1] = np.nan
        for r, mask, value in zip(flagged.tolist(), masks, values.tolist(), strict=True):
            alone[r].add(k, 0.1 * k, np.flatnonzero(mask), value)
        batch.add(k, 0.1 * k, flagged, masks, values)
    for r in range(runs):
        got = batch.settle(r).items
        want = alone[r].items
        assert len(got) == len(want) > 3
        for a, b in zip(got, want, strict=True):
            assert dataclasses.astuple(a)[:5] == dataclasses.astuple(b)[:5]
            assert a.first == b.first
            assert (np.isnan(a.worst) and np.isnan(b.worst)) or a.worst == b.worst


def _states(rng, n: int, scenario, eps: float):
    """One run's random state: positions near their desired ones (some far), velocities (some desired ones
    still), mix-up entries (some over eps), random pairs of N^z and of the active cone."""
    z = rng.uniform(-20, 20, (n, 2))
    z_d = z + rng.normal(scale=rng.choice([0.01, 0.5]), size=(n, 2))
    v = rng.normal(size=(n, 2)) * (rng.random((n, 1)) < 0.7)
    v_d = rng.normal(size=(n, 2)) * (rng.random((n, 1)) < 0.5)
    mix = rng.normal(scale=eps * 0.5, size=(n, 2))
    i, j = np.triu_indices(n, 1)
    nz = np.stack([i, j], 1)[rng.random(i.size) < rng.choice([0.0, 0.002, 0.01])]
    nv = np.stack([i, j], 1)[rng.random(i.size) < rng.choice([0.0, 0.005])]
    d = float(rng.choice([scenario.params.collision_distance * 0.9, 1.0, np.inf]))
    pair = (int(i[0]), int(j[0])) if np.isfinite(d) else (-1, -1)
    return z, v, z_d, v_d, mix, nz, nv, d, pair


def test_batch_checks_leave_every_run_its_alone_checker():
    """Runs of a storyboard program (two groups that morph, so A3's morph part and the pictures are fed),
    each with its own eps and length, checked on random states: every flag (A3, A5, A6, (6), (7), (8), the
    pictures), every interval and the verdict of (8) equal the run's own checker's."""
    program = scenario_file.load_scenario("scenarios/letters-pass-through.json")
    swarm = Swarm.from_scenario(program)
    n = swarm.n_robots
    rng = np.random.default_rng(5)
    lengths = [260, 90, 261, 200, 261]
    runs = [dataclasses.replace(program, params=dataclasses.replace(program.params, epsilon=e))
            for e in (0.1, 0.05, 0.1, 0.2, 0.08)]  # fmt: skip
    alone = [RunChecker(sc, swarm) for sc in runs]
    batched = [RunChecker(sc, swarm) for sc in runs]
    checks = BatchChecks(batched, swarm.group_of, max(lengths))
    for k in range(max(lengths)):
        t = float(k)
        alive = [m for m, length in enumerate(lengths) if k < length]
        states = [_states(rng, n, runs[m], runs[m].params.epsilon) for m in alive]
        for m, (z, v, z_d, v_d, mix, nz, nv, d, pair) in zip(alive, states, strict=True):
            alone[m].add_state(k, t, z=z, v=v, z_d=z_d, v_d=v_d, mix=mix, nz_pairs=nz, nv_pairs=nv, min_distance=d,
                               min_pair=pair)  # fmt: skip
        stacked = [np.concatenate([s[i] for s in states]) for i in range(5)]
        nz = np.concatenate([s[5] + a * n for a, s in enumerate(states)])
        nv = np.concatenate([s[6] + a * n for a, s in enumerate(states)])
        checks.add_state(k, t, np.array(alive), z=stacked[0], v=stacked[1], z_d=stacked[2], v_d=stacked[3],
                         mix=stacked[4], nz_pairs=nz, nv_pairs=nv, min_distance=np.array([s[7] for s in states]),
                         min_pair=np.array([s[8] for s in states]).reshape(-1, 2))  # fmt: skip
    seen = set()
    for m, length in enumerate(lengths):
        one, other = alone[m], checks.settle(m)
        stop = None if length == 261 else Stop("barrier", float(length - 1), "collision", [], 0.1, "stopped")
        for a, b in zip(one.finish(stop), other.finish(stop), strict=True):
            assert a == b or (a.as_dict() == b.as_dict())
        assert [f.as_dict() for f in one.finish(stop)] == [f.as_dict() for f in other.finish(stop)]
        for name in ("a3", "a3_morph", "a5", "mixup", "collision"):
            assert getattr(one, name).items == getattr(other, name).items, name
            seen |= {name} if getattr(one, name).items else set()
        assert one.tracking(stop is None) == other.tracking(stop is None)
        assert one.last_interaction == other.last_interaction and one.t == other.t
        assert [(t, r.tolist()) for t, r in one._recent] == [(t, r.tolist()) for t, r in other._recent]
        assert [p.as_dict(one.scenario, stop is None) for p in one.pictures] == \
            [p.as_dict(other.scenario, stop is None) for p in other.pictures]  # fmt: skip
    assert seen == {"a3", "a3_morph", "a5", "mixup", "collision"}, seen  # every check was flagged somewhere
