"""Controller parameters of Kobayashi, Endo and Matsuno (2018), Table 1, and the other settings.

Each setting is declared once, here, with ``setting()``: its default, its unit and meaning, and its
``Rule`` (the range it must be in). The dataclass checks the rule in ``__post_init__`` through
``check_settings``, and the scenario file's schema (``core.files.scenario_file.settings_model``) is
built from the same fields, so a default or a range cannot differ between a file and the Python
API. New settings (a later file format's included) are declared the same way.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any


@dataclasses.dataclass(frozen=True, kw_only=True)
class Rule:
    """The range of one setting.

    Attributes:
        gt: the value must be greater than this (None: no lower bound of this kind).
        ge: the value must be at least this.
        le: the value must be at most this.
        integer: the value is an integer (else a finite number).
        nullable: None is allowed (a limit that is not set).
        choices: the value is one of these (a name, such as an integration method).
        boolean: the value is true or false (nothing else, not 0 or 1).
    """

    gt: float | None = None
    ge: float | None = None
    le: float | None = None
    integer: bool = False
    nullable: bool = False
    choices: tuple[str, ...] | None = None
    boolean: bool = False

    def describe(self) -> str:
        if self.boolean:
            return "true or false"
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        kind = "an integer" if self.integer else "a finite number"
        if self.gt == 0 and self.ge is None and self.le is None:
            kind = "a positive integer" if self.integer else "a positive finite number"
        elif self.ge is not None and self.le is not None:
            kind += f" from {self.ge:g} to {self.le:g}"
        elif self.gt is not None or self.ge is not None or self.le is not None:
            bounds = ((">", self.gt), (">=", self.ge), ("<=", self.le))
            kind += " " + " and ".join(f"{op} {bound:g}" for op, bound in bounds if bound is not None)
        return kind + (" or null" if self.nullable else "")

    def problem(self, value: Any) -> str | None:
        """Why ``value`` breaks the rule, or None."""
        if value is None and self.nullable:
            return None
        if self.boolean:
            return None if isinstance(value, bool) else f"must be {self.describe()}, got {value!r}"
        if self.choices is not None:
            return None if value in self.choices else f"must be {self.describe()}, got {value!r}"
        ok_type = isinstance(value, int) if self.integer else isinstance(value, (int, float))
        ok = (
            ok_type
            and not isinstance(value, bool)
            and math.isfinite(value)
            and (self.gt is None or value > self.gt)
            and (self.ge is None or value >= self.ge)
            and (self.le is None or value <= self.le)
        )
        return None if ok else f"must be {self.describe()}, got {value!r}"


POSITIVE = Rule(gt=0)
POSITIVE_OR_NONE = Rule(gt=0, nullable=True)
BOOLEAN = Rule(boolean=True)


def setting(default: Any, doc: str, rule: Rule = POSITIVE) -> Any:
    """A dataclass field with its meaning (unit first: ``"m: ..."``) and its range (``Rule``)."""
    return dataclasses.field(default=default, metadata={"doc": doc, "rule": rule})


def check_settings(obj: Any, section: str) -> None:
    """Raise ValueError naming ``section.field`` and the bad value for the first field that breaks its rule."""
    for field in dataclasses.fields(obj):
        if "rule" not in field.metadata:  # an array or a record, not a setting
            continue
        problem = field.metadata["rule"].problem(getattr(obj, field.name))
        if problem is not None:
            raise ValueError(f"{section}.{field.name}: {problem}")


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

    robot_radius: float = setting(0.12, "r, m")
    safe_radius: float = setting(0.36, "R_safe, m")
    sense_radius: float = setting(10.0, "R_sense, m")
    epsilon: float = setting(0.1, "eps, m: bound on the formation mix-up (6)")
    c1z: float = setting(0.010, "formation position gain, eq. (14)")
    c1v: float = setting(1.0, "formation velocity gain, eq. (15)")
    c2z: float = setting(0.002e-3, "collision position gain, eq. (23)")
    c2v: float = setting(0.002e-1, "collision velocity gain, eq. (24)")
    c3z: float = setting(0.005, "tracking position gain, eq. (53)")
    c3v: float = setting(0.200, "tracking velocity gain, eq. (54)")
    control_period: float = setting(0.1, "Ts, s")

    def __post_init__(self) -> None:
        check_settings(self, "params")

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
class GainSchedule:
    """The tracking gain schedule (an extension beyond the paper, ``core.control.schedule``): opt-in per scenario.

    Each robot uses Table 1's tracking gains (``Params.c3z``, ``Params.c3v``) while it senses a robot of
    another group within R_sense, and these stronger arrival gains otherwise, blended over ``blend_s``.

    Attributes:
        arrival_c3z: 1/s^2: the tracking position gain of a robot that senses no other group.
        arrival_c3v: 1/s: the tracking velocity gain of a robot that senses no other group.
        blend_s: s: the blend from Table 1's gains to the arrival gains takes this long (back: a tenth of it).
    """

    arrival_c3z: float = setting(0.05, "1/s^2: tracking position gain while the robot senses no other group")
    arrival_c3v: float = setting(0.6, "1/s: tracking velocity gain while the robot senses no other group")
    blend_s: float = setting(10.0, "s: the blend up to the arrival gains lasts this long (down: a tenth of it)")

    def __post_init__(self) -> None:
        check_settings(self, "gain_schedule")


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

    neighbor_dist: float = setting(1.5, "m: robots within this distance are considered")
    max_neighbors: int = setting(10, "robots considered at most", Rule(ge=1, le=1000, integer=True))
    time_horizon: float = setting(2.0, "s: velocities are collision-free for this long")
    max_speed: float = setting(0.5, "m/s")
    kp: float = setting(1.0, "1/s: preferred velocity -kp (z - z^d) + v^d")

    def __post_init__(self) -> None:
        check_settings(self, "orca")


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

    max_speed: float | None = setting(None, "m/s, on the velocity command", POSITIVE_OR_NONE)
    max_accel: float | None = setting(None, "m/s^2, on the input", POSITIVE_OR_NONE)
    max_jerk: float | None = setting(None, "m/s^3, flagged only", POSITIVE_OR_NONE)
    saturate: bool = setting(False, "clip commands to max_speed and max_accel in the simulation", BOOLEAN)

    def __post_init__(self) -> None:
        check_settings(self, "robot")

    @property
    def any(self) -> bool:
        return any(v is not None for v in (self.max_speed, self.max_accel, self.max_jerk))
