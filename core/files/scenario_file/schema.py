"""The file's schema: pydantic models of formats 1 and 2 (the file's edge, with explicit conversion to
the core dataclasses elsewhere), their JSON Schema, and the lists <-> arrays of points."""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import pydantic
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from core.files.scenario_file.limits import MAX_ROBOTS, MAX_TEXT_CHARS
from core.model import graphs
from core.model.params import GainSchedule, OrcaParams, Params, RobotLimits, Rule
from core.model.scenario import Integration, Scenario, ShapeKey

FORMAT = "massgame.scenario/1"
FORMAT_2 = "massgame.scenario/2"
FORMATS = (FORMAT, FORMAT_2)


def _vec2(value: Any) -> tuple[float, float]:
    if (
        not isinstance(value, (list, tuple))
        or len(value) != 2
        or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in value)
    ):
        raise ValueError("expected [x, y], two numbers")
    try:
        finite = all(math.isfinite(float(c)) for c in value)
    except OverflowError:
        finite = False
    if not finite:
        raise ValueError("expected [x, y] of finite numbers (NaN and infinity are not allowed)")
    return float(value[0]), float(value[1])


def _graph(value: Any) -> str | list[tuple[int, int]]:
    if isinstance(value, str):
        if value not in graphs.GRAPH_KINDS:
            raise ValueError(
                f"unknown graph {value!r}; expected one of {', '.join(graphs.GRAPH_KINDS)} or an edge list"
            )
        return value
    if isinstance(value, list):
        edges = []
        for k, edge in enumerate(value):
            if (
                not isinstance(edge, (list, tuple))
                or len(edge) != 2
                or not all(isinstance(c, int) and not isinstance(c, bool) for c in edge)
            ):
                raise ValueError(f"edge [{k}]: expected [a, b], two robot indices")
            edges.append((int(edge[0]), int(edge[1])))
        return edges
    raise ValueError(f"expected one of {', '.join(graphs.GRAPH_KINDS)} or an edge list [[0, 1], ...]")


Vec2 = Annotated[tuple[float, float], BeforeValidator(_vec2)]
GraphSpec = Annotated[
    Literal["mesh", "path", "ring", "complete", "delaunay"] | list[tuple[int, int]], BeforeValidator(_graph)
]
Positive = Annotated[float, Field(gt=0)]
MIN_DISTANCE = 0.05
"""The smallest spacing or letter height of a template or text shape, m (a robot's radius is 0.12 m in the
presets; under 0.05 m no robot fits, and the outlines would need millions of points)."""
MAX_DISTANCE = 100.0
"""The largest spacing or letter height of a template or text shape, m (a stadium field is about 100 m)."""
MAX_HEADING = 3600.0
"""The largest rotation of a template, degrees either way (ten turns)."""
Distance = Annotated[float, Field(ge=MIN_DISTANCE, le=MAX_DISTANCE, allow_inf_nan=False)]
"""A shape's spacing or height, m, in [MIN_DISTANCE, MAX_DISTANCE], checked at parse time (1e308 hung the
text maker's search for a scale, 1e-320 made its points 0 m apart)."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def _annotation(rule: Rule) -> Any:
    """The pydantic type of a setting, from its rule."""
    if rule.boolean:
        return bool
    if rule.choices is not None:
        return Literal[rule.choices]
    base = Annotated[int if rule.integer else float, Field(gt=rule.gt, ge=rule.ge, le=rule.le)]
    return base | None if rule.nullable else base


def settings_model(cls: type, name: str, doc: str) -> type[BaseModel]:
    """The file schema of a settings dataclass declared with ``core.model.params.setting``: the same defaults,
    units and ranges (the single source), so a file and the Python API cannot disagree."""
    fields = {
        f.name: (_annotation(f.metadata["rule"]), Field(f.default, description=f.metadata["doc"]))
        for f in dataclasses.fields(cls)
    }
    return pydantic.create_model(name, __base__=_Strict, __doc__=doc, **fields)


ParamsModel = settings_model(Params, "ParamsModel", "Controller parameters (Table 1 defaults): m, s.")
OrcaModel = settings_model(OrcaParams, "OrcaModel", "Settings of the ORCA baseline (core.model.params.OrcaParams).")
RobotModel = settings_model(
    RobotLimits, "RobotModel", "The real robots' limits; null: none (core.model.params.RobotLimits)."
)
GainScheduleModel = settings_model(
    GainSchedule, "GainScheduleModel",
    "The tracking gain schedule, beyond the paper (core.model.params.GainSchedule); absent or null: Table 1's gains.",
)
IntegrationModel = settings_model(
    Integration, "IntegrationModel", "Integration of the loop (core.model.scenario.Integration)."
)


class WaypointModel(_Strict):
    t: float = Field(description="time, s")
    at: Vec2 = Field(description="representative position [x, y], m")


class PathModel(_Strict):
    interpolation: Literal["step", "smooth", "timed"] = Field(
        "step", description="step: jump to each waypoint at its time; smooth: stop at each; timed: pass each on time"
    )
    waypoints: list[WaypointModel] = Field(min_length=1)


class GroupModel(_Strict):
    name: str = Field(min_length=1, max_length=64)
    color: Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$")] | None = None
    formation: list[Vec2] = Field(min_length=1, description="offsets sigma_ij, m")
    graph: GraphSpec = graphs.DEFAULT_GRAPH
    start: Vec2 = Field(description="initial representative position, m")
    path: PathModel
    initial_positions: list[Vec2] | None = None
    initial_velocities: list[Vec2] | None = None


def _scenario_field(name: str) -> Any:
    """A top-level setting of the file, with ``core.model.scenario.Scenario``'s default, meaning and range."""
    field = next(f for f in dataclasses.fields(Scenario) if f.name == name)
    return Annotated[_annotation(field.metadata["rule"]), Field(field.default, description=field.metadata["doc"])]


def _key_field(name: str, **extra: Any) -> Any:
    """A storyboard key's timing field, from ``core.model.scenario.ShapeKey``'s setting (the single source)."""
    field = next(f for f in dataclasses.fields(ShapeKey) if f.name == name)
    return Annotated[_annotation(field.metadata["rule"]), Field(description=field.metadata["doc"], **extra)]


class TemplateSpec(_Strict):
    """A shape from a template (``core.geometry.shapes.template``): its kind, spacing and size."""

    kind: str = Field(min_length=1, max_length=32, description="grid, line, circle, wedge, ...")
    spacing: Distance = Field(description="distance between neighbours, m, in [0.05, 100]")
    count: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = Field(
        None, description="robots (default: the group's; required for the first shape unless rows x cols)"
    )
    rows: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = None
    cols: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = None
    heading: float = Field(
        0.0, ge=-MAX_HEADING, le=MAX_HEADING, allow_inf_nan=False, description="rotation, degrees, in [-3600, 3600]"
    )


class TextSpec(_Strict):
    """A shape sampled along a string's glyph outlines (``core.geometry.shapes.text_points``)."""

    text: str = Field(min_length=1, max_length=MAX_TEXT_CHARS)
    spacing: Distance = Field(description="distance between neighbouring points along the outlines, m, in [0.05, 100]")
    count: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = Field(
        None, description="robots (default: the group's after the first shape; derived from spacing for the first)"
    )
    height: Distance | None = Field(None, description="letter height, m, in [0.05, 100]")


SHAPE_KINDS = ("points", "template", "text", "captured")


class ShapeModel(_Strict):
    """One key of a group's storyboard: a picture reached at ``time`` after a morph of ``morph`` seconds."""

    time: _key_field("time")  # type: ignore[valid-type]
    morph: _key_field("morph")  # type: ignore[valid-type]
    transit: _key_field("transit") = False  # type: ignore[valid-type]
    points: list[Vec2] | None = Field(None, description="explicit offsets, m")
    template: TemplateSpec | None = None
    text: TextSpec | None = None
    captured: list[Vec2] | None = Field(None, description="offsets captured from a state, m")

    @model_validator(mode="after")
    def _one_kind(self) -> ShapeModel:
        given = [k for k in SHAPE_KINDS if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(
                f"expected exactly one of {', '.join(SHAPE_KINDS)}; got {', '.join(given) if given else 'none'}"
            )
        return self

    @property
    def kind(self) -> str:
        return next(k for k in SHAPE_KINDS if getattr(self, k) is not None)


class GroupModel2(_Strict):
    name: str = Field(min_length=1, max_length=64)
    color: Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$")] | None = None
    shapes: list[ShapeModel] = Field(
        min_length=1, description="the storyboard: keys in time order, the first the starting picture (time 0)"
    )
    graph: GraphSpec = graphs.DEFAULT_GRAPH
    start: Vec2 = Field(description="initial representative position, m")
    path: PathModel
    initial_positions: list[Vec2] | None = None
    initial_velocities: list[Vec2] | None = None


class ScenarioModel(_Strict):
    """A massgame choreography (format ``massgame.scenario/1``)."""

    format: Literal["massgame.scenario/1"]
    name: str = Field(min_length=1, max_length=200)
    description: str = ""
    duration: Positive = Field(description="s")
    settle_time: _scenario_field("settle_time")  # type: ignore[valid-type]
    tracking_tolerance: _scenario_field("tracking_tolerance")  # type: ignore[valid-type]
    picture_tolerance: _scenario_field("picture_tolerance")  # type: ignore[valid-type]
    integration: IntegrationModel = Field(default_factory=IntegrationModel)
    params: ParamsModel = Field(default_factory=ParamsModel)
    controller: _scenario_field("controller")  # type: ignore[valid-type]
    orca: OrcaModel = Field(default_factory=OrcaModel)
    robot: RobotModel = Field(default_factory=RobotModel)
    gain_schedule: GainScheduleModel | None = Field(  # type: ignore[valid-type]
        None, description="Table 1's tracking gains while a robot senses another group, arrival gains otherwise"
    )
    groups: list[GroupModel] = Field(description="the swarms; may be empty while a program is drawn")


class ScenarioModel2(ScenarioModel):
    """A massgame choreography with a storyboard (format ``massgame.scenario/2``)."""

    format: Literal["massgame.scenario/2"]  # type: ignore[assignment]
    groups: list[GroupModel2] = Field(description="the swarms; may be empty while a program is drawn")  # type: ignore[assignment]


def json_schema(version: int | None = None) -> dict[str, Any]:
    """The JSON Schema of the scenario file: both formats (default), or format ``version`` alone."""
    if version is not None:
        schema = (ScenarioModel if version == 1 else ScenarioModel2).model_json_schema()
        schema["$id"] = FORMATS[version - 1]
        return schema
    adapter = pydantic.TypeAdapter(Annotated[ScenarioModel | ScenarioModel2, Field(discriminator="format")])
    schema = adapter.json_schema()
    schema["$id"] = "massgame.scenario"
    schema["title"] = "massgame scenario (format 1 or 2)"
    return schema


def points_array(points: list[tuple[float, float]]) -> npt.NDArray[np.float64]:
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def point_list(array: np.ndarray) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(array).reshape(-1, 2)]
