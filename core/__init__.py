"""massgame simulation core: scenario model, crossing controller, stepper, metrics, checks, exporters.

Pure numpy/scipy (and pydantic for the file schema). Nothing here imports ``app``, viser or fastapi.

The Python API, for notebooks and the designer::

    import core
    scenario = core.load_scenario("scenarios/experiment.json")
    run = core.simulate(scenario, on_step=lambda info: print(info.t, info.measurement.min_distance))
    run.z, run.u, run.mixup_per_group, run.min_distance, run.tracking_error   # numpy arrays
    core.summarize(run)["conditions"]                                          # (6), (7), (8)
    core.write_run(run, "runs/experiment")                                     # timeline.csv, ...
"""

from core.checks import Flag, static_checks
from core.export import write_run
from core.model import Integration, Scenario
from core.run import Run, Stop
from core.run_checks import RunChecker, dynamic_checks
from core.scenario_file import dumps, load_scenario, parse_scenario, save_scenario
from core.stepper import SimulationRefused, StepInfo, simulate
from core.summary import summarize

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
