"""Per-state measurements: the three curves of the paper's Figs. 7, 11 and 13."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from core.model.scenario import Swarm

Array = npt.NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class Measurement:
    """Measurements of one state.

    Attributes:
        mixup_per_group: (n,) max over the group's robots of ||L'_i(z_i - sigma_i)||_inf, m (6).
        mixup_robot: robot with the largest mix-up entry overall.
        min_distance: smallest distance between any two robots, m (7).
        min_pair: the two robots at that distance (i < j), or (-1, -1).
        tracking_error: sqrt(sum over robots of ||z - z^d||^2), m (8).
    """

    mixup_per_group: Array
    mixup_robot: int
    min_distance: float
    min_pair: tuple[int, int]
    tracking_error: float


def mixup_per_group(swarm: Swarm, mix: Array) -> tuple[Array, int]:
    """Per-group mix-up index from the mix-up entries (N, 2), and the robot with the largest entry."""
    per_robot = np.abs(mix).max(axis=1) if mix.size else np.zeros(0)
    per_group = np.zeros(len(swarm.group_names))
    np.maximum.at(per_group, swarm.group_of, per_robot)
    worst = int(np.argmax(per_robot)) if per_robot.size else -1
    return per_group, worst


def tracking_error(z: Array, z_d: Array) -> float:
    """The tracking error of condition (8): sqrt(sum over robots of ||z_ij - z_ij^d||^2), m."""
    err = z - z_d
    return float(np.sqrt(np.sum(err * err)))
