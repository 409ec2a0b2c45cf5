"""The record of a simulated run: states, inputs, measurements, interactions, and how it ended."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.model import Scenario, Swarm

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]


@dataclasses.dataclass(frozen=True)
class Stop:
    """Why a run ended before its duration.

    Attributes:
        reason: ``"barrier"`` (a state left a barrier's domain or stopped being finite) or
            ``"cancelled"`` (the caller asked to stop).
        t: time of the state (or RK4 stage) where it was found, s.
        condition: for a barrier: ``"collision"``, ``"formation"`` or ``"non-finite"``.
        robots: ids (``group/index``) of the robots involved.
        value: the offending distance or mix-up entry, m (nan where none applies).
        message: a readable sentence, with a hint for barrier stops.
    """

    reason: str
    t: float
    condition: str
    robots: list[str]
    value: float
    message: str


@dataclasses.dataclass
class Run:
    """A simulated run at the control period Ts.

    States are recorded at t = k Ts for k = 0..S-1; inputs for k = 0..S-2 (the input applied over
    [t_k, t_k + Ts) that led to state k + 1). A run that reached its end has S = K + 1 states.

    Attributes:
        scenario: the scenario as run.
        swarm: its flattened robots.
        t: (S,) times, s.
        z, v: (S, N, 2) positions (m) and velocities (m/s).
        z_d, v_d, u_d: (S, N, 2) desired positions, velocities, accelerations.
        u: (S - 1, N, 2) inputs, m/s^2. In RK4 mode the mean acceleration over the period,
            (v[k+1] - v[k]) / Ts, so that v + Ts u is the velocity reached at the end of it.
        mixup_per_group: (S, n) mix-up index of each group, m.
        mixup_robot: (S,) robot with the largest mix-up entry.
        min_distance: (S,) smallest distance between two robots, m.
        min_pair: (S, 2) the robots at that distance.
        tracking_error: (S,) sqrt(sum over robots of ||z - z^d||^2), m.
        nz_step, nz_pairs: state index and robot pair (i < j) of every pair in N^z (L < R_safe).
        nv_step, nv_pairs: the same for cross-group pairs in the active velocity cone.
        stop: why the run ended early, or None when it reached its duration.
        sat_step, sat_robots: control step and robot of every input clipped by saturation.
    """

    scenario: Scenario
    swarm: Swarm
    t: Array
    z: Array
    v: Array
    z_d: Array
    v_d: Array
    u_d: Array
    u: Array
    mixup_per_group: Array
    mixup_robot: IndexArray
    min_distance: Array
    min_pair: IndexArray
    tracking_error: Array
    nz_step: IndexArray
    nz_pairs: IndexArray
    nv_step: IndexArray
    nv_pairs: IndexArray
    stop: Stop | None = None
    sat_step: IndexArray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))
    sat_robots: IndexArray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int64))

    @property
    def n_states(self) -> int:
        return int(self.t.shape[0])

    @property
    def completed(self) -> bool:
        return self.stop is None

    @property
    def mixup(self) -> Array:
        """(S,) overall mix-up index (max over groups), m."""
        return self.mixup_per_group.max(axis=1) if self.mixup_per_group.size else np.zeros(self.n_states)

    def command_velocity(self) -> Array:
        """(S - 1, N, 2) velocity command v + Ts u sent to the robots, m/s."""
        return self.v[:-1] + self.scenario.params.control_period * self.u
