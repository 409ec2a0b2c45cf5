"""Collision avoidance on velocities, eqs. (24), (33)-(52): J_2v, active inside the R_safe cone.

N^v_ij holds the robots of OTHER groups closer than R_sense. For a pair, with d = z_kl - z_ij and
the relative velocity v_ij,kl = v_ij - v_kl, the term is active when the angle alpha between d and
v_ij,kl is below beta = arcsin(R_safe / L) (pi/2 inside R_safe), i.e. the relative velocity points
into the cone of the R_safe circle around robot kl. v^pref is the projection of v_ij,kl onto the
nearer of the cone's two tangent directions theta+- = atan2(d) +- beta (eqs. 35, 36, 39).

Computed once per unordered pair (i < j) and scattered to both robots. The tangent directions are
built by rotating d / L by +-beta, which is the paper's (cos theta+-, sin theta+-); written this way,
swapping the pair (d -> -d, v -> -v) flips them exactly and leaves the choice unchanged, so the
reciprocity v^pref_kl,ij = -v^pref_ij,kl of eq. (48) holds to the last bit, ties included.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.geometry.neighbors import Pairs, scatter_pair_force

Array = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Cone:
    """The velocity-cone geometry of P pairs.

    Attributes:
        active: (P,) alpha < beta and v_ij,kl != 0 (the pair is in the active set).
        tangent: (P, 2) unit direction of the chosen tangent, theta^pref (v+ on a tie).
        rel_vel: (P, 2) v_i - v_j, m/s.
    """

    active: npt.NDArray[np.bool_]
    tangent: Array
    rel_vel: Array


def cone(d: Array, dist: Array, rel_vel: Array, *, safe_radius: float | Array) -> Cone:
    """Active set and tangent choice of eqs. (35)-(39).

    Args:
        d: (P, 2) z_j - z_i, m.
        dist: (P,) ||d||, m.
        rel_vel: (P, 2) v_i - v_j, m/s.
        safe_radius: R_safe, m: a number, or (P,) one per pair (a batch's runs' own).

    Returns:
        The cone geometry of each pair. Only approaching pairs (d . v > 0) can be active, so the
        tangent is computed for them alone and left zero for the others.
    """
    if not len(dist):
        return Cone(active=np.zeros(0, dtype=bool), tangent=np.zeros_like(d), rel_vel=rel_vel)
    dx, dy, vx, vy = d[:, 0], d[:, 1], rel_vel[:, 0], rel_vel[:, 1]
    dot = dx * vx + dy * vy
    positive = dot > 0.0
    every = bool(positive.all())  # the controller passes approaching pairs only
    if every:
        dx_a, dy_a, vx_a, vy_a, dist_a, dot_a = dx, dy, vx, vy, dist, dot
    else:
        approaching = positive.nonzero()[0]
        if not approaching.size:
            return Cone(active=np.zeros(len(dist), dtype=bool), tangent=np.zeros_like(d), rel_vel=rel_vel)
        d_a, v_a = d.take(approaching, axis=0), rel_vel.take(approaching, axis=0)
        dx_a, dy_a, vx_a, vy_a = d_a[:, 0], d_a[:, 1], v_a[:, 0], v_a[:, 1]
        dist_a, dot_a = dist[approaching], dot[approaching]
        safe_radius = _at(safe_radius, approaching)
    sin_beta, cos_beta = beta(dist_a, safe_radius)
    cross = dx_a * vy_a - dy_a * vx_a
    inside = in_cone(dot_a, dist_a, cos_beta, vx_a, vy_a)
    unit_x, unit_y = dx_a / dist_a, dy_a / dist_a
    # e+- = R(+-beta) d / L; p+- = e+- . v; v+- = p+- e+-; ||v - v+-||^2 = |v|^2 - p+-^2.
    p_plus = (cos_beta * dot_a + sin_beta * cross) / dist_a
    p_minus = (cos_beta * dot_a - sin_beta * cross) / dist_a
    sign = np.where(p_plus * p_plus >= p_minus * p_minus, 1.0, -1.0)
    if every:
        active = inside
        tangent = np.empty_like(d)
        rows = slice(None)
    else:
        active = np.zeros(len(dist), dtype=bool)
        active[approaching] = inside
        tangent = np.zeros_like(d)
        rows = approaching
    tangent[rows, 0] = cos_beta * unit_x - sign * sin_beta * unit_y
    tangent[rows, 1] = sign * sin_beta * unit_x + cos_beta * unit_y
    return Cone(active=active, tangent=tangent, rel_vel=rel_vel)


def beta(dist: Array, safe_radius: float | Array) -> tuple[Array, Array]:
    """(sin(beta), cos(beta)) of each pair, beta = arcsin(R_safe / L) outside R_safe, pi/2 inside (eq. 36)."""
    # R_safe / L outside R_safe, 1 inside (R_safe / R_safe is 1 exactly).
    sin_beta = safe_radius / np.maximum(dist, safe_radius)
    return sin_beta, np.sqrt(np.maximum(0.0, 1.0 - sin_beta * sin_beta))


def in_cone(dot: Array, dist: Array, cos_beta: Array, vx: Array, vy: Array) -> npt.NDArray[np.bool_]:
    """(P,) alpha < beta and v_ij,kl != 0: the active test of ``cone`` from d . v, L, cos(beta) and v_ij,kl."""
    speed = np.hypot(vx, vy)
    # alpha < beta  <=>  cos(alpha) > cos(beta), both angles in [0, pi]; v = 0 is inactive.
    return (speed > 0.0) & (dot > cos_beta * dist * speed)


def inside(dist: Array, dot: Array, vx: Array, vy: Array, safe_radius: float | Array) -> npt.NDArray[np.bool_]:
    """(P,) ``cone``'s active test alone (no tangents), for pairs with d . v = ``dot``: the same numbers."""
    return in_cone(dot, dist, beta(dist, safe_radius)[1], vx, vy)


def preferred_velocity(geometry: Cone) -> Array:
    """v^pref = C_2(theta^pref) v_ij,kl, (P, 2), eqs. (35), (42)-(43)."""
    along = np.sum(geometry.tangent * geometry.rel_vel, axis=1)
    return along[:, None] * geometry.tangent


def coefficient(dist: Array, *, sense_radius: float, robot_radius: float) -> Array:
    """c^v of eq. (52): (R_sense^2 - L^2)^2 / (L^2 - (2r)^2)^2, (P,)."""
    return coefficient_sq(dist, sense_radius**2, (2.0 * robot_radius) ** 2)


def coefficient_sq(dist: Array, sense_sq: float | Array, two_r_sq: float | Array) -> Array:
    """c^v of eq. (52) from R_sense^2 and (2r)^2: numbers, or (P,) arrays (each pair's run's own, in a batch)."""
    dist_sq = dist * dist
    return (sense_sq - dist_sq) ** 2 / (dist_sq - two_r_sq) ** 2


def cost(pairs: Pairs, geometry: Cone, *, sense_radius: float, robot_radius: float, c2v: float) -> float:
    """J_2v = c2v sum over ordered active pairs of (1/4) c^v ||v_ij,kl - v^pref||^2, eq. (41).

    Each unordered pair counts twice (G^v_ij,kl = G^v_kl,ij, eq. 49). The active set and the
    tangent choice are those of ``geometry`` (held fixed, as in the gradient).
    """
    residual = geometry.rel_vel - preferred_velocity(geometry)
    c = coefficient(pairs.dist, sense_radius=sense_radius, robot_radius=robot_radius)
    return float(0.5 * c2v * np.sum((c * np.sum(residual * residual, axis=1))[geometry.active]))


def force(n: int, pairs: Pairs, geometry: Cone, *, sense_radius: float, robot_radius: float, c2v: float) -> Array:
    """-dJ_2v/dv, (N, 2): - c2v sum_{kl in active N^v_ij} c^v (v_ij,kl - v^pref_ij,kl), eq. (51).

    Args:
        n: number of robots.
        pairs: cross-group pairs with L < R_sense, all with L > 2r.
        geometry: their cone, from ``cone``.
    """
    return force_of(n, pairs, geometry, sense_sq=sense_radius**2, two_r_sq=(2.0 * robot_radius) ** 2, c2v=c2v)


def force_of(
    n: int, pairs: Pairs, geometry: Cone, *, sense_sq: float | Array, two_r_sq: float | Array, c2v: float | Array
) -> Array:
    """Eq. (51) from R_sense^2, (2r)^2 and c2v: numbers, or (P,) arrays one per pair (a batch's runs' own)."""
    active, force_on_i = pair_force(pairs, geometry, sense_sq=sense_sq, two_r_sq=two_r_sq, c2v=c2v)
    return scatter_pair_force(n, pairs.select(active), force_on_i)


def pair_force(
    pairs: Pairs, geometry: Cone, *, sense_sq: float | Array, two_r_sq: float | Array, c2v: float | Array
) -> tuple[npt.NDArray[np.int64], Array]:
    """(the active pairs' indices, (A, 2) the force of eq. (51) each exerts on its robot i)."""
    active = geometry.active.nonzero()[0]
    tangent = geometry.tangent.take(active, axis=0)
    rel_vel = geometry.rel_vel.take(active, axis=0)
    along = tangent[:, 0] * rel_vel[:, 0] + tangent[:, 1] * rel_vel[:, 1]
    residual = rel_vel - along[:, None] * tangent  # v_ij,kl - v^pref on the active pairs alone
    c = coefficient_sq(pairs.dist[active], _at(sense_sq, active), _at(two_r_sq, active))
    return active, -(_at(c2v, active) * c)[:, None] * residual


def _at(value: float | Array, keep: npt.NDArray[np.int64]) -> float | Array:
    """A number as it is; a per-pair array at the pairs kept."""
    return value[keep] if isinstance(value, np.ndarray) else value


def grad(n: int, pairs: Pairs, geometry: Cone, *, sense_radius: float, robot_radius: float, c2v: float) -> Array:
    """dJ_2v/dv with the active set held fixed, (N, 2), eq. (51)."""
    return -force(n, pairs, geometry, sense_radius=sense_radius, robot_radius=robot_radius, c2v=c2v)
