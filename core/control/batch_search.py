"""A batch's pair search (``core.control.batch``): N^z and N^v of every run found for the whole batch at
once, each run within its own robots, its forces summed as the run alone sums them.

Every pair of every run is listed at once (``unordered_pairs`` tiled over the runs: (K, P) arrays, a run a
row), its x^2 + y^2 computed, and only the candidates go further (``Candidates``: the pairs within a hair
beyond one of the run's radii, their L computed only where a set may need it); each run keeps the pairs its
own search finds. A run that senses most of itself lists every pair alone too
(``core.geometry.neighbors.all_pairs``): its order is the batch's, its closest pair the first of the least L
(``Closest``). A spread run searches k-d trees alone (``core.control.controller.found_pairs``): the batch
takes the same pairs by the trees' own test, in an order that sums every robot's forces as the trees' order
does, or, where that order cannot be had without the trees, the run's own tree lists them
(``BatchSearch._spread_runs`` says when). docs/sweeps.md ("How a batch finds a spread run's pairs") tells the
argument; ``tests/core/control/test_batch.py`` and ``test_batch_search.py`` check it.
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

        Every pair of every run is listed at once (``unordered_pairs`` tiled over the runs: a run's P pairs
        after the previous run's) and its x^2 + y^2 computed; only the pairs that may be in one of the run's
        sets are carried further (``Candidates``): their L (``np.hypot``, as the run alone computes it) and
        the tests of each set. A run that senses most of itself (R_sense at least half its extent) lists
        every pair alone too (``core.geometry.neighbors.all_pairs``): N^z and N^v by L, in its own order,
        its closest pair the first of the least L (``Closest``). A spread run searches k-d trees alone
        (``core.control.controller.found_pairs``); the batch takes the same pairs by the trees' own test,
        in an order that sums every robot's forces as the trees' order does (``_spread_runs``), or, where
        that order cannot be had without the trees, the run's own tree lists them.
        """
        n, k = self.n, len(params)
        if not 1 < n <= SMALL_SWARM:
            return self._with_own_searches(z, v, g, params, list(range(k)), [], [], [(math.inf, -1, -1)] * k,
                                           np.ones(k, bool))  # fmt: skip
        ib, jb = self._tiled_pairs(k)
        per_run = unordered_pairs(n)[0].size
        zx, zy = z[:, 0], z[:, 1]
        x_of, y_of = zx.reshape(k, n), zy.reshape(k, n)
        # max - min of each axis, the larger of the two (np.ptp's numbers: max and min are exact)
        extent = np.maximum(x_of.max(axis=1) - x_of.min(axis=1), y_of.max(axis=1) - y_of.min(axis=1))
        spread = ~(g.sense_radius >= 0.5 * extent)
        dx = zx.take(jb)
        dx -= zx.take(ib)  # z_j - z_i, as ``difference``
        dy = zy.take(jb)
        dy -= zy.take(ib)
        sq = dx * dx
        sq += dy * dy  # x^2 + y^2, as the trees test it
        found = Candidates.of(dx, dy, sq, v, ib, jb, _per_run(g.reach, k), _per_run(g.sense_radius, k), spread,
                              cross_of_all_pairs(self.swarm.group_of))  # fmt: skip
        closest = Closest.of(dx, dy, sq.reshape(k, per_run), spread, n)
        nearest = closest.nearest
        own_mask = np.zeros(k, bool)  # the runs that search their own trees
        listed_mask = np.zeros(k, bool)  # the runs whose pairs within reach their own tree lists
        if spread.any():
            if not self.groups_one_leaf:  # a group's tree has several leaves: its order is the traversal's
                own_mask = spread.copy()
            else:
                own_mask, listed_mask = self._spread_runs(g, spread, found, closest)
        own, tree_listed = np.flatnonzero(own_mask).tolist(), np.flatnonzero(listed_mask).tolist()
        pairs = found.listed(found.in_reach & ~(own_mask | listed_mask)[found.row])
        kept = np.flatnonzero(found.in_sense & ~own_mask[found.row])
        sensed = found.listed(kept)
        if spread.any() and self.groups_one_leaf and len(sensed):
            # A spread run's sensed pairs come group pair by group pair (``cross_group_index_pairs``), each
            # group's tree one leaf: (group of i, group of j, i, j) order, a stable sort of the listed order.
            run, pair = found.row[kept], found.pair[kept]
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

    def _spread_runs(self, g: RunParams, spread, found: Candidates, closest: Closest) -> tuple:
        """((K,) the runs that search their own trees at this state, (K,) the spread runs whose pairs within
        reach their own tree lists).

        The trees list the pairs with x^2 + y^2 <= r^2 (summed in that order, r^2 as r r): ``Candidates``
        tests a spread run's pairs so, then narrows them as the run alone does (L < R_safe, L < R_sense by
        ``np.hypot``). Each robot's forces are sums over its pairs in their listed order
        (``scatter_pair_force``: one ``bincount`` for the pairs where it is i, one where it is j), so only the
        order of each robot's pairs matters. A group of at most ``KD_LEAF_SIZE`` robots is one leaf, whose
        sensed pairs come (i, j) in index order for each pair of groups: the caller sorts them so.
        ``pairs_within``'s order over the whole run is the tree's traversal: a run's own tree lists its pairs
        within reach when a robot has three pairs or more in N^z on one side (as i, or as j: its sum in
        another order may differ in the last bit), or, when the outputs keep the runs' own pair order
        (``keep_pair_order``: a record lists N^z), when the run has two pairs or more in N^z. A run with a
        pair within 1e-9 (relative) of max(R_safe, 2r), or an approaching cross-group pair within 1e-9 of
        R_sense (the trees' bounding boxes may admit it untested; a receding pair they admit the run's own
        approach test drops), or with its closest distance tied or zero (the trees' search from one robot
        breaks the tie: ``nearest_pair``; ``Closest``) searches its own trees.
        """
        n, k = self.n, spread.size
        on = np.flatnonzero(spread[found.row])  # the candidates of spread runs
        row, sq, reach_sq, sense_sq = found.row[on], found.sq[on], found.reach_sq[on], found.sense_sq[on]
        close = np.abs(sq - reach_sq) <= 1e-9 * reach_sq
        close |= found.cross[on] & (np.abs(sq - sense_sq) <= 1e-9 * sense_sq)
        own = np.zeros(k, bool)
        own[row[close]] = True
        own |= spread & closest.undecided
        near = on[found.tree_reach[on]]
        near = near[found.dist[near] < _per_run(g.safe_radius, k)[found.row[near]]]
        row, pair = found.row[near], found.pair[near]
        if self.keep_pair_order:
            several = np.bincount(row, minlength=k) >= 2
        else:
            i0, j0 = unordered_pairs(n)
            several = np.zeros(k, bool)
            for side in (i0, j0):  # a robot of the run with three pairs or more as i, or as j
                several[np.flatnonzero(np.bincount(row * n + side[pair], minlength=k * n) >= 3) // n] = True
        return own, spread & ~own & several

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


@dataclasses.dataclass(frozen=True)
class Candidates:
    """The pairs of a batch's runs that may be in one of a run's sets, with their L. Every array is (C,), the
    candidates in the order of the batch's pairs (run by run, each run's in ``unordered_pairs`` order).

    A candidate has x^2 + y^2 within a hair (2e-9, relative) beyond the square of max(R_safe, 2r), or is an
    approaching cross-group pair ((z_j - z_i) . (v_i - v_j) > 0, as the run alone tests its sensed pairs
    before their L: a receding pair is never in N^v) within as much beyond R_sense^2. Every pair of a set,
    or within 1e-9 of a radius (a spread run's close call), is one: L = ``np.hypot`` is within an ulp of the
    pair's distance and x^2 + y^2 within a few ulps of its square. The approach is tested only for the
    pairs within the hairs (the first cut), L computed only for the candidates.

    Attributes:
        at: each candidate's index in the batch's (K P,) pair arrays (run a times P plus its pair).
        row, pair: its run, and its pair in ``unordered_pairs``.
        i, j: its robots in the batch (i < j).
        x, y: z_j - z_i, m.
        sq: x^2 + y^2 (the k-d trees' test), m^2.
        dist: L = np.hypot(x, y), m, as ``all_pairs`` computes it.
        cross: whether it joins robots of different groups and approaches (a receding pair is never sensed).
        reach_sq, sense_sq: its run's max(R_safe, 2r)^2 and R_sense^2, each r r.
        tree_reach: x^2 + y^2 <= max(R_safe, 2r)^2, the trees' test.
        in_reach: within max(R_safe, 2r) as its run alone lists it: L <= max(R_safe, 2r) (a run that lists
            every pair), the trees' test (a spread run).
        in_sense: approaching, cross-group, L < R_sense (and, in a spread run, x^2 + y^2 <= R_sense^2: the
            trees' test): the run's sensed pairs.
    """

    at: IndexArray
    row: IndexArray
    pair: IndexArray
    i: IndexArray
    j: IndexArray
    x: Array
    y: Array
    sq: Array
    dist: Array
    cross: npt.NDArray[np.bool_]
    reach_sq: Array
    sense_sq: Array
    tree_reach: npt.NDArray[np.bool_]
    in_reach: npt.NDArray[np.bool_]
    in_sense: npt.NDArray[np.bool_]

    @classmethod
    def of(cls, dx: Array, dy: Array, sq: Array, v: Array, ib: IndexArray, jb: IndexArray, reach: Array,
           sense: Array, spread, cross) -> Candidates:  # fmt: skip
        """The candidates among the (K P,) pairs' x, y and x^2 + y^2 (``ib``, ``jb``: their batch robots, v the
        batch's velocities), for the runs' (K,) radii max(R_safe, 2r) and R_sense and (K,) ``spread``."""
        k, per_run = reach.size, cross.size
        reach_sq, sense_sq = reach * reach, sense * sense
        sq_of = sq.reshape(k, per_run)
        reach_hair = reach_sq * (1.0 + 2e-9)
        band = sq_of <= (sense_sq * (1.0 + 2e-9))[:, None]
        band &= cross[None, :]
        band |= sq_of <= reach_hair[:, None]
        at = band.ravel().nonzero()[0]
        row = at // per_run
        i, j, sq_c = ib.take(at), jb.take(at), sq.take(at)
        x, y = dx.take(at), dy.take(at)
        vx, vy = v[:, 0], v[:, 1]
        dot = x * (vx.take(i) - vx.take(j))
        dot += y * (vy.take(i) - vy.take(j))  # d . (v_i - v_j), as the run alone tests its sensed pairs
        approaching = dot > 0.0
        keep = np.flatnonzero(approaching | (sq_c <= reach_hair.take(row)))
        at, row, i, j, x, y, sq_c = (a.take(keep) for a in (at, row, i, j, x, y, sq_c))
        pair = at - row * per_run
        dist = np.hypot(x, y)
        cross_c = cross.take(pair) & approaching.take(keep)
        r_sq, s_sq = reach_sq.take(row), sense_sq.take(row)
        tree_reach = sq_c <= r_sq
        in_sense = cross_c & (dist < sense.take(row))
        if spread.any():
            on = spread.take(row)
            in_reach = np.where(on, tree_reach, dist <= reach.take(row))
            in_sense &= ~on | (sq_c <= s_sq)
        else:
            in_reach = dist <= reach.take(row)
        return cls(at, row, pair, i, j, x, y, sq_c, dist, cross_c, r_sq, s_sq, tree_reach, in_reach, in_sense)

    def listed(self, keep: npt.NDArray[np.bool_] | IndexArray) -> Pairs:
        """The candidates where ``keep`` (a mask, or their indices) as batch pairs."""
        if keep.dtype == np.bool_:
            keep = np.flatnonzero(keep)
        d = np.empty((keep.size, 2))
        d[:, 0] = self.x.take(keep)
        d[:, 1] = self.y.take(keep)
        return Pairs(self.i.take(keep), self.j.take(keep), d, self.dist.take(keep))


TINY_SQ = 1e-200
"""Below this least x^2 + y^2 of a run (m^2), its squares may have underflowed: the closest pair of a run
that lists every pair is then found from every pair's L (``Closest``)."""


@dataclasses.dataclass(frozen=True)
class Closest:
    """Each run's closest pair as its own search finds it.

    Attributes:
        nearest: (distance, i, j) of each run: a run that lists every pair, the first pair of the least
            L = np.hypot(x, y) (``argmin``); a spread run, sqrt of the least x^2 + y^2 and its pair, as
            ``nearest_pair`` finds it from the trees (``_closest_of``: sqrt rounds monotonically) when that
            distance is neither tied nor zero.
        undecided: (K,) the spread runs whose closest distance is tied or zero: the trees' search from one
            robot breaks the tie, so they search their own trees.
    """

    nearest: list[tuple[float, int, int]]
    undecided: npt.NDArray[np.bool_]

    @classmethod
    def of(cls, dx: Array, dy: Array, sq: Array, spread, n: int) -> Closest:
        """From the (K P,) ``dx``, ``dy`` and the (K, P) ``sq`` of runs of n robots (``spread`` (K,)).

        Only the pairs within 1e-12 (relative) of a run's least x^2 + y^2 can have its least L or tie its
        closest distance: L is within an ulp of the distance and x^2 + y^2 within a few ulps of its square,
        so a pair whose L is at most another's has x^2 + y^2 within about 1e-15 of it. A run with only one
        such pair has it as its closest, untied; the others have theirs compared. A run that lists every
        pair and whose least x^2 + y^2 is below ``TINY_SQ`` (underflow) has every pair's L computed.
        """
        k, per_run = sq.shape
        i0, j0 = unordered_pairs(n)
        best_at = sq.argmin(axis=1)
        first = np.arange(k) * per_run + best_at
        best_sq = sq.ravel().take(first)
        within = sq <= (best_sq * (1.0 + 1e-12))[:, None]
        # each run has its least at least: more in all only when a run has several
        several = np.flatnonzero(np.count_nonzero(within, axis=1) > 1) if np.count_nonzero(within) > k else \
            np.zeros(0, np.int64)  # fmt: skip
        best = np.where(spread, np.sqrt(best_sq), np.hypot(dx.take(first), dy.take(first)))
        undecided = spread & ~(best > 0.0)
        nearest = list(zip(best.tolist(), i0[best_at].tolist(), j0[best_at].tolist(), strict=True))
        if several.size:
            tie_row, tie_pair = np.nonzero(within[several])
            run = several[tie_row]
            at = run * per_run + tie_pair
            for a, r in enumerate(several.tolist()):
                mine = tie_row == a
                if spread[r]:  # tied when another pair's sqrt(x^2 + y^2) is the least too
                    undecided[r] |= np.count_nonzero(np.sqrt(sq.ravel().take(at[mine])) == best[r]) > 1
                else:  # the first of the least L
                    dist = np.hypot(dx.take(at[mine]), dy.take(at[mine]))
                    b = int(tie_pair[mine][int(dist.argmin())])
                    nearest[r] = (float(dist.min()), int(i0[b]), int(j0[b]))
        for r in np.flatnonzero(~spread & (best_sq < TINY_SQ)).tolist():
            every = np.hypot(dx[r * per_run : (r + 1) * per_run], dy[r * per_run : (r + 1) * per_run])
            b = int(every.argmin())
            nearest[r] = (float(every[b]), int(i0[b]), int(j0[b]))
        return cls(nearest, undecided)


def _per_run(value, k: int) -> Array:
    """A per-run number as a (K,) array (a number shared by the runs repeated)."""
    return value if isinstance(value, np.ndarray) else np.full(k, value, dtype=np.float64)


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
