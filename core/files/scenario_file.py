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
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import json
import math
import os
import re
import stat
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import numpy.typing as npt
import pydantic
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from core.errors import Problem, ScenarioError
from core.files.atomic import atomic_write_text
from core.geometry import storyboard
from core.model import graphs
from core.model.desired_path import DesiredPath
from core.model.params import OrcaParams, Params, RobotLimits, Rule
from core.model.scenario import Group, Integration, Scenario, ShapeKey

FORMAT = "massgame.scenario/1"
FORMAT_2 = "massgame.scenario/2"
FORMATS = (FORMAT, FORMAT_2)

# The limits of loading, in one place. Each is checked before its cost is paid: the file's size
# before it is read, the counts below on the decoded JSON before anything is validated or built.
MAX_FILE_BYTES = 20 * 1024 * 1024
"""Scenario files larger than this are refused before parsing (at most this + 1 bytes are read)."""
MAX_ROBOTS = 50_000
"""Robots in one scenario, all groups together."""
MAX_EDGES = 200_000
"""Graph edges in one scenario, explicit and generated, all groups together (``complete`` on m
robots makes m(m-1)/2: 632 robots at most; ``delaunay`` at most 3m - 6; ``path`` m - 1; ``ring`` m)."""
MAX_STEPS = 200_000
"""Control steps of one run (duration / control period): 5.5 hours at 10 Hz."""
MAX_GROUPS = 5_000
"""Groups in one scenario (each costs its own graph, path and checks)."""
MAX_WAYPOINTS = 10_000
"""Waypoints of one path."""
MAX_ALL_WAYPOINTS = 100_000
"""Waypoints of all paths together."""
MAX_TEXT_CHARS = 200
"""Characters of one text shape."""
# The storyboard's own limits are core.geometry.storyboard's: MAX_KEYS, MAX_KEY_POINTS, MAX_ASSIGNMENT_ROBOTS,
# MAX_ASSIGNMENT_ENTRIES.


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
GraphSpec = Annotated[Literal["path", "ring", "complete", "delaunay"] | list[tuple[int, int]], BeforeValidator(_graph)]
Positive = Annotated[float, Field(gt=0)]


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
IntegrationModel = settings_model(
    Integration, "IntegrationModel", "Integration of the loop (core.model.scenario.Integration)."
)


class WaypointModel(_Strict):
    t: float = Field(description="time, s")
    at: Vec2 = Field(description="representative position [x, y], m")


class PathModel(_Strict):
    interpolation: Literal["step", "smooth"] = "step"
    waypoints: list[WaypointModel] = Field(min_length=1)


class GroupModel(_Strict):
    name: str = Field(min_length=1, max_length=64)
    color: Annotated[str, Field(pattern=r"^#[0-9a-fA-F]{6}$")] | None = None
    formation: list[Vec2] = Field(min_length=1, description="offsets sigma_ij, m")
    graph: GraphSpec = "delaunay"
    start: Vec2 = Field(description="initial representative position, m")
    path: PathModel
    initial_positions: list[Vec2] | None = None
    initial_velocities: list[Vec2] | None = None


def _key_field(name: str, **extra: Any) -> Any:
    """A storyboard key's timing field, from ``core.model.scenario.ShapeKey``'s setting (the single source)."""
    field = next(f for f in dataclasses.fields(ShapeKey) if f.name == name)
    return Annotated[_annotation(field.metadata["rule"]), Field(description=field.metadata["doc"], **extra)]


class TemplateSpec(_Strict):
    """A shape from a template (``core.geometry.shapes.template``): its kind, spacing and size."""

    kind: str = Field(min_length=1, max_length=32, description="grid, line, circle, wedge, ...")
    spacing: Positive = Field(description="distance between neighbours, m")
    count: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = Field(
        None, description="robots (default: the group's; required for the first shape unless rows x cols)"
    )
    rows: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = None
    cols: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = None
    heading: float = Field(0.0, description="rotation, degrees")


class TextSpec(_Strict):
    """A shape sampled along a string's glyph outlines (``core.geometry.shapes.text_points``)."""

    text: str = Field(min_length=1, max_length=MAX_TEXT_CHARS)
    spacing: Positive = Field(description="distance between neighbouring points along the outlines, m")
    count: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] | None = Field(
        None, description="robots (default: the group's after the first shape; derived from spacing for the first)"
    )
    height: Positive | None = Field(None, description="letter height, m")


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
    graph: GraphSpec = "delaunay"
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
    settle_time: Annotated[float, Field(ge=0)] = Field(20.0, description="A6 window before the end, s")
    integration: IntegrationModel = Field(default_factory=IntegrationModel)
    params: ParamsModel = Field(default_factory=ParamsModel)
    controller: Literal["crossing", "orca"] = Field("crossing", description="crossing: eq. (57); orca: RVO2 baseline")
    orca: OrcaModel = Field(default_factory=OrcaModel)
    robot: RobotModel = Field(default_factory=RobotModel)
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


# ---------------------------------------------------------------------------------------------
# Loading


def _place(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith(("function-", "literal[", "list[")):
            continue  # pydantic's names for validator and union branches, not places in the file
        else:
            out += ("." if out else "") + str(part)
    return out


def _message(error: dict[str, Any]) -> str:
    kind = error["type"]
    if kind == "missing":
        return "missing required key"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "finite_number":
        return "expected a finite number (NaN and infinity are not allowed)"
    msg = str(error["msg"])
    return msg.removeprefix("Value error, ")


def _problems_from(err: pydantic.ValidationError) -> list[Problem]:
    problems = []
    for e in err.errors():
        problems.append(Problem(_place(tuple(e["loc"])), _message(e)))
    return problems


def parse_scenario(text: str | bytes, source: str | None = None) -> Scenario:
    """Parse and validate a scenario from JSON text.

    Args:
        text: the file's content.
        source: a name for messages (a path or an upload name).

    Raises:
        ScenarioError: with every problem and its place.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError(
            [Problem("", f"file is {len(text)} bytes, over the limit of {MAX_FILE_BYTES} bytes")], source
        )
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ScenarioError([Problem("", f"not UTF-8 text (byte {e.start})")], source) from None
    with _collector_paused():
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise ScenarioError(
                [Problem(f"line {e.lineno}, column {e.colno}", f"malformed JSON: {e.msg}")], source
            ) from None
        except RecursionError:
            raise ScenarioError([Problem("", "malformed JSON: nested too deeply")], source) from None
        except ValueError as e:  # an integer of more than sys.get_int_max_str_digits() digits
            raise ScenarioError([Problem("", f"malformed JSON: {e}")], source) from None
        return scenario_from_data(data, source)


_gc_lock = threading.Lock()
_gc_pausers = 0
_gc_was_enabled = False


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Pause Python's cycle collector while a document is decoded and validated.

    Decoding builds up to millions of small lists and dicts, none of them in a cycle; the collector
    would walk them over and over (a 17 MB document: 5.6 s with it, 0.9 s without). Nested and
    concurrent pauses are counted: the collector comes back, if it was on, when the last one ends.
    """
    global _gc_pausers, _gc_was_enabled
    with _gc_lock:
        if _gc_pausers == 0:
            _gc_was_enabled = gc.isenabled()
            gc.disable()
        _gc_pausers += 1
    try:
        yield
    finally:
        with _gc_lock:
            _gc_pausers -= 1
            if _gc_pausers == 0 and _gc_was_enabled:
                gc.enable()


def scenario_from_data(data: Any, source: str | None = None) -> Scenario:
    """Validate a decoded JSON document and convert it to a Scenario."""
    if not isinstance(data, dict):
        raise ScenarioError([Problem("", "expected a JSON object at the top level")], source)
    if data.get("format") not in (None, *FORMATS):
        raise ScenarioError(
            [Problem("format", f"unsupported format {data.get('format')!r}; expected {FORMAT!r} or {FORMAT_2!r}")],
            source,
        )
    problems = cost_problems(data)
    if problems:
        raise ScenarioError(problems, source)
    version2 = data.get("format") == FORMAT_2
    try:
        model = (ScenarioModel2 if version2 else ScenarioModel).model_validate(data)
    except pydantic.ValidationError as err:
        raise ScenarioError(_problems_from(err), source) from None
    shapes: list[list[np.ndarray]] | None = None
    if version2:
        shapes, problems = resolve_shapes(model)
        if problems:
            raise ScenarioError(problems, source)
    formations = [s[0] for s in shapes] if shapes is not None else [_array(g.formation) for g in model.groups]
    problems, edges = _semantic_problems(model, formations)
    if problems:
        raise ScenarioError(problems, source)
    if shapes is None:
        return to_scenario(model, edges)
    problems = storyboard_problems(model, shapes)
    if problems:
        raise ScenarioError(problems, source)
    scenario = to_scenario(model, edges, shapes=shapes)
    problems = jump_problems(scenario)  # the assignment runs here (and is kept for the run)
    if problems:
        raise ScenarioError(problems, source)
    return scenario


def _array(points: list[tuple[float, float]]) -> npt.NDArray[np.float64]:
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def resolve_shapes(model: ScenarioModel2) -> tuple[list[list[np.ndarray]], list[Problem]]:
    """Every key's offsets (m_k, 2) of every group, in slot order, and the problems of resolving them.

    The first key sets the group's robot count m; a later text or template key is made with m
    points, explicit points must have m. Text and templates come from ``core.geometry.shapes``, imported
    here only (text rendering stays off the controller's import chain).
    """
    out: list[list[np.ndarray]] = []
    problems: list[Problem] = []
    robots = 0
    for gi, g in enumerate(model.groups):
        arrays: list[np.ndarray] = []
        m: int | None = None
        for k, key in enumerate(g.shapes):
            here = f"groups[{gi}].shapes[{k}]"
            try:
                points = _resolve_key(key, m, here)
            except ValueError as err:
                problems.append(Problem(f"{here}.{key.kind}", str(err)))
                points = np.zeros((m or 0, 2))
            except ImportError:  # core.geometry.shapes is not there (a build without the shape module)
                problems.append(
                    Problem(f"{here}.{key.kind}", f"{key.kind} shapes need core.geometry.shapes, not installed")
                )
                points = np.zeros((m or 0, 2))
            if not np.all(np.isfinite(points)):
                problems.append(Problem(f"{here}.{key.kind}", "the shape has non-finite points"))
                points = np.zeros((m or 0, 2))
            robots += points.shape[0] if m is None else 0
            if m is None and robots > MAX_ROBOTS:  # a text without a count: its points are known only now
                problems.append(
                    Problem(f"{here}.{key.kind}", f"{robots} robots in all, over the limit of {MAX_ROBOTS}")
                )
                return out, problems
            if m is None:
                m = points.shape[0]
                if m == 0:
                    problems.append(Problem(f"{here}.{key.kind}", "the first shape has no points"))
            elif points.shape[0] != m:
                problems.append(
                    Problem(
                        f"{here}.{key.kind}",
                        f"{points.shape[0]} points, but the group has {m} robots (its first shape's count); "
                        "they must be equal",
                    )
                )
            arrays.append(points)
        out.append(arrays)
    return out, problems


def _resolve_key(key: ShapeModel, m: int | None, here: str) -> np.ndarray:
    """One key's (count, 2) offsets (m: the group's robot count, None for the first key)."""
    if key.points is not None:
        return _array(key.points)
    if key.captured is not None:
        return _array(key.captured)
    from core.geometry import shapes  # text and templates only: matplotlib stays off the controller's imports

    if key.template is not None:
        spec = key.template
        count = spec.count if spec.count is not None else m
        if count is None and spec.rows is not None and spec.cols is not None:
            count = spec.rows * spec.cols
        if count is None:
            raise ValueError("count is required for the first shape (it sets the group's robot count)")
        extra = {name: getattr(spec, name) for name in ("rows", "cols") if getattr(spec, name) is not None}
        if spec.heading:
            extra["heading"] = spec.heading
        return np.asarray(shapes.template(spec.kind, count, spec.spacing, **extra), dtype=np.float64).reshape(-1, 2)
    spec = key.text
    assert spec is not None
    count = spec.count if spec.count is not None else m
    return np.asarray(
        shapes.text_points(spec.text, spacing=spec.spacing, count=count, height=spec.height), dtype=np.float64
    ).reshape(-1, 2)


def storyboard_problems(model: ScenarioModel2, shapes: list[list[np.ndarray]]) -> list[Problem]:
    """The keys' times in order, each morph starting after the previous key, the assignment's limits."""
    problems: list[Problem] = []
    entries = 0
    for gi, g in enumerate(model.groups):
        first = g.shapes[0]
        if first.time != 0:
            problems.append(
                Problem(
                    f"groups[{gi}].shapes[0].time", f"the first shape is the start: time must be 0, got {first.time:g}"
                )
            )
        if first.morph != 0:
            problems.append(
                Problem(
                    f"groups[{gi}].shapes[0].morph",
                    f"the first shape is the start: morph must be 0, got {first.morph:g}",
                )
            )
        for k in range(1, len(g.shapes)):
            key, before = g.shapes[k], g.shapes[k - 1]
            here = f"groups[{gi}].shapes[{k}]"
            if key.time <= before.time:
                problems.append(Problem(f"{here}.time", f"times must increase: {key.time:g} after {before.time:g}"))
            elif key.time - key.morph < before.time:
                problems.append(
                    Problem(
                        f"{here}.morph",
                        f"the morph of {key.morph:g} s would start at {key.time - key.morph:g} s, before the "
                        f"previous shape is reached at {before.time:g} s",
                    )
                )
        m = shapes[gi][0].shape[0]
        if len(g.shapes) > 1:
            if m > storyboard.MAX_ASSIGNMENT_ROBOTS:
                problems.append(
                    Problem(
                        f"groups[{gi}].shapes",
                        f"a group of {m} robots cannot morph: the assignment is limited to "
                        f"{storyboard.MAX_ASSIGNMENT_ROBOTS} robots per group (its cost matrix is m^2)",
                    )
                )
            entries += m * m * (len(g.shapes) - 1)
    if entries > storyboard.MAX_ASSIGNMENT_ENTRIES:
        problems.append(
            Problem(
                "groups",
                f"the morphs need {entries} assignment cost entries in all (m^2 per morph), over the limit of "
                f"{storyboard.MAX_ASSIGNMENT_ENTRIES}",
            )
        )
    return problems


def jump_problems(scenario: Scenario) -> list[Problem]:
    """A zero-length morph whose jump of the mix-up index reaches eps, placed (``core.geometry.storyboard.jumps``)."""
    return [
        Problem(
            f"groups[{jump.group}].shapes[{jump.key}].morph",
            f"a zero-length morph jumps the formation mix-up index by {jump.value:.4g} m, not below "
            f"eps = {scenario.params.epsilon:g} m (condition (6)); give it a duration",
        )
        for jump in storyboard.jumps(scenario)
    ]


def cost_problems(data: dict[str, Any]) -> list[Problem]:
    """What a decoded document asks to build, counted from its lists alone (robots, graph edges
    explicit and generated, waypoints) against the limits, before anything is validated or built.

    A malformed part is skipped here: validation then reports it with its place.
    """
    groups = data.get("groups")
    if not isinstance(groups, list):
        return []
    if len(groups) > MAX_GROUPS:
        return [Problem("groups", f"{len(groups)} groups, over the limit of {MAX_GROUPS}")]
    problems: list[Problem] = []
    robots = edges = waypoint_count = key_points = 0
    for gi, g in enumerate(groups):
        if not isinstance(g, dict):
            continue
        here = f"groups[{gi}]"
        m = len(g["formation"]) if isinstance(g.get("formation"), list) else 0
        if isinstance(g.get("shapes"), list):
            m, points, problem = _shape_costs(g["shapes"], here)
            key_points += points
            if problem is not None:
                problems.append(problem)
        robots += m
        graph = g.get("graph", "delaunay")
        if isinstance(graph, list):
            e, what = len(graph), f"{len(graph)} explicit edges"
        elif isinstance(graph, str) and graph in graphs.GRAPH_KINDS:
            e = graphs.edge_count(graph, m)
            what = f"graph {graph!r} on {m} robots makes {'up to ' if graph == 'delaunay' else ''}{e} edges"
        else:
            e = 0
        if e > MAX_EDGES:
            problems.append(Problem(f"{here}.graph", f"{what}, over the limit of {MAX_EDGES} graph edges per scenario"))
        edges += e
        path = g.get("path")
        waypoints = path.get("waypoints") if isinstance(path, dict) else None
        waypoint_count += len(waypoints) if isinstance(waypoints, list) else 0
        if isinstance(waypoints, list) and len(waypoints) > MAX_WAYPOINTS:
            problems.append(
                Problem(
                    f"{here}.path.waypoints",
                    f"{len(waypoints)} waypoints, over the limit of {MAX_WAYPOINTS}",
                )
            )
        for key in ("initial_positions", "initial_velocities"):
            values = g.get(key)
            if isinstance(values, list) and len(values) > MAX_ROBOTS:
                message = f"{len(values)} entries, over the limit of {MAX_ROBOTS} robots"
                problems.append(Problem(f"{here}.{key}", message))
    if robots > MAX_ROBOTS:
        message = f"{robots} robots in all, over the limit of {MAX_ROBOTS}"
        problems.insert(0, Problem("groups", message))
    if key_points > storyboard.MAX_KEY_POINTS:
        message = f"the shapes have {key_points} points in all, over the limit of {storyboard.MAX_KEY_POINTS}"
        problems.append(Problem("groups", message))
    if waypoint_count > MAX_ALL_WAYPOINTS and not any(p.place.endswith(".waypoints") for p in problems):
        message = f"{waypoint_count} waypoints in all paths, over the limit of {MAX_ALL_WAYPOINTS} per scenario"
        problems.append(Problem("groups", message))
    if edges > MAX_EDGES and not any(p.place.endswith(".graph") for p in problems):
        problems.append(
            Problem(
                "groups",
                f"the graphs make {edges} edges in all (explicit and generated), "
                f"over the limit of {MAX_EDGES} graph edges per scenario",
            )
        )
    return problems


def _shape_count(shape: Any) -> int:
    """Points a decoded key declares (explicit points, or a text's or template's count; 0 if unknown)."""
    if not isinstance(shape, dict):
        return 0
    for kind in ("points", "captured"):
        if isinstance(shape.get(kind), list):
            return len(shape[kind])
    for kind in ("template", "text"):
        spec = shape.get(kind)
        if isinstance(spec, dict):
            count = spec.get("count")
            if isinstance(count, int) and not isinstance(count, bool):
                return count
            rows, cols = spec.get("rows"), spec.get("cols")
            if all(isinstance(x, int) and not isinstance(x, bool) for x in (rows, cols)):
                return int(rows) * int(cols)
    return 0


def _shape_costs(shapes: list[Any], here: str) -> tuple[int, int, Problem | None]:
    """(robots, key points, a problem) of a decoded group's storyboard, counted before validation."""
    if len(shapes) > storyboard.MAX_KEYS:
        return (
            0,
            0,
            Problem(f"{here}.shapes", f"{len(shapes)} shapes, over the limit of {storyboard.MAX_KEYS} per group"),
        )
    counts = [_shape_count(s) for s in shapes]
    m = counts[0] if counts else 0
    # A later key without a count is made with the group's m points.
    points = sum(c if c else m for c in counts)
    if any(c > MAX_ROBOTS for c in counts):
        k = next(i for i, c in enumerate(counts) if c > MAX_ROBOTS)
        return m, points, Problem(f"{here}.shapes[{k}]", f"{counts[k]} points, over the limit of {MAX_ROBOTS} robots")
    return min(m, MAX_ROBOTS + 1), points, None


_NOT_REGULAR = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _not_regular(mode: int) -> Problem | None:
    if stat.S_ISREG(mode):
        return None
    kind = next((name for test, name in _NOT_REGULAR if test(mode)), "not a file")
    return Problem("", f"not a regular file but {kind}: a scenario is read from a regular file")


def load_scenario(path: str | os.PathLike[str]) -> Scenario:
    """Load a scenario file. Raises ScenarioError (with places) or OSError (missing, unreadable).

    Only a regular file is read (``/dev/zero`` never ends, a FIFO blocks until a writer comes, a
    directory has no text), and at most MAX_FILE_BYTES + 1 bytes of it, whatever its size says.
    """
    path = Path(path)
    problem = _not_regular(path.stat().st_mode)  # stat first: opening a FIFO blocks
    if problem is not None:
        raise ScenarioError([problem], str(path))
    # Non-blocking, so that a FIFO swapped in after the stat cannot block; checked again on the fd.
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    with os.fdopen(fd, "rb") as f:
        info = os.fstat(f.fileno())
        problem = _not_regular(info.st_mode)
        if problem is None and info.st_size > MAX_FILE_BYTES:
            problem = Problem("", f"file is {info.st_size} bytes, over the limit of {MAX_FILE_BYTES} bytes")
        if problem is not None:
            raise ScenarioError([problem], str(path))
        text = f.read(MAX_FILE_BYTES + 1)
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError([Problem("", f"file is over the limit of {MAX_FILE_BYTES} bytes")], str(path))
    return parse_scenario(text, str(path))


def _semantic_problems(
    model: ScenarioModel, formations: list[npt.NDArray[np.float64]]
) -> tuple[list[Problem], list[npt.NDArray[np.int64]]]:
    """The problems beyond the schema's, and every group's resolved edges (built once, here).

    Args:
        model: the validated file model (either format).
        formations: every group's starting offsets S_0, (m, 2) (format 1: its ``formation``).
    """
    problems: list[Problem] = []
    resolved: list[npt.NDArray[np.int64]] = []
    bad_groups: set[int] = set()
    steps = model.duration / model.params.control_period
    if steps > MAX_STEPS:
        problems.append(
            Problem("duration", f"{model.duration:g} s is {steps:.0f} control steps, over the limit of {MAX_STEPS}")
        )
    seen: dict[str, int] = {}
    for gi, g in enumerate(model.groups):
        here = f"groups[{gi}]"
        if g.name in seen:
            problems.append(Problem(f"{here}.name", f"duplicate group name {g.name!r} (also groups[{seen[g.name]}])"))
        seen.setdefault(g.name, gi)
        m = len(formations[gi])
        bad_edge = False
        if isinstance(g.graph, list):
            for k, (a, b) in enumerate(g.graph):
                if not (0 <= a < m and 0 <= b < m):
                    problems.append(Problem(f"{here}.graph[{k}]", f"robot index out of range 0..{m - 1}: [{a}, {b}]"))
                    bad_edge = True
                elif a == b:
                    problems.append(
                        Problem(f"{here}.graph[{k}]", f"an edge must join two different robots: [{a}, {b}]")
                    )
                    bad_edge = True
        if bad_edge:
            bad_groups.add(gi)
            resolved.append(np.zeros((0, 2), dtype=np.int64))
        else:
            edges = (
                graphs.build_edges(g.graph, formations[gi])
                if isinstance(g.graph, str)
                else graphs.normalize_edges(g.graph)
            )
            resolved.append(edges)
        for key in ("initial_positions", "initial_velocities"):
            values = getattr(g, key)
            if values is not None and len(values) != m:
                problems.append(Problem(f"{here}.{key}", f"expected {m} entries (one per robot), got {len(values)}"))
        times = [w.t for w in g.path.waypoints]
        for k in range(1, len(times)):
            if times[k] <= times[k - 1]:
                problems.append(
                    Problem(
                        f"{here}.path.waypoints[{k}].t", f"times must increase: {times[k]:g} after {times[k - 1]:g}"
                    )
                )
    # Connectivity, all groups in one pass (a group with a bad edge is reported for that alone).
    counts = graphs.parts_per_group([len(f) for f in formations], resolved)
    for gi, parts in enumerate(counts):
        if parts > 1 and gi not in bad_groups:
            message = f"the communication graph is disconnected ({parts} parts); it must be connected"
            problems.append(Problem(f"groups[{gi}].graph", message))
    return problems, resolved


# ---------------------------------------------------------------------------------------------
# Conversion


def to_scenario(
    model: ScenarioModel,
    edges_of: list[npt.NDArray[np.int64]] | None = None,
    *,
    shapes: list[list[np.ndarray]] | None = None,
) -> Scenario:
    """Convert a validated file model to the core Scenario.

    Args:
        model: the validated file model (either format).
        edges_of: every group's resolved edges, when they are built already.
        shapes: a format-2 model's resolved key offsets (``resolve_shapes``), when resolved already.
    """
    if isinstance(model, ScenarioModel2) and shapes is None:
        shapes, problems = resolve_shapes(model)
        if problems:
            raise ScenarioError(problems)
    groups = []
    for gi, g in enumerate(model.groups):
        keys: tuple[ShapeKey, ...] = ()
        if shapes is not None:
            keys = tuple(
                ShapeKey(
                    time=float(key.time), morph=float(key.morph), offsets=shapes[gi][k], spec=_key_spec(key),
                    transit=key.transit,
                )
                for k, key in enumerate(g.shapes)
            )
            offsets = shapes[gi][0]
        else:
            offsets = np.array(g.formation, dtype=np.float64).reshape(-1, 2)
        spec: str | list[list[int]] = g.graph if isinstance(g.graph, str) else [list(e) for e in g.graph]
        if edges_of is not None:
            edges = edges_of[gi]
        else:
            edges = graphs.build_edges(spec, offsets) if isinstance(spec, str) else graphs.normalize_edges(spec)
        groups.append(
            Group(
                name=g.name,
                color=g.color,
                formation=offsets,
                graph=spec,
                edges=edges,
                start=np.array(g.start, dtype=np.float64),
                path=DesiredPath(
                    interpolation=g.path.interpolation,
                    times=np.array([w.t for w in g.path.waypoints], dtype=np.float64),
                    points=np.array([w.at for w in g.path.waypoints], dtype=np.float64).reshape(-1, 2),
                ),
                initial_positions=None
                if g.initial_positions is None
                else np.array(g.initial_positions, dtype=np.float64),
                initial_velocities=None
                if g.initial_velocities is None
                else np.array(g.initial_velocities, dtype=np.float64),
                keys=keys,
            )
        )
    return Scenario(
        name=model.name,
        description=model.description,
        duration=model.duration,
        params=Params(**model.params.model_dump()),
        groups=tuple(groups),
        settle_time=model.settle_time,
        integration=Integration(method=model.integration.method, substeps=model.integration.substeps),
        controller=model.controller,
        orca=OrcaParams(**model.orca.model_dump()),
        robot=RobotLimits(**model.robot.model_dump()),
    )


def _points(array: np.ndarray) -> list[list[float]]:
    return [[float(x), float(y)] for x, y in np.asarray(array).reshape(-1, 2)]


def _key_spec(key: ShapeModel) -> dict[str, Any]:
    """A key's shape as the file writes it, without time and morph (``ShapeKey.spec``)."""
    kind = key.kind
    if kind in ("points", "captured"):
        return {kind: _points(_array(getattr(key, kind)))}
    spec = getattr(key, kind)
    return {kind: {k: v for k, v in spec.model_dump().items() if v is not None}}


def _key_document(key: ShapeKey) -> dict[str, Any]:
    doc: dict[str, Any] = {"time": float(key.time), "morph": float(key.morph)}
    if key.transit:  # written only when set: files without transit keys read and write as before
        doc["transit"] = True
    spec = key.spec or {"points": _points(key.offsets)}
    kind = next(iter(spec))
    if kind in ("points", "captured"):
        doc[kind] = _points(np.asarray(spec[kind], dtype=np.float64))
    else:
        doc[kind] = dict(spec[kind])
    return doc


def uses_format_2(scenario: Scenario) -> bool:
    """Whether a scenario needs format 2 (a group has a storyboard)."""
    return any(g.keys for g in scenario.groups)


def migrate(scenario: Scenario) -> Scenario:
    """The same scenario in format 2: each group without a storyboard gets one key, its formation."""
    groups = tuple(
        g
        if g.keys
        else dataclasses.replace(
            g, keys=(ShapeKey(time=0.0, morph=0.0, offsets=g.formation, spec={"points": _points(g.formation)}),)
        )
        for g in scenario.groups
    )
    return dataclasses.replace(scenario, groups=groups)


def to_document(scenario: Scenario, *, resolve_graphs: bool = False, version: int | None = None) -> dict[str, Any]:
    """The canonical JSON document of a scenario.

    Args:
        scenario: the scenario.
        resolve_graphs: write every graph as its explicit edge list (the scenario as run).
        version: the file format, 1 or 2; default 2 if a group has a storyboard, else 1.
    """
    version2 = uses_format_2(scenario) if version is None else version == 2
    if not version2 and uses_format_2(scenario):
        raise ValueError("this scenario has a storyboard: it can only be written as format 2")
    groups = []
    for g in scenario.groups:
        doc: dict[str, Any] = {"name": g.name}
        if g.color is not None:
            doc["color"] = g.color
        if version2:
            keys = g.keys or migrate(dataclasses.replace(scenario, groups=(g,))).groups[0].keys
            doc["shapes"] = [_key_document(key) for key in keys]
            if not np.array_equal(keys[0].offsets, g.formation):  # the formation edited after the keys were made
                doc["shapes"][0] = {"time": 0.0, "morph": 0.0, "points": _points(g.formation)}
        else:
            doc["formation"] = _points(g.formation)
        doc["graph"] = (
            [[int(a), int(b)] for a, b in g.edges] if resolve_graphs or not isinstance(g.graph, str) else g.graph
        )
        doc["start"] = [float(g.start[0]), float(g.start[1])]
        doc["path"] = {
            "interpolation": g.path.interpolation,
            "waypoints": [
                {"t": float(t), "at": [float(p[0]), float(p[1])]}
                for t, p in zip(g.path.times, g.path.points, strict=True)
            ],
        }
        if g.initial_positions is not None:
            doc["initial_positions"] = _points(g.initial_positions)
        if g.initial_velocities is not None:
            doc["initial_velocities"] = _points(g.initial_velocities)
        groups.append(doc)
    return {
        "format": FORMAT_2 if version2 else FORMAT,
        "name": scenario.name,
        "description": scenario.description,
        "duration": float(scenario.duration),
        "settle_time": float(scenario.settle_time),
        "integration": {"method": scenario.integration.method, "substeps": scenario.integration.substeps},
        "params": {f.name: float(getattr(scenario.params, f.name)) for f in dataclasses.fields(scenario.params)},
        "controller": scenario.controller,
        "orca": {
            f.name: int(getattr(scenario.orca, f.name))
            if f.name == "max_neighbors"
            else float(getattr(scenario.orca, f.name))
            for f in dataclasses.fields(scenario.orca)
        },
        "robot": {
            f.name: (None if getattr(scenario.robot, f.name) is None else float(getattr(scenario.robot, f.name)))
            if f.name != "saturate"
            else bool(scenario.robot.saturate)
            for f in dataclasses.fields(scenario.robot)
        },
        "groups": groups,
    }


def dumps(scenario: Scenario, *, resolve_graphs: bool = False, version: int | None = None) -> str:
    """The canonical JSON text of a scenario (two-space indent, newline at the end; ``version`` as to_document)."""
    document = to_document(scenario, resolve_graphs=resolve_graphs, version=version)
    return _compact_pairs(json.dumps(document, indent=2)) + "\n"


def _compact_pairs(text: str) -> str:
    """Put short numeric arrays ([x, y] and [a, b]) on one line, for readable files."""
    number = r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
    return re.sub(rf"\[\s*({number}),\s*({number})\s*\]", r"[\1, \2]", text)


def save_scenario(scenario: Scenario, path: str | os.PathLike[str]) -> None:
    """Save a scenario in the canonical format, atomically."""
    atomic_write_text(path, dumps(scenario))
