"""Stepping the closed loop: zero-order hold at Ts (default) or RK4 sub-steps (fine mode).

Two-phase stepping: every robot's input is computed from one snapshot of the state, then all robots
are integrated; no robot sees a half-updated neighbour. A state outside a barrier's domain stops
the run at once with the time, the robots and the condition; nothing is clamped or carried on.
"""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.checks import between_samples, static
from core.control.controller import ControlOutput, CrossingController
from core.control.saturation import saturate
from core.errors import BarrierError
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Integration, Scenario, Swarm, initial_state
from core.results.run import Run, Stop
from core.sim.recorder import Recorder, StepCallback, StepInfo

if TYPE_CHECKING:
    from core.control.perception import Perception

__all__ = ["SimulationRefused", "StepCallback", "StepInfo", "check_can_simulate", "simulate", "zoh_step"]

Array = npt.NDArray[np.float64]


class SimulationRefused(ValueError):
    """The scenario cannot be simulated as it stands (an A1/A2 violation at t = 0)."""

    def __init__(self, flags: list[static.Flag]) -> None:
        self.flags = flags
        super().__init__("cannot simulate: " + "; ".join(f"{f.check}: {f.detail}" for f in flags))


REPAIR_HINT = (
    " `massgame repair` (the designer's Repair tab) tries staggered starts, staged approaches, the control"
    " rate and the radii, and keeps only what a full run verifies."
)
"""Where a barrier stop's message sends the designer: a dense crossing is rarely fixed by the rate alone."""


def zoh_step(z: Array, v: Array, u: Array, ts: float) -> tuple[Array, Array]:
    """Exact integration of the double integrator with u held over one period.

    z[k+1] = z[k] + Ts v[k] + Ts^2 / 2 u[k],  v[k+1] = v[k] + Ts u[k].
    """
    return z + ts * v + (0.5 * ts * ts) * u, v + ts * u


def check_can_simulate(scenario: Scenario) -> None:
    """Raise SimulationRefused when the initial state violates A1 or A2, a zero-length morph jumps the
    mix-up index to eps (``static.check_jumps``), or there are no robots."""
    refused = [
        f for f in static.static_checks(scenario) if f.check in ("A1", "A2", "morph") and f.severity == "violation"
    ]
    if not any(g.size for g in scenario.groups):
        refused.append(static.Flag("A2", 0.0, 0.0, (), "the scenario has no robots: add a group first"))
    if refused:
        raise SimulationRefused(refused)


def simulate(
    scenario: Scenario,
    *,
    duration: float | None = None,
    integration: Integration | None = None,
    on_step: StepCallback | None = None,
    record: str | os.PathLike[str] | None | bool = None,
    perception: Perception | None = None,
) -> Run:
    """Run a scenario with its controller (the crossing controller, or the ORCA baseline).

    Args:
        scenario: the choreography.
        duration: run length in s (default: the scenario's).
        integration: how to integrate (default: the scenario's).
        on_step: called after every state; returning False cancels the run.
        record: the folder the run record is written to as the run goes (``core.results.record``; a
            run folder's ``timeline.parquet/`` and the rest); default a temporary folder removed
            when the returned run is closed or dropped; False to keep no timeline at all (the
            summary and the per-state measurements only, as a sweep needs).
        perception: what each robot perceives (``core.control.perception.Perception``: sensing noise, delay,
            actuation noise, dropout); None (the default) for the exact controller. Under ZOH only.

    Returns:
        The run; ``run.stop`` says why it ended early, if it did.

    Raises:
        SimulationRefused: the initial state violates A1 or A2 (the costs are undefined there).
    """
    check_can_simulate(scenario)
    if duration is not None:
        scenario = dataclasses.replace(scenario, duration=duration)
    if integration is not None:
        scenario = dataclasses.replace(scenario, integration=integration)
    if perception is not None and (scenario.controller != "crossing" or scenario.integration.method != "zoh"):
        raise ValueError("a perception model (core.control.perception) runs the crossing controller sampled: it needs "
                         f"controller crossing and integration zoh, not {scenario.controller} and "
                         f"{scenario.integration.method}")  # fmt: skip
    if scenario.controller == "orca":
        from core.control.orca import simulate_orca

        return simulate_orca(scenario, on_step=on_step, record=record)
    return _Stepper(scenario, record, perception).run(on_step)


class _Stepper:
    def __init__(
        self,
        scenario: Scenario,
        record: str | os.PathLike[str] | None | bool = None,
        perception: Perception | None = None,
    ) -> None:
        self.perception = perception
        self.scenario = scenario
        self.swarm = Swarm.from_scenario(scenario)
        self.controller = CrossingController(scenario.params, self.swarm)
        self.desired = DesiredTrajectory(scenario, self.swarm)
        self.ts = scenario.params.control_period
        self.rec = Recorder(scenario, self.swarm, record)

    def run(self, on_step: StepCallback | None) -> Run:
        n_steps = self.scenario.n_steps
        z, v = initial_state(self.scenario)
        stop: Stop | None = None
        try:
            out = self._evaluate(0.0, z, v)
        except BarrierError as err:  # A1 passed, so only an overflow lands here
            return self.rec.finish(self.scenario, self._stop(0.0, err))
        for k in range(n_steps + 1):
            t = k * self.ts
            z_d, v_d, u_d = self.desired(t)
            if self.perception is not None:  # a robot that dropped out is no longer asked to track
                z_d, v_d, u_d = self.perception.desired(t, z_d, v_d, u_d)
            measurement = self.rec.add_state(t, z, v, z_d, v_d, u_d, out)
            if on_step is not None:
                info = StepInfo(k, n_steps, t, z, v, z_d, v_d, out, measurement)
                if on_step(info) is False:
                    stop = Stop("cancelled", t, "", [], float("nan"), f"cancelled at t = {t:.6g} s")
                    break
            if k == n_steps:
                break
            try:
                z_next, v_next, u_report = self._advance(t, z, v, out)
                out = self._evaluate((k + 1) * self.ts, z_next, v_next)
            except _StageBarrier as stage:
                stop = self._stop(stage.t, stage.error)
                break
            except BarrierError as err:
                stop = self._stop(t + err.tau if err.tau is not None else (k + 1) * self.ts, err)
                break
            self.rec.add_input(u_report)
            z, v = z_next, v_next
        return self.rec.finish(self.scenario, stop)

    def _evaluate(self, t: float, z: Array, v: Array) -> ControlOutput:
        z_d, v_d, u_d = self.desired(t)
        if self.perception is not None:  # each robot's input from what it perceives; checks on the true state
            return self.perception(t, z, v, z_d, v_d, u_d)
        formation = self.desired.formation
        if formation.static:
            out = self.controller(z, v, z_d, v_d, u_d)
        else:
            sigma, sigma_dot, _ = formation(t)
            out = self.controller(
                z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot if formation.moving(t) else None
            )
        limits = self.scenario.robot
        if limits.saturate and (limits.max_speed is not None or limits.max_accel is not None):
            u, changed = saturate(out.u, v, limits, self.ts)
            out = dataclasses.replace(out, u=u, saturated=np.flatnonzero(changed))
        return out

    def _advance(self, t: float, z: Array, v: Array, out: ControlOutput) -> tuple[Array, Array, Array]:
        integration = self.scenario.integration
        p = self.scenario.params
        if integration.method == "zoh":
            laplacian = self.swarm.laplacian if self.perception is None else self.perception.laplacian
            between_samples.check_period(
                z, v, out.u, self.ts,
                collision_distance=p.collision_distance, mix=out.mixup, laplacian=laplacian,
                mix_rate=out.mixup_rate, epsilon=p.epsilon, tree=out.tree, closest=out.nearest[0],
                formation=None if self.desired.formation.static else self.desired.formation, t=t,
            )  # fmt: skip
            z_next, v_next = zoh_step(z, v, out.u, self.ts)
            u_report = out.u
        else:
            z_next, v_next = self._rk4(t, z, v, out.u, integration.substeps)
            u_report = (v_next - v) / self.ts
        if not (np.all(np.isfinite(z_next)) and np.all(np.isfinite(v_next))):
            bad = np.flatnonzero(~(np.isfinite(z_next).all(axis=1) & np.isfinite(v_next).all(axis=1)))
            raise BarrierError("non-finite", bad.tolist(), float("nan"), "the state overflowed to a non-finite value")
        return z_next, v_next, u_report

    def _rk4(self, t: float, z: Array, v: Array, u0: Array, substeps: int) -> tuple[Array, Array]:
        h = self.ts / substeps

        def accel(tau: float, zs: Array, vs: Array) -> Array:
            try:
                return self._evaluate(tau, zs, vs).u
            except BarrierError as err:
                raise _StageBarrier(tau, err) from err

        for s in range(substeps):
            t0 = t + s * h
            a1 = u0 if s == 0 else accel(t0, z, v)
            z2, v2 = z + 0.5 * h * v, v + 0.5 * h * a1
            a2 = accel(t0 + 0.5 * h, z2, v2)
            z3, v3 = z + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = accel(t0 + 0.5 * h, z3, v3)
            z4, v4 = z + h * v3, v + h * a3
            a4 = accel(t0 + h, z4, v4)
            z_new = z + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            try:  # the chord of each sub-step, for pairs that would pass through each other
                between_samples.check_period(
                    z, (z_new - z) / h, np.zeros_like(z), h,
                    collision_distance=self.scenario.params.collision_distance, mix=None, laplacian=None,
                    epsilon=self.scenario.params.epsilon, tree=scipy.spatial.cKDTree(z),
                )  # fmt: skip
            except BarrierError as err:
                raise _StageBarrier(t0 + (err.tau or 0.0), err) from err
            z = z_new
        return z, v

    def _stop(self, t: float, err: BarrierError) -> Stop:
        ids = [self.swarm.robot_id(i) for i in err.robots]
        shown = ", ".join(ids[:8]) + (f" and {len(ids) - 8} more" if len(ids) > 8 else "")
        method = self.scenario.integration
        if err.condition not in ("collision", "formation"):
            hint = ""
        elif method.method == "zoh":
            hint = " A shorter control period or the fine mode (RK4 sub-steps) may avoid it." + REPAIR_HINT
        else:
            hint = (
                " More RK4 sub-steps or a shorter control period may avoid it,"
                " unless the program drives robots into it." + REPAIR_HINT
            )
        mode = "ZOH" if method.method == "zoh" else f"RK4 x{method.substeps}"
        message = (
            f"stopped at t = {t:.6g} s ({mode}, Ts = {self.ts:g} s): {err.detail}; robots {shown}. "
            f"The run up to the last valid state is kept.{hint}"
        )
        return Stop("barrier", float(t), err.condition, ids, err.value, message)


class _StageBarrier(Exception):
    """A barrier met at an RK4 stage inside a period, at stage time t."""

    def __init__(self, t: float, error: BarrierError) -> None:
        self.t = t
        self.error = error
