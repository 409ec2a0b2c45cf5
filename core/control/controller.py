"""The controllers the loop (``core.sim.loop``) steps, behind one interface, and the exact one.

A ``Controller`` turns one snapshot of the state into every robot's input (``ControlOutput``) and
says what the run is judged against; RVO2's split is the model: the law lives in one place
(``core.control.law``, eq. 57) and the loop only schedules it. Three controllers implement it:

- ``CrossingController`` (here): the exact run, eq. (57) from the true state, for all robots at once.
- ``core.control.perception.PerceivingController``: eq. (57) from what each robot perceives (noise,
  delay, dropout), the true state judged for the conditions and barriers.
- ``core.control.orca.OrcaController``: the ORCA baseline, velocity-level: it owns its integration
  (``Integrator``), RVO2 moving the robots.

Each robot's input depends only on its graph neighbours and on robots within R_safe / R_sense, so
the controller is distributed; it is evaluated here for all robots at once from one snapshot.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Protocol

import numpy as np
import numpy.typing as npt
import scipy.sparse
import scipy.spatial

from core.control import law
from core.control.law import Plan
from core.control.saturation import saturate
from core.control.terms import collision_position, collision_velocity
from core.geometry import sparse_product
from core.geometry.neighbors import (
    SMALL_SWARM,
    Pairs,
    all_pairs,
    cross_group_index_pairs,
    difference,
    nearest_pair,
    pairs_within,
)
from core.model.params import Params, RobotLimits
from core.model.scenario import Swarm

Array = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class ControlOutput:
    """The controller's answer for one state.

    Attributes:
        u: (N, 2) acceleration input, m/s^2.
        mixup: (N, 2) mix-up entries L'(z - sigma(t)), m.
        mixup_rate: (N, 2) their rate of change L'(v - sigmadot(t)), m/s.
        nz_pairs: (P1, 2) pairs in N^z (L < R_safe, any groups), i < j.
        nv_active_pairs: (P2, 2) cross-group pairs with L < R_sense in the active velocity cone.
        terms: (N, 2) contribution of each term to u, keyed ``formation``, ``collision_position``,
            ``collision_velocity``, ``tracking`` (tracking includes u^d).
        tree: the k-d tree built on z (for metrics on the same state); None when none was built (a small
            swarm's pairs are listed directly, a batch's runs): whoever needs one builds it on z.
        nearest: (distance, i, j) of the closest pair of robots (inf, -1, -1 with fewer than two).
        saturated: robots whose input was clipped to the robots' limits (saturation).
    """

    u: Array
    mixup: Array
    mixup_rate: Array
    nz_pairs: npt.NDArray[np.int64]
    nv_active_pairs: npt.NDArray[np.int64]
    terms: dict[str, Array]
    tree: scipy.spatial.cKDTree | None
    nearest: tuple[float, int, int]
    saturated: npt.NDArray[np.int64] = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))


class Integrator(Protocol):
    """How a controller that owns its integration moves the robots over one control period (ORCA: RVO2).

    The loop's own integrators (zero-order hold, RK4 sub-steps) serve the controllers without one.
    """

    label: str
    """How the run is integrated, for messages (``ZOH``, ``RK4 x4``, ``RVO2``)."""
    remedy: str
    """What may avoid a barrier met between samples, for the stop's message ('' for none)."""

    def start(self, z: Array, v: Array) -> tuple[Array, Array]:
        """The state the integration starts from, given the scenario's initial (N, 2) z (m), v (m/s)."""
        ...

    def advance(self, t: float, z: Array, v: Array, out: ControlOutput, plan: Plan) -> tuple[Array, Array, Array]:
        """(z, v) one period after t and the (N, 2) input reported for the period (m/s^2).

        Raises:
            BarrierError: the motion over the period meets a barrier (its ``tau`` the time into the period).
        """
        ...


class Controller(Protocol):
    """What the loop steps: every robot's input from one snapshot of the state, all robots at once."""

    @property
    def laplacian(self) -> scipy.sparse.csr_matrix:
        """(N, N) the graph Laplacian L' the mix-up is judged on (the robots still in their groups' graphs)."""
        ...

    @property
    def integrator(self) -> Integrator | None:
        """The controller's own integration, or None for the loop's (ZOH or RK4, from the scenario)."""
        ...

    def desired(self, plan: Plan) -> Plan:
        """The desired values the run records and is judged against (a dropped-out robot's: where it rests)."""
        ...

    def control(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        """The input every robot applies at the state (z, v) with the plan of the same time.

        Raises:
            BarrierError: the state is at or beyond a barrier (a pair at or below 2r, a mix-up at eps).
        """
        ...


class CrossingController:
    """The exact run: eq. (57) for every robot of a swarm from the true state.

    Args:
        params: controller parameters.
        swarm: the robots (groups, offsets, graphs).
        limits: the robots' limits; ``control`` saturates the input to them when they say so.
    """

    integrator = None

    def __init__(self, params: Params, swarm: Swarm, limits: RobotLimits | None = None) -> None:
        self.params = params
        self.swarm = swarm
        self.laplacian = swarm.laplacian
        self._limits = limits if limits is not None and limits.saturate else None
        if self._limits is not None and self._limits.max_speed is None and self._limits.max_accel is None:
            self._limits = None

    def __call__(
        self,
        z: Array,
        v: Array,
        z_d: Array,
        v_d: Array,
        u_d: Array,
        *,
        sigma: Array | None = None,
        sigma_dot: Array | None = None,
    ) -> ControlOutput:
        """Input of every robot for the state (z, v) and desired values at the same time (never saturated).

        Args:
            z, v: (N, 2) positions (m) and velocities (m/s), finite (the loop's one check,
                ``core.sim.loop.non_finite``, sees to it: so does it for the input returned).
            z_d, v_d, u_d: (N, 2) desired positions, velocities, accelerations (with sigma(t) in them).
            sigma: (N, 2) the formation sigma(t) at this time (``core.geometry.storyboard.Formation``); None:
                the constant ``swarm.sigma`` (format 1).
            sigma_dot: (N, 2) sigmadot(t); None: zero (no morph under way).

        Returns:
            The input and what it was computed from.

        Raises:
            BarrierError: the state is outside a barrier's domain (a pair at or below 2r, a mix-up
                entry at or beyond eps).
        """
        plan = Plan(math.nan, z_d, v_d, u_d, self.swarm.sigma if sigma is None else sigma, sigma_dot)
        return self._input(z, v, plan)

    def desired(self, plan: Plan) -> Plan:
        return plan

    def control(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        """The input every robot applies (saturated to the robots' limits when they say so)."""
        out = self._input(z, v, plan)
        if self._limits is not None:
            u, changed = saturate(out.u, v, self._limits, self.params.control_period)
            out = dataclasses.replace(out, u=u, saturated=np.flatnonzero(changed))
        return out

    def _input(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        p, swarm = self.params, self.swarm
        n = swarm.n_robots
        assert z.shape == (n, 2) and v.shape == (n, 2), (z.shape, v.shape, n)
        truth = true_state(z, v, plan, self.laplacian, swarm, p)
        found = truth.found
        snapshot = law.Snapshot(
            z, v, plan, truth.mix, truth.mix_rate, self.laplacian, found.near, found.sensed, found.cone
        )
        u, terms = law.crossing_input(snapshot, p)
        return truth.output(u, terms)


@dataclasses.dataclass(frozen=True)
class TrueState:
    """What the conditions and the barriers are judged on: the true state's mix-up and neighbour sets.

    Attributes:
        mix: (N, 2) the mix-up entries L'(z - sigma(t)), m.
        mix_rate: (N, 2) L'(v - sigmadot(t)), m/s.
        found: the neighbour sets (N^z, N^v, the closest pair).
    """

    mix: Array
    mix_rate: Array
    found: Interactions

    def output(
        self, u: Array, terms: dict[str, Array], saturated: npt.NDArray[np.int64] | None = None
    ) -> ControlOutput:
        """The ControlOutput of the input u applied at this state."""
        found = self.found
        return ControlOutput(
            u=u,
            mixup=self.mix,
            mixup_rate=self.mix_rate,
            nz_pairs=found.near.as_array(),
            nv_active_pairs=found.sensed.select(found.cone.active).as_array(),
            terms=terms,
            tree=found.tree,
            nearest=found.nearest,
            saturated=np.zeros(0, np.int64) if saturated is None else saturated,
        )


def true_state(
    z: Array, v: Array, plan: Plan, laplacian: scipy.sparse.csr_matrix, swarm: Swarm, params: Params
) -> TrueState:
    """The true state's mix-up and neighbour sets, after the barrier checks every controller of eq. (57) shares.

    Args:
        z, v: (N, 2) the true positions (m) and velocities (m/s).
        plan: sigma(t) and sigmadot(t) of the same time.
        laplacian: (N, N) the graph Laplacian L' of the robots still in their groups' graphs.
        swarm: the robots.
        params: controller parameters.

    Raises:
        BarrierError: a mix-up entry at or beyond eps (every robot over it named), or a pair at or
            below 2r (the closest pair first, then every other robot in contact).
    """
    # L'(z - sigma) and L'(v - sigmadot) in one product: the mix-up and the velocity mismatch of
    # eq. (21), with the storyboard's moving formation (L' 1 = 0: the hat variables of eq. (61)).
    sigma_dot = plan.sigma_dot
    rate = v if sigma_dot is None else v - sigma_dot
    both = sparse_product.matmul(laplacian, np.concatenate([z - plan.sigma, rate], axis=1))
    mix, mix_rate = both[:, :2], both[:, 2:]
    law.check_formation(mix, params.epsilon)
    found = interactions(z, v, swarm, params)
    law.check_collisions(found.pairs, params.collision_distance)
    return TrueState(mix, mix_rate, found)


@dataclasses.dataclass(frozen=True)
class Interactions:
    """The neighbour sets of one state.

    Attributes:
        tree: k-d tree on z; None when none was built (a small swarm's pairs are listed directly).
        pairs: every pair within max(R_safe, 2r) (any groups: the barrier check and N^z).
        near: the pairs in N^z (L < R_safe, any groups).
        sensed: the approaching cross-group pairs with L < R_sense ((z_j - z_i) . (v_i - v_j) > 0):
            the part of N^v that can be in the velocity cone (a receding pair never is).
        cone: the velocity-cone geometry of ``sensed`` (its ``active`` mask is the active part of N^v).
        nearest: (distance, i, j) of the closest pair of robots.
    """

    tree: scipy.spatial.cKDTree | None
    pairs: Pairs
    near: Pairs
    sensed: Pairs
    cone: collision_velocity.Cone
    nearest: tuple[float, int, int]


def interactions(z: Array, v: Array, swarm: Swarm, params: Params) -> Interactions:
    """N^z and N^v of every robot for the state (z, v), with no barrier check (baselines use it too).

    A small swarm that senses most of itself has every pair listed at once and no k-d tree built
    (``Interactions.tree`` is None: whoever needs one builds it on z, the same tree).
    """
    tree, pairs, sensed, rel_vel, nearest = _searches(z, v, swarm, params)
    near = pairs.select(collision_position.in_range(pairs, safe_radius=params.safe_radius))
    cone = collision_velocity.cone(sensed.d, sensed.dist, rel_vel, safe_radius=params.safe_radius)
    return Interactions(tree, pairs, near, sensed, cone, nearest)


def found_pairs(
    z: Array, v: Array, swarm: Swarm, params: Params
) -> tuple[scipy.spatial.cKDTree | None, Pairs, Pairs, tuple[float, int, int]]:
    """The searches of ``interactions``: (tree or None, every pair within max(R_safe, 2r), the approaching
    cross-group pairs within R_sense, the closest pair), in its order (a batch makes N^z and the cone for
    many runs at once)."""
    tree, pairs, sensed, _, nearest = _searches(z, v, swarm, params)
    return tree, pairs, sensed, nearest


def _searches(
    z: Array, v: Array, swarm: Swarm, params: Params
) -> tuple[scipy.spatial.cKDTree | None, Pairs, Pairs, Array, tuple[float, int, int]]:
    """``found_pairs`` and the sensed pairs' (P, 2) relative velocities v_i - v_j (computed once)."""
    reach = max(params.safe_radius, params.collision_distance)
    n = swarm.n_robots
    small = n <= SMALL_SWARM
    # max - min of each axis, as np.ptp computes it, through the methods (no wrappers).
    extent = float((z.max(axis=0) - z.min(axis=0)).max()) if small and n > 1 else 0.0
    tree = None
    if small and params.sense_radius >= 0.5 * extent:
        # A small swarm that senses most of itself: every pair at once, then the two selections.
        every = all_pairs(z)
        pairs = every.select(every.dist <= reach)
        sensed = every.select(cross_of_all_pairs(swarm.group_of) & (every.dist < params.sense_radius))
        rel_vel = difference(v, sensed.j, sensed.i)  # v_i - v_j
        keep = _approaching(sensed.d, rel_vel)
        sensed, rel_vel = sensed.select(keep), rel_vel.take(keep, axis=0)
        if len(every):
            k = int(every.dist.argmin())
            nearest = (float(every.dist[k]), int(every.i[k]), int(every.j[k]))
        else:
            nearest = (float("inf"), -1, -1)
    else:
        tree = scipy.spatial.cKDTree(z)
        pairs = pairs_within(z, reach, tree)
        nearest = nearest_pair(z, tree, within=pairs, radius=reach)
        sensed, rel_vel = _approaching_cross_pairs(z, v, swarm.group_start, params.sense_radius)
    return tree, pairs, sensed, rel_vel, nearest


@functools.lru_cache(maxsize=16)
def _cross_mask(group_of: bytes) -> npt.NDArray[np.bool_]:
    groups = np.frombuffer(group_of, dtype=np.int64)
    i, j = np.triu_indices(groups.shape[0], k=1)
    mask = groups[i] != groups[j]
    mask.flags.writeable = False
    return mask


def cross_of_all_pairs(group_of: npt.NDArray[np.int64]) -> npt.NDArray[np.bool_]:
    """(N (N - 1) / 2,) whether each pair of ``all_pairs`` (in its order) joins robots of different groups.

    The same for every state of a swarm: computed once per swarm (keyed by its ``group_of``), read-only.
    """
    return _cross_mask(np.asarray(group_of, dtype=np.int64).tobytes())


def _approaching(d: Array, rel_vel: Array) -> npt.NDArray[np.int64]:
    """Indices of the pairs that approach each other: d . v_ij,kl > 0, as ``collision_velocity.cone`` tests it."""
    return (d[:, 0] * rel_vel[:, 0] + d[:, 1] * rel_vel[:, 1] > 0.0).nonzero()[0]


def _approaching_cross_pairs(
    z: Array, v: Array, group_start: npt.NDArray[np.int64], radius: float
) -> tuple[Pairs, Array]:
    """The approaching cross-group pairs with L < radius, in the order of ``cross_group_pairs_within``,
    and their (P, 2) relative velocities v_i - v_j.

    Only approaching pairs can be in the velocity cone, and in a crossing about half the sensed
    pairs recede: they are dropped before their distance is computed.
    """
    i, j = cross_group_index_pairs(z, group_start, radius)
    d = difference(z, i, j)
    rel_vel = difference(v, j, i)  # v_i - v_j
    keep = _approaching(d, rel_vel)
    i, j, d, rel_vel = i[keep], j[keep], d.take(keep, axis=0), rel_vel.take(keep, axis=0)
    dist = np.hypot(d[:, 0], d[:, 1])
    inside = (dist < radius).nonzero()[0]
    return Pairs(i[inside], j[inside], d.take(inside, axis=0), dist[inside]), rel_vel.take(inside, axis=0)
