"""Each run's normals served from blocks (core/control/normal_blocks.py) are the values the run alone draws
step by step from its own generator (``rng.standard_normal(shape)`` a step, as ``core.control.perception.noise``),
to the bit: across a block's end, when a step needs more than a block, and when runs leave the batch."""

from __future__ import annotations

import numpy as np
import pytest

from core.control.normal_blocks import NormalBlocks


def streams(runs: int) -> list[np.random.Generator]:
    return [np.random.default_rng(np.random.SeedSequence([11, r])) for r in range(runs)]


@pytest.mark.parametrize("per_step, steps", [(7, 3), (40, 1), (5, 128)])
def test_served_normals_are_each_runs_own_draws_step_by_step(per_step, steps):
    runs, n_steps = 5, 60
    rng = np.random.default_rng(3)
    # each step: which runs are alive (run 3 leaves at step 20, run 0 at 45) and how many values each takes,
    # sometimes more than a block, sometimes none
    alive_at = [[r for r in range(runs) if not (r == 3 and k >= 20) and not (r == 0 and k >= 45)]
                for k in range(n_steps)]  # fmt: skip
    wanted = [rng.integers(0, 3 * per_step * steps + 5, size=len(alive)) for alive in alive_at]
    wanted[10][1] = 9 * per_step * steps + 3  # one step needing several blocks
    alone = streams(runs)
    blocks = NormalBlocks(streams(runs), per_step, steps)
    for alive, counts in zip(alive_at, wanted, strict=True):
        expected = np.concatenate([alone[r].standard_normal(int(c)) for r, c in zip(alive, counts, strict=True)])
        got = blocks.take(np.array(alive), counts)
        assert got.tobytes() == expected.tobytes()


def test_a_run_served_by_two_takes_a_step_gets_them_in_order():
    """Sensing noise: the positions' values then the velocities' from one stream, at each step."""
    alone = streams(3)
    blocks = NormalBlocks(streams(3), 10, 2)
    for k in range(30):
        counts = np.array([2 * (k % 7), 2 * (k % 5), 6])
        for _ in ("position", "velocity"):
            expected = np.concatenate([alone[r].standard_normal((c // 2, 2)).ravel() for r, c in enumerate(counts)])
            assert blocks.take(np.arange(3), counts).tobytes() == expected.tobytes()


def test_equal_takes_served_by_row_slices_are_each_runs_own_draws():
    """``take_each`` (every run the same count, the rows in step: a row slice each) gives the values ``take``
    gives: while the rows are in step, across a block's end (every row refilled at once), after unequal
    takes put the rows out of step (``take`` then serves), and when runs leave."""
    runs = 4
    alone = streams(runs)
    blocks = NormalBlocks(streams(runs), 6, 5)  # blocks of 30 values: a take of 6 reaches a block's end
    sliced = 0
    for k in range(40):
        alive = np.array([r for r in range(runs) if not (r == 2 and k >= 25)])
        if k in (12, 13):  # unequal: the rows go out of step (and back in only by refilling)
            counts = np.arange(1, len(alive) + 1)
            got = blocks.take(alive, counts)
        else:
            counts = np.full(len(alive), 6)
            at = blocks._next[alive].copy()
            got = blocks.take_each(alive, 6)
            sliced += bool((at == at[0]).all() and at[0] + 6 <= blocks._end[alive].min())
        expected = np.concatenate([alone[r].standard_normal(int(c)) for r, c in zip(alive, counts, strict=True)])
        assert got.tobytes() == expected.tobytes(), k
    assert 5 < sliced < 38  # both ways served (once out of step, the rows stay so: each is refilled alone)


def test_clipped_blocks_serve_each_value_as_its_own_clip():
    """``clip``: every value served is ``np.clip`` of the value drawn (what the alone run's noise clips)."""
    plain, clipped = NormalBlocks(streams(3), 8, 4), NormalBlocks(streams(3), 8, 4, clip=1.0)
    for k in range(20):
        counts = np.array([8, k % 5, 3])
        drawn = plain.take(np.arange(3), counts)
        assert clipped.take(np.arange(3), counts).tobytes() == np.clip(drawn, -1.0, 1.0).tobytes()
        assert (np.abs(drawn) > 1.0).any() or k
