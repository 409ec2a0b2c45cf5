"""The ORCA baseline: the same choreography with RVO2's collision avoidance alone (the paper's
Experiment 2), for comparing what formation-aware control buys.

Each robot's preferred velocity is the paper's u^d = -K_p (z - z^d) (+ v^d where the path moves),
with K_p = kp I, clipped to the maximum speed; RVO2 (through ``pyrvo``) picks the velocity nearest to
it outside every other robot's velocity obstacle. ORCA is a velocity-level method: the command is a
velocity, and the timeline reports the implied acceleration (v[k+1] - v[k]) / Ts as u. It does not
stop at barriers: overlaps are flagged as collisions (condition (7)) and the run carries on.
"""

from __future__ import annotations

import os

import numpy as np
import numpy.typing as npt

from core.control.controller import ControlOutput, interactions
from core.control.terms import formation
from core.errors import BarrierError
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.run import Run, Stop
from core.sim.recorder import Recorder, StepInfo

Array = npt.NDArray[np.float64]


def preferred_velocity(z: Array, z_d: Array, v_d: Array, *, kp: float, max_speed: float) -> Array:
    """u^d = -kp (z - z^d) + v^d, clipped to max_speed, (N, 2) in m/s."""
    pref = -kp * (z - z_d) + v_d
    speed = np.hypot(pref[:, 0], pref[:, 1])
    scale = np.where(speed > max_speed, max_speed / np.where(speed > 0, speed, 1.0), 1.0)
    return pref * scale[:, None]


class OrcaStepper:
    """Steps a scenario with RVO2; records the run like the crossing controller's stepper."""

    def __init__(self, scenario: Scenario, record: str | os.PathLike[str] | None | bool = None) -> None:
        import pyrvo  # the RVO2 2.0.3 bindings

        self.scenario = scenario
        self.swarm = Swarm.from_scenario(scenario)
        self.desired = DesiredTrajectory(scenario, self.swarm)
        self.ts = scenario.params.control_period
        o, r = scenario.orca, scenario.params.robot_radius
        self.sim = pyrvo.RVOSimulator()
        self.sim.set_time_step(self.ts)
        self.sim.set_agent_defaults(o.neighbor_dist, o.max_neighbors, o.time_horizon, o.time_horizon, r, o.max_speed)
        z0, v0 = initial_state(scenario)
        for p, v in zip(z0, v0, strict=True):
            agent = self.sim.add_agent((float(p[0]), float(p[1])))
            self.sim.set_agent_velocity(agent, (float(v[0]), float(v[1])))
        self.rec = Recorder(scenario, self.swarm, record)

    def _state(self) -> tuple[Array, Array]:
        n = self.swarm.n_robots
        z = np.array([self.sim.get_agent_position(i).to_tuple() for i in range(n)], dtype=np.float64).reshape(n, 2)
        v = np.array([self.sim.get_agent_velocity(i).to_tuple() for i in range(n)], dtype=np.float64).reshape(n, 2)
        return z, v

    def _output(self, z: Array, v: Array, u: Array, t: float = 0.0) -> ControlOutput:
        found = interactions(z, v, self.swarm, self.scenario.params)
        sigma, sigma_dot, _ = self.desired.formation(t)  # the storyboard's sigma(t); swarm.sigma without one
        return ControlOutput(
            u=u,
            mixup=formation.mixup(self.swarm.laplacian, z, sigma),
            mixup_rate=np.asarray(self.swarm.laplacian @ (v - sigma_dot)),
            nz_pairs=found.near.as_array(),
            nv_active_pairs=found.sensed.select(found.cone.active).as_array(),
            terms={},
            tree=found.tree,
            nearest=found.nearest,
        )

    def run(self, on_step=None) -> Run:
        n_steps = self.scenario.n_steps
        o = self.scenario.orca
        z, v = self._state()
        stop: Stop | None = None
        for k in range(n_steps + 1):
            t = k * self.ts
            z_d, v_d, u_d = self.desired(t)
            out = self._output(z, v, np.zeros_like(z), t)
            measurement = self.rec.add_state(t, z, v, z_d, v_d, u_d, out)
            if on_step is not None and on_step(StepInfo(k, n_steps, t, z, v, z_d, v_d, out, measurement)) is False:
                stop = Stop("cancelled", t, "", [], float("nan"), f"cancelled at t = {t:.6g} s")
                break
            if k == n_steps:
                break
            pref = preferred_velocity(z, z_d, v_d, kp=o.kp, max_speed=o.max_speed)
            for i, p in enumerate(pref):
                self.sim.set_agent_pref_velocity(i, (float(p[0]), float(p[1])))
            self.sim.do_step()
            z_next, v_next = self._state()
            if not (np.all(np.isfinite(z_next)) and np.all(np.isfinite(v_next))):
                bad = np.flatnonzero(~np.isfinite(z_next).all(axis=1)).tolist()
                err = BarrierError("non-finite", bad, float("nan"), "RVO2 returned a non-finite state")
                ids = [self.swarm.robot_id(i) for i in bad]
                stop = Stop("barrier", t + self.ts, "non-finite", ids, float("nan"), f"stopped: {err.detail}")
                break
            self.rec.add_input((v_next - v) / self.ts)
            z, v = z_next, v_next
        return self.rec.finish(self.scenario, stop)


def simulate_orca(scenario: Scenario, *, on_step=None, record: str | os.PathLike[str] | None | bool = None) -> Run:
    """Run a scenario with ORCA; same record, same measurements as the crossing controller."""
    return OrcaStepper(scenario, record).run(on_step)
