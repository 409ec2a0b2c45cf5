"""Saturation: the input nearest to the computed one that the real robots can apply (RobotLimits)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from core.model.params import RobotLimits

Array = npt.NDArray[np.float64]


def saturate(u: Array, v: Array, limits: RobotLimits, ts: float) -> tuple[Array, npt.NDArray[np.bool_]]:
    """The input nearest to u that keeps |u| <= max_accel and, where one period allows it, |v + Ts u| <= max_speed.

    The acceleration limit is physical and always holds. The speed limit is a disc of inputs
    centred on -v / Ts (radius max_speed / Ts): where it meets the acceleration disc, the input is
    the point of their intersection nearest to u (the projection onto two convex sets: onto one
    disc if that lands in the other, else the nearer corner where the circles cross); where it
    does not (|v| > max_speed + Ts max_accel), the input brakes at max_accel straight against v,
    the command speed |v| - Ts max_accel is the nearest to max_speed one period allows, and
    ``limit_flags`` reports it as ``limit:speed``.

    Args:
        u: (N, 2) inputs, m/s^2.
        v: (N, 2) velocities, m/s.
        limits: the robots' limits.
        ts: control period, s.

    Returns:
        (clipped inputs, (N,) mask of the robots whose input was changed).
    """
    out = np.array(u, dtype=np.float64, copy=True)
    accel, speed = limits.max_accel, limits.max_speed
    if accel is not None:
        out = _into_disc(out, np.zeros_like(out), accel)
    if speed is not None:
        centre = -v / ts
        radius = speed / ts
        outside = _norm(out - centre) > radius
        if accel is None:
            out[outside] = _into_disc(out[outside], centre[outside], radius)
        elif np.any(outside):
            out[outside] = _into_both(np.asarray(u, np.float64)[outside], centre[outside], radius, accel)
    changed = np.any(out != u, axis=1)
    return out, changed


def _norm(x: Array) -> Array:
    return np.hypot(x[..., 0], x[..., 1])


def _into_disc(p: Array, centre: Array, radius: float) -> Array:
    """(M, 2) points p moved radially onto the disc |x - centre| <= radius where they lie outside."""
    gap = p - centre
    dist = _norm(gap)
    over = dist > radius
    out = p.copy()
    out[over] = centre[over] + gap[over] * (radius / dist[over])[:, None]
    return out


def _into_both(p: Array, centre: Array, radius: float, accel: float) -> Array:
    """(M, 2) nearest points to p in {|x| <= accel} and {|x - centre| <= radius}, or, where the two
    discs do not meet, the point of the first nearest to the second."""
    slack = 1.0 + 1e-12
    on_accel = _into_disc(p, np.zeros_like(p), accel)
    on_speed = _into_disc(p, centre, radius)
    d = _norm(centre)
    out = np.empty_like(p)
    done = np.zeros(p.shape[0], dtype=bool)
    ok = _norm(on_accel - centre) <= radius * slack
    out[ok], done = on_accel[ok], ok
    ok = ~done & (_norm(on_speed) <= accel * slack)
    out[ok], done = on_speed[ok], done | ok
    apart = ~done & (d >= accel + radius)
    if np.any(apart):  # no input keeps the speed: brake at max_accel towards the speed disc
        out[apart] = centre[apart] * (accel / d[apart])[:, None]
        done |= apart
    cross = ~done
    if np.any(cross):  # the nearest of the two points where the circles cross
        dc, c = d[cross], centre[cross]
        e = c / dc[:, None]
        along = (accel**2 - radius**2 + dc**2) / (2.0 * dc)
        h = np.sqrt(np.maximum(accel**2 - along**2, 0.0))
        side = np.stack([-e[:, 1], e[:, 0]], axis=1)
        base = e * along[:, None]
        first, second = base + side * h[:, None], base - side * h[:, None]
        pick = _norm(first - p[cross]) <= _norm(second - p[cross])
        out[cross] = np.where(pick[:, None], first, second)
    return out
