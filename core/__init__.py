"""massgame simulation core: scenario model, crossing controller, stepper, metrics, checks, exporters.

Pure numpy/scipy (and pydantic for the file schema). Nothing here imports ``app``, viser or fastapi.

The Python API, for notebooks and the designer::

    import core
    scenario = core.load_scenario("scenarios/experiment.json")
    run = core.simulate(scenario, on_step=lambda info: print(info.t, info.measurement.min_distance))
    run.z, run.u, run.mixup_per_group, run.min_distance, run.tracking_error   # numpy arrays
    core.summarize(run)["conditions"]                                          # (6), (7), (8)
    core.write_run(run, "runs/experiment")                                     # timeline.csv, ...

The names below are loaded on first use (PEP 562), so that ``import core.controller`` pulls in
numpy and scipy only, not pydantic (the file schema), the stepper or the exporters.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "Flag": "core.checks",
    "static_checks": "core.checks",
    "write_run": "core.export",
    "Integration": "core.model",
    "Scenario": "core.model",
    "Run": "core.run",
    "Stop": "core.run",
    "RunChecker": "core.run_checks",
    "dynamic_checks": "core.run_checks",
    "dumps": "core.scenario_file",
    "load_scenario": "core.scenario_file",
    "parse_scenario": "core.scenario_file",
    "save_scenario": "core.scenario_file",
    "SimulationRefused": "core.stepper",
    "StepInfo": "core.recorder",
    "simulate": "core.stepper",
    "summarize": "core.summary",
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
    from core.checks import Flag, static_checks
    from core.export import write_run
    from core.model import Integration, Scenario
    from core.recorder import StepInfo
    from core.run import Run, Stop
    from core.run_checks import RunChecker, dynamic_checks
    from core.scenario_file import dumps, load_scenario, parse_scenario, save_scenario
    from core.stepper import SimulationRefused, simulate
    from core.summary import summarize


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
