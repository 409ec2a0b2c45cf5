"""Shared set-up of the benchmarks: crossing swarms at a given size, machine and version lines."""

from __future__ import annotations

import os
import platform
import sys

import numpy as np

from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm, initial_state


def machine_line() -> str:
    import numpy
    import scipy

    cpu = "unknown cpu"
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(line.split(":", 1)[1].strip() for line in f if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (
        f"machine: {platform.node()} {platform.machine()} {cpu}, {os.cpu_count()} cores; "
        f"python {sys.version.split()[0]}, numpy {numpy.__version__}, scipy {scipy.__version__}"
    )


def crossing_swarms(n: int, *, spacing: float = 0.5, groups: int = 2, sense_radius: float = 1.5):
    """n robots in `groups` square grids (spacing m apart) that interpenetrate half-way, moving
    towards each other: a mid-crossing snapshot with many cross-group pairs in range.

    Returns:
        (scenario, swarm, z, v, z_d, v_d, u_d)
    """
    per = n // groups
    side = int(np.ceil(np.sqrt(per)))
    xs, ys = np.meshgrid(np.arange(side) * spacing, np.arange(side) * spacing)
    grid = np.stack([xs.ravel(), ys.ravel()], axis=1)[:per]
    grid = grid - grid.mean(axis=0)
    width = side * spacing
    doc_groups = []
    for g in range(groups):
        # Offset by half a cell so robots of different groups are never closer than spacing / sqrt(2).
        shift = np.array([(g - (groups - 1) / 2) * width / 2, 0.0]) + (g % 2) * spacing / 2
        goal = shift * -1.0
        doc_groups.append(
            {
                "name": f"g{g}",
                "formation": grid.tolist(),
                "graph": "path",
                "start": shift.tolist(),
                "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": goal.tolist()}]},
            }
        )
    doc = {
        "format": "massgame.scenario/1",
        "name": f"bench {n}",
        "duration": 10.0,
        "params": {"sense_radius": sense_radius},
        "groups": doc_groups,
    }
    scenario = scenario_file.scenario_from_data(doc)
    swarm = Swarm.from_scenario(scenario)
    z, _ = initial_state(scenario)
    v = np.zeros_like(z)
    for g in range(groups):  # 0.2 m/s towards the goal, on the other side: the groups approach each other
        v[swarm.group_of == g, 0] = -0.2 * np.sign(doc_groups[g]["start"][0])
    z_d, v_d, u_d = DesiredTrajectory(scenario, swarm)(0.0)
    return scenario, swarm, z, v, z_d, v_d, u_d
