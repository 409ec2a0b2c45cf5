"""The true state's neighbour sets of a perceiving batch: what the checks and the screen read, nothing more.

A perceiving run's input comes from its robots' perception (``core.control.perception.perceived_law``);
of the true state it needs only the barrier check (a pair at or below 2r), the closest pair (the
between-samples screen, (7), the recorded closest pair), the pairs of N^z and the active pairs of
N^v (the run checks A3, A5, A6 and a record). Alone it gets them from
``core.control.controller.true_state``, which for a small swarm that senses most of itself lists every
pair i < j at once (``core.geometry.neighbors.all_pairs``) and computes the whole velocity cone of its
sensed pairs. ``find`` gives every run of a batch those sets at once and no more: the same pairs, the
same distances (``np.hypot`` of z_j - z_i), the same first closest pair, the same active test of the
cone (``collision_velocity.inside``) on the same numbers, each run's pairs in the order it lists them
(i < j, run after run), but no pair lists, no tangents and no Python loop over the runs. A batch with
a spread run (R_sense under half its extent: the run alone searches k-d trees) gets None, and the
batch's general search (``core.control.batch_search.BatchSearch``) is used for that state.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.control.batch_search import tiled, unordered_pairs
from core.control.controller import cross_of_all_pairs
from core.control.terms import collision_velocity
from core.geometry.neighbors import SMALL_SWARM, Pairs
from core.model.params import Params

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True)
class Truth:
    """The true state's sets of A runs of n robots (batch rows, run after run).

    Attributes:
        n: robots a run.
        nearest: (A, 3) each run's closest pair: distance, i, j (its own robots).
        nz_pairs: (P, 2) the pairs in N^z (L < R_safe), run by run.
        nv_pairs: (Q, 2) the active pairs of N^v, run by run.
        dx, dy, dist: (A, n (n - 1) / 2) z_j - z_i and its length of every pair i < j of every run.
    """

    n: int
    nearest: Array
    nz_pairs: IndexArray
    nv_pairs: IndexArray
    dx: Array
    dy: Array
    dist: Array

    def pairs_of(self, a: int, radius: float) -> Pairs:
        """Run a's pairs within ``radius`` in its own robots, in its order (``all_pairs`` then ``select``)."""
        i0, j0 = unordered_pairs(self.n)
        keep = np.flatnonzero(self.dist[a] <= radius)
        d = np.empty((keep.size, 2))
        d[:, 0], d[:, 1] = self.dx[a, keep], self.dy[a, keep]
        return Pairs(i0[keep], j0[keep], d, self.dist[a, keep])


class TruthSearch:
    """``find`` for the batches of one swarm layout (the pair indices kept for the number of runs).

    Args:
        group_of: (n,) each robot's group (every run of a batch has the same).
    """

    def __init__(self, group_of: IndexArray) -> None:
        self.n = n = len(group_of)
        self.cross = cross_of_all_pairs(np.asarray(group_of, np.int64))[None, :] if n > 1 else None
        self._tiled: tuple[int, IndexArray, IndexArray] | None = None

    def find(self, z: Array, v: Array, p: Params) -> Truth | None:
        """The sets of every run at the state (z, v), (A n, 2), all runs with the parameters p; None when a run
        is spread (R_sense < half its extent, ``core.control.controller._searches``) or n is not 2..SMALL_SWARM."""
        n = self.n
        if not 1 < n <= SMALL_SWARM:
            return None
        k = z.shape[0] // n
        i0, j0 = unordered_pairs(n)
        if self._tiled is None or self._tiled[0] != k:
            self._tiled = (k, tiled(i0, k, n), tiled(j0, k, n))
        _, ib, jb = self._tiled
        d = z.take(jb, axis=0) - z.take(ib, axis=0)  # z_j - z_i, as ``difference``
        dx, dy = d[:, 0].reshape(k, -1), d[:, 1].reshape(k, -1)
        dist = np.hypot(dx, dy)
        # extent <= the largest distance of a pair (a pair spans each axis's range at least): when every pair is
        # within 2 R_sense no run is spread; else each run's extent as the run alone computes it.
        if not dist.max(initial=0.0) <= 2.0 * p.sense_radius * (1.0 - 1e-12):  # (a margin for hypot's rounding)
            zr = z.reshape(k, n, 2)
            if not (p.sense_radius >= 0.5 * (zr.max(axis=1) - zr.min(axis=1)).max(axis=1)).all():
                return None
        best_at = dist.argmin(axis=1)
        nearest = np.empty((k, 3))
        nearest[:, 0] = dist.min(axis=1)  # the value at the first least (a distance is never -0 or NaN here)
        nearest[:, 1] = i0[best_at]
        nearest[:, 2] = j0[best_at]
        near = dist < p.safe_radius  # N^z: within max(R_safe, 2r) and L < R_safe
        sensed = (self.cross & (dist < p.sense_radius)).ravel().nonzero()[0]
        si, sj = ib[sensed], jb[sensed]
        sdx, sdy, sdist = dx.ravel()[sensed], dy.ravel()[sensed], dist.ravel()[sensed]
        rel = v.take(si, axis=0) - v.take(sj, axis=0)  # v_i - v_j
        rx, ry = rel[:, 0], rel[:, 1]
        dot = sdx * rx + sdy * ry
        # approaching ((z_j - z_i) . (v_i - v_j) > 0) and inside the cone, as ``collision_velocity.cone``
        active = sensed[(dot > 0.0) & collision_velocity.inside(sdist, dot, rx, ry, p.safe_radius)]
        nz = near.ravel().nonzero()[0]
        return Truth(n, nearest, _stacked(ib, jb, nz), _stacked(ib, jb, active), dx, dy, dist)


def _stacked(ib: IndexArray, jb: IndexArray, at: IndexArray) -> IndexArray:
    out = np.empty((at.size, 2), np.int64)
    out[:, 0] = ib.take(at)
    out[:, 1] = jb.take(at)
    return out


__all__ = ["Truth", "TruthSearch"]
