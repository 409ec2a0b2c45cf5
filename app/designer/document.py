"""The scenario a designer edits, as an immutable value, and the commands that change it.

A :class:`Document` is never changed: :meth:`Document.apply` turns one revision into the next and
returns a new value (prosemirror's transactions work this way). Each group carries a stable id
that survives edits of the others, and a :class:`Command` names its group by that id, never by an
index: a command whose group has been removed is refused with a message. Every command is
validated by the core loader; one that would make the scenario invalid is refused with the
loader's message and the document stays as it was.

A group's storyboard (format 2: ``shapes``, keys in time order, the first its starting picture) is
edited by the key commands (``add_key``, ``set_key_time``, ``set_key_morph``, ``set_key_shape``,
``move_key``, ``delete_key``). While a command runs, every group carries ``formation`` (its first
key's offsets), so the formation edits work on either format; afterwards the document is put back
in file form, and its format follows its content: format 2 exactly when some group uses a format-2
feature (more than one key, or a key from a template, text or capture), format 1 otherwise. The
format is never state of its own, so undoing the first key's addition gives back the format-1
document it was made from.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import re
from collections.abc import Callable
from typing import Any

from app.designer import templates
from app.designer.keys import (  # noqa: F401 (EditRefused, KEY_OPS, SHAPE_KINDS: the document's names)
    KEY_OPS,
    SHAPE_KINDS,
    EditRefused,
    _add_key,
    _delete_key,
    _move_key,
    _set_key_morph,
    _set_key_shape,
    _set_key_time,
    _xy,
    file_form,
    working_form,
)
from app.designer.labels import in_words as by_label
from app.designer.scene import PALETTE
from core.errors import Problem, ScenarioError
from core.files import scenario_file
from core.model import graphs
from core.model.params import Params
from core.model.scenario import Scenario
from core.results.words import at_time

DEFAULT_SEGMENT_TIME = 20.0
START_MATCH_M = 1e-6
"""m: a waypoint this close to a group's start stands at it (moving the start moves it too)."""

_PLACE_PART = re.compile(r"(\w+)(?:\[(\d+)\])?")
_PLACE_WORDS = {"waypoints": "waypoint", "shapes": "shape", "formation": "robot", "points": "point"}


def in_words(problem: Problem, doc: dict[str, Any], before: dict[str, Any] | None = None) -> str:
    """A problem with its place in the designer's words: by the label of the field that shows it
    (``app.designer.labels``: ``params.control_period: Input should be greater than 0`` as ``Ts, control period
    (s) must be greater than 0``), else ``groups[1].path.waypoints[1].t: times must increase`` as ``group 'blue',
    waypoint 1, time: times must increase`` (the numbers as the panels show them)."""
    labelled = by_label(problem.place, problem.message, doc, before)
    if labelled is not None:
        return labelled
    words = []
    for part in problem.place.split("."):
        match = _PLACE_PART.fullmatch(part)
        if match is None:
            words.append(part)
            continue
        name, index = match.group(1), match.group(2)
        groups = doc.get("groups") or []
        if name == "groups" and index is not None and int(index) < len(groups):
            words.append(f"group {groups[int(index)].get('name', index)!r}")
        elif name == "path":  # the waypoints are the path's
            continue
        elif index is not None and name in _PLACE_WORDS:
            words.append(f"{_PLACE_WORDS[name]} {index}")
        else:
            words.append("time" if part == "t" else part)
    place = ", ".join(words)
    return f"{place}: {problem.message}" if place else problem.message
"""s: time given to a new waypoint after the previous one."""
SMOOTH_SPEED = 0.15
"""m/s: the mean speed a one-waypoint path is timed for when it is made smooth."""
CLEARANCE = 2.0
"""m: the gap left between a new group and the nearest robot or path of the others."""
SETTINGS = ("name", "description", "duration", "settle_time", "params", "integration", "controller", "seed")
"""The document's keys outside ``groups``: what a settings edit (and its undo) touches."""


def empty_document(name: str = "untitled") -> dict[str, Any]:
    return scenario_file.to_document(Scenario(name=name, description="", duration=120.0, params=Params(), groups=()))


@dataclasses.dataclass(frozen=True)
class Command:
    """One edit, as data: replaying the same commands on the same document gives the same result.

    Args:
        op: the edit's name, one of :data:`OPS` (``add_group``, ``move_waypoint``, ...).
        group: the stable id of the group it edits (None: the program, or a new group).
        args: the edit's other arguments (waypoint and robot numbers, points, values), in order.
        kwargs: keyword arguments (a template's shape), as sorted pairs.
    """

    op: str
    group: int | None = None
    args: tuple = ()
    kwargs: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def make(cls, op: str, group: int | None = None, *args: Any, **kwargs: Any) -> Command:
        if op not in OPS:
            raise EditRefused(f"unknown edit {op!r}")
        return cls(op, group, tuple(args), tuple(sorted(kwargs.items())))

    @property
    def scope(self) -> frozenset:
        """What this command may change: group ids, ``"settings"``, or ``"all"`` (a load)."""
        if self.op in ("load", "restore"):
            return frozenset({"all"}) if self.op == "load" else frozenset(self.args[0])
        if self.group is None:
            return frozenset({"settings"})
        return frozenset({self.group})


@dataclasses.dataclass(frozen=True)
class Document:
    """One revision of the scenario under edit.

    Attributes:
        doc: the canonical file form (``massgame.scenario/1``, or ``/2`` when a group uses a
            storyboard); treat it as read-only.
        scenario: the same, loaded by the core.
        ids: the stable id of each group, in the order of ``doc["groups"]``.
        next_id: the id the next new group gets.
    """

    doc: dict[str, Any] = None  # type: ignore[assignment]
    scenario: Scenario = None  # type: ignore[assignment]
    ids: tuple[int, ...] = ()
    next_id: int = 1

    def __post_init__(self) -> None:
        if self.doc is None:  # Document(): an empty program
            first = Document.new()
            for field in ("doc", "scenario", "ids", "next_id"):
                object.__setattr__(self, field, getattr(first, field))

    @classmethod
    def new(cls, doc: dict[str, Any] | None = None) -> Document:
        """A first revision from a valid document (None: an empty program)."""
        doc = empty_document() if doc is None else copy.deepcopy(doc)
        file_form(doc, {})
        scenario = scenario_file.scenario_from_data(doc)
        n = len(scenario.groups)
        return cls(scenario_file.to_document(scenario), scenario, tuple(range(1, n + 1)), n + 1)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Document:
        return cls.new(scenario_file.to_document(scenario))

    # -- reading -------------------------------------------------------------------------------

    @property
    def group_names(self) -> list[str]:
        return [g["name"] for g in self.doc["groups"]]

    def index_of(self, gid: int | None) -> int:
        """The position of group ``gid``; EditRefused if it has been removed."""
        if gid is None or gid not in self.ids:
            raise EditRefused(f"group #{gid} no longer exists (deleted or replaced by a load): nothing changed")
        return self.ids.index(gid)

    def group(self, gid: int) -> dict[str, Any]:
        return self.doc["groups"][self.index_of(gid)]

    def id_named(self, name: str) -> int | None:
        names = self.group_names
        return self.ids[names.index(name)] if name in names else None

    def same_content(self, other: Document) -> bool:
        return self.ids == other.ids and json.dumps(self.doc, sort_keys=True) == json.dumps(other.doc, sort_keys=True)

    def free_spot(self, offsets: list[list[float]]) -> tuple[float, float]:
        """A start for a new formation clear of every robot and path of the others (to the right)."""
        points = []
        for g in self.scenario.groups:
            points += [p for p in (g.start + g.formation).tolist()] + g.path.points.tolist()
        if not points:
            return (0.0, 0.0)
        xs = [p[0] for p in points]
        ys = [p[1] for p in points]
        half = max((abs(o[0]) for o in offsets), default=0.0)
        return (round(max(xs) + CLEARANCE + half + self.scenario.params.safe_radius, 2), round(sum(ys) / len(ys), 2))

    # -- the one way to change it ----------------------------------------------------------------

    def apply(self, command: Command) -> tuple[Document, Any]:
        """The next revision and the edit's result (a new group's id, a waypoint number, a note).

        Raises:
            EditRefused: the command's group is gone, or the result would be invalid.
        """
        try:
            edit = OPS[command.op]
        except KeyError:
            raise EditRefused(f"unknown edit {command.op!r}") from None
        candidate = copy.deepcopy(self.doc)
        ids, next_id = list(self.ids), self.next_id
        state = _Draft(candidate, ids, next_id, self)
        state.firsts = working_form(candidate, self.scenario)
        result = edit(state, command.group, *command.args, **dict(command.kwargs))
        file_form(state.doc, state.firsts)
        try:
            scenario = scenario_file.scenario_from_data(state.doc)
        except ScenarioError as err:
            raise EditRefused("; ".join(in_words(p, state.doc, self.doc) for p in err.problems)) from None
        return Document(scenario_file.to_document(scenario), scenario, tuple(state.ids), state.next_id), result

    def edit(self, op: str, group: int | None = None, *args: Any, **kwargs: Any) -> tuple[Document, Any]:
        """Shorthand for ``apply(Command.make(op, group, *args, **kwargs))``."""
        return self.apply(Command.make(op, group, *args, **kwargs))

    def restore_command(self, scope: frozenset) -> Command:
        """A command that puts back this revision's ``scope`` (group ids and/or ``settings``): the
        body of an undo. A group in scope that this revision lacks is removed."""
        if "all" in scope:
            return Command("restore", None, (frozenset(scope), self.ids, _freeze(self.doc), "null"))
        groups = {g: (self.ids.index(g), self.doc["groups"][self.ids.index(g)]) for g in scope if g in self.ids}
        settings = {k: self.doc[k] for k in SETTINGS if k in self.doc} if "settings" in scope else None
        gids = tuple(sorted(g for g in scope if isinstance(g, int)))
        return Command("restore", None, (frozenset(scope), gids, _freeze(groups), _freeze(settings)))


@dataclasses.dataclass
class _Draft:
    """The mutable copy a command works on (it never escapes ``apply``)."""

    doc: dict[str, Any]
    ids: list[int]
    next_id: int
    base: Document
    firsts: dict[int, list[list[float]]] = dataclasses.field(default_factory=dict)
    """id() of each format-2 group's dict -> its first key's offsets as the command found them."""

    def group(self, gid: int | None) -> dict[str, Any]:
        return self.doc["groups"][self.base.index_of(gid)]

    def waypoint(self, gid: int | None, w: int) -> dict[str, Any]:
        g = self.group(gid)
        if not 0 <= w < len(g["path"]["waypoints"]):
            raise EditRefused(f"group {g['name']!r} has no waypoint {w}")
        return g["path"]["waypoints"][w]

    def explicit(self, gid: int | None) -> dict[str, Any]:
        g = self.group(gid)
        if "initial_positions" in g:
            raise EditRefused(f"group {g['name']!r} has explicit initial positions; edit them in the file")
        return g

    def robot(self, g: dict[str, Any], robot: int) -> None:
        if not 0 <= robot < len(g["formation"]):
            raise EditRefused(f"group {g['name']!r} has no robot {robot}")

    def keys(self, gid: int | None) -> list[dict[str, Any]]:
        """The group's storyboard, made (one key: its formation) if it has none yet."""
        g = self.group(gid)
        if "shapes" not in g:
            g["shapes"] = [{"time": 0.0, "morph": 0.0, "points": copy.deepcopy(g["formation"])}]
        return g["shapes"]

    def key(self, gid: int | None, k: int, *, first: bool = False) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        """Key k of the group and its storyboard; key 0 (the start) only where ``first`` allows it."""
        g = self.group(gid)
        shapes = self.keys(gid)
        if not isinstance(k, int) or isinstance(k, bool) or not 0 <= k < len(shapes):
            raise EditRefused(f"group {g['name']!r} has no shape {k!r} (it has shapes 0 to {len(shapes) - 1})")
        if k == 0 and not first:
            raise EditRefused(
                f"shape 0 of {g['name']!r} is its start (time 0, no morph): its time and morph cannot change, "
                "nor can it be deleted"
            )
        return shapes[k], shapes


def _freeze(value: Any) -> str:
    return json.dumps(value, sort_keys=True)


# -- the edits (each changes a draft; Document.apply validates the result) ------------------------


def _load(d: _Draft, _gid, doc_text: str) -> None:
    doc = json.loads(doc_text)
    d.doc.clear()
    d.doc.update(doc)
    n = len(doc.get("groups", []))
    d.ids = list(range(d.next_id, d.next_id + n))
    d.next_id += n


def _restore(d: _Draft, _gid, scope: frozenset, gids: tuple, groups_text: str, settings_text: str) -> None:
    if "all" in scope:
        d.doc.clear()
        d.doc.update(json.loads(groups_text))
        d.ids = list(gids)
        d.next_id = max([d.next_id, *[g + 1 for g in gids]])
        return
    groups = {int(k): v for k, v in json.loads(groups_text).items()}
    settings = json.loads(settings_text)
    if settings is not None:
        for k in SETTINGS:
            d.doc.pop(k, None)
        d.doc.update(settings)
    for gid in gids:
        if gid in d.ids:  # drop the current version; put the kept one back where it was
            i = d.ids.index(gid)
            d.ids.pop(i)
            d.doc["groups"].pop(i)
        if gid in groups:
            at, body = groups[gid]
            at = min(at, len(d.ids))
            d.ids.insert(at, gid)
            d.doc["groups"].insert(at, body)
    d.next_id = max([d.next_id, *[g + 1 for g in gids]])


def default_graph(template: str) -> str:
    """The graph a new formation gets: the file's default (``mesh``: Delaunay's short edges, bounded
    degree), a ring the cycle, a line the path.

    Plain Delaunay on points of one circle is a fan: one robot linked to all the others (degree
    m - 1, lambda_max(L) = m), which steps past the formation barrier at 10 Hz as soon as the ring
    moves (``core.checks.stiffness`` predicts it).
    """
    return {"circle": "ring", "line": "path"}.get(template, graphs.DEFAULT_GRAPH)


def _add_group(d: _Draft, _gid, template: str = "grid", *, start=None, name: str | None = None, **shape: Any) -> int:
    try:
        offsets = templates.formation(template, **shape)
    except ValueError as err:
        raise EditRefused(str(err)) from None
    taken = {g["name"] for g in d.doc["groups"]}
    if name is None:
        name = next(f"group{k}" for k in range(1, len(taken) + 2) if f"group{k}" not in taken)
    at = d.base.free_spot(offsets) if start is None else _xy(start)
    gid = d.next_id
    d.doc["groups"].append({
        "name": name,
        "color": PALETTE[len(d.doc["groups"]) % len(PALETTE)],
        "formation": offsets,
        "graph": default_graph(template),
        "start": list(at),
        "path": {"interpolation": "timed", "waypoints": [{"t": 0.0, "at": list(at)}]},
    })  # fmt: skip
    d.ids.append(gid)
    d.next_id += 1
    return gid


def _set_template(d: _Draft, gid, template: str, **shape: Any) -> None:
    try:
        offsets = templates.formation(template, **shape)
    except ValueError as err:
        raise EditRefused(str(err)) from None
    g = d.group(gid)
    g["formation"], g["graph"] = offsets, default_graph(template)
    g.pop("initial_positions", None)
    g.pop("initial_velocities", None)


def _rename(d: _Draft, gid, name: str) -> None:
    d.group(gid)["name"] = name.strip()


def _recolor(d: _Draft, gid, color: str) -> None:
    d.group(gid)["color"] = color


def _delete_group(d: _Draft, gid) -> None:
    i = d.base.index_of(gid)
    d.doc["groups"].pop(i)
    d.ids.pop(i)


def _set_graph(d: _Draft, gid, graph) -> None:
    d.group(gid)["graph"] = [list(e) for e in graph] if isinstance(graph, (list, tuple)) else graph


def _toggle_edge(d: _Draft, gid, a: int, b: int) -> None:
    i = d.base.index_of(gid)
    edges = [list(e) for e in d.base.scenario.groups[i].edges.tolist()]
    edge = sorted([int(a), int(b)])
    d.group(gid)["graph"] = [e for e in edges if e != edge] if edge in edges else edges + [edge]


def _add_robot(d: _Draft, gid, at) -> int:
    g = d.explicit(gid)
    g["formation"].append([float(at[0]) - g["start"][0], float(at[1]) - g["start"][1]])
    g.pop("initial_velocities", None)
    return len(g["formation"]) - 1


def _move_robot(d: _Draft, gid, robot: int, at) -> None:
    g = d.explicit(gid)
    d.robot(g, robot)
    g["formation"][robot] = [float(at[0]) - g["start"][0], float(at[1]) - g["start"][1]]


def _delete_robot(d: _Draft, gid, robot: int) -> None:
    g = d.explicit(gid)
    d.robot(g, robot)
    if len(g["formation"]) == 1:
        raise EditRefused(f"robot {robot} is the last of group {g['name']!r}: delete the group instead")
    g["formation"].pop(robot)
    g.pop("initial_velocities", None)
    if isinstance(g["graph"], list):  # drop its edges and renumber the robots after it
        g["graph"] = [[a - (a > robot), b - (b > robot)] for a, b in g["graph"] if robot not in (a, b)]


def _set_start(d: _Draft, gid, at) -> None:
    """The group's start moves, and the path's first waypoints that stand at the old start (its t = 0
    waypoint, a hold there) move with it: else the group sets off at once for the old place. A first
    waypoint placed elsewhere stays where the person put it."""
    g = d.group(gid)
    old, new = [float(c) for c in g["start"]], _xy(at)
    for waypoint in g["path"]["waypoints"]:
        if max(abs(float(a) - b) for a, b in zip(waypoint["at"], old, strict=True)) > START_MATCH_M:
            break
        waypoint["at"] = list(new)
    g["start"] = new


def _append_waypoint(d: _Draft, gid, at, t: float | None = None) -> int:
    waypoints = d.group(gid)["path"]["waypoints"]
    when = t if t is not None else (waypoints[-1]["t"] + DEFAULT_SEGMENT_TIME if waypoints else 0.0)
    waypoints.append({"t": float(when), "at": _xy(at)})
    return len(waypoints) - 1


def _move_waypoint(d: _Draft, gid, w: int, at) -> None:
    d.waypoint(gid, w)["at"] = _xy(at)


def _set_waypoint_time(d: _Draft, gid, w: int, t: float) -> None:
    d.waypoint(gid, w)["t"] = float(t)


def _delete_waypoint(d: _Draft, gid, w: int) -> None:
    d.waypoint(gid, w)
    waypoints = d.group(gid)["path"]["waypoints"]
    if len(waypoints) == 1:
        raise EditRefused("a path needs at least one waypoint")
    waypoints.pop(w)


def _set_interpolation(d: _Draft, gid, interpolation: str) -> str:
    """A one-waypoint path made smooth or timed would hold still, so it becomes a move from the
    group's start (t = 0) to that waypoint, timed for about 0.15 m/s. Returns a note."""
    g = d.group(gid)
    path = g["path"]
    path["interpolation"] = interpolation
    if interpolation in ("smooth", "timed") and len(path["waypoints"]) == 1:
        goal = path["waypoints"][0]["at"]
        distance = ((goal[0] - g["start"][0]) ** 2 + (goal[1] - g["start"][1]) ** 2) ** 0.5
        if distance > 1e-9:
            arrive = float(max(DEFAULT_SEGMENT_TIME, round(distance / SMOOTH_SPEED)))
            path["waypoints"] = [{"t": 0.0, "at": list(g["start"])}, {"t": arrive, "at": goal}]
            return (
                f"the path of {g['name']} now starts at its start position (t = 0) and reaches the waypoint "
                f"at {at_time(arrive)}; change the times in the Path panel"
            )
    return ""


def _set_param(d: _Draft, _gid, name: str, value: float) -> None:
    if name not in d.doc["params"]:
        raise EditRefused(f"unknown parameter {name!r}")
    d.doc["params"][name] = float(value)


def _set_setting(d: _Draft, _gid, name: str, value: Any) -> None:
    """``name``, ``description``, ``duration``, ``settle_time``, ``integration.method``/``substeps``."""
    if name.startswith("integration."):
        d.doc["integration"][name.split(".", 1)[1]] = value
    elif name in ("name", "description", "duration", "settle_time"):
        d.doc[name] = value
    else:
        raise EditRefused(f"unknown setting {name!r}")


OPS: dict[str, Callable[..., Any]] = {
    "load": _load,
    "restore": _restore,
    "add_group": _add_group,
    "set_template": _set_template,
    "rename_group": _rename,
    "recolor_group": _recolor,
    "delete_group": _delete_group,
    "set_graph": _set_graph,
    "toggle_edge": _toggle_edge,
    "add_robot": _add_robot,
    "move_robot": _move_robot,
    "delete_robot": _delete_robot,
    "set_start": _set_start,
    "append_waypoint": _append_waypoint,
    "move_waypoint": _move_waypoint,
    "set_waypoint_time": _set_waypoint_time,
    "delete_waypoint": _delete_waypoint,
    "set_interpolation": _set_interpolation,
    "set_param": _set_param,
    "set_setting": _set_setting,
    "add_key": _add_key,
    "set_key_time": _set_key_time,
    "set_key_morph": _set_key_morph,
    "set_key_shape": _set_key_shape,
    "move_key": _move_key,
    "delete_key": _delete_key,
}


def load_command(doc: dict[str, Any]) -> Command:
    """A command that replaces the whole program (a preset, an upload, a saved file)."""
    return Command("load", None, (json.dumps(doc, sort_keys=True),))
