"""Desired representative trajectories zbar_i^d(t) of the groups, with exact derivatives.

Two interpolations:
- ``step``: the desired point is the last waypoint whose time is <= t (the first one before the
  first waypoint time); v^d = u^d = 0 everywhere. The paper runs every experiment this way.
- ``smooth``: a minimum-jerk (quintic) blend between consecutive waypoints, with zero velocity and
  acceleration at each waypoint; held before the first waypoint and after the last.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import numpy.typing as npt

Interpolation = Literal["step", "smooth"]
INTERPOLATIONS: tuple[str, ...] = ("step", "smooth")


@dataclasses.dataclass(frozen=True, kw_only=True)
class DesiredPath:
    """A group's desired representative path.

    Attributes:
        interpolation: ``"step"`` or ``"smooth"``.
        times: (W,) waypoint times in s, strictly increasing.
        points: (W, 2) waypoint positions in m.
    """

    interpolation: Interpolation
    times: npt.NDArray[np.float64]
    points: npt.NDArray[np.float64]

    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"path.interpolation: expected one of {INTERPOLATIONS}, got {self.interpolation!r}")
        if self.times.ndim != 1 or self.times.size == 0:
            raise ValueError("path.waypoints: at least one waypoint is needed")
        if self.points.shape != (self.times.size, 2):
            raise ValueError(f"path.waypoints: points have shape {self.points.shape}, expected ({self.times.size}, 2)")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("path.waypoints: times must be strictly increasing")

    def evaluate(self, t: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Desired position, velocity and acceleration at time t.

        Args:
            t: time in s.

        Returns:
            (zbar_d, vbar_d, ubar_d), each of shape (2,), in m, m/s, m/s^2.
        """
        zero = np.zeros(2)
        # Index of the last waypoint at or before t (-1 when t precedes them all).
        k = int(np.searchsorted(self.times, t, side="right")) - 1
        if self.interpolation == "step" or k < 0 or k >= self.times.size - 1:
            return self.points[max(k, 0)].copy(), zero, zero.copy()
        t0, t1 = self.times[k], self.times[k + 1]
        p0, p1 = self.points[k], self.points[k + 1]
        span = t1 - t0
        tau = (t - t0) / span
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        delta = p1 - p0
        return p0 + delta * s, delta * (ds / span), delta * (dds / span**2)

    def is_static_everywhere(self) -> bool:
        """True when v^d = 0 at all times (a step path, or a single waypoint)."""
        return self.interpolation == "step" or self.times.size == 1
