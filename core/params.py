"""Controller parameters of Kobayashi, Endo and Matsuno (2018), Table 1."""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True, kw_only=True)
class Params:
    """Parameters of the crossing controller, eq. (57). Defaults are the paper's Table 1.

    Attributes:
        robot_radius: r, m. Each robot fits in a circle of this radius; pairs closer than 2r collide.
        safe_radius: R_safe, m. Pairs closer than this repel each other (J_2z, eq. 23).
        sense_radius: R_sense, m. Robots of other groups within this distance are avoided by
            velocity (J_2v, eq. 24).
        epsilon: eps, m. Bound on the formation mix-up index, condition (6).
        c1z: formation position gain, eq. (14).
        c1v: formation velocity gain, eq. (15).
        c2z: collision position gain, eq. (23).
        c2v: collision velocity gain, eq. (24).
        c3z: tracking position gain, eq. (53).
        c3v: tracking velocity gain, eq. (54).
        control_period: Ts, s. The robots run the controller at this period.
    """

    robot_radius: float = 0.12
    safe_radius: float = 0.36
    sense_radius: float = 10.0
    epsilon: float = 0.1
    c1z: float = 0.010
    c1v: float = 1.0
    c2z: float = 0.002e-3
    c2v: float = 0.002e-1
    c3z: float = 0.005
    c3v: float = 0.200
    control_period: float = 0.1

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"params.{field.name}: must be a positive finite number, got {value!r}")

    @property
    def collision_distance(self) -> float:
        """2r, m: the distance at or below which two robots overlap (condition (7))."""
        return 2.0 * self.robot_radius

    def radii_warning(self) -> str | None:
        """The paper's guideline 2r < R_safe < R_sense, as a warning text when it does not hold."""
        r2, safe, sense = self.collision_distance, self.safe_radius, self.sense_radius
        if r2 < safe < sense:
            return None
        return (
            f"the guideline 2r < R_safe < R_sense does not hold: 2r = {r2:g} m, "
            f"R_safe = {safe:g} m, R_sense = {sense:g} m"
        )


@dataclasses.dataclass(frozen=True, kw_only=True)
class OrcaParams:
    """Settings of the ORCA baseline (RVO2 2.0.3), the paper's Experiment 2 comparison.

    Attributes:
        neighbor_dist: m. Other robots within this distance are taken into account. The larger, the
            longer the run time; too small and the robot reacts late. Must be positive.
        max_neighbors: how many of them at most. Must be at least 1.
        time_horizon: s. ORCA's velocities are safe for this long against other robots; the larger,
            the sooner a robot responds to others, and the less freely it moves. Must be positive.
        max_speed: m/s. The preferred velocity is clipped to this, and so is ORCA's answer.
        kp: 1/s. The preferred velocity is u^d = -kp (z - z^d) + v^d (the paper: K_p = I).
    """

    neighbor_dist: float = 1.5
    max_neighbors: int = 10
    time_horizon: float = 2.0
    max_speed: float = 0.5
    kp: float = 1.0

    def __post_init__(self) -> None:
        for name in ("neighbor_dist", "time_horizon", "max_speed", "kp"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"orca.{name}: must be a positive finite number, got {value!r}")
        if not isinstance(self.max_neighbors, int) or self.max_neighbors < 1:
            raise ValueError(f"orca.max_neighbors: must be an integer >= 1, got {self.max_neighbors!r}")


@dataclasses.dataclass(frozen=True, kw_only=True)
class RobotLimits:
    """What the real robots can do; commands beyond it are flagged, or clipped with ``saturate``.

    Attributes:
        max_speed: m/s, on the velocity command v + Ts u (None: no limit).
        max_accel: m/s^2, on the input u (None: no limit).
        max_jerk: m/s^3, on (u[k] - u[k-1]) / Ts (None: no limit; flagged only, never clipped).
        saturate: clip every command to max_speed and max_accel in the simulation itself, so the run
            shows what the real robots would do.
    """

    max_speed: float | None = None
    max_accel: float | None = None
    max_jerk: float | None = None
    saturate: bool = False

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "max_jerk"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0):
                raise ValueError(f"robot.{name}: must be a positive finite number or null, got {value!r}")

    @property
    def any(self) -> bool:
        return any(v is not None for v in (self.max_speed, self.max_accel, self.max_jerk))
