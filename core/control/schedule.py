"""The tracking gain schedule: Table 1's gains near another group, stronger arrival gains elsewhere.

An extension beyond the paper (``docs/theory.md``, "Beyond the paper"), opt-in per scenario
(``core.model.params.GainSchedule``). With Table 1's c3z = 0.005, c3v = 0.2 the tracking poles of a
group's centre are -0.029 and -0.171 1/s (a 34 s time constant): a picture after a crossing or a
long step is late. The schedule keeps a blend w_i in [0, 1] per robot, updated once per control
period from what robot i senses alone (a distributed rule):

- while robot i senses no robot of another group within R_sense, w_i rises by Ts / blend_s;
- while it senses one, w_i falls by Ts / (DROP_FRACTION blend_s): over a tenth of the blend.

Its gains are c3 = c3_table1 + s(w_i) (c3_arrival - c3_table1), s(w) = 3 w^2 - 2 w^3 a smooth step,
so u changes by at most 1.5 (Ts / blend time) (c3_arrival - c3_table1) |error| in one period: it stays
continuous (no jump). Why fall over a tenth and not at once: at once is a jump of u by
(c3_arrival - c3_table1) |error| in one period, as large as the tracking input itself; a tenth of the
default 10 s is 1 s, in which two robots first sensing each other at R_sense = 10 m would have to
close 9.64 m (relative speed above 9.6 m/s) to come within R_safe before their gains are back at
Table 1's. The Theorem 1 argument needs the gains at Table 1's (no rise) wherever a robot has
cross-group terms; a fall only lowers V.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.control.law import Plan
from core.geometry.neighbors import cross_group_index_pairs
from core.model.params import GainSchedule, Params

Array = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

DROP_FRACTION = 0.1
"""The fall of w_i back to Table 1's gains lasts this fraction of ``blend_s`` (0: at once, a jump in u)."""


def smooth_step(w: Array) -> Array:
    """s(w) = 3 w^2 - 2 w^3 on [0, 1]: s(0) = 0, s(1) = 1, s'(0) = s'(1) = 0, |s'| <= 1.5."""
    return w * w * (3.0 - 2.0 * w)


def senses_other_group(z: Array, group_start: npt.NDArray[np.int64], sense_radius: float) -> BoolArray:
    """(N,) the robots that sense a robot of another group within R_sense (approaching or not).

    Args:
        z: (N, 2) positions as the robots sense them, m.
        group_start: (n + 1,) first robot index of each group, then N (``core.model.scenario.Swarm``).
        sense_radius: R_sense, m.
    """
    n = z.shape[0]
    i, j = cross_group_index_pairs(z, group_start, sense_radius)
    d = z[i] - z[j]
    inside = np.hypot(d[:, 0], d[:, 1]) < sense_radius
    sensing = np.zeros(n, dtype=bool)
    sensing[i[inside]] = True
    sensing[j[inside]] = True
    return sensing


@dataclasses.dataclass
class Blend:
    """The per-robot blend state of the schedule and the gains it gives.

    Args:
        schedule: the scenario's gain schedule.
        params: the controller parameters (Table 1's c3z, c3v; Ts; R_sense).
        group_start: (n + 1,) first robot index of each group, then N.

    Attributes:
        w: (N,) the blend of each robot, in [0, 1] (0: Table 1's gains), starting at 0.
        sensing: (N,) whether each robot sensed another group at the last update.
    """

    schedule: GainSchedule
    params: Params
    group_start: npt.NDArray[np.int64]
    w: Array = dataclasses.field(init=False)
    sensing: BoolArray = dataclasses.field(init=False)

    def __post_init__(self) -> None:
        n = int(self.group_start[-1])
        self.w = np.zeros(n)
        self.sensing = np.zeros(n, dtype=bool)

    def update(self, sensing: BoolArray) -> None:
        """One control period: w rises by Ts / blend_s where nothing is sensed, falls over a tenth where it is."""
        ts, blend = self.params.control_period, self.schedule.blend_s
        drop = DROP_FRACTION * blend
        fallen = np.zeros_like(self.w) if drop <= 0.0 else np.maximum(self.w - ts / drop, 0.0)
        self.w = np.where(sensing, fallen, np.minimum(self.w + ts / blend, 1.0))
        self.sensing = np.asarray(sensing, dtype=bool)

    def step(self, z: Array) -> None:
        """One control period from the positions the robots sense, (N, 2) m."""
        self.update(senses_other_group(z, self.group_start, self.params.sense_radius))

    @property
    def c3z(self) -> Array:
        """(N, 1) each robot's tracking position gain now, 1/s^2."""
        base = self.params.c3z
        return (base + smooth_step(self.w) * (self.schedule.arrival_c3z - base))[:, None]

    @property
    def c3v(self) -> Array:
        """(N, 1) each robot's tracking velocity gain now, 1/s."""
        base = self.params.c3v
        return (base + smooth_step(self.w) * (self.schedule.arrival_c3v - base))[:, None]

    def apply(self, plan: Plan) -> Plan:
        """The plan with each robot's gains of now (held until the next ``step``)."""
        return dataclasses.replace(plan, c3z=self.c3z, c3v=self.c3v)
