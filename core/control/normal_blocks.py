"""Each run's standard normals from its own generator, drawn a block at a time and served in order.

A batch of perceiving runs (``core.control.batch``) needs, at every control step, each run's sensing and
actuation noise from that run's own stream, as the run alone draws it (``core.control.perception.noise``:
``rng.standard_normal(shape)`` a step). numpy's Generators cannot be drawn across runs at once, so a
Python call a run and a step would remain. A Generator's ``standard_normal`` fills its output one
value after the next from the bit generator, keeping nothing between calls (no cached second value,
as the legacy ``RandomState.standard_normal``'s polar method has), so m values drawn and then k values
drawn are the m + k values of one draw, to the bit (``tests/core/control/test_normal_blocks.py``
checks it). ``NormalBlocks`` therefore draws each run's normals a block of many steps at a time and
serves every alive run's slice of a step with one gather: each run gets the values the alone run
draws, in its order. A run that needs more than is left of its block is refilled (what is left kept
first, then the next values of its stream); a run that leaves the batch just stops being served.
The values drawn past a run's end are never used: the stream belongs to that run of that batch
(``core.studies.robustness.prepare`` spawns a run's streams afresh each time it is run).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

BLOCK_BYTES = 16 * 2**20
"""The most memory the blocks of a batch hold together, bytes (a block is never smaller than one step's need)."""


class NormalBlocks:
    """Standard normals of each run of a batch, each from its own generator, in its own order.

    Args:
        rngs: each run's generator (by member index).
        per_step: the most values a run may take at one step (sizes the blocks; a larger request is
            still served, the block grown for it).
        steps: how many steps' worth a block holds at most (fewer when ``BLOCK_BYTES`` would be passed).
        clip: serve each value clipped to [-clip, clip] (``np.clip``, elementwise: the values the caller's clip
            of each served value gives), None: as drawn.
    """

    def __init__(self, rngs: list[np.random.Generator], per_step: int, steps: int = 128,
                 clip: float | None = None) -> None:  # fmt: skip
        self.rngs = rngs
        self.clip = clip
        runs = max(len(rngs), 1)
        fit = BLOCK_BYTES // (8 * runs * max(per_step, 1))
        self.size = max(per_step, 1) * max(1, min(steps, fit))
        self._values = np.empty((len(rngs), self.size))
        self._next = np.zeros(len(rngs), np.int64)  # each run's next unserved value in its row
        self._end = np.zeros(len(rngs), np.int64)  # each run's values drawn so far in its row (none yet)

    def take(self, members: IndexArray, counts: IndexArray) -> Array:
        """(sum(counts),) the next counts[a] normals of each member's stream, member after member.

        Args:
            members: (A,) member indices, each at most once.
            counts: (A,) how many values each takes (>= 0).
        """
        members = np.asarray(members, np.int64)
        counts = np.asarray(counts, np.int64)
        assert members.shape == counts.shape, (members.shape, counts.shape)
        short = self._next[members] + counts > self._end[members]
        if short.any():
            for m, c in zip(members[short].tolist(), counts[short].tolist(), strict=True):
                self._refill(m, c)
        total = int(counts.sum())
        first = members * self.size + self._next[members]  # each member's first value, in the flat rows
        before = np.cumsum(counts) - counts
        at = np.repeat(first - before, counts) + np.arange(total, dtype=np.int64)
        self._next[members] += counts
        return self._values.ravel().take(at)

    def take_each(self, members: IndexArray, count: int) -> Array:
        """``take`` with every member taking ``count`` values: the same values, a row slice each while the
        members' rows are in step (every member at the same next value, none short: the members have taken
        equal counts since their rows were filled together)."""
        at = self._next[members]
        first = int(at[0]) if at.size else 0
        if at.size and first + count <= int(self._end[members].min()) and bool((at == first).all()):
            self._next[members] = first + count
            return self._values[members, first : first + count].ravel()
        return self.take(members, np.full(len(members), count, np.int64))

    def _refill(self, m: int, count: int) -> None:
        """Member m's row: what is left of it first, then its stream's next values (at least ``count`` in all)."""
        left = self._values[m, self._next[m] : self._end[m]].copy()
        if count > self.size:  # one step needs more than a block: every row grown (kept as it is)
            grown = np.empty((len(self.rngs), count))
            grown[:, : self.size] = self._values
            self._values, self.size = grown, count
        self._values[m, : left.size] = left
        drawn = self.rngs[m].standard_normal(self.size - left.size)
        self._values[m, left.size :] = drawn if self.clip is None else np.clip(drawn, -self.clip, self.clip)
        self._next[m], self._end[m] = 0, self.size


__all__ = ["BLOCK_BYTES", "NormalBlocks"]
