"""Desired representative trajectories zbar_i^d(t) of the groups, with exact derivatives.

Three interpolations (what a waypoint's time means in each):
- ``step``: the desired point is the last waypoint whose time is <= t (the first one before the
  first waypoint time); v^d = u^d = 0 everywhere. The paper runs every experiment this way. A
  waypoint's time is when the target jumps there.
- ``smooth``: a minimum-jerk (quintic) blend between consecutive waypoints, with zero velocity and
  acceleration at each waypoint; held before the first waypoint and after the last. A waypoint's
  time is when the group arrives there and stops.
- ``timed``: through every waypoint at its time without stopping, at a steady pace, at rest (zero
  velocity and acceleration) only at the first and the last: minimum-jerk quintics between the
  waypoints, velocity and acceleration continuous at each (``timed_spline``); held before the first
  waypoint and after the last. A waypoint's time is when the group passes it. Two waypoints give
  exactly ``smooth``'s blend.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import numpy.typing as npt

Interpolation = Literal["step", "smooth", "timed"]
INTERPOLATIONS: tuple[str, ...] = ("step", "smooth", "timed")


@dataclasses.dataclass(frozen=True, kw_only=True)
class DesiredPath:
    """A group's desired representative path.

    Attributes:
        interpolation: ``"step"``, ``"smooth"`` or ``"timed"``.
        times: (W,) waypoint times in s, strictly increasing.
        points: (W, 2) waypoint positions in m.
    """

    interpolation: Interpolation
    times: npt.NDArray[np.float64]
    points: npt.NDArray[np.float64]
    _spline: npt.NDArray[np.float64] | None = dataclasses.field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.interpolation not in INTERPOLATIONS:
            raise ValueError(f"path.interpolation: expected one of {INTERPOLATIONS}, got {self.interpolation!r}")
        if self.times.ndim != 1 or self.times.size == 0:
            raise ValueError("path.waypoints: at least one waypoint is needed")
        if self.points.shape != (self.times.size, 2):
            raise ValueError(f"path.waypoints: points have shape {self.points.shape}, expected ({self.times.size}, 2)")
        if np.any(np.diff(self.times) <= 0):
            raise ValueError("path.waypoints: times must be strictly increasing")
        if self.interpolation == "timed" and self.times.size > 1:
            object.__setattr__(self, "_spline", timed_spline(self.times, self.points))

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
        if self._spline is not None:
            return _piece(self._spline[k], t - self.times[k])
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


def timed_spline(times: npt.NDArray[np.float64], points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The ``timed`` path's pieces: (W - 1, 6, 2) coefficients of each segment's quintic in
    (t - t_k), lowest degree first (m, m/s, m/s^2, ...).

    At an interior waypoint the velocity and acceleration are those of the parabola through it and
    its two neighbours at their times (exact for a steady, or steadily changing, pace); at the first
    and the last both are zero. Each segment is the minimum-jerk quintic between its two waypoints'
    position, velocity and acceleration, so the path is C2 (v^d and u^d continuous and exact) and
    local: a waypoint moves the path over its two segments only, without the ringing a global spline
    spreads from the rest at the ends (a line of evenly timed waypoints is flown at its one speed
    between the first and the last segment).
    """
    h = np.diff(times)[:, None]  # (W - 1, 1) segment durations, s
    chord = np.diff(points, axis=0) / h  # (W - 1, 2) each segment's mean velocity, m/s
    v = np.zeros_like(points)
    a = np.zeros_like(points)
    if len(times) > 2:
        before, after, hb, ha = chord[:-1], chord[1:], h[:-1], h[1:]
        v[1:-1] = (ha * before + hb * after) / (hb + ha)
        a[1:-1] = 2.0 * (after - before) / (hb + ha)
    p0, p1, v0, v1, a0, a1 = points[:-1], points[1:], v[:-1], v[1:], a[:-1], a[1:]
    d = p1 - p0
    c = np.empty((len(h), 6, 2))
    c[:, 0], c[:, 1], c[:, 2] = p0, v0, 0.5 * a0
    c[:, 3] = (20.0 * d - (8.0 * v1 + 12.0 * v0) * h - (3.0 * a0 - a1) * h**2) / (2.0 * h**3)
    c[:, 4] = (-30.0 * d + (14.0 * v1 + 16.0 * v0) * h + (3.0 * a0 - 2.0 * a1) * h**2) / (2.0 * h**4)
    c[:, 5] = (12.0 * d - 6.0 * (v1 + v0) * h - (a0 - a1) * h**2) / (2.0 * h**5)
    return c


def _piece(c: npt.NDArray[np.float64], tau: float):
    """Position, velocity and acceleration of one quintic piece (6, 2) at tau = t - t_k (Horner)."""
    z = c[5]
    v = 5.0 * c[5]
    a = 20.0 * c[5]
    for n in (4, 3, 2):
        z = z * tau + c[n]
        v = v * tau + n * c[n]
        a = a * tau + n * (n - 1) * c[n]
    z = z * tau + c[1]
    v = v * tau + c[1]
    z = z * tau + c[0]
    return z, v, a
