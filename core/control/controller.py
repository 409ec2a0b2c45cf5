"""The distributed crossing controller, eq. (57): the sum of the gradients of the cost terms.

u = -dJ_z/dz - dJ_v/dv + u^d (eq. 13), with J_z = J_1z + J_2z + J_3z and J_v = J_1v + J_2v + J_3v.
Each robot's input depends only on its graph neighbours and on robots within R_safe / R_sense, so
the controller is distributed; it is evaluated here for all robots at once from one snapshot.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.control.terms import collision_position, collision_velocity, formation, tracking
from core.errors import BarrierError
from core.geometry.neighbors import (
    SMALL_SWARM,
    Pairs,
    all_pairs,
    cross_group_index_pairs,
    difference,
    nearest_pair,
    pairs_within,
)
from core.model.params import Params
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
        tree: the k-d tree built on z (for metrics on the same state).
        nearest: (distance, i, j) of the closest pair of robots (inf, -1, -1 with fewer than two).
        saturated: robots whose input was clipped to the robots' limits (saturation).
    """

    u: Array
    mixup: Array
    mixup_rate: Array
    nz_pairs: npt.NDArray[np.int64]
    nv_active_pairs: npt.NDArray[np.int64]
    terms: dict[str, Array]
    tree: scipy.spatial.cKDTree
    nearest: tuple[float, int, int]
    saturated: npt.NDArray[np.int64] = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))


class CrossingController:
    """Eq. (57) for every robot of a swarm.

    Args:
        params: controller parameters.
        swarm: the robots (groups, offsets, graphs).
    """

    def __init__(self, params: Params, swarm: Swarm) -> None:
        self.params = params
        self.swarm = swarm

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
        """Input of every robot for the state (z, v) and desired values at the same time.

        Args:
            z, v: (N, 2) positions (m) and velocities (m/s).
            z_d, v_d, u_d: (N, 2) desired positions, velocities, accelerations (with sigma(t) in them).
            sigma: (N, 2) the formation sigma(t) at this time (``core.geometry.storyboard.Formation``); None:
                the constant ``swarm.sigma`` (format 1).
            sigma_dot: (N, 2) sigmadot(t); None: zero (no morph under way).

        Returns:
            The input and what it was computed from.

        Raises:
            BarrierError: the state is outside a barrier's domain (a pair at or below 2r, a mix-up
                entry at or beyond eps) or not finite.
        """
        p, swarm = self.params, self.swarm
        n = swarm.n_robots
        assert z.shape == (n, 2) and v.shape == (n, 2), (z.shape, v.shape, n)
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(v))):
            bad = np.flatnonzero(~(np.isfinite(z).all(axis=1) & np.isfinite(v).all(axis=1)))
            raise BarrierError("non-finite", bad.tolist(), float("nan"), "the state holds NaN or infinite values")

        # L'(z - sigma) and L'(v - sigmadot) in one product: the mix-up and the velocity mismatch of
        # eq. (21), with the storyboard's moving formation (L' 1 = 0: the hat variables of eq. (61)).
        sigma = swarm.sigma if sigma is None else sigma
        both = np.asarray(swarm.laplacian @ np.hstack([z - sigma, v if sigma_dot is None else v - sigma_dot]))
        mix, lap_v = both[:, :2], both[:, 2:]
        if mix.size and np.abs(mix).max() >= p.epsilon:  # one reduction; the robots only when needed
            over = np.abs(mix).max(axis=1) >= p.epsilon
            worst = int(np.argmax(np.abs(mix).max(axis=1)))
            value = float(np.abs(mix[worst]).max())
            raise BarrierError(
                "formation",
                np.flatnonzero(over).tolist(),
                value,
                f"formation mix-up {value:.6g} m reached eps = {p.epsilon:g} m (condition (6))",
            )

        found = interactions(z, v, swarm, p)
        _check_collisions(found.pairs, p.collision_distance)
        near, sensed, geometry = found.near, found.sensed, found.cone

        terms = {
            "formation": -formation.grad_z_from_mixup(swarm.laplacian, mix, epsilon=p.epsilon, c1z=p.c1z)
            - p.c1v * lap_v,  # formation.grad_v of v - sigmadot, from the product above
            "collision_position": collision_position.force(
                n, near, safe_radius=p.safe_radius, robot_radius=p.robot_radius, c2z=p.c2z
            ),
            "collision_velocity": collision_velocity.force(
                n, sensed, geometry, sense_radius=p.sense_radius, robot_radius=p.robot_radius, c2v=p.c2v
            ),
            "tracking": -tracking.grad_z(z, z_d, c3z=p.c3z) - tracking.grad_v(v, v_d, c3v=p.c3v) + u_d,
        }
        u = terms["formation"] + terms["collision_position"] + terms["collision_velocity"] + terms["tracking"]
        if not np.all(np.isfinite(u)):
            bad = np.flatnonzero(~np.isfinite(u).all(axis=1))
            raise BarrierError("non-finite", bad.tolist(), float("nan"), "the input overflowed to a non-finite value")
        return ControlOutput(
            u=u,
            mixup=mix,
            mixup_rate=lap_v,
            nz_pairs=near.as_array(),
            nv_active_pairs=sensed.select(geometry.active).as_array(),
            terms=terms,
            tree=found.tree,
            nearest=found.nearest,
        )


@dataclasses.dataclass(frozen=True)
class Interactions:
    """The neighbour sets of one state.

    Attributes:
        tree: k-d tree on z.
        pairs: every pair within max(R_safe, 2r) (any groups: the barrier check and N^z).
        near: the pairs in N^z (L < R_safe, any groups).
        sensed: the approaching cross-group pairs with L < R_sense ((z_j - z_i) . (v_i - v_j) > 0):
            the part of N^v that can be in the velocity cone (a receding pair never is).
        cone: the velocity-cone geometry of ``sensed`` (its ``active`` mask is the active part of N^v).
        nearest: (distance, i, j) of the closest pair of robots.
    """

    tree: scipy.spatial.cKDTree
    pairs: Pairs
    near: Pairs
    sensed: Pairs
    cone: collision_velocity.Cone
    nearest: tuple[float, int, int]


def interactions(z: Array, v: Array, swarm: Swarm, params: Params) -> Interactions:
    """N^z and N^v of every robot for the state (z, v), with no barrier check (baselines use it too)."""
    tree = scipy.spatial.cKDTree(z)
    reach = max(params.safe_radius, params.collision_distance)
    small = swarm.n_robots <= SMALL_SWARM
    extent = float(np.ptp(z, axis=0).max()) if small and swarm.n_robots > 1 else 0.0
    if small and params.sense_radius >= 0.5 * extent:
        # A small swarm that senses most of itself: every pair at once, then the two selections.
        every = all_pairs(z)
        pairs = every.select(every.dist <= reach)
        cross = swarm.group_of[every.i] != swarm.group_of[every.j]
        sensed = every.select(cross & (every.dist < params.sense_radius))
        sensed = sensed.select(_approaching(sensed.d, difference(v, sensed.j, sensed.i)))
        if len(every):
            k = int(np.argmin(every.dist))
            nearest = (float(every.dist[k]), int(every.i[k]), int(every.j[k]))
        else:
            nearest = (float("inf"), -1, -1)
    else:
        pairs = pairs_within(z, reach, tree)
        nearest = nearest_pair(z, tree, within=pairs, radius=reach)
        sensed = _approaching_cross_pairs(z, v, swarm.group_start, params.sense_radius)
    near = pairs.select(collision_position.in_range(pairs, safe_radius=params.safe_radius))
    rel_vel = difference(v, sensed.j, sensed.i)  # v_i - v_j
    cone = collision_velocity.cone(sensed.d, sensed.dist, rel_vel, safe_radius=params.safe_radius)
    return Interactions(tree, pairs, near, sensed, cone, nearest)


def _approaching(d: Array, rel_vel: Array) -> npt.NDArray[np.int64]:
    """Indices of the pairs that approach each other: d . v_ij,kl > 0, as ``collision_velocity.cone`` tests it."""
    return np.flatnonzero(d[:, 0] * rel_vel[:, 0] + d[:, 1] * rel_vel[:, 1] > 0.0)


def _approaching_cross_pairs(z: Array, v: Array, group_start: npt.NDArray[np.int64], radius: float) -> Pairs:
    """The approaching cross-group pairs with L < radius, in the order of ``cross_group_pairs_within``.

    Only approaching pairs can be in the velocity cone, and in a crossing about half the sensed
    pairs recede: they are dropped before their distance is computed.
    """
    i, j = cross_group_index_pairs(z, group_start, radius)
    d = difference(z, i, j)
    keep = _approaching(d, difference(v, j, i))
    i, j, d = i[keep], j[keep], np.take(d, keep, axis=0)
    dist = np.hypot(d[:, 0], d[:, 1])
    return Pairs(i, j, d, dist).select(dist < radius)


def _check_collisions(pairs: Pairs, collision_distance: float) -> None:
    hit = pairs.dist <= collision_distance
    if np.any(hit):
        k = int(np.argmin(np.where(hit, pairs.dist, np.inf)))
        value = float(pairs.dist[k])
        # The closest pair first, then every other robot in an overlapping pair.
        robots = [int(pairs.i[k]), int(pairs.j[k])]
        robots += [r for r in np.unique(np.concatenate([pairs.i[hit], pairs.j[hit]])).tolist() if r not in robots]
        raise BarrierError(
            "collision",
            robots,
            value,
            f"two robots are {value:.6g} m apart, at or below 2r = {collision_distance:g} m (condition (7))",
        )
