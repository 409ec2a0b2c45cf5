"""The ORCA baseline: the same choreography with RVO2's collision avoidance alone (the paper's
Experiment 2), for comparing what formation-aware control buys.

Each robot's preferred velocity is the paper's u^d = -K_p (z - z^d) (+ v^d where the path moves),
with K_p = kp I, clipped to the maximum speed; RVO2 (through ``pyrvo``) picks the velocity nearest to
it outside every other robot's velocity obstacle. ORCA is a velocity-level method: the command is a
velocity, and the timeline reports the implied acceleration (v[k+1] - v[k]) / Ts as u. It does not
stop at barriers: overlaps are flagged as collisions (condition (7)) and the run carries on.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import scipy.sparse

from core.control.controller import ControlOutput, interactions
from core.control.law import Plan
from core.control.terms import formation
from core.model.scenario import Scenario, Swarm

Array = npt.NDArray[np.float64]


def preferred_velocity(z: Array, z_d: Array, v_d: Array, *, kp: float, max_speed: float) -> Array:
    """u^d = -kp (z - z^d) + v^d, clipped to max_speed, (N, 2) in m/s."""
    pref = -kp * (z - z_d) + v_d
    speed = np.hypot(pref[:, 0], pref[:, 1])
    scale = np.where(speed > max_speed, max_speed / np.where(speed > 0, speed, 1.0), 1.0)
    return pref * scale[:, None]


class OrcaController:
    """The ORCA baseline behind the loop's interface: measurements of each state, RVO2 moving the robots.

    Its ``control`` only measures (the input is RVO2's, chosen in ``Rvo2.advance``); it never stops at
    a barrier.

    Args:
        scenario: the scenario (its ``orca`` settings).
        swarm: its robots.
    """

    def __init__(self, scenario: Scenario, swarm: Swarm) -> None:
        self.scenario = scenario
        self.swarm = swarm
        self.laplacian: scipy.sparse.csr_matrix = swarm.laplacian
        self.integrator = Rvo2(scenario)

    def desired(self, plan: Plan) -> Plan:
        return plan

    def control(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        """The state's measurements, with u = 0 (the command is a velocity, chosen by RVO2 from the plan)."""
        found = interactions(z, v, self.swarm, self.scenario.params)
        return ControlOutput(
            u=np.zeros_like(z),
            mixup=formation.mixup(self.laplacian, z, plan.sigma),
            mixup_rate=np.asarray(self.laplacian @ (v if plan.sigma_dot is None else v - plan.sigma_dot)),
            nz_pairs=found.near.as_array(),
            nv_active_pairs=found.sensed.select(found.cone.active).as_array(),
            terms={},
            tree=found.tree,
            nearest=found.nearest,
        )


class Rvo2:
    """RVO2 (through ``pyrvo``) integrating the robots at the velocity each picks, in single precision.

    Args:
        scenario: the scenario (its ``orca`` settings, the robot radius, Ts).
    """

    label = "RVO2"
    remedy = ""

    def __init__(self, scenario: Scenario) -> None:
        import pyrvo  # the RVO2 2.0.3 bindings

        self.ts = scenario.params.control_period
        self.orca = o = scenario.orca
        self.sim = pyrvo.RVOSimulator()
        self.sim.set_time_step(self.ts)
        r = scenario.params.robot_radius
        self.sim.set_agent_defaults(o.neighbor_dist, o.max_neighbors, o.time_horizon, o.time_horizon, r, o.max_speed)
        self.n = 0

    def start(self, z: Array, v: Array) -> tuple[Array, Array]:
        """The agents placed at (z, v); returns the state as RVO2 holds it (in float)."""
        for p, vel in zip(z, v, strict=True):
            agent = self.sim.add_agent((float(p[0]), float(p[1])))
            self.sim.set_agent_velocity(agent, (float(vel[0]), float(vel[1])))
        self.n = len(z)
        return self._state()

    def advance(self, t: float, z: Array, v: Array, out: ControlOutput, plan: Plan) -> tuple[Array, Array, Array]:
        """One doStep from the preferred velocities of the plan; u is the implied (v[k+1] - v[k]) / Ts."""
        o = self.orca
        pref = preferred_velocity(z, plan.z_d, plan.v_d, kp=o.kp, max_speed=o.max_speed)
        for i, p in enumerate(pref):
            self.sim.set_agent_pref_velocity(i, (float(p[0]), float(p[1])))
        self.sim.do_step()
        z_next, v_next = self._state()
        return z_next, v_next, (v_next - v) / self.ts

    def _state(self) -> tuple[Array, Array]:
        n, sim = self.n, self.sim
        z = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)], dtype=np.float64).reshape(n, 2)
        v = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)], dtype=np.float64).reshape(n, 2)
        return z, v
