"""Many runs as one swarm: the controllers of eq. (57) evaluated for a whole batch at once.

A batch is K runs with the same control period and group sizes (``core.sim.batch.share_key``): a
robustness study's runs (one program, each with its own placement, noise streams, delay buffers and
dropouts), or a sweep's (each with its own parameters, graphs and plan). Their robots sit in one
(K n, 2) array, run after run; every pair search is made within a run only (the run's pairs, in the
order the run alone would list them, moved by the run's offset), never by moving runs apart in space.
Every operation is then either elementwise, a row of a block-diagonal product, or a sum onto a robot
of its own pairs in its own order, so each run's numbers are the same to the last bit as when it runs
alone (``core.sim.batch`` tests that over the presets). Runs whose parameters differ carry them as
arrays (``RunParams``): one element per robot row or per pair, each the run's own number computed as
the run alone computes it (R_safe^2 squared in Python, as the alone law does), so that an elementwise
product gives the bits of the alone product by a number.

The barriers are screened for the whole batch at once; a run that may be at one is judged by the
alone check on its own slice (``core.control.law.check_formation``, ``check_collisions``), so its
message is the alone run's, and that run leaves the batch (``Evaluation.failed``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt
import scipy.sparse

from core.control import law
from core.control.controller import ControlOutput, CrossingController, cross_of_all_pairs, found_pairs
from core.control.law import Plan
from core.control.perception import TRUNCATE, PerceivingController, perceived_law
from core.control.run_params import RunParams
from core.control.saturation import saturate
from core.control.terms import collision_position, collision_velocity
from core.errors import BarrierError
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


@functools.lru_cache(maxsize=8)
def ordered_pairs(n: int) -> tuple[IndexArray, IndexArray]:
    """Every ordered pair (i, j != i) of n robots, sorted by i then j (a perceiving controller's order)."""
    i, j = np.divmod(np.arange(n * n, dtype=np.int64), n)
    keep = i != j
    return i[keep], j[keep]


def tiled(index: IndexArray, runs: int, n: int) -> IndexArray:
    """(runs x P,) a run's robot indices repeated for every run of the batch, moved by each run's offset."""
    return (index[None, :] + n * np.arange(runs, dtype=np.int64)[:, None]).ravel()


def block_laplacian(laplacians: list[scipy.sparse.csr_matrix]) -> scipy.sparse.csr_matrix:
    """The block-diagonal L' of the runs, each row's entries in its run's own order (so each row's product
    sums in the same order as the run's own L')."""
    n = sum(lap.shape[0] for lap in laplacians)
    data = np.concatenate([lap.data for lap in laplacians]) if laplacians else np.zeros(0)
    offsets = np.cumsum([0] + [lap.shape[0] for lap in laplacians])
    indices = np.concatenate([lap.indices + o for lap, o in zip(laplacians, offsets, strict=False)]) \
        if laplacians else np.zeros(0, np.int32)  # fmt: skip
    starts = np.cumsum([0] + [lap.nnz for lap in laplacians])
    indptr = np.concatenate([[0]] + [lap.indptr[1:] + s for lap, s in zip(laplacians, starts, strict=False)])
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=(n, n))


def _crossing_input(s: law.Snapshot, each: RunParams) -> tuple[Array, dict[str, Array]]:
    """Eq. (57) of every run from the true-state snapshot of the batch: ``law.crossing_input`` when the
    runs share their parameters, else ``law.crossing_input_each`` with each run's own."""
    if each.uniform is not None:
        return law.crossing_input(s, each.uniform)
    return law.crossing_input_each(s, each)


@dataclasses.dataclass
class Evaluation:
    """The batch's controller output at one state.

    Attributes:
        outputs: the ControlOutput of each run that is not at a barrier (its own robot indices), by member.
        failed: the BarrierError of each run at a barrier at this state, by member.
    """

    outputs: dict[int, ControlOutput]
    failed: dict[int, BarrierError]


class BatchController:
    """The controller of every run of a batch, evaluated for all of them at once.

    Args:
        swarm: one run's robots (every run has the same group sizes; graphs may differ: each member's own).
        members: each run's controller: the exact one (``CrossingController``, each with its own parameters
            and limits) or a perceiving one (``PerceivingController``, every run with the same parameters,
            limits and perturbation magnitudes).
        keep_pair_order: each output's N^z pairs (``ControlOutput.nz_pairs``) in the order the run alone lists
            them, as a record keeps them; False: in any order (the inputs are the alone runs' to the last bit
            either way: ``_spread_runs``), for runs that keep no record.

    Raises:
        ValueError: perceiving runs whose parameters or limits differ.
    """

    def __init__(self, swarm: Swarm, members: list[CrossingController | PerceivingController], *,
                 keep_pair_order: bool = True):  # fmt: skip
        self.swarm = swarm
        self.keep_pair_order = keep_pair_order
        self.members = members
        self.member_params = [_params_of(c) for c in members]
        self.n = swarm.n_robots
        self.alive = list(range(len(members)))
        self.perceiving = isinstance(members[0], PerceivingController)
        if self.perceiving and any(p != self.member_params[0] or c.scenario.robot != members[0].scenario.robot
                                   for p, c in zip(self.member_params, members, strict=True)):  # fmt: skip
            raise ValueError("the perceiving runs of a batch must share their parameters and robot limits")
        self.run_params = RunParams(self.member_params, self.n)
        self._laplacians: list[int] = []
        self.laplacian = block_laplacian([])
        self._states: dict[int, tuple[Array, Array]] = {}
        self._broadcast: dict[int, Array] = {}
        self._last_dsc = np.zeros((len(members) * self.n, 2))
        self._edge_key: tuple[int, ...] = ()
        # the control steps at which some robot of each member drops out (drop_at: -1 for none)
        self._drop_steps = [set(c.drop_at.tolist()) if self.perceiving else set() for c in members]
        # whether each group's k-d tree is one leaf (its pairs then come in index order: ``_spread_runs``)
        self.groups_one_leaf = bool(np.diff(swarm.group_start).max(initial=0) <= KD_LEAF_SIZE)
        self._tiled: tuple[IndexArray, IndexArray] | None = None
        self._pair_key: IndexArray | None = None
        self._refresh()

    # -- the members still running -----------------------------------------------------------------

    def keep(self, members: list[int]) -> None:
        """Only these members go on (in their order in ``alive``): every buffer keeps their robots' rows."""
        rows = self._rows(members)
        self.alive = [m for m in self.alive if m in set(members)]
        self._states = {k: (z[rows], v[rows]) for k, (z, v) in self._states.items()}
        self._broadcast = {k: b[rows] for k, b in self._broadcast.items()}
        self._last_dsc = self._last_dsc[rows]
        self._refresh()

    def _rows(self, members: list[int]) -> IndexArray:
        where = {m: a for a, m in enumerate(self.alive)}
        base = np.array([where[m] for m in self.alive if m in set(members)], np.int64) * self.n
        return (base[:, None] + np.arange(self.n)[None, :]).ravel()

    def _refresh(self) -> None:
        """The batch's L', group of each robot and (perceiving) graph-edge mask, from the members' own."""
        key = tuple((m, id(self.members[m].laplacian)) for m in self.alive)
        if key == self._edge_key:
            return
        self._edge_key = key
        self._tiled = None
        k = len(self.alive)
        self.run_params = RunParams([self.member_params[m] for m in self.alive], self.n)
        self.laplacian = block_laplacian([self.members[m].laplacian for m in self.alive])
        self.group_of = np.tile(self.swarm.group_of, k)
        if self.perceiving:
            oi, oj = ordered_pairs(self.n)
            masks = [_member_mask(oi * self.n + oj, self.members[m]._edge_keys) for m in self.alive]
            self.on_edge_template = np.concatenate(masks) if masks else np.zeros(0, bool)

    def slices(self) -> list[tuple[int, slice]]:
        return [(m, slice(a * self.n, (a + 1) * self.n)) for a, m in enumerate(self.alive)]

    # -- one state ------------------------------------------------------------------------------------

    def control(self, k: int, z: Array, v: Array, plan: Plan) -> Evaluation:
        """Every alive run's input at its state (z, v), (K n, 2), with the plan of time plan.t tiled over the runs.

        A run at a barrier is in ``failed`` (the alone run's error) and left out of the rest of the
        evaluation (its perception does not go on: no brakes, no draws).
        """
        failed: dict[int, BarrierError] = {}
        if self.perceiving:
            delay = self.members[self.alive[0]].perturbation.delay
            self._states[k] = (z, v)
            self._states.pop(k - delay - 1, None)
            for m, rows in self.slices():
                if k not in self._drop_steps[m]:
                    continue
                c = self.members[m]
                newly = np.flatnonzero((c.drop_at == k) & ~c.dropped)
                if newly.size:
                    c._drop(newly, z[rows], v[rows], plan.t)
            self._refresh()
        sigma_dot = plan.sigma_dot
        both = np.asarray(self.laplacian @ np.hstack([z - plan.sigma, v if sigma_dot is None else v - sigma_dot]))
        mix, mix_rate = both[:, :2], both[:, 2:]
        g = self.run_params
        each = self.member_params
        if mix.size:
            over = (np.abs(mix).max(axis=1) >= g.epsilon_row).reshape(-1, self.n).any(axis=1)
            for a in np.flatnonzero(over).tolist():
                m = self.alive[a]
                failed[m] = _raised(law.check_formation, mix[a * self.n : (a + 1) * self.n], each[m].epsilon)
        found = self._interactions(z, v)
        hit = found.pairs.dist <= g.at(g.collision_distance, found.pairs.i)
        if hit.any():
            for a in np.unique(found.pairs.i[hit] // self.n).tolist():
                m = self.alive[a]
                if m not in failed:  # a spread run's pairs as its own tree lists them (the closest first on a tie)
                    p = each[m]
                    rows = slice(a * self.n, (a + 1) * self.n)
                    own = pairs_within(z[rows], max(p.safe_radius, p.collision_distance)) if found.spread[a] else \
                        _local(found.pairs, a, self.n)  # fmt: skip
                    failed[m] = _raised(law.check_collisions, own, p.collision_distance)
        if failed:
            go_on = [m for m in self.alive if m not in failed]
            rows = self._rows(go_on)
            self.keep(go_on)  # the failed runs' perception stops before this state's input
            if not go_on:
                return Evaluation({}, failed)
            z, v, mix, mix_rate = z[rows], v[rows], mix[rows], mix_rate[rows]
            plan = _rows_of_plan(plan, rows)
            found = found.keep_rows(rows, self.n)
        if self.perceiving:
            u, terms, saturated = self._perceived(k, z, v, plan, mix, mix_rate)
        else:
            snapshot = law.Snapshot(z, v, plan, mix, mix_rate, self.laplacian, found.near, found.sensed, found.cone)
            u, terms = _crossing_input(snapshot, self.run_params)
            u, saturated = self._saturated(u, v)
        return Evaluation(self._outputs(u, terms, mix, mix_rate, found, saturated), failed)

    def _saturated(self, u: Array, v: Array) -> tuple[Array, npt.NDArray[np.bool_]]:
        """Each exact run's input clipped to its own limits (``saturate`` is row by row: the runs with the
        same limits are clipped at once)."""
        saturated = np.zeros(len(u), bool)
        by_limits: dict = {}
        for a, m in enumerate(self.alive):
            limits = self.members[m]._limits
            if limits is not None:
                by_limits.setdefault(limits, []).append(a)
        if not by_limits:
            return u, saturated
        u = u.copy()
        for limits, runs in by_limits.items():
            rows = (np.array(runs, np.int64)[:, None] * self.n + np.arange(self.n)[None, :]).ravel()
            ts = self.member_params[self.alive[runs[0]]].control_period
            clipped, changed = saturate(u[rows], v[rows], limits, ts)
            u[rows], saturated[rows] = clipped, changed
        return u, saturated

    def _outputs(self, u, terms, mix, mix_rate, found: BatchInteractions, saturated) -> dict[int, ControlOutput]:
        n = self.n
        near_run = found.near.i // n
        active = found.sensed.select(found.cone.active)
        active_run = active.i // n
        near_at = np.searchsorted(near_run, np.arange(len(self.alive) + 1))
        active_at = np.searchsorted(active_run, np.arange(len(self.alive) + 1))
        near_pairs = found.near.as_array()
        active_pairs = active.as_array()
        clipped = np.flatnonzero(saturated)
        clipped_at = np.searchsorted(clipped // n, np.arange(len(self.alive) + 1))
        outs = {}
        for a, m in enumerate(self.alive):
            rows = slice(a * n, (a + 1) * n)
            outs[m] = ControlOutput(
                u=u[rows], mixup=mix[rows], mixup_rate=mix_rate[rows],
                nz_pairs=near_pairs[near_at[a] : near_at[a + 1]] - a * n,
                nv_active_pairs=active_pairs[active_at[a] : active_at[a + 1]] - a * n,
                terms=_TermRows(terms, rows), tree=None, nearest=found.nearest[a],
                saturated=clipped[clipped_at[a] : clipped_at[a + 1]] - a * n,
            )  # fmt: skip
        return outs

    def _interactions(self, z: Array, v: Array) -> BatchInteractions:
        """N^z and N^v of every run, each within its own robots, summed as the run alone sums them.

        Every pair of every run is listed at once (``unordered_pairs`` tiled over the runs: (K, P) arrays, a
        run a row), and each run keeps the pairs its own search finds. A run that senses most of itself
        (R_sense at least half its extent) lists every pair alone too: the order is its own. A spread run
        searches k-d trees alone (``core.control.controller.found_pairs``); the batch takes the same pairs
        by the trees' own test, in an order that sums every robot's forces as the trees' order does
        (``_spread_runs``), or, where that order cannot be had without the trees, the run's own tree lists
        them.
        """
        g, n, k = self.run_params, self.n, len(self.alive)
        if not 1 < n <= SMALL_SWARM:
            return self._with_own_searches(z, v, list(range(k)), [], [], [(math.inf, -1, -1)] * k, np.ones(k, bool))
        ib, jb = self._tiled_pairs()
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
                own, tree_listed = self._spread_runs(spread, dx, dy, dist, in_reach, in_sense, nearest)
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
            p = self.member_params[self.alive[a]]
            parts.append(_moved(pairs_within(z[a * n : (a + 1) * n], max(p.safe_radius, p.collision_distance)), a * n))
        if len(parts) > 1:
            parts = [_by_run(_concat(parts), n)]
        return self._with_own_searches(z, v, own, parts, [sensed], nearest, spread)

    def _spread_runs(self, spread, dx, dy, dist, in_reach, in_sense, nearest) -> tuple[list[int], list[int]]:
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
        g, n = self.run_params, self.n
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

    def _tiled_pairs(self) -> tuple[IndexArray, IndexArray]:
        """Every pair of every alive run (``unordered_pairs`` tiled over the runs), built once for them."""
        if self._tiled is None:
            i0, j0 = unordered_pairs(self.n)
            k = len(self.alive)
            self._tiled = (tiled(i0, k, self.n), tiled(j0, k, self.n))
        return self._tiled

    def _group_pair_key(self) -> IndexArray:
        """(P,) group of i times the groups plus group of j, for each pair of ``unordered_pairs``."""
        if self._pair_key is None:
            i0, j0 = unordered_pairs(self.n)
            group_of = self.swarm.group_of
            self._pair_key = group_of[i0] * len(self.swarm.group_names) + group_of[j0]
        return self._pair_key

    def _with_own_searches(self, z: Array, v: Array, own: list[int], parts: list[Pairs], sensed_parts: list[Pairs],
                           nearest: list[tuple[float, int, int]], spread) -> BatchInteractions:  # fmt: skip
        """The interactions, with the ``own`` runs' k-d tree searches (``found_pairs``) added to the listed
        ``parts`` (each run's pairs together, in the run's own order)."""
        g, n = self.run_params, self.n
        for a in own:
            rows = slice(a * n, (a + 1) * n)
            _, pairs, sensed, nearest[a] = found_pairs(z[rows], v[rows], self.swarm, self.member_params[self.alive[a]])
            parts.append(_moved(pairs, a * n))
            sensed_parts.append(_moved(sensed, a * n))
        if len(parts) > 1:
            parts, sensed_parts = [_by_run(_concat(parts), n)], [_by_run(_concat(sensed_parts), n)]
        pairs, sensed = _concat(parts), _concat(sensed_parts)
        near = pairs.select(collision_position.in_range(pairs, safe_radius=g.at(g.safe_radius, pairs.i)))
        rel_vel = difference(v, sensed.j, sensed.i)
        cone = collision_velocity.cone(sensed.d, sensed.dist, rel_vel, safe_radius=g.at(g.safe_radius, sensed.i))
        return BatchInteractions(pairs, near, sensed, cone, nearest, np.asarray(spread, bool))

    # -- perceiving runs ------------------------------------------------------------------------------

    def _perceived(self, k: int, z: Array, v: Array, plan: Plan, mix_true: Array, rate_true: Array):
        """Every run's eq. (57) from its robots' perception (``PerceivingController._perceived_input``)."""
        first = self.members[self.alive[0]]
        pert, p, n = first.perturbation, self.member_params[self.alive[0]], self.n
        z_seen, v_seen = self._states[max(k - pert.delay, 0)]
        runs = len(self.alive)
        oi, oj = ordered_pairs(n)
        ob, tb = tiled(oi, runs, n), tiled(oj, runs, n)
        reach = max(p.sense_radius, p.safe_radius, p.collision_distance)
        reach += TRUNCATE * math.sqrt(2.0) * pert.sense_position
        gap = z.take(ob, axis=0) - z_seen.take(tb, axis=0)
        within = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] <= reach * reach
        keep = np.flatnonzero(within | self.on_edge_template)
        obs, tgt = ob[keep], tb[keep]
        on_edge = self.on_edge_template[keep]
        z_hat = z_seen.take(tgt, axis=0)
        v_hat = v_seen.take(tgt, axis=0)
        if pert.sense_position or pert.sense_velocity:
            counts = np.bincount(obs // n, minlength=runs)
            cuts = np.concatenate([[0], np.cumsum(counts)])
            if pert.sense_position:  # each run's draws from its own stream, in its own order
                z_hat = z_hat + self._draws(cuts, pert.sense_position)
            if pert.sense_velocity:
                v_hat = v_hat + self._draws(cuts, pert.sense_velocity)
        dropped = np.concatenate([self.members[m].dropped for m in self.alive])
        received = self._broadcast_ring(k, pert.delay)
        result = perceived_law(z, v, plan, obs, tgt, on_edge, z_hat, v_hat, self.group_of, p, self.laplacian,
                               self._last_dsc, received)  # fmt: skip
        self._last_dsc = result.sent
        u = result.u
        braking = (result.brake_formation | result.brake_collision) & ~dropped
        if braking.any():
            u[braking] = first._brake(v[braking])
            for a in np.unique(np.flatnonzero(braking) // n).tolist():
                rows = slice(a * n, (a + 1) * n)
                self.members[self.alive[a]].count_brakes(
                    result.brake_formation[rows], result.brake_collision[rows], plan.t
                )
        for a, m in enumerate(self.alive):
            self.members[m].senses_other_group = result.senses_other_group[a * n : (a + 1) * n]
        limits = first.scenario.robot
        saturated = np.zeros(len(z), bool)
        if limits.saturate and (limits.max_speed is not None or limits.max_accel is not None):
            u, saturated = saturate(u, v, limits, first.ts)
        if dropped.any():
            u[dropped] = first._brake(v[dropped])
        if pert.actuation:
            raw = np.concatenate([self.members[m].streams.actuation.standard_normal((n, 2)) for m in self.alive])
            shake = pert.actuation * np.clip(raw, -TRUNCATE, TRUNCATE)  # perception.noise, for the batch at once
            u = u + np.where(dropped[:, None], 0.0, shake)
        return u, result.terms, saturated

    def _draws(self, cuts: IndexArray, scale: float) -> Array:
        """Each run's sensing noise from its own stream, in its order (``perception.noise``: the normals
        drawn run by run, clipped and scaled for the batch at once, elementwise)."""
        counts = np.diff(cuts).tolist()
        raw = [self.members[m].streams.sensing.standard_normal((counts[a], 2)) for a, m in enumerate(self.alive)]
        return scale * np.clip(np.concatenate(raw), -TRUNCATE, TRUNCATE)

    def _broadcast_ring(self, k: int, delay: int):
        def received(sent: Array) -> Array:
            self._broadcast[k] = sent
            self._broadcast.pop(k - delay - 1, None)
            return self._broadcast[max(k - delay, 0)]

        return received

    def desired(self, m: int, plan_rows: tuple[Array, Array, Array]) -> tuple[Array, Array, Array]:
        """(z_d, v_d, u_d) of member m as recorded (a dropped robot's: where it rests)."""
        c = self.members[m]
        if not self.perceiving or not c.dropped.any():
            return plan_rows
        z_d, v_d, u_d = (x.copy() for x in plan_rows)
        z_d[c.dropped] = c.rest[c.dropped]
        v_d[c.dropped] = 0.0
        u_d[c.dropped] = 0.0
        return z_d, v_d, u_d


class _TermRows(Mapping):
    """A run's rows of each term of eq. (57), sliced when read: no recorder reads them (a run of a batch
    has no per-step callback), so a batched step does not slice every term for every run."""

    def __init__(self, terms: dict[str, Array], rows: slice) -> None:
        self._terms, self._rows = terms, rows

    def __getitem__(self, key: str) -> Array:
        return self._terms[key][self._rows]

    def __iter__(self):
        return iter(self._terms)

    def __len__(self) -> int:
        return len(self._terms)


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


def _params_of(controller: CrossingController | PerceivingController) -> Params:
    return controller.params if isinstance(controller, CrossingController) else controller.scenario.params


def _raised(check, *args) -> BarrierError:
    try:
        check(*args)
    except BarrierError as err:
        return err
    raise AssertionError("a barrier screened as met was not met by the run's own check")


def _local(pairs: Pairs, a: int, n: int) -> Pairs:
    keep = np.flatnonzero(pairs.i // n == a)
    return Pairs(pairs.i[keep] - a * n, pairs.j[keep] - a * n, np.take(pairs.d, keep, axis=0), pairs.dist[keep])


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


def _member_mask(keys: IndexArray, sorted_keys: IndexArray) -> npt.NDArray[np.bool_]:
    if not sorted_keys.size:
        return np.zeros(keys.shape, dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.size - 1)
    return sorted_keys[at] == keys


def _rows_of_plan(plan: Plan, rows: IndexArray) -> Plan:
    def of(x):
        return x[rows] if isinstance(x, np.ndarray) and x.ndim >= 1 and x.shape[0] > 1 else x

    return Plan(plan.t, plan.z_d[rows], plan.v_d[rows], plan.u_d[rows], plan.sigma[rows],
                None if plan.sigma_dot is None else plan.sigma_dot[rows], of(plan.c3z), of(plan.c3v))  # fmt: skip
