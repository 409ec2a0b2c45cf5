"""massgame simulation core: scenario model, crossing controller, stepper, metrics, checks, exporters.

Pure numpy/scipy (and pydantic for the file schema). Nothing here imports ``app``, viser or fastapi.

The Python API, for notebooks and the designer::

    import core
    scenario = core.load_scenario("scenarios/experiment.json")
    run = core.simulate(scenario, on_step=lambda info: print(info.t, info.measurement.min_distance))
    run.z, run.u, run.mixup_per_group, run.min_distance, run.tracking_error   # numpy arrays
    core.summarize(run)["conditions"]                                          # (6), (7), (8)
    core.write_run(run, "runs/experiment")                                     # timeline.csv, ...

The names below are loaded on first use (PEP 562), so that ``import core.control.controller`` pulls in
numpy and scipy only, not pydantic (the file schema), the stepper or the exporters.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "Flag": "core.checks.static",
    "static_checks": "core.checks.static",
    "write_run": "core.files.run_writer",
    "Integration": "core.model.scenario",
    "Scenario": "core.model.scenario",
    "Run": "core.results.run",
    "Stop": "core.results.run",
    "RunChecker": "core.checks.dynamic",
    "dynamic_checks": "core.checks.dynamic",
    "dumps": "core.files.scenario_file",
    "load_scenario": "core.files.scenario_file",
    "parse_scenario": "core.files.scenario_file",
    "save_scenario": "core.files.scenario_file",
    "SimulationRefused": "core.sim.stepper",
    "StepInfo": "core.sim.recorder",
    "simulate": "core.sim.stepper",
    "summarize": "core.checks.summary",
}

__all__ = [
    "Flag",
    "Integration",
    "Run",
    "RunChecker",
    "Scenario",
    "SimulationRefused",
    "StepInfo",
    "Stop",
    "dumps",
    "dynamic_checks",
    "load_scenario",
    "parse_scenario",
    "save_scenario",
    "simulate",
    "static_checks",
    "summarize",
    "write_run",
]

if TYPE_CHECKING:
    from core.checks.dynamic import RunChecker, dynamic_checks
    from core.checks.static import Flag, static_checks
    from core.checks.summary import summarize
    from core.files.run_writer import write_run
    from core.files.scenario_file import dumps, load_scenario, parse_scenario, save_scenario
    from core.model.scenario import Integration, Scenario
    from core.results.run import Run, Stop
    from core.sim.recorder import StepInfo
    from core.sim.stepper import SimulationRefused, simulate


def __getattr__(name: str) -> Any:
    """``core.simulate`` and the other names of the API, and ``core.<submodule>``, imported on first use."""
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
    else:
        try:
            value = importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"{__name__}.{name}":
                raise
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
