"""Trajectory tracking, eqs. (53)-(55): J_3z and J_3v."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]


def cost_z(z: Array, z_d: Array, *, c3z: float) -> float:
    """J_3z = (c3z / 2) ||z - z^d||^2, eq. (53). z, z_d: (N, 2), m."""
    err = z - z_d
    return float(0.5 * c3z * np.sum(err * err))


def grad_z(z: Array, z_d: Array, *, c3z: float) -> Array:
    """dJ_3z/dz = c3z (z - z^d), (N, 2), eq. (55)."""
    return c3z * (z - z_d)


def cost_v(v: Array, v_d: Array, *, c3v: float) -> float:
    """J_3v = (c3v / 2) ||v - v^d||^2, eq. (54). v, v_d: (N, 2), m/s."""
    err = v - v_d
    return float(0.5 * c3v * np.sum(err * err))


def grad_v(v: Array, v_d: Array, *, c3v: float) -> Array:
    """dJ_3v/dv = c3v (v - v^d), (N, 2), eq. (55)."""
    return c3v * (v - v_d)
