"""Barrier checks along the motion between two sampled states, not only at the samples.

A sampled controller can jump a pair of robots past each other within one control period (the
sampled distances both look safe) or push a mix-up entry past eps and back. Under a held input the
motion inside the period is known exactly: z(tau) = z + tau v + tau^2 / 2 u. These checks follow it
exactly: the closest approach of every pair near enough to meet (the minimum of a quartic, through
the roots of its cubic derivative) and the largest mix-up entry (the vertex of a parabola).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.errors import BarrierError
from core.geometry import sparse_product

Array = npt.NDArray[np.float64]

NEWTON_STEPS = 3
"""Newton steps that polish each closed-form root of the cubic (they are kept only where they help)."""


def closest_approach(a: Array, b: Array, c: Array, period: float) -> tuple[Array, Array]:
    """The exact minimum of ||a + tau b + tau^2 c|| over tau in [0, period], pair by pair.

    The squared distance is a quartic in tau; its minimum over the period is at an end or at a real
    root of its derivative, the cubic 2 c.c tau^3 + 3 b.c tau^2 + (2 a.c + b.b) tau + a.b. The roots
    come in closed form (Cardano, or the trigonometric form when all three are real), vectorised
    over pairs; the roots of the cubic without its leading term and of the linear part join them, so
    that a nearly vanishing c.c (pairs with almost the same acceleration) loses no root, and a few
    Newton steps polish every candidate. Each candidate is a time inside the period at which the
    distance is evaluated exactly, so no candidate can report a distance below the true one.

    Args:
        a: (P, 2) relative positions at tau = 0, m.
        b: (P, 2) relative velocities, m/s.
        c: (P, 2) half the relative accelerations, m/s^2.
        period: length of the period, s (> 0).

    Returns:
        ((P,) minimum distances in m, (P,) times tau of the minimum in s).
    """
    # In s = tau / period the coefficients share one scale (metres).
    b = b * period
    c = c * period**2
    k3 = 2.0 * np.sum(c * c, axis=1)
    k2 = 3.0 * np.sum(b * c, axis=1)
    k1 = 2.0 * np.sum(a * c, axis=1) + np.sum(b * b, axis=1)
    k0 = np.sum(a * b, axis=1)
    candidates = np.concatenate(
        [np.zeros((a.shape[0], 1)), np.ones((a.shape[0], 1)), _cubic_roots(k3, k2, k1, k0),
         _quadratic_roots(k2, k1, k0), _linear_root(k1, k0)[:, None]],
        axis=1,
    )  # fmt: skip
    s = np.clip(np.nan_to_num(candidates, nan=0.0, posinf=0.0, neginf=0.0), 0.0, 1.0)
    for _ in range(NEWTON_STEPS):
        g = ((k3[:, None] * s + k2[:, None]) * s + k1[:, None]) * s + k0[:, None]
        dg = (3.0 * k3[:, None] * s + 2.0 * k2[:, None]) * s + k1[:, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.clip(s - g / dg, 0.0, 1.0)
        g_step = ((k3[:, None] * step + k2[:, None]) * step + k1[:, None]) * step + k0[:, None]
        better = np.isfinite(step) & (np.abs(g_step) < np.abs(g))
        s = np.where(better, step, s)
    # Both the polished and the unpolished candidates are times in the period: keep the closest.
    s = np.concatenate([s, np.clip(np.nan_to_num(candidates, nan=0.0), 0.0, 1.0)], axis=1)
    p = a[:, None, :] + s[..., None] * b[:, None, :] + (s * s)[..., None] * c[:, None, :]
    dist = np.hypot(p[..., 0], p[..., 1])
    best = np.argmin(dist, axis=1)
    rows = np.arange(a.shape[0])
    return dist[rows, best], s[rows, best] * period


def _linear_root(k1: Array, k0: Array) -> Array:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(k1 != 0, -k0 / k1, np.nan)


def _quadratic_roots(k2: Array, k1: Array, k0: Array) -> Array:
    """(P, 2) real roots of k2 s^2 + k1 s + k0 (nan where none), in the cancellation-free form."""
    disc = k1 * k1 - 4.0 * k2 * k0
    with np.errstate(divide="ignore", invalid="ignore"):
        q = -0.5 * (k1 + np.copysign(np.sqrt(np.where(disc >= 0, disc, np.nan)), k1))
        return np.stack([np.where(k2 != 0, q / k2, np.nan), np.where(q != 0, k0 / q, np.nan)], axis=1)


def _cubic_roots(k3: Array, k2: Array, k1: Array, k0: Array) -> Array:
    """(P, 3) real roots of k3 s^3 + k2 s^2 + k1 s + k0 (nan where fewer, or where k3 = 0)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        bb, cc, dd = k2 / k3, k1 / k3, k0 / k3
        shift = bb / 3.0
        p = cc - bb * bb / 3.0
        q = 2.0 * bb**3 / 27.0 - bb * cc / 3.0 + dd
        disc = (q / 2.0) ** 2 + (p / 3.0) ** 3
        # One real root (disc >= 0): Cardano.
        root = np.sqrt(np.where(disc >= 0, disc, np.nan))
        one = np.cbrt(-q / 2.0 + root) + np.cbrt(-q / 2.0 - root) - shift
        # Three real roots (disc < 0, so p < 0): the trigonometric form.
        m = 2.0 * np.sqrt(np.where(disc < 0, -p / 3.0, np.nan))
        arg = np.clip(3.0 * q / (p * m), -1.0, 1.0)
        phi = np.arccos(arg) / 3.0
        three = [m * np.cos(phi - 2.0 * np.pi * j / 3.0) - shift for j in range(3)]
        single = disc >= 0
        out = np.stack(
            [np.where(single, one, three[0]), np.where(single, np.nan, three[1]), np.where(single, np.nan, three[2])],
            axis=1,
        )
        return np.where((k3 != 0)[:, None], out, np.nan)


def swept_collision(
    z: Array, v: Array, accel: Array, period: float, collision_distance: float,
    tree: scipy.spatial.cKDTree | None, closest: float = 0.0,
) -> tuple[float, int, int, float] | None:  # fmt: skip
    """The closest approach of any pair during z(tau) = z + tau v + tau^2 / 2 accel, tau in [0, period].

    Exact (``closest_approach``): under a held input each pair's relative position is a quadratic
    in tau. With accel = 0 it is the closest approach along the straight chord from z to
    z + period v (the RK4 sub-steps use it so).

    Args:
        z, v, accel: (N, 2) state at the start of the period and the held acceleration.
        period: length of the period, s.
        collision_distance: 2r, m.
        tree: k-d tree on z; None: built here if the search is made (a small swarm's controller builds none).
        closest: the distance of the closest pair at z (m), if known (the controller's): when the
            search radius is below it, no pair can reach 2r and no search is made.

    Returns:
        (distance, i, j, tau) for the pair that comes closest, if it comes to or below 2r; else None.
    """
    if z.shape[0] < 2:
        return None
    reach = period * np.hypot(v[:, 0], v[:, 1]) + 0.5 * period**2 * np.hypot(accel[:, 0], accel[:, 1])
    radius = collision_distance + 2.0 * float(reach.max())
    if radius < closest * (1.0 - 1e-9):  # the search would find no pair (margin: the tree's own rounding)
        return None
    if tree is None:
        tree = scipy.spatial.cKDTree(z)
    found = tree.query_pairs(radius, output_type="ndarray")
    if not len(found):
        return None
    i, j = found[:, 0], found[:, 1]
    dist, when = closest_approach(z[j] - z[i], v[j] - v[i], 0.5 * (accel[j] - accel[i]), period)
    k = int(np.argmin(dist))
    if dist[k] > collision_distance:
        return None
    return float(dist[k]), int(i[k]), int(j[k]), float(when[k])


def swept_mixup(
    mix: Array, mix_rate: Array, mix_accel: Array, period: float, epsilon: float
) -> tuple[float, int, float] | None:
    """The largest mix-up entry along m(tau) = m + tau m' + tau^2 / 2 m'', tau in [0, period] (exact).

    Args:
        mix: (N, 2) L'(z - sigma) at the start of the period.
        mix_rate: (N, 2) L' v.
        mix_accel: (N, 2) L' u.
        period: s.
        epsilon: eps, m.

    Returns:
        (entry, robot, tau) of the largest |entry| if it reaches eps inside the period; else None.
    """
    # |m + tau m' + tau^2/2 m''| <= |m| + T |m'| + T^2/2 |m''| on [0, T]: when that bound, with a margin far
    # above the rounding of either side, is below eps everywhere, no candidate can reach eps (the usual
    # period, in a few array operations instead of the candidates' dozen).
    if mix.size:
        bound = np.abs(mix) + period * np.abs(mix_rate) + (0.5 * period * period) * np.abs(mix_accel)
        if bound.max() * (1.0 + 1e-9) < epsilon:
            return None
    taus, values = swept_mixup_values(mix, mix_rate, mix_accel, period)
    worst = values.max(axis=0)  # (N, 2)
    flat = int(np.argmax(worst))
    robot, axis = divmod(flat, 2)
    value = float(worst[robot, axis])
    if value < epsilon:
        return None
    which = int(np.argmax(values[:, robot, axis]))
    return value, robot, float(taus[which, robot, axis])


def swept_mixup_values(mix: Array, mix_rate: Array, mix_accel: Array, period: float) -> tuple[Array, Array]:
    """(3, N, 2) the candidate times of each entry's largest |value| in the period (its ends and the
    parabola's vertex) and the |value| at each, entry by entry (a batch of runs screens them at once)."""
    candidates = [np.zeros_like(mix), np.full_like(mix, period)]
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(mix_accel != 0, -mix_rate / mix_accel, 0.0)
    candidates.append(np.clip(vertex, 0.0, period))
    taus = np.stack(candidates)  # (3, N, 2)
    return taus, np.abs(mix + taus * mix_rate + 0.5 * taus**2 * mix_accel)


def swept_mixup_morphing(
    mix: Array,
    v: Array,
    accel: Array,
    sigma_now: Array,
    pieces: list[tuple[float, float, Array]],
    laplacian,
    epsilon: float,
) -> tuple[float, int, float] | None:
    """The largest mix-up entry over a period in which the formation moves, exactly.

    m(tau) = L'(z + tau v + tau^2 / 2 accel - sigma(t + tau)) with sigma a quintic (or constant) in
    tau on each piece (``core.geometry.storyboard.Formation.pieces``): a polynomial of degree 5 per entry.
    A bound (the sum of |coefficient| tau_end^i) clears almost every entry at once; an entry it does
    not clear is maximised exactly, at the ends of its piece and the real roots of its derivative.

    Args:
        mix: (N, 2) L'(z - sigma(t)) at the start of the period.
        v, accel: (N, 2) velocities and the held acceleration.
        sigma_now: (N, 2) sigma(t).
        pieces: [(tau_start, tau_end, (6, N, 2) coefficients of sigma(t + tau) in tau)].
        laplacian: (N, N) L'.
        epsilon: eps, m.

    Returns:
        (entry, robot, tau) of the largest |entry| if it reaches eps inside the period; else None.
    """
    worst: tuple[float, int, float] | None = None
    for lo, hi, coef in pieces:
        # Coefficients of m(tau) in tau, (6, N, 2), from one sparse product of 12 columns.
        rhs = np.concatenate([sigma_now - coef[0], v - coef[1], 0.5 * accel - coef[2], -coef[3], -coef[4], -coef[5]],
                             axis=1)  # fmt: skip
        prod = np.asarray(laplacian @ rhs)  # (N, 12): coefficient i of entry (robot, axis) at [robot, 2 i + axis]
        prod[:, :2] += mix
        bound = np.abs(prod[:, :2])
        for i in range(1, 6):
            bound += np.abs(prod[:, 2 * i : 2 * i + 2]) * hi**i
        for robot, axis in zip(*np.nonzero(bound >= epsilon), strict=True):
            c = prod[robot, axis::2]
            deriv = np.polynomial.polynomial.polyder(c)
            taus = [lo, hi]
            if np.any(deriv):
                roots = np.polynomial.polynomial.polyroots(np.trim_zeros(deriv, "b"))
                taus += [float(r.real) for r in roots if abs(r.imag) < 1e-9 and lo <= r.real <= hi]
            values = np.abs(np.polynomial.polynomial.polyval(np.array(taus), c))
            k = int(np.argmax(values))
            if values[k] >= epsilon and (worst is None or values[k] > worst[0]):
                worst = (float(values[k]), int(robot), float(taus[k]))
    return worst


def swept_mixup_moving(mix, mix_rate, v, accel, period, laplacian, epsilon, formation, t):
    """The swept mix-up with sigma's motion: a cheap sound test first, the exact one when it may hit.

    Within one phase sigma(t + tau) = sigma + tau sigmadot + tau^2 / 2 sigmaddot + R(tau) with
    |R| <= tau^3 / 6 times the bound of the third derivative (sigmaddot is Lipschitz), so each entry
    of L' R is within 2 max-degree times that: the quadratic with L'(v - sigmadot) and
    L'(u - sigmaddot) against eps minus this margin clears the period, or the exact polynomial
    check (``swept_mixup_morphing``) decides, and names the entry and the time.
    """
    if formation.within_one_phase(t, period):
        _, sigma_dot, sigma_ddot = formation(t)
        rate = mix_rate if mix_rate is not None else np.asarray(laplacian @ (v - sigma_dot))
        degree = float(laplacian.diagonal().max(initial=0.0))
        margin = 2.0 * degree * period**3 / 6.0 * formation.third_derivative_bound(t)
        if margin < epsilon and swept_mixup(mix, rate, np.asarray(laplacian @ (accel - sigma_ddot)), period,
                                            epsilon - margin) is None:  # fmt: skip
            return None
    return swept_mixup_morphing(mix, v, accel, formation(t)[0], formation.pieces(t, period), laplacian, epsilon)


def check_period(
    z: Array,
    v: Array,
    accel: Array,
    period: float,
    *,
    collision_distance: float,
    mix: Array | None,
    laplacian,
    mix_rate: Array | None = None,
    epsilon: float,
    tree: scipy.spatial.cKDTree | None,
    formation=None,
    t: float = 0.0,
    closest: float = 0.0,
) -> None:
    """Raise BarrierError if the held-input motion over the period touches a barrier.

    The error's ``value`` is the offending distance or mix-up entry, its ``tau`` the time after the
    start of the period. With a ``formation`` (``core.geometry.storyboard.Formation``) that moves within
    [t, t + period], the mix-up follows sigma's own motion in the period (``swept_mixup_morphing``);
    ``mix`` and ``mix_rate`` are then L'(z - sigma(t)) and L'(v - sigmadot(t)). ``closest``: the
    distance of the closest pair at z, if known (m).
    """
    hit = swept_collision(z, v, accel, period, collision_distance, tree, closest)
    if hit is not None:
        dist, i, j, tau = hit
        err = BarrierError(
            "collision",
            [i, j],
            dist,
            f"two robots come {dist:.6g} m apart between control steps, at or below 2r = {collision_distance:g} m "
            f"(condition (7))",
            tau,
        )
        raise err
    if mix is not None:
        if formation is not None and formation.moving_within(t, period):
            over = swept_mixup_moving(mix, mix_rate, v, accel, period, laplacian, epsilon, formation, t)
        else:
            rate = mix_rate if mix_rate is not None else sparse_product.matmul(laplacian, v)
            over = swept_mixup(mix, rate, sparse_product.matmul(laplacian, accel), period, epsilon)
        if over is not None:
            value, robot, tau = over
            err = BarrierError(
                "formation",
                [robot],
                value,
                f"formation mix-up reaches {value:.6g} m between control steps, eps = {epsilon:g} m (condition (6))",
                tau,
            )
            raise err
