"""The scenario file formats ``massgame.scenario/1`` and ``/2``: schema, loading with placed errors, saving.

Format 2 adds the storyboard: a group has ``shapes`` (keys in time order, the first its starting
picture) in place of ``formation``. A format-1 file loads unchanged and a scenario is saved as
format 1 unless a group has a storyboard (``Group.keys``); ``migrate`` turns a format-1 document
into format 2.

JSON is the canonical format. Loading validates everything and reports every problem with its
place in the file (``groups[1].formation[3]: expected [x, y]``), unknown keys included. Saving
writes the canonical form (every parameter spelled out), so load -> save -> load is the identity
and saving a loaded canonical file reproduces it byte for byte.

The pydantic models below are the file's edge; ``to_scenario`` / ``to_document`` convert
explicitly to and from the core dataclasses.

The package, by job: ``schema`` (the pydantic models and the JSON Schema), ``limits`` (the limits of
loading and the costs counted against them before anything is built), ``load`` (read, decode, count,
validate, convert), ``problems`` (placed problems beyond the schema), ``resolve`` (storyboard keys made
into offsets), ``convert`` (file model -> ``Scenario``), ``dump`` (``Scenario`` -> document and text),
``collector`` (the garbage collector paused while decoding). This module is their face: callers write
``scenario_file.load_scenario(path)``.
"""

from __future__ import annotations

from core.files.scenario_file.convert import to_scenario
from core.files.scenario_file.dump import dumps, migrate, save_scenario, to_document, uses_format_2
from core.files.scenario_file.limits import (
    MAX_ALL_WAYPOINTS,
    MAX_EDGES,
    MAX_FILE_BYTES,
    MAX_GROUPS,
    MAX_ROBOTS,
    MAX_STEPS,
    MAX_TEXT_CHARS,
    MAX_WAYPOINTS,
    cost_problems,
)
from core.files.scenario_file.load import load_scenario, parse_scenario, scenario_from_data
from core.files.scenario_file.problems import jump_problems, storyboard_problems
from core.files.scenario_file.resolve import resolve_shapes
from core.files.scenario_file.schema import (
    FORMAT,
    FORMAT_2,
    FORMATS,
    SHAPE_KINDS,
    GroupModel,
    GroupModel2,
    IntegrationModel,
    OrcaModel,
    ParamsModel,
    PathModel,
    RobotModel,
    ScenarioModel,
    ScenarioModel2,
    ShapeModel,
    TemplateSpec,
    TextSpec,
    WaypointModel,
    json_schema,
    settings_model,
)

__all__ = [
    "FORMAT", "FORMATS", "FORMAT_2", "MAX_ALL_WAYPOINTS", "MAX_EDGES", "MAX_FILE_BYTES", "MAX_GROUPS", "MAX_ROBOTS",
    "MAX_STEPS", "MAX_TEXT_CHARS", "MAX_WAYPOINTS", "SHAPE_KINDS", "GroupModel", "GroupModel2", "IntegrationModel",
    "OrcaModel", "ParamsModel", "PathModel", "RobotModel", "ScenarioModel", "ScenarioModel2", "ShapeModel",
    "TemplateSpec", "TextSpec", "WaypointModel", "cost_problems", "dumps", "json_schema", "jump_problems",
    "load_scenario", "migrate", "parse_scenario", "resolve_shapes", "save_scenario", "scenario_from_data",
    "settings_model", "storyboard_problems", "to_document", "to_scenario", "uses_format_2",
]  # fmt: skip
