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
from core.control.batch_search import BatchInteractions, BatchSearch, tiled
from core.control.batch_truth import Truth, TruthSearch
from core.control.controller import ControlOutput, CrossingController
from core.control.law import Plan
from core.control.normal_blocks import NormalBlocks
from core.control.perception import TRUNCATE, PerceivingController, perceived_law
from core.control.run_params import RunParams
from core.control.saturation import saturate
from core.errors import BarrierError
from core.geometry import sparse_product
from core.geometry.neighbors import Pairs, pairs_within
from core.model.params import Params
from core.model.scenario import Swarm

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@functools.lru_cache(maxsize=8)
def ordered_pairs(n: int) -> tuple[IndexArray, IndexArray]:
    """Every ordered pair (i, j != i) of n robots, sorted by i then j (a perceiving controller's order)."""
    i, j = np.divmod(np.arange(n * n, dtype=np.int64), n)
    keep = i != j
    return i[keep], j[keep]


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
        stacked: the outputs of the runs that are not at a barrier, stacked in their order (None: no run goes on).
        failed: the BarrierError of each run at a barrier at this state, by member.
    """

    stacked: BatchOutput | None
    failed: dict[int, BarrierError]

    @property
    def outputs(self) -> dict[int, ControlOutput]:
        """The ControlOutput of each run that is not at a barrier (its own robot indices), by member."""
        return {} if self.stacked is None else {m: RowOutput(self.stacked, a) for a, m in enumerate(self.stacked.runs)}


class BatchController:
    """The controller of every run of a batch, evaluated for all of them at once.

    Args:
        swarm: one run's robots (every run has the same group sizes; graphs may differ: each member's own).
        members: each run's controller: the exact one (``CrossingController``, each with its own parameters
            and limits) or a perceiving one (``PerceivingController``, every run with the same parameters,
            limits and perturbation magnitudes).
        keep_pair_order: each output's N^z pairs (``ControlOutput.nz_pairs``) in the order the run alone lists
            them, as a record keeps them; False: in any order (the inputs are the alone runs' to the last bit
            either way: ``core.control.batch_search.BatchSearch``), for runs that keep no record.

    Raises:
        ValueError: perceiving runs whose parameters or limits differ.
    """

    def __init__(self, swarm: Swarm, members: list[CrossingController | PerceivingController], *,
                 keep_pair_order: bool = True):  # fmt: skip
        self.swarm = swarm
        self.search = BatchSearch(swarm, keep_pair_order=keep_pair_order)
        self.truth = TruthSearch(swarm.group_of)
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
        # (runs, observers, targets, of different groups) of every ordered pair of the alive runs
        self._ordered: tuple[int, IndexArray, IndexArray, npt.NDArray[np.bool_]] | None = None
        # the members with a robot dropping out at each control step (drop_at: -1 for none)
        self._drops_at: dict[int, list[int]] = {}
        for m, c in enumerate(members if self.perceiving else []):
            for step in sorted(set(c.drop_at.tolist()) - {-1}):
                self._drops_at.setdefault(step, []).append(m)
        # each run's sensing and actuation normals from its own streams, a block of steps at a time
        self._sensing = self._actuation = None
        if self.perceiving:
            pert = members[0].perturbation
            if pert.sense_position or pert.sense_velocity:
                self._sensing = NormalBlocks([c.streams.sensing for c in members], 2 * self.n * max(self.n - 1, 1),
                                             clip=TRUNCATE)  # fmt: skip
            if pert.actuation:
                self._actuation = NormalBlocks([c.streams.actuation for c in members], 2 * self.n, clip=TRUNCATE)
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

    def _refresh(self, *, dropped: bool = False) -> None:
        """The batch's L', group of each robot and (perceiving) graph-edge mask, the dropped robots and where
        they rest, from the members' own: rebuilt when the batch changes (``dropped``: a robot dropped out)."""
        key = tuple((m, id(self.members[m].laplacian)) for m in self.alive)
        if key == self._edge_key and not dropped:
            return
        self._edge_key = key
        k = len(self.alive)
        self.alive_members = np.array(self.alive, np.int64)
        self.run_params = RunParams([self.member_params[m] for m in self.alive], self.n)
        self.laplacian = block_laplacian([self.members[m].laplacian for m in self.alive])
        self.group_of = np.tile(self.swarm.group_of, k)
        if self.perceiving:
            oi, oj = ordered_pairs(self.n)
            masks = [_member_mask(oi * self.n + oj, self.members[m]._edge_keys) for m in self.alive]
            self.on_edge_template = np.concatenate(masks) if masks else np.zeros(0, bool)
            self.dropped = np.concatenate([self.members[m].dropped for m in self.alive]) if k else np.zeros(0, bool)
            self.any_dropped = bool(self.dropped.any())
            self.rest = np.concatenate([self.members[m].rest for m in self.alive]) if k else np.zeros((0, 2))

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
            dropping = False
            if k in self._drops_at:
                at = {m: a for a, m in enumerate(self.alive)}
                for m in self._drops_at[k]:
                    if m not in at:
                        continue
                    c, rows = self.members[m], slice(at[m] * self.n, (at[m] + 1) * self.n)
                    newly = np.flatnonzero((c.drop_at == k) & ~c.dropped)
                    if newly.size:
                        c._drop(newly, z[rows], v[rows], plan.t)
                        dropping = True
            if dropping:  # a member's graph and dropped robots changed (the batch's members did not)
                self._refresh(dropped=True)
        sigma_dot = plan.sigma_dot
        both = sparse_product.matmul(
            self.laplacian, np.concatenate((z - plan.sigma, v if sigma_dot is None else v - sigma_dot), axis=1)
        )
        mix, mix_rate = both[:, :2], both[:, 2:]
        g = self.run_params
        each = self.member_params
        mix_max = np.abs(mix).max(axis=1) if mix.size else np.zeros(0)  # each robot's largest |entry|
        over_robot = mix_max >= g.epsilon_row if mix.size else None
        if over_robot is not None and over_robot.any():  # the runs at the barrier only when a robot is
            over = over_robot.reshape(-1, self.n).any(axis=1)
            for a in np.flatnonzero(over).tolist():
                m = self.alive[a]
                failed[m] = _raised(law.check_formation, mix[a * self.n : (a + 1) * self.n], each[m].epsilon)
        # A perceiving batch reads of the true state only its sets (``batch_truth``: None when a run is spread)
        truth = self.truth.find(z, v, each[self.alive[0]]) if self.perceiving and self.alive else None
        found = None
        if truth is not None:  # a run is at the barrier only when its closest pair is
            p = each[self.alive[0]]
            for a in (truth.nearest[:, 0] <= p.collision_distance).nonzero()[0].tolist():
                m = self.alive[a]
                if m not in failed:
                    own = truth.pairs_of(a, max(p.safe_radius, p.collision_distance))
                    failed[m] = _raised(law.check_collisions, own, p.collision_distance)
        else:
            found = self.search.interactions(z, v, self.run_params, [self.member_params[m] for m in self.alive])
            hit = found.pairs.dist <= g.at(g.collision_distance, found.pairs.i)
            if hit.any():
                for a in np.unique(found.pairs.i[hit] // self.n).tolist():
                    m = self.alive[a]
                    if m not in failed:  # a spread run's pairs as its own tree lists them (the closest first on a tie)
                        p = each[m]
                        rows = slice(a * self.n, (a + 1) * self.n)
                        own = pairs_within(z[rows], max(p.safe_radius, p.collision_distance)) if found.spread[a] \
                            else _local(found.pairs, a, self.n)  # fmt: skip
                        failed[m] = _raised(law.check_collisions, own, p.collision_distance)
        if failed:
            go_on = [m for m in self.alive if m not in failed]
            rows = self._rows(go_on)
            self.keep(go_on)  # the failed runs' perception stops before this state's input
            if not go_on:
                return Evaluation(None, failed)
            z, v, mix, mix_rate, mix_max = z[rows], v[rows], mix[rows], mix_rate[rows], mix_max[rows]
            plan = _rows_of_plan(plan, rows)
            if found is not None:
                found = found.keep_rows(rows, self.n)
            else:  # the same sets of the runs that go on (each run's numbers its own)
                truth = self.truth.find(z, v, each[self.alive[0]])
                if truth is None:
                    found = self.search.interactions(z, v, self.run_params, [self.member_params[m] for m in self.alive])
        if self.perceiving:
            u, terms, saturated = self._perceived(k, z, v, plan, mix, mix_rate)
            if truth is not None:
                return Evaluation(self._truth_outputs(u, terms, mix, mix_rate, mix_max, truth, saturated), failed)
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

    def _truth_outputs(self, u, terms, mix, mix_rate, mix_max, truth: Truth, saturated) -> BatchOutput:
        """The alive perceiving runs' outputs stacked, their true state's sets from ``batch_truth``."""
        return BatchOutput(
            runs=tuple(self.alive), n=self.n, u=u, mixup=mix, mixup_rate=mix_rate, nz_pairs=truth.nz_pairs,
            nv_active_pairs=truth.nv_pairs, nearest=truth.nearest, saturated=np.asarray(saturated, bool), terms=terms,
            nz_at=None, nv_at=None, nearest_of=None, mix_max=mix_max,
        )  # fmt: skip

    def _outputs(self, u, terms, mix, mix_rate, found: BatchInteractions, saturated) -> BatchOutput:
        """The alive runs' outputs stacked (``BatchOutput``; each run's ``RowOutput`` its rows, sliced when read)."""
        n = self.n
        active = found.sensed.select(found.cone.active)
        return BatchOutput(
            runs=tuple(self.alive), n=n, u=u, mixup=mix, mixup_rate=mix_rate, nz_pairs=found.near.as_array(),
            nv_active_pairs=active.as_array(), nearest=np.array(found.nearest, np.float64).reshape(-1, 3),
            saturated=np.asarray(saturated, bool), terms=terms,
            nz_at=np.searchsorted(found.near.i // n, np.arange(len(self.alive) + 1)),
            nv_at=np.searchsorted(active.i // n, np.arange(len(self.alive) + 1)),
            nearest_of=found.nearest,
        )  # fmt: skip

    # -- perceiving runs ------------------------------------------------------------------------------

    def _perceived(self, k: int, z: Array, v: Array, plan: Plan, mix_true: Array, rate_true: Array):
        """Every run's eq. (57) from its robots' perception (``PerceivingController._perceived_input``)."""
        first = self.members[self.alive[0]]
        pert, p, n = first.perturbation, self.member_params[self.alive[0]], self.n
        z_seen, v_seen = self._states[max(k - pert.delay, 0)]
        runs = len(self.alive)
        if self._ordered is None or self._ordered[0] != runs:  # built again only when a run leaves
            oi, oj = ordered_pairs(n)
            ob, tb = tiled(oi, runs, n), tiled(oj, runs, n)
            self._ordered = (runs, ob, tb, self.group_of.take(ob) != self.group_of.take(tb))
        _, ob, tb, cross = self._ordered
        reach = max(p.sense_radius, p.safe_radius, p.collision_distance)
        reach += TRUNCATE * math.sqrt(2.0) * pert.sense_position
        gap = z.take(ob, axis=0) - z_seen.take(tb, axis=0)
        within = gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] <= reach * reach
        every = bool(within.all())  # every robot sees every other within reach: every ordered pair kept
        if every:
            obs, tgt, on_edge = ob, tb, self.on_edge_template
        else:
            keep = np.flatnonzero(within | self.on_edge_template)
            obs, tgt = ob.take(keep), tb.take(keep)
            on_edge, cross = self.on_edge_template.take(keep), cross.take(keep)
        z_hat = z_seen.take(tgt, axis=0)
        v_hat = v_seen.take(tgt, axis=0)
        if self._sensing is not None:  # each run's draws from its own stream, in its own order
            counts = None if every else 2 * np.bincount(obs // n, minlength=runs)  # None: 2 n (n - 1) each
            if pert.sense_position:
                z_hat = z_hat + self._noise(self._sensing, counts, pert.sense_position)
            if pert.sense_velocity:
                v_hat = v_hat + self._noise(self._sensing, counts, pert.sense_velocity)
        dropped = self.dropped
        received = self._broadcast_ring(k, pert.delay)
        result = perceived_law(z, v, plan, obs, tgt, on_edge, z_hat, v_hat, self.group_of, p, self.laplacian,
                               self._last_dsc, received, cross=cross)  # fmt: skip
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
        # (A n,) what each robot perceived of other groups (``PerceivingController.senses_other_group``, which
        # only a gain schedule reads: runs with one are not batched), for the batch's rows
        self.senses_other_group = result.senses_other_group
        limits = first.scenario.robot
        saturated = np.zeros(len(z), bool)
        if limits.saturate and (limits.max_speed is not None or limits.max_accel is not None):
            u, saturated = saturate(u, v, limits, first.ts)
        if self.any_dropped:
            u[dropped] = first._brake(v[dropped])
        if self._actuation is not None:
            shake = self._noise(self._actuation, np.full(runs, 2 * n, np.int64), pert.actuation)
            u = u + np.where(dropped[:, None], 0.0, shake)
        return u, result.terms, saturated

    def _noise(self, blocks: NormalBlocks, counts: IndexArray | None, scale: float) -> Array:
        """(sum(counts) / 2, 2) each alive run's noise from its own stream, in its order, counts[a] values for
        run a (None: 2 n (n - 1) each, a value a coordinate of every ordered pair) (``perception.noise``: its
        normals clipped, by the blocks as they are drawn, and scaled, elementwise, for the batch at once)."""
        if counts is None:
            raw = blocks.take_each(self.alive_members, 2 * self.n * (self.n - 1)).reshape(-1, 2)
        else:
            raw = blocks.take(self.alive_members, counts).reshape(-1, 2)
        return scale * raw

    def _broadcast_ring(self, k: int, delay: int):
        def received(sent: Array) -> Array:
            self._broadcast[k] = sent
            self._broadcast.pop(k - delay - 1, None)
            return self._broadcast[max(k - delay, 0)]

        return received


@dataclasses.dataclass(frozen=True)
class BatchOutput:
    """The controller outputs of a batch's alive runs at one state, stacked run after run (batch rows).

    Attributes:
        runs: the members, in row order.
        n: robots per run.
        u, mixup, mixup_rate: (A n, 2) as ``ControlOutput``'s.
        nz_pairs: (P, 2) pairs in N^z, in batch rows, run by run (``nz_at``: run a's are [nz_at[a], nz_at[a + 1]);
            None: found from the pairs when read).
        nv_active_pairs: (Q, 2) pairs in the active cone, in batch rows, run by run (``nv_at`` likewise).
        nearest: (A, 3) each run's closest pair: distance, i, j (its own robots; inf, -1, -1 for none).
        saturated: (A n,) the robots whose input was clipped.
        terms: each term of eq. (57), (A n, 2).
        nearest_of: each run's closest pair as a (distance, i, j) tuple (None: read from ``nearest``).
        mix_max: (A n,) each robot's largest |mix-up entry| (None: not computed), as ``np.abs(mixup).max(axis=1)``.
    """

    runs: tuple[int, ...]
    n: int
    u: Array
    mixup: Array
    mixup_rate: Array
    nz_pairs: IndexArray
    nv_active_pairs: IndexArray
    nearest: Array
    saturated: npt.NDArray[np.bool_]
    terms: dict[str, Array]
    nz_at: IndexArray | None
    nv_at: IndexArray | None
    nearest_of: list[tuple[float, int, int]] | None
    mix_max: Array | None = None


class RowOutput(ControlOutput):
    """Run a's ``ControlOutput`` as rows of the batch's ``BatchOutput``, each field sliced when read: a batched
    step reads a few fields of a few runs (the screen, a run at a barrier), and the recorder reads the
    stacked arrays themselves (``core.sim.batch_recorder``), so no run's output is sliced field by field."""

    def __init__(self, stacked: BatchOutput, a: int) -> None:  # not the dataclass's: every field is a view
        self.stacked = stacked
        self.a = a

    def _rows(self, x: Array) -> Array:
        n = self.stacked.n
        return x[self.a * n : (self.a + 1) * n]

    def _pairs(self, pairs: IndexArray, at: IndexArray | None) -> IndexArray:
        n = self.stacked.n
        if at is None:  # run by run: each run's pairs from the first of its own
            at = np.searchsorted(pairs.reshape(-1, 2)[:, 0] // n, np.arange(len(self.stacked.runs) + 1))
        return pairs[at[self.a] : at[self.a + 1]] - self.a * n

    u = property(lambda self: self._rows(self.stacked.u))  # type: ignore[assignment]
    mixup = property(lambda self: self._rows(self.stacked.mixup))  # type: ignore[assignment]
    mixup_rate = property(lambda self: self._rows(self.stacked.mixup_rate))  # type: ignore[assignment]
    nz_pairs = property(lambda self: self._pairs(self.stacked.nz_pairs, self.stacked.nz_at))  # type: ignore[assignment]
    nv_active_pairs = property(  # type: ignore[assignment]
        lambda self: self._pairs(self.stacked.nv_active_pairs, self.stacked.nv_at))
    terms = property(lambda self: _TermRows(self.stacked.terms, slice(self.a * self.stacked.n,  # type: ignore[assignment]
                                                                      (self.a + 1) * self.stacked.n)))
    tree = property(lambda self: None)  # type: ignore[assignment]
    nearest = property(lambda self: _nearest(self.stacked, self.a))  # type: ignore[assignment]
    saturated = property(lambda self: np.flatnonzero(self._rows(self.stacked.saturated)))  # type: ignore[assignment]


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


def _nearest(stacked: BatchOutput, a: int) -> tuple[float, int, int]:
    """Run a's closest pair (distance, i, j), as the run alone gives it."""
    if stacked.nearest_of is not None:
        return stacked.nearest_of[a]
    x, i, j = stacked.nearest[a].tolist()
    return (x, int(i), int(j))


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
