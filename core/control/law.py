"""The control law, eq. (57), in one place: every robot's input from what it knows at one instant.

u_ij = formation (20)-(22) + collision on positions (31) + collision on velocities (51) + tracking (55):
the four term modules (``core.control.terms``) are summed here and nowhere else. A ``Snapshot`` says
what each robot knows: its own state (exactly), its mix-up entries and their rate (from what it
sees of its graph neighbours, against the planned sigma(t)), the pairs it sees inside R_safe and
R_sense, the D^sc values its neighbours sent, and its desired values (a ``Plan``). Two kinds of
snapshot feed it:

- the true state (``core.control.controller.CrossingController``): every robot sees every other exactly
  and now. The pairs are unordered (i < j) and each pair's force lands on both robots, equal and
  opposite to the last bit; the neighbours' D^sc are the current ones, so the formation term is the
  Laplacian product c1z L D^sc.
- what each robot perceives (``core.control.perception.PerceivingController``): ordered pairs
  (observer, seen), each force summed onto its observer alone; the D^sc heard from a neighbour may
  be old (``Heard``).

Each kind keeps its own order of summation, so that the true state's input is the same to the last
bit as the whole-swarm sum of eq. (57) always was, and a perceived input the same as the per-robot
sum. The barrier checks (a pair at or below 2r, a mix-up entry at or beyond eps) and their messages
are shared by both kinds: they name every robot at the barrier.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.sparse

from core.control.terms import collision_position, collision_velocity, formation, tracking
from core.errors import BarrierError
from core.geometry.neighbors import Pairs
from core.model.params import Params

if TYPE_CHECKING:
    from core.control.run_params import RunParams
    from core.geometry.desired import DesiredTrajectory

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True, slots=True)
class Plan:
    """What every robot is told for time t: planned, never sensed, so never delayed or noisy.

    Attributes:
        t: time, s.
        z_d, v_d, u_d: (N, 2) desired positions (m), velocities (m/s), accelerations (m/s^2), sigma(t) in them.
        sigma: (N, 2) the formation sigma(t), m (``core.geometry.storyboard.Formation``).
        sigma_dot: (N, 2) sigmadot(t), m/s; None when no morph is under way (it is zero).
        c3z, c3v: the tracking gains of eq. (55), a number or an array broadcastable to (N, 1) (one gain
            per robot); None: the scenario's ``params.c3z`` / ``params.c3v``.
    """

    t: float
    z_d: Array
    v_d: Array
    u_d: Array
    sigma: Array
    sigma_dot: Array | None = None
    c3z: float | Array | None = None
    c3v: float | Array | None = None

    @classmethod
    def at(cls, desired: DesiredTrajectory, t: float) -> Plan:
        """The plan of time t from the desired trajectory and its sigma(t) (sigmadot None between morphs)."""
        z_d, v_d, u_d = desired(t)
        formation = desired.formation
        sigma, sigma_dot, _ = formation(t)
        return cls(t, z_d, v_d, u_d, sigma, sigma_dot if formation.moving(t) else None)


@dataclasses.dataclass(frozen=True, slots=True)
class Heard:
    """The D^sc values of eq. (22) as the robots exchanged them (a perceived snapshot).

    Attributes:
        observer: (E,) the robot of each ordered graph edge that listens.
        neighbour: (E,) the robot it hears.
        own: (N, 2) the D^sc each robot computed from its own view now (0 where it could not).
        received: (N, 2) the D^sc each robot is heard at (indexed by sender): what it broadcast
            ``delay`` periods ago.
    """

    observer: IndexArray
    neighbour: IndexArray
    own: Array
    received: Array


@dataclasses.dataclass(frozen=True, slots=True)
class Snapshot:
    """What every robot knows at one instant: all eq. (57) needs.

    Attributes:
        z, v: (N, 2) each robot's own position (m) and velocity (m/s), known exactly.
        plan: its desired values and sigma(t).
        mix: (N, 2) its mix-up entries sum_l (z_ij - sigma_ij) - (z_il - sigma_il) over its graph
            neighbours as it sees them, m; every |entry| < eps where the input is computed.
        mix_rate: (N, 2) the same of (v - sigmadot), m/s (L'(v - sigmadot) for the true state).
        laplacian: (N, N) the graph Laplacian L' of the robots still in their groups' graphs.
        near: the pairs in N^z (L < R_safe, any groups), every one with L > 2r.
        sensed: the approaching cross-group pairs with L < R_sense (the part of N^v that can be active).
        cone: the velocity-cone geometry of ``sensed`` (``collision_velocity.cone``).
        heard: None for the true state (every neighbour's D^sc is the current one: c1z L D^sc);
            otherwise the D^sc values as exchanged.
        observed: False for the true state (unordered pairs i < j, each force on both robots);
            True when the pairs are (observer, seen) and each force acts on the observer alone.
    """

    z: Array
    v: Array
    plan: Plan
    mix: Array
    mix_rate: Array
    laplacian: scipy.sparse.csr_matrix
    near: Pairs
    sensed: Pairs
    cone: collision_velocity.Cone
    heard: Heard | None = None
    observed: bool = False


def crossing_input(snapshot: Snapshot, params: Params) -> tuple[Array, dict[str, Array]]:
    """Eq. (57): every robot's input from what it knows.

    Args:
        snapshot: what each robot knows (inside every barrier: the caller checked them).
        params: controller parameters.

    Returns:
        (u, terms): u (N, 2) in m/s^2, and each term's (N, 2) contribution keyed ``formation``,
        ``collision_position``, ``collision_velocity``, ``tracking`` (tracking includes u^d).
    """
    s, p = snapshot, params
    n = s.z.shape[0]
    plan = s.plan
    c3z = p.c3z if plan.c3z is None else plan.c3z
    c3v = p.c3v if plan.c3v is None else plan.c3v
    # Unordered pairs land on both robots (+ on i, - on j); an observer's pairs on the observer alone:
    # each pair's force summed onto its observer, in the pairs' order (what a dummy partner N whose row
    # is dropped gives: its sum less 0).
    if s.observed:
        near_f = collision_position.pair_force(s.near, collision_position.coefficient(
            s.near.dist, safe_radius=p.safe_radius, robot_radius=p.robot_radius), p.c2z)  # fmt: skip
        active, sensed_f = collision_velocity.pair_force(
            s.sensed, s.cone, sense_sq=p.sense_radius**2, two_r_sq=(2.0 * p.robot_radius) ** 2, c2v=p.c2v
        )
        position = sum_onto(s.near.i, near_f, n)
        velocity = sum_onto(s.sensed.i.take(active), sensed_f, n)
    else:
        position = collision_position.force(n, s.near, safe_radius=p.safe_radius, robot_radius=p.robot_radius,
                                            c2z=p.c2z)  # fmt: skip
        velocity = collision_velocity.force(n, s.sensed, s.cone, sense_radius=p.sense_radius,
                                            robot_radius=p.robot_radius, c2v=p.c2v)  # fmt: skip
    terms = {
        "formation": _formation(s, p, n),
        "collision_position": position,
        "collision_velocity": velocity,
        "tracking": -tracking.grad_z(s.z, plan.z_d, c3z=c3z) - tracking.grad_v(s.v, plan.v_d, c3v=c3v) + plan.u_d,
    }
    u = terms["formation"] + terms["collision_position"] + terms["collision_velocity"] + terms["tracking"]
    return u, terms


def crossing_input_each(snapshot: Snapshot, each: RunParams) -> tuple[Array, dict[str, Array]]:
    """Eq. (57) of a batch of runs whose parameters differ, from the batch's true-state snapshot.

    The same terms as ``crossing_input``, summed in the same order, with each run's numbers as arrays
    (``core.control.run_params.RunParams``: per robot row, or per pair from its run): every elementwise
    operation gives each run the bits of its own ``crossing_input``.
    """
    s, g = snapshot, each
    n, plan = s.z.shape[0], s.plan
    near_c = collision_position.coefficient_sq(s.near.dist, g.at(g.safe_sq, s.near.i), g.at(g.two_r_sq, s.near.i))
    mix_term = formation.grad_z_from_mixup(s.laplacian, s.mix, epsilon=g.epsilon_col, c1z=g.c1z_col)
    sensed_i = s.sensed.i
    terms = {
        "formation": -mix_term - g.c1v_col * s.mix_rate,
        "collision_position": collision_position.force_of(n, s.near, near_c, g.at(g.c2z, s.near.i)),
        "collision_velocity": collision_velocity.force_of(
            n, s.sensed, s.cone, sense_sq=g.at(g.sense_sq, sensed_i), two_r_sq=g.at(g.two_r_sq, sensed_i),
            c2v=g.at(g.c2v, sensed_i),
        ),  # fmt: skip
        "tracking": -tracking.grad_z(s.z, plan.z_d, c3z=g.c3z_col) - tracking.grad_v(s.v, plan.v_d, c3v=g.c3v_col)
        + plan.u_d,
    }  # fmt: skip
    u = terms["formation"] + terms["collision_position"] + terms["collision_velocity"] + terms["tracking"]
    return u, terms


def _formation(s: Snapshot, p: Params, n: int) -> Array:
    """-c1z sum_l (D^sc_ij - D^sc_il) - c1v sum_l ((v_ij - sigmadot_ij) - (v_il - sigmadot_il)), eqs. (20)-(22)."""
    if s.heard is None:  # the true state: L D^sc in one product, as the whole-swarm law sums it
        return -formation.grad_z_from_mixup(s.laplacian, s.mix, epsilon=p.epsilon, c1z=p.c1z) - p.c1v * s.mix_rate
    h = s.heard
    spread = sum_onto(h.observer, h.own.take(h.observer, axis=0) - h.received.take(h.neighbour, axis=0), n)
    return -p.c1z * spread - p.c1v * s.mix_rate


def d_sc(mix: Array, epsilon: float, blocked: npt.NDArray[np.bool_] | None = None) -> Array:
    """D^sc = sin(D) / cos(D)^2 of eq. (22), with D = (pi / (2 eps)) mix (eq. 17), (N, 2).

    Args:
        mix: (N, 2) mix-up entries, m.
        epsilon: eps, m.
        blocked: (N,) robots whose entries are at or beyond eps: their D^sc is 0 (they cannot compute it).
    """
    angle = formation.barrier_angle(mix, epsilon)
    if blocked is not None:
        angle = np.where(blocked[:, None], 0.0, angle)
    cos = np.cos(angle)
    return np.sin(angle) / (cos * cos)


def sum_onto(index: IndexArray, values: Array, n: int) -> Array:
    """(N, C): row i is the sum of the values (P, C) of the entries whose index is i.

    One ``bincount`` over the entries' columns flattened (entry e's column c in bin index[e] C + c): each
    bin sums its entries in their order from 0, as a ``bincount`` of one column at a time does.
    """
    columns = values.shape[1]
    bins = (index[:, None] * columns + np.arange(columns)).ravel()
    return np.bincount(bins, weights=values.ravel(), minlength=n * columns).reshape(n, columns)


# -- the barriers, shared by every snapshot ---------------------------------------------------------


def over_eps(mix: Array, epsilon: float) -> npt.NDArray[np.bool_]:
    """(N,) the robots with a mix-up entry at or beyond eps: outside the formation barrier (condition (6))."""
    return np.abs(mix).max(axis=1) >= epsilon


def check_formation(mix: Array, epsilon: float) -> None:
    """Raise BarrierError naming every robot with a mix-up entry at or beyond eps (the worst entry as value).

    Args:
        mix: (N, 2) mix-up entries, m.
        epsilon: eps, m.
    """
    if mix.size and np.abs(mix).max() >= epsilon:  # one reduction; the robots only when needed
        per_robot = np.abs(mix).max(axis=1)
        value = float(per_robot.max())
        raise BarrierError(
            "formation",
            np.flatnonzero(per_robot >= epsilon).tolist(),
            value,
            f"formation mix-up {value:.6g} m reached eps = {epsilon:g} m (condition (6))",
        )


def check_collisions(pairs: Pairs, collision_distance: float) -> None:
    """Raise BarrierError if a pair is at or below 2r: the closest pair first, then every other robot in contact.

    Args:
        pairs: pairs of robots with their distances (any that may be at or below 2r).
        collision_distance: 2r, m.
    """
    hit = pairs.dist <= collision_distance
    if hit.any():
        k = int(np.argmin(np.where(hit, pairs.dist, np.inf)))
        value = float(pairs.dist[k])
        robots = [int(pairs.i[k]), int(pairs.j[k])]
        robots += [r for r in np.unique(np.concatenate([pairs.i[hit], pairs.j[hit]])).tolist() if r not in robots]
        raise BarrierError(
            "collision",
            robots,
            value,
            f"two robots are {value:.6g} m apart, at or below 2r = {collision_distance:g} m (condition (7))",
        )
