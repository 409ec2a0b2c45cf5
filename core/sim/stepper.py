"""Running a scenario: refuse what cannot start, choose its controller, step it with the one loop.

``simulate`` is the entry point. The controller is the scenario's (the crossing controller of eq. (57)
from the true state, or the ORCA baseline), or a perceiving controller handed in
(``core.control.perception.PerceivingController``); ``core.sim.loop.Loop`` steps every one of them.
"""

from __future__ import annotations

import dataclasses
import os
from typing import TYPE_CHECKING

from core.checks import static
from core.control.controller import Controller, CrossingController
from core.model.scenario import Integration, Scenario, Swarm
from core.results.run import Run
from core.sim.loop import REPAIR_HINT, Loop, zoh_step
from core.sim.recorder import StepCallback, StepInfo

if TYPE_CHECKING:
    from core.control.perception import PerceivingController

__all__ = [
    "REPAIR_HINT", "SimulationRefused", "StepCallback", "StepInfo", "check_can_simulate", "simulate", "zoh_step",
]  # fmt: skip


class SimulationRefused(ValueError):
    """The scenario cannot be simulated as it stands (an A1/A2 violation at t = 0)."""

    def __init__(self, flags: list[static.Flag]) -> None:
        self.flags = flags
        super().__init__("cannot simulate: " + "; ".join(f"{f.check}: {f.detail}" for f in flags))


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
    perception: PerceivingController | None = None,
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
        perception: a controller from what each robot perceives (``core.control.perception.PerceivingController``:
            sensing noise, delay, actuation noise, dropout); None (the default) for the scenario's
            controller from the true state. Under ZOH only.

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
    swarm = Swarm.from_scenario(scenario)
    controller: Controller
    if perception is not None:
        controller = perception
    elif scenario.controller == "orca":
        from core.control.orca import OrcaController  # imports pyrvo

        controller = OrcaController(scenario, swarm)
    else:
        controller = CrossingController(scenario.params, swarm, scenario.robot)
    return Loop(scenario, swarm, controller, record).run(on_step)
