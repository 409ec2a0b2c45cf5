"""Barrier checks along the motion between two sampled states, not only at the samples.

A sampled controller can jump a pair of robots past each other within one control period (the
sampled distances both look safe) or push a mix-up entry past eps and back. Under a held input the
motion inside the period is known exactly: z(tau) = z + tau v + tau^2 / 2 u. These checks follow it.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.errors import BarrierError

Array = npt.NDArray[np.float64]

CHORDS = 8
"""Pieces of the relative trajectory checked for the closest approach (chords of the parabola)."""


def swept_collision(
    z: Array, v: Array, accel: Array, period: float, collision_distance: float, tree: scipy.spatial.cKDTree
) -> tuple[float, int, int, float] | None:
    """The closest approach of any pair during z(tau) = z + tau v + tau^2 / 2 accel, tau in [0, period].

    Args:
        z, v, accel: (N, 2) state at the start of the period and the held acceleration.
        period: length of the period, s.
        collision_distance: 2r, m.
        tree: k-d tree on z.

    Returns:
        (distance, i, j, tau) for the pair that comes closest, if it comes to or below 2r; else None.
    """
    if z.shape[0] < 2:
        return None
    reach = period * np.hypot(v[:, 0], v[:, 1]) + 0.5 * period**2 * np.hypot(accel[:, 0], accel[:, 1])
    radius = collision_distance + 2.0 * float(reach.max())
    found = tree.query_pairs(radius, output_type="ndarray")
    if not len(found):
        return None
    i, j = found[:, 0], found[:, 1]
    a = z[j] - z[i]
    b = v[j] - v[i]
    c = 0.5 * (accel[j] - accel[i])
    tau = np.linspace(0.0, period, CHORDS + 1)
    # Relative position at each chord end: (P, CHORDS + 1, 2).
    p = a[:, None, :] + tau[None, :, None] * b[:, None, :] + (tau**2)[None, :, None] * c[:, None, :]
    start, seg = p[:, :-1], np.diff(p, axis=1)
    seg_sq = np.sum(seg * seg, axis=2)
    s = np.clip(-np.sum(start * seg, axis=2) / np.where(seg_sq > 0, seg_sq, 1.0), 0.0, 1.0)
    closest = start + s[..., None] * seg
    dist = np.hypot(closest[..., 0], closest[..., 1])  # (P, CHORDS)
    flat = int(np.argmin(dist))
    k, piece = divmod(flat, CHORDS)
    best = float(dist[k, piece])
    if best > collision_distance:
        return None
    when = float(tau[piece] + s[k, piece] * (tau[piece + 1] - tau[piece]))
    return best, int(i[k]), int(j[k]), when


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
    candidates = [np.zeros_like(mix), np.full_like(mix, period)]
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = np.where(mix_accel != 0, -mix_rate / mix_accel, 0.0)
    candidates.append(np.clip(vertex, 0.0, period))
    taus = np.stack(candidates)  # (3, N, 2)
    values = np.abs(mix + taus * mix_rate + 0.5 * taus**2 * mix_accel)
    worst = values.max(axis=0)  # (N, 2)
    flat = int(np.argmax(worst))
    robot, axis = divmod(flat, 2)
    value = float(worst[robot, axis])
    if value < epsilon:
        return None
    which = int(np.argmax(values[:, robot, axis]))
    return value, robot, float(taus[which, robot, axis])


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
    tree: scipy.spatial.cKDTree,
) -> None:
    """Raise BarrierError if the held-input motion over the period touches a barrier.

    The error's ``value`` is the offending distance or mix-up entry, its ``tau`` the time after the
    start of the period.
    """
    hit = swept_collision(z, v, accel, period, collision_distance, tree)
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
        rate = mix_rate if mix_rate is not None else np.asarray(laplacian @ v)
        over = swept_mixup(mix, rate, np.asarray(laplacian @ accel), period, epsilon)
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
