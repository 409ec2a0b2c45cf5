"""A batch's pair search (``core.control.batch``): N^z and N^v of every run found for the whole batch at
once, each run within its own robots, its forces summed as the run alone sums them.

Every pair of every run is listed at once (``unordered_pairs`` tiled over the runs: (K, P) arrays, a run a
row) and each run keeps the pairs its own search finds. A run that senses most of itself lists every pair
alone too (``core.geometry.neighbors.all_pairs``): its order is the batch's. A spread run searches k-d
trees alone (``core.control.controller.found_pairs``): the batch takes the same pairs by the trees' own
test, in an order that sums every robot's forces as the trees' order does, or, where that order cannot be
had without the trees, the run's own tree lists them (``BatchSearch._spread_runs`` says when). docs/sweeps.md
("How a batch finds a spread run's pairs") tells the argument; ``tests/core/control/test_batch.py`` checks it.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np
import numpy.typing as npt

from core.control.controller import cross_of_all_pairs, found_pairs
from core.control.run_params import RunParams
from core.control.terms import collision_position, collision_velocity
from core.geometry.neighbors import KD_LEAF_SIZE, SMALL_SWARM, Pairs, difference, pairs_within
from core.model.params import Params
from core.model.scenario import Swarm

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@functools.lru_cache(maxsize=8)
def unordered_pairs(n: int) -> tuple[IndexArray, IndexArray]:
    """Every pair i < j of n robots, in ``core.geometry.neighbors.all_pairs`` order."""
    i, j = np.triu_indices(n, k=1)
    return i.astype(np.int64), j.astype(np.int64)


def tiled(index: IndexArray, runs: int, n: int) -> IndexArray:
    """(runs x P,) a run's robot indices repeated for every run of the batch, moved by each run's offset."""
    return (index[None, :] + n * np.arange(runs, dtype=np.int64)[:, None]).ravel()


class BatchSearch:
    """The pair search of a batch's runs (every run with the swarm's group sizes).

    Args:
        swarm: one run's robots.
        keep_pair_order: each run's N^z (``BatchInteractions.near``) in the order the run alone lists it, as a
            record keeps it; False: in any order (each robot's sums are the alone run's to the last bit
            either way: ``_spread_runs``), for runs that keep no record.
    """

    def __init__(self, swarm: Swarm, *, keep_pair_order: bool = True) -> None:
        self.swarm = swarm
        self.n = swarm.n_robots
        self.keep_pair_order = keep_pair_order
        # whether each group's k-d tree is one leaf (its pairs then come in index order: ``_spread_runs``)
        self.groups_one_leaf = bool(np.diff(swarm.group_start).max(initial=0) <= KD_LEAF_SIZE)
        self._tiled: tuple[IndexArray, IndexArray] | None = None
        self._pair_key: IndexArray | None = None

    def interactions(self, z: Array, v: Array, g: RunParams, params: list[Params]) -> BatchInteractions:
        """N^z and N^v of every run, each within its own robots, summed as the run alone sums them.

        Every pair of every run is listed at once (``unordered_pairs`` tiled over the runs: (K, P) arrays, a
        run a row), and each run keeps the pairs its own search finds. A run that senses most of itself
        (R_sense at least half its extent) lists every pair alone too: the order is its own. A spread run
        searches k-d trees alone (``core.control.controller.found_pairs``); the batch takes the same pairs
        by the trees' own test, in an order that sums every robot's forces as the trees' order does
        (``_spread_runs``), or, where that order cannot be had without the trees, the run's own tree lists
        them.
        """
        n, k = self.n, len(params)
        if not 1 < n <= SMALL_SWARM:
            return self._with_own_searches(z, v, g, params, list(range(k)), [], [], [(math.inf, -1, -1)] * k,
                                           np.ones(k, bool))  # fmt: skip
        ib, jb = self._tiled_pairs(k)
        i0, j0 = unordered_pairs(n)
        per_run = i0.size
        extent = np.ptp(z.reshape(k, n, 2), axis=1).max(axis=1)
        spread = ~(g.sense_radius >= 0.5 * extent)
        zx, zy = z[:, 0].reshape(k, n), z[:, 1].reshape(k, n)
        dx, dy = zx[:, j0] - zx[:, i0], zy[:, j0] - zy[:, i0]  # z_j - z_i, as ``difference``
        cross = cross_of_all_pairs(self.swarm.group_of)[None, :]
        dist = np.empty((k, per_run))
        in_reach, in_sense = np.empty((k, per_run), bool), np.empty((k, per_run), bool)
        nearest: list[tuple[float, int, int]] = [(math.inf, -1, -1)] * k
        every_pair = np.flatnonzero(~spread)
        if every_pair.size:  # every pair listed alone: N^z and N^v by L, the closest its argmin
            whole = every_pair.size == k
            at = slice(None) if whole else every_pair
            d_every = np.hypot(dx, dy) if whole else np.hypot(dx[at], dy[at])
            dist[at] = d_every
            in_reach[at] = d_every <= _per_row(g.reach, None if whole else every_pair)
            in_sense[at] = cross & (d_every < _per_row(g.sense_radius, None if whole else every_pair))
            best_at = d_every.argmin(axis=1)
            best = d_every[np.arange(every_pair.size), best_at].tolist()
            for a, b, x in zip(every_pair.tolist(), best_at.tolist(), best, strict=True):
                nearest[a] = (x, int(i0[b]), int(j0[b]))
        own: list[int] = []  # the runs that search their own trees
        tree_listed: list[int] = []  # the runs whose pairs within reach their own tree lists
        if spread.any():
            if not self.groups_one_leaf:  # a group's tree has several leaves: its order is the traversal's
                own = np.flatnonzero(spread).tolist()
                in_reach[own], in_sense[own] = False, False
            else:
                own, tree_listed = self._spread_runs(g, spread, dx, dy, dist, in_reach, in_sense, nearest)
        listed = np.ones(k, bool)
        listed[own] = False
        in_sense &= listed[:, None]
        listed[tree_listed] = False
        in_reach &= listed[:, None]
        pairs = _listed(ib, jb, dx, dy, dist, np.flatnonzero(in_reach))
        at = np.flatnonzero(in_sense)
        sensed = _listed(ib, jb, dx, dy, dist, at)
        rel = difference(v, sensed.j, sensed.i)
        approaching = np.flatnonzero(sensed.d[:, 0] * rel[:, 0] + sensed.d[:, 1] * rel[:, 1] > 0.0)
        sensed = sensed.select(approaching)
        if spread.any() and self.groups_one_leaf and len(sensed):
            # A spread run's sensed pairs come group pair by group pair (``cross_group_index_pairs``), each
            # group's tree one leaf: (group of i, group of j, i, j) order, a stable sort of the listed order.
            run, pair = np.divmod(at[approaching], per_run)
            groups = len(self.swarm.group_names)
            key = run * (groups * groups) + np.where(spread[run], self._group_pair_key()[pair], 0)
            sensed = sensed.select(np.argsort(key, kind="stable"))
        parts = [pairs]
        for a in tree_listed:
            p = params[a]
            parts.append(_moved(pairs_within(z[a * n : (a + 1) * n], max(p.safe_radius, p.collision_distance)), a * n))
        if len(parts) > 1:
            parts = [_by_run(_concat(parts), n)]
        return self._with_own_searches(z, v, g, params, own, parts, [sensed], nearest, spread)

    def _spread_runs(self, g: RunParams, spread, dx, dy, dist, in_reach, in_sense, nearest) -> tuple[list, list]:
        """The spread runs' rows of the (K, P) ``dist``, ``in_reach`` and ``in_sense`` (filled in place) by
        their k-d trees' test, their closest pairs (into ``nearest``), and (the runs that search their own
        trees at this state, the runs whose pairs within reach their own tree lists).

        The trees list the pairs with x^2 + y^2 <= r^2 (summed in that order, r^2 as r r): the same test
        here, then the alone run's own narrowing (L < R_safe, L < R_sense by ``np.hypot``; L is computed
        for the pairs within one of the radii alone, and left unset beyond). Each robot's forces are sums
        over its pairs in their listed order (``scatter_pair_force``: one ``bincount`` for the pairs where
        it is i, one where it is j), so only the order of each robot's pairs matters. A group of at most
        ``KD_LEAF_SIZE`` robots is one leaf, whose sensed pairs come (i, j) in index order for each pair of
        groups: the caller sorts them so. ``pairs_within``'s order over the whole run is the tree's
        traversal: a run's own tree lists its pairs within reach when a robot has three pairs or more in N^z
        on one side (as i, or as j: its sum in another order may differ in the last bit), or, when the
        outputs keep the runs' own pair order (``keep_pair_order``: a record lists N^z), when the run has
        two pairs or more in N^z. A run with a pair within 1e-9 (relative) of a radius (the trees' bounding
        boxes may admit it untested) or with its closest distance tied or zero (the trees' search from one
        robot breaks the tie: ``nearest_pair``) searches its own trees.
        """
        n = self.n
        rows = np.flatnonzero(spread)
        x, y = dx[rows], dy[rows]
        sq = x * x + y * y
        per_run = sq.shape[1]
        reach, sense = _per_row(g.reach, rows), _per_row(g.sense_radius, rows)
        reach_sq, sense_sq = reach * reach, sense * sense
        # Only the pairs within a hair beyond the larger radius can be in a set or a close call.
        cut = np.flatnonzero(sq <= np.maximum(reach_sq, sense_sq) * (1.0 + 2e-9))
        row_of, pair_of = np.divmod(cut, per_run)
        sq_c = sq.ravel()[cut]
        reach_c, sense_c = _at_rows(reach_sq, row_of), _at_rows(sense_sq, row_of)
        tree_reach, tree_sense = sq_c <= reach_c, sq_c <= sense_c
        d_c = np.hypot(x.ravel()[cut], y.ravel()[cut])
        d_rows = np.full(sq.shape, np.inf)
        d_rows.ravel()[cut] = d_c
        dist[rows] = d_rows
        cross = cross_of_all_pairs(self.swarm.group_of)
        flat = np.zeros(sq.size, bool)
        flat[cut] = tree_reach
        in_reach[rows] = flat.reshape(sq.shape)
        flat[cut] = cross[pair_of] & tree_sense & (d_c < _at_rows(sense, row_of))
        in_sense[rows] = flat.reshape(sq.shape)
        close_call = np.zeros(rows.size, bool)
        close = np.abs(sq_c - reach_c) <= 1e-9 * reach_c
        close |= cross[pair_of] & (np.abs(sq_c - sense_c) <= 1e-9 * sense_c)
        close_call[row_of[close]] = True
        # nearest_pair's distance is sqrt(x^2 + y^2), the least the sqrt of the least x^2 + y^2 (sqrt rounds
        # monotonically); another pair ties only within a few ulps of it.
        best_at = sq.argmin(axis=1)
        best_sq = sq[np.arange(rows.size), best_at]
        best = np.sqrt(best_sq)
        tie_row, tie_pair = np.nonzero(sq <= (best_sq * (1.0 + 1e-14))[:, None])
        tied = np.bincount(tie_row[np.sqrt(sq[tie_row, tie_pair]) == best[tie_row]], minlength=rows.size) > 1
        own = close_call | tied | ~(best > 0.0)
        near_c = tree_reach & (d_c < _at_rows(_per_row(g.safe_radius, rows), row_of))
        row, pair = row_of[near_c], pair_of[near_c]
        if self.keep_pair_order:
            several = np.bincount(row, minlength=rows.size) >= 2
        else:
            i0, j0 = unordered_pairs(n)
            on_i = np.bincount(row * n + i0[pair], minlength=rows.size * n).reshape(rows.size, n)
            on_j = np.bincount(row * n + j0[pair], minlength=rows.size * n).reshape(rows.size, n)
            several = (on_i.max(axis=1, initial=0) >= 3) | (on_j.max(axis=1, initial=0) >= 3)
        listed = ~own & several
        i0, j0 = unordered_pairs(n)
        for a, b, x_best, alone in zip(rows.tolist(), best_at.tolist(), best.tolist(), own.tolist(), strict=True):
            if not alone:
                nearest[a] = (x_best, int(i0[b]), int(j0[b]))
        return rows[own].tolist(), rows[listed].tolist()

    def _tiled_pairs(self, k: int) -> tuple[IndexArray, IndexArray]:
        """Every pair of k runs (``unordered_pairs`` tiled over the runs), built once for k."""
        if self._tiled is None or self._tiled[0].size != k * unordered_pairs(self.n)[0].size:
            i0, j0 = unordered_pairs(self.n)
            self._tiled = (tiled(i0, k, self.n), tiled(j0, k, self.n))
        return self._tiled

    def _group_pair_key(self) -> IndexArray:
        """(P,) group of i times the groups plus group of j, for each pair of ``unordered_pairs``."""
        if self._pair_key is None:
            i0, j0 = unordered_pairs(self.n)
            group_of = self.swarm.group_of
            self._pair_key = group_of[i0] * len(self.swarm.group_names) + group_of[j0]
        return self._pair_key

    def _with_own_searches(self, z: Array, v: Array, g: RunParams, params: list[Params], own: list[int],
                           parts: list[Pairs], sensed_parts: list[Pairs], nearest: list[tuple[float, int, int]],
                           spread) -> BatchInteractions:  # fmt: skip
        """The interactions, with the ``own`` runs' k-d tree searches (``found_pairs``) added to the listed
        ``parts`` (each run's pairs together, in the run's own order)."""
        n = self.n
        for a in own:
            rows = slice(a * n, (a + 1) * n)
            _, pairs, sensed, nearest[a] = found_pairs(z[rows], v[rows], self.swarm, params[a])
            parts.append(_moved(pairs, a * n))
            sensed_parts.append(_moved(sensed, a * n))
        if len(parts) > 1:
            parts, sensed_parts = [_by_run(_concat(parts), n)], [_by_run(_concat(sensed_parts), n)]
        pairs, sensed = _concat(parts), _concat(sensed_parts)
        near = pairs.select(collision_position.in_range(pairs, safe_radius=g.at(g.safe_radius, pairs.i)))
        rel_vel = difference(v, sensed.j, sensed.i)
        cone = collision_velocity.cone(sensed.d, sensed.dist, rel_vel, safe_radius=g.at(g.safe_radius, sensed.i))
        return BatchInteractions(pairs, near, sensed, cone, nearest, np.asarray(spread, bool))

@dataclasses.dataclass(frozen=True)
class BatchInteractions:
    """The neighbour sets of every run of a batch (batch robot indices; ``nearest`` in each run's own)."""

    pairs: Pairs
    near: Pairs
    sensed: Pairs
    cone: collision_velocity.Cone
    nearest: list[tuple[float, int, int]]
    spread: npt.NDArray[np.bool_]
    """(K,) the runs whose own search is by k-d trees (spread beyond twice R_sense)."""

    def keep_rows(self, rows: IndexArray, n: int) -> BatchInteractions:
        """The sets of the runs whose robots are ``rows`` (whole runs, in order), renumbered."""
        runs = rows[::n] // n
        where = np.full(int(runs.max(initial=-1)) + 2, -1, np.int64)
        where[runs] = np.arange(runs.size)

        def of(pairs: Pairs) -> tuple[Pairs, IndexArray]:
            run = pairs.i // n
            keep = np.flatnonzero(np.isin(run, runs))
            moved = (where[run[keep]] - run[keep]) * n
            return Pairs(pairs.i[keep] + moved, pairs.j[keep] + moved, np.take(pairs.d, keep, axis=0),
                         pairs.dist[keep]), keep  # fmt: skip

        sensed, kept = of(self.sensed)
        cone = collision_velocity.Cone(*(np.take(x, kept, axis=0) for x in dataclasses.astuple(self.cone)))
        return BatchInteractions(of(self.pairs)[0], of(self.near)[0], sensed, cone,
                                 [self.nearest[r] for r in runs.tolist()], self.spread[runs])  # fmt: skip


def _listed(ib: IndexArray, jb: IndexArray, dx: Array, dy: Array, dist: Array, at: IndexArray) -> Pairs:
    """The pairs at the flat indices ``at`` of the batch's (K, P) pair arrays."""
    d = np.empty((at.size, 2))
    d[:, 0] = dx.ravel().take(at)
    d[:, 1] = dy.ravel().take(at)
    return Pairs(ib.take(at), jb.take(at), d, dist.ravel().take(at))


def _at_rows(value, rows: IndexArray):
    """A (K, 1) column's values at ``rows`` (a number as it is)."""
    return value[rows, 0] if isinstance(value, np.ndarray) else value


def _per_row(value, rows: IndexArray | None = None):
    """A per-run number as a (K, 1) column (at ``rows``) to broadcast over a (K, P) array of pairs (a number
    shared by the runs as it is)."""
    if not isinstance(value, np.ndarray):
        return value
    return (value if rows is None else value[rows])[:, None]


def _moved(pairs: Pairs, offset: int) -> Pairs:
    return Pairs(pairs.i + offset, pairs.j + offset, pairs.d, pairs.dist)


def _by_run(pairs: Pairs, n: int) -> Pairs:
    """The pairs ordered by run, each run's in their order (a stable sort)."""
    order = np.argsort(pairs.i // n, kind="stable")
    return Pairs(pairs.i[order], pairs.j[order], np.take(pairs.d, order, axis=0), pairs.dist[order])


def _concat(parts: list[Pairs]) -> Pairs:
    if len(parts) == 1:
        return parts[0]
    return Pairs(*(np.concatenate([getattr(x, f) for x in parts]) for f in ("i", "j", "d", "dist")))
