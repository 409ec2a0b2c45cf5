"""The crossing forecast: which pairs of groups will meet without lanes, before any run.

The rule. Predict every group's motion as if no group interacted with another (``core.geometry.crossings``:
each group's robots follow the tracking loop at their slots, exactly what the controller does while no
collision term acts). A pair of groups is warned when, in that motion,

1. a robot of one comes inside R_safe of a robot of the other, and
2. the other group stands as a wall in its way (``wall_shift``: seen along the pair's relative velocity,
   some robot would have to move more than WALL x R_safe across its path to find a gap through the other
   group), or the pair meets faster than FAST m/s.

Then their pictures meet without lanes, and (6) is expected to break. A pair that never comes inside
R_safe is never warned; when also no relative velocity points into a velocity cone, no collision term
ever acts, the run is the prediction, and the crossing cannot break (6). A slow pair with gaps to slip
through (sparse or small groups: the paper's own crossings) is deflected by the velocity-cone term and
usually holds: not warned.

Why these two: the velocity-cone term turns a pair's relative velocity gently while the pair is far
apart, and its gain grows as c2v R_sense^4 / L^4; at 10 Hz it is unstable for pairs closer than about
0.71 m (c2v cv(L) Ts = 1). A pair clears before it gets that close when a small turn suffices (a gap
nearby) and it approaches slowly; a wall needs a turn no pair-by-pair term can give, and a fast pair
reaches the unstable range still turning.

Measured on generated crossings against full runs (``bench/lanes.py --forecast N --seed S`` prints the
confusion table; a run breaks when (6) or (7) fails or a barrier stops it). WALL and FAST were chosen on 300
crossings (seeds 1000-1299: 226 of 232 breaking crossings warned, 7 of 68 holding ones) and checked on 200
others (seeds 5000-5199: 136 of 147 warned, 92.5 %; 4 of 53 holding ones, 7.5 %). Warning on every pair that
comes inside R_safe warns every breaking crossing (232 of 232, 147 of 147) but 16 of 68 and 9 of 53 holding
ones, and the paper's own crossings (the experiment, simulations 1 and 2), which hold.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.checks import schedule, static
from core.checks.static import Flag
from core.geometry import crossings
from core.model.scenario import Scenario
from core.results.words import at_time

WALL = 1.5
"""x R_safe: a shift across the relative velocity larger than this to find a gap makes the other group a wall."""
FAST = 0.8
"""m/s: a pair whose robots come inside R_safe at a relative speed above this is expected to break anyway."""

MAX_FORECAST_GROUPS = 2000
"""groups: above this many the forecast is not made (a warning says so). The pairs of groups that come near
each other are found all at once (``core.geometry.crossings.window_pairs``), so the time grows with the
pairs that do (``bench/forecast_speed.py``: a row of 2,000 small groups in about 2 s; before, pair by pair in
Python, 300 groups took 3 s and 2,000 minutes)."""
MAX_FORECAST_PAIRS = 5000
"""pairs of groups within R_sense of each other: above this many the forecast is not made (a warning says so):
each such pair's robots are compared sample by sample."""


@dataclasses.dataclass(frozen=True)
class Forecast:
    """The forecast of one meeting of two groups.

    Attributes:
        meeting: the meeting (``core.geometry.crossings.Meeting``).
        wall: m: the largest shift across the relative velocity a robot of either group needs to find a gap
            through the other (``wall_shift``; 0 when no pair comes inside R_safe).
        speed: m/s: the groups' relative speed when a pair first comes inside R_safe (0 if none).
        breaks: the rule's verdict: (6) is expected to break.
    """

    meeting: crossings.Meeting
    wall: float
    speed: float
    breaks: bool


def _gap_shift(offsets: npt.NDArray[np.float64], radius: float) -> float:
    """The smallest |d| such that every offset is at least ``radius`` from d (the nearest gap), m."""
    if not len(offsets):
        return 0.0
    order = np.argsort(offsets)
    lo, hi = offsets[order] - radius, offsets[order] + radius
    start, end = float(lo[0]), float(hi[0])
    for a, b in zip(lo[1:].tolist(), hi[1:].tolist(), strict=True):
        if a <= end:
            end = max(end, b)
            continue
        if start < 0.0 < end:
            return min(-start, end)
        start, end = a, b
    return min(-start, end) if start < 0.0 < end else 0.0


def wall_shift(prediction: crossings.Prediction, meeting: crossings.Meeting, safe_radius: float) -> float:
    """m: how far across its relative path a robot must move to slip through the other group.

    At the predicted closest approach, each robot of one group is seen moving along the pair's relative
    velocity; the robots of the other group block the stripes within R_safe of their own lines. The shift is
    the distance from the robot's line to the nearest unblocked line, the largest over both groups' robots.
    """
    a, b = meeting.groups
    rel = meeting.relative_velocity
    speed = float(np.hypot(rel[0], rel[1]))
    if speed <= crossings.INTERACTION_SPEED:
        return 0.0
    across = np.array([-rel[1], rel[0]]) / speed
    k = int(np.searchsorted(prediction.t, meeting.contact.t_closest - 1e-9))
    z = prediction.positions(k)
    s = prediction.swarm.group_start
    ya, yb = z[s[a] : s[a + 1]] @ across, z[s[b] : s[b + 1]] @ across
    shift = max((_gap_shift(yb - y, safe_radius) for y in ya), default=0.0)
    return max(shift, max((_gap_shift(ya - y, safe_radius) for y in yb), default=0.0))


def forecast(scenario: Scenario, prediction: crossings.Prediction | None = None) -> list[Forecast]:
    """The forecast of every meeting of two groups (``crossings.meetings``), in order of first contact.

    Raises:
        ValueError: more than MAX_FORECAST_PAIRS pairs of groups come within R_sense of each other.
    """
    prediction = prediction if prediction is not None else crossings.predict(scenario)
    r_safe = scenario.params.safe_radius
    found = []
    for m in crossings.meetings(scenario, prediction, max_pairs=MAX_FORECAST_PAIRS):
        c = m.contact
        if not np.isfinite(c.t_inside):
            found.append(Forecast(m, 0.0, 0.0, False))
            continue
        k = int(np.searchsorted(prediction.t, c.t_inside - 1e-9))
        a, b = m.groups
        speed = float(np.hypot(*(prediction.velocity[a, k] - prediction.velocity[b, k])))
        wall = wall_shift(prediction, m, r_safe)
        found.append(Forecast(m, wall, speed, wall > WALL * r_safe or speed > FAST))
    return found


def picture_name(scenario: Scenario, group: int, key: int) -> str:
    """What a person calls a group's picture: a text's letters, a template's kind, else "picture k"."""
    g = scenario.groups[group]
    if not g.keys:
        return "formation"
    k = g.keys[key]
    if k.transit:
        return "lanes"
    spec = k.spec or {}
    if "text" in spec:
        return str(spec["text"].get("text", f"picture {key}"))
    if "template" in spec:
        return str(spec["template"].get("kind", f"picture {key}"))
    return f"picture {key}"


def crossing_flags(scenario: Scenario) -> list[Flag]:
    """One warning per meeting of two groups that the rule expects to break (6) (module docstring).

    Skipped (no flags) for the ORCA baseline, whose motion this does not predict; a warning says so when the
    prediction would be larger than ``core.geometry.crossings.MAX_PREDICTION_SAMPLES``.
    """
    if scenario.controller != "crossing" or len(scenario.groups) < 2:
        return []
    if len(scenario.groups) > MAX_FORECAST_GROUPS:
        why = f"{len(scenario.groups)} groups, over the limit of {MAX_FORECAST_GROUPS}"
        return [Flag("crossing", 0.0, 0.0, (), f"the crossing forecast was not made: {why}", severity="warning")]
    try:
        prediction = crossings.predict(scenario)
        forecasts = forecast(scenario, prediction)
    except ValueError as err:
        return [Flag("crossing", 0.0, 0.0, (), f"the crossing forecast was not made: {err}", severity="warning")]
    p = scenario.params
    flags = []
    for f in forecasts:
        if not f.breaks:
            continue
        c = f.meeting.contact
        a, b = f.meeting.groups
        names = scenario.groups[a].name, scenario.groups[b].name
        ka, kb = crossings.key_at(scenario, a, c.t_inside), crossings.key_at(scenario, b, c.t_inside)
        ids = tuple(prediction.swarm.robot_ids(list(c.pair)))
        why = (
            f"one group stands as a wall in the other's way: a robot would have to move {f.wall:.2g} m across to "
            "find a gap"
            if f.wall > WALL * p.safe_radius
            else f"they meet at {f.speed:.2g} m/s, over {FAST:g} m/s"
        )
        flags.append(
            Flag(
                "crossing",
                float(c.t_inside),
                float(c.t_last_interact),
                ids,
                # "around": a forecast's estimate, in whole seconds; the moments it measured to 0.1 s (at_time)
                f"{names[0]}'s {picture_name(scenario, a, ka)} meets {names[1]}'s {picture_name(scenario, b, kb)} "
                f"around {at_time(c.t_inside)} without lanes: (6) is expected to break (moving as if alone, "
                f"{' and '.join(ids)} come {c.closest:.3g} m apart at {at_time(c.t_closest)}, inside R_safe = "
                f"{p.safe_radius:g} m, and {why}); a pass-through (`massgame pass-through`) puts them "
                "in lanes",
                float(c.closest),
                severity="warning",
            )
        )
    return flags


def checks_before_run(scenario: Scenario) -> list[Flag]:
    """The static checks (``core.checks.static.static_checks``), the crossing forecast (``crossing_flags``) and the
    gain schedule's A3 check (``core.checks.schedule.schedule_flags``): what ``massgame check``, ``POST /api/check``
    and the designer's flags show before any run."""
    return static.static_checks(scenario) + crossing_flags(scenario) + schedule.schedule_flags(scenario)
