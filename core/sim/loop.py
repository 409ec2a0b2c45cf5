"""The one stepping loop: every controller (exact, perceiving, ORCA) stepped state by state.

Two-phase stepping: every robot's input is computed from one snapshot of the state
(``core.control.controller.Controller``), then all robots are integrated; no robot sees a
half-updated neighbour. The loop only schedules: it asks the plan of each time (desired values and
sigma(t)), the controller's input, the integration of one period (the zero-order hold at Ts with the
between-samples check, RK4 sub-steps, or the controller's own: RVO2 for ORCA), and records each
state with its checks. A state outside a barrier's domain, or a number that is not finite, stops
the run at once with the time, the robots and the condition; nothing is clamped or carried on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.checks import between_samples
from core.control.controller import Controller, ControlOutput, Integrator
from core.control.law import Plan
from core.control.schedule import Blend
from core.errors import BarrierError
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.run import Run, Stop
from core.results.words import at_time
from core.sim.recorder import Recorder, StepCallback, StepInfo

Array = npt.NDArray[np.float64]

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


def non_finite(z: Array | None, v: Array | None, u: Array | None) -> BarrierError | None:
    """The one non-finite check: a BarrierError naming the robots whose state or input is not finite, else None.

    Args:
        z, v: (N, 2) a state, or None; u: (N, 2) an input, or None.
    """
    arrays = [x for x in (z, v, u) if x is not None]
    if all(np.isfinite(x).all() for x in arrays):  # the methods: no wrappers, twice a step
        return None
    bad = np.flatnonzero(~np.logical_and.reduce([np.isfinite(x).all(axis=1) for x in arrays]))
    detail = "the state holds NaN or infinite values" if u is None else "the input overflowed to a non-finite value"
    return BarrierError("non-finite", bad.tolist(), float("nan"), detail)


class Zoh:
    """The zero-order hold at Ts: the input held over each period, the between-samples check first.

    Args:
        scenario: the scenario (its params).
        controller: the controller (its ``laplacian``, read each period: robots may drop out of the graph).
        formation: sigma(t) (``core.geometry.storyboard.Formation``).
    """

    label = "ZOH"
    remedy = " A shorter control period or the fine mode (RK4 sub-steps) may avoid it." + REPAIR_HINT

    def __init__(self, scenario: Scenario, controller: Controller, formation) -> None:
        self.params = scenario.params
        self.ts = scenario.params.control_period
        self.controller = controller
        self.formation = None if formation.static else formation

    def start(self, z: Array, v: Array) -> tuple[Array, Array]:
        return z, v

    def advance(self, t: float, z: Array, v: Array, out: ControlOutput, plan: Plan) -> tuple[Array, Array, Array]:
        p = self.params
        between_samples.check_period(
            z, v, out.u, self.ts,
            collision_distance=p.collision_distance, mix=out.mixup, laplacian=self.controller.laplacian,
            mix_rate=out.mixup_rate, epsilon=p.epsilon, tree=out.tree, closest=out.nearest[0],
            formation=self.formation, t=t,
        )  # fmt: skip
        z_next, v_next = zoh_step(z, v, out.u, self.ts)
        return z_next, v_next, out.u


class Rk4:
    """RK4 sub-steps (the fine mode): the controller evaluated at every stage, each sub-step's chord checked.

    The input reported for a period is the mean acceleration (v[k+1] - v[k]) / Ts, so that the
    commands reach the next velocity.

    Args:
        scenario: the scenario (its params and ``integration.substeps``).
        accel: the input at a stage, from (tau, z, v); it raises BarrierError at a barrier.
    """

    remedy = (
        " More RK4 sub-steps or a shorter control period may avoid it, unless the program drives robots into it."
        + REPAIR_HINT
    )

    def __init__(self, scenario: Scenario, accel: Callable[[float, Array, Array], Array]) -> None:
        self.params = scenario.params
        self.ts = scenario.params.control_period
        self.substeps = scenario.integration.substeps
        self.label = f"RK4 x{self.substeps}"
        self._accel = accel

    def start(self, z: Array, v: Array) -> tuple[Array, Array]:
        return z, v

    def advance(self, t: float, z: Array, v: Array, out: ControlOutput, plan: Plan) -> tuple[Array, Array, Array]:
        v_start = v
        h = self.ts / self.substeps
        for s in range(self.substeps):
            t0 = t + s * h
            a1 = out.u if s == 0 else self.accel(t0, z, v)
            z2, v2 = z + 0.5 * h * v, v + 0.5 * h * a1
            a2 = self.accel(t0 + 0.5 * h, z2, v2)
            z3, v3 = z + 0.5 * h * v2, v + 0.5 * h * a2
            a3 = self.accel(t0 + 0.5 * h, z3, v3)
            z4, v4 = z + h * v3, v + h * a3
            a4 = self.accel(t0 + h, z4, v4)
            z_new = z + (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            try:  # the chord of each sub-step, for pairs that would pass through each other
                between_samples.check_period(
                    z, (z_new - z) / h, np.zeros_like(z), h,
                    collision_distance=self.params.collision_distance, mix=None, laplacian=None,
                    epsilon=self.params.epsilon, tree=scipy.spatial.cKDTree(z),
                )  # fmt: skip
            except BarrierError as err:
                raise StageBarrier(t0 + (err.tau or 0.0), err) from err
            z = z_new
        return z, v, (v - v_start) / self.ts

    def accel(self, tau: float, z: Array, v: Array) -> Array:
        try:
            return self._accel(tau, z, v)
        except BarrierError as err:
            raise StageBarrier(tau, err) from err


class StageBarrier(Exception):
    """A barrier met inside a period (at an RK4 stage or sub-step), at time t."""

    def __init__(self, t: float, error: BarrierError) -> None:
        self.t = t
        self.error = error


class Loop:
    """Steps one scenario with one controller and records the run.

    Args:
        scenario: the scenario (its duration, integration, control period).
        swarm: its robots.
        controller: what computes the inputs (``core.control.controller.Controller``).
        record: where the run record goes (``core.sim.recorder.Recorder``).

    Attributes:
        schedule: the tracking gain schedule's blend state (``core.control.schedule.Blend``), stepped once
            per control period from the state (a perceiving controller: from what its robots perceived,
            ``senses_other_group``) and held over it (RK4 stages included); None when the
            scenario has no ``gain_schedule`` or the controller owns its integration (ORCA has no c3z, c3v).
    """

    def __init__(self, scenario: Scenario, swarm: Swarm, controller: Controller, record=None) -> None:
        self.scenario = scenario
        self.swarm = swarm
        self.controller = controller
        self.desired = DesiredTrajectory(scenario, swarm)
        self.ts = scenario.params.control_period
        own: Integrator | None = controller.integrator
        if own is not None:
            self.integrator: Integrator = own
        elif scenario.integration.method == "zoh":
            self.integrator = Zoh(scenario, controller, self.desired.formation)
        else:
            self.integrator = Rk4(scenario, lambda tau, z, v: self.control(z, v, self.plan(tau)).u)
        self.rec = Recorder(scenario, swarm, record)
        gains = scenario.gain_schedule
        self.schedule = None if gains is None or own is not None else Blend(gains, scenario.params, swarm.group_start)

    def plan(self, t: float) -> Plan:
        """The desired values and sigma(t) at t (sigmadot None when no morph is under way), with each robot's
        scheduled tracking gains of the current period when the scenario has a gain schedule."""
        plan = Plan.at(self.desired, t)
        return plan if self.schedule is None else self.schedule.apply(plan)

    def _period(self, z: Array, t: float) -> Plan:
        """The plan of a control period's start: the schedule's blend stepped from what the robots sense at z."""
        if self.schedule is not None:
            # A perceiving controller's robots step on what they perceived at the last input (one period
            # old); the exact controller's, and every robot's first period, on the state itself.
            perceived = getattr(self.controller, "senses_other_group", None)
            if perceived is None:
                self.schedule.step(z)
            else:
                self.schedule.update(perceived)
        return self.plan(t)

    def control(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        """The controller's output at a finite state, its input finite."""
        err = non_finite(z, v, None)
        if err is None:
            out = self.controller.control(z, v, plan)
            err = non_finite(None, None, out.u)
        if err is not None:
            raise err
        return out

    def run(self, on_step: StepCallback | None) -> Run:
        scenario, ts = self.scenario, self.ts
        n_steps = scenario.n_steps
        z, v = self.integrator.start(*initial_state(scenario))
        plan = self._period(z, 0.0)
        stop: Stop | None = None
        try:
            out = self.control(z, v, plan)
        except BarrierError as err:  # A1 passed, so only an overflow lands here
            return self.rec.finish(scenario, self._stop(0.0, err))
        for k in range(n_steps + 1):
            t = k * ts
            told = self.controller.desired(plan)  # a robot that dropped out is no longer asked to track
            measurement = self.rec.add_state(t, z, v, told.z_d, told.v_d, told.u_d, out)
            if on_step is not None:
                info = StepInfo(k, n_steps, t, z, v, told.z_d, told.v_d, out, measurement, self.rec.checker)
                if on_step(info) is False:
                    stop = Stop("cancelled", t, "", [], float("nan"), f"cancelled at {at_time(t)}")
                    break
            if k == n_steps:
                break
            try:
                z_next, v_next, u_applied = self.integrator.advance(t, z, v, out, plan)
                plan = self._period(z_next, (k + 1) * ts)
                out = self.control(z_next, v_next, plan)
            except StageBarrier as stage:
                stop = self._stop(stage.t, stage.error)
                break
            except BarrierError as err:
                stop = self._stop(t + err.tau if err.tau is not None else (k + 1) * ts, err)
                break
            self.rec.add_input(u_applied)
            z, v = z_next, v_next
        return self.rec.finish(scenario, stop)

    def _stop(self, t: float, err: BarrierError) -> Stop:
        return barrier_stop(self.swarm, self.integrator, self.ts, t, err)


def barrier_stop(swarm: Swarm, integrator: Integrator, ts: float, t: float, err: BarrierError) -> Stop:
    """The Stop of a run that met a barrier at t: the robots named by id, the integration's remedy."""
    ids = [swarm.robot_id(i) for i in err.robots]
    shown = ", ".join(ids[:8]) + (f" and {len(ids) - 8} more" if len(ids) > 8 else "")
    hint = integrator.remedy if err.condition in ("collision", "formation") else ""
    message = (
        f"stopped at {at_time(t)} ({integrator.label}, Ts = {ts:g} s): {err.detail}; robots {shown}. "
        f"The run up to the last valid state is kept.{hint}"
    )
    return Stop("barrier", float(t), err.condition, ids, err.value, message)
