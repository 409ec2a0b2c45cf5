"""A group's storyboard in the designer's document: the key commands and the file form.

The key commands (``add_key``, ``set_key_time``, ``set_key_morph``, ``set_key_shape``, ``move_key``,
``delete_key``) change a draft of :class:`~app.designer.document.Document` (its ``group``, ``keys`` and
``key`` methods); ``working_form`` and ``file_form`` turn a document into the form every formation edit
works on and back (see the document module's docstring for the format rules).
"""

from __future__ import annotations

import copy
import json
from typing import Any, Protocol

from core.files import scenario_file
from core.model.scenario import Scenario


class Draft(Protocol):
    """What the storyboard's edits need of the document's draft (``app.designer.document._Draft``, which calls
    them): a group's dict, its storyboard, one key of it."""

    def group(self, gid: int | None) -> dict[str, Any]: ...

    def keys(self, gid: int | None) -> list[dict[str, Any]]: ...

    def key(self, gid: int | None, k: int, *, first: bool = False) -> tuple[dict[str, Any], list[dict[str, Any]]]: ...


DEFAULT_KEY_GAP = 20.0
"""s: time given to a new key after the group's last one."""
DEFAULT_MORPH = 10.0
"""s: the morph duration of a new key (at most the gap to the key before it)."""
SHAPE_KINDS = scenario_file.SHAPE_KINDS
KEY_OPS = frozenset({"add_key", "set_key_time", "set_key_morph", "set_key_shape", "move_key", "delete_key"})
"""The storyboard's commands (each edits one group's keys)."""


class EditRefused(ValueError):
    """An edit would make the scenario invalid, or addresses a group that is gone; nothing changed."""


def _xy(at: Any) -> list[float]:
    return [float(at[0]), float(at[1])]


def working_form(doc: dict[str, Any], scenario: Scenario) -> dict[int, list[list[float]]]:
    """Give every format-2 group of ``doc`` its first key's offsets as ``formation`` (from the loaded
    ``scenario``), so that formation edits work on both formats. Returns those offsets by id() of the
    group's dict, for ``file_form`` to see whether a command changed them."""
    firsts = {}
    for g, loaded in zip(doc.get("groups", []), scenario.groups, strict=False):
        if "shapes" in g and "formation" not in g:
            g["formation"] = [[float(x), float(y)] for x, y in loaded.formation.tolist()]
            firsts[id(g)] = copy.deepcopy(g["formation"])
    return firsts


def uses_storyboard(g: dict[str, Any]) -> bool:
    """Whether a group (file or working form) uses a format-2 feature: more than one key, or a
    first key that is not plain points."""
    shapes = g.get("shapes")
    return isinstance(shapes, list) and (len(shapes) > 1 or (len(shapes) == 1 and "points" not in shapes[0]))


def file_form(doc: dict[str, Any], firsts: dict[int, list[list[float]]]) -> None:
    """Put ``doc`` back in file form, in place: format 2 if some group uses a storyboard (every
    group then has ``shapes``), format 1 otherwise (every group has ``formation``).

    A group with both (a format-2 group in working form, or one that just got its first key) keeps
    its first key unless the command changed ``formation``; then its first key becomes those points.
    """
    groups = doc.get("groups")
    if not isinstance(groups, list) or not all(isinstance(g, dict) for g in groups):
        return  # the loader says what is wrong
    for g in groups:
        if "shapes" in g and "formation" in g:
            formation = g.pop("formation")
            if firsts.get(id(g)) != formation and isinstance(g["shapes"], list) and g["shapes"]:
                g["shapes"][0] = {"time": 0.0, "morph": 0.0, "points": formation}
    version2 = any(uses_storyboard(g) for g in groups)
    for g in groups:
        if version2 and "shapes" not in g and "formation" in g:
            g["shapes"] = [{"time": 0.0, "morph": 0.0, "points": g.pop("formation")}]
        elif not version2 and "shapes" in g and isinstance(g["shapes"], list) and len(g["shapes"]) == 1:
            g["formation"] = g.pop("shapes")[0]["points"]
    if groups or "format" in doc:
        doc["format"] = scenario_file.FORMAT_2 if version2 else scenario_file.FORMAT


def shape_spec(shape: Any) -> dict[str, Any]:
    """A key's shape as a command carries it: ``{"template": {...}}``, ``{"text": {...}}``,
    ``{"points": [[x, y], ...]}`` or ``{"captured": [[x, y], ...]}`` (offsets, m). Its contents are
    checked by the loader when the edit is applied."""
    if isinstance(shape, str):
        try:
            shape = json.loads(shape)
        except json.JSONDecodeError as err:
            raise EditRefused(f"a shape must be JSON: {err}") from None
    if not isinstance(shape, dict) or len(shape) != 1 or next(iter(shape)) not in SHAPE_KINDS:
        raise EditRefused(f"a shape is one of {', '.join(SHAPE_KINDS)}, as {{kind: value}}; got {shape!r}")
    kind, value = next(iter(shape.items()))
    if kind in ("points", "captured"):
        try:
            value = [_xy(p) for p in value]
        except (TypeError, ValueError, IndexError):
            raise EditRefused(f"{kind}: expected a list of [x, y] offsets in metres") from None
    elif not isinstance(value, dict):
        raise EditRefused(f"{kind}: expected an object of its settings, got {value!r}")
    return {kind: copy.deepcopy(value)}


def _first_key_spec(spec: dict[str, Any], m: int) -> dict[str, Any]:
    """A shape made the first key: a template without a robot count gets the group's (the first key sets it)."""
    kind, value = next(iter(spec.items()))
    if kind == "template" and "count" not in value and not ("rows" in value and "cols" in value):
        return {kind: {**value, "count": m}}
    if kind == "text" and "count" not in value:
        return {kind: {**value, "count": m}}
    return spec


def _timing_problem(name: str, shapes: list[dict[str, Any]], k: int, t: float, morph: float) -> str | None:
    """Why key k (of ``shapes``, itself excluded) cannot be reached at t after a morph of ``morph`` s."""
    if not (t == t and morph == morph) or t in (float("inf"), float("-inf")) or morph == float("inf"):
        return f"time and morph must be finite numbers of seconds, got {t!r} and {morph!r}"
    if morph < 0:
        return f"a morph cannot last {morph:g} s: it must be 0 or more"
    before, after = shapes[k - 1], shapes[k] if k < len(shapes) else None
    if t <= before["time"]:
        return (
            f"shape {k} of {name!r} at {t:g} s would not come after shape {k - 1} at {before['time']:g} s: shapes stay "
            "in time order (move a shape earlier or later to reorder)"
        )
    if after is not None and t >= after["time"]:
        return (
            f"shape {k} of {name!r} at {t:g} s would not come before shape {k + 1} at {after['time']:g} s: shapes stay "
            "in time order (move a shape earlier or later to reorder)"
        )
    if t - morph < before["time"]:
        return (
            f"the morph into shape {k} of {name!r} ({morph:g} s) would start at {t - morph:g} s, before shape {k - 1} "
            f"is reached at {before['time']:g} s: morphs cannot overlap (at most {t - before['time']:g} s here)"
        )
    if after is not None and after["time"] - after["morph"] < t:
        return (
            f"shape {k} of {name!r} reached at {t:g} s would overlap the morph into shape {k + 1}, which starts at "
            f"{after['time'] - after['morph']:g} s: morphs cannot overlap"
        )
    return None


def _add_key(d: Draft, gid, shape, time: float | None = None, morph: float | None = None) -> int:
    """A new key (at the end by default, DEFAULT_KEY_GAP after the last, morph DEFAULT_MORPH); with
    ``time`` given, it goes where that time falls. Returns its index."""
    spec = shape_spec(shape)
    g = d.group(gid)
    shapes = d.keys(gid)
    t = shapes[-1]["time"] + DEFAULT_KEY_GAP if time is None else float(time)
    k = next((i for i, key in enumerate(shapes) if key["time"] >= t), len(shapes))
    if k < len(shapes) and shapes[k]["time"] == t:
        raise EditRefused(f"shape {k} of {g['name']!r} is reached at {t:g} s already: two shapes cannot share a time")
    if k == 0:
        raise EditRefused(f"shape 0 of {g['name']!r} is its start at 0 s: a new shape comes after it")
    if morph is None:
        morph = min(DEFAULT_MORPH, t - shapes[k - 1]["time"])
        if k < len(shapes):
            morph = max(0.0, min(morph, shapes[k]["time"] - shapes[k]["morph"] - shapes[k - 1]["time"]))
    problem = _timing_problem(g["name"], shapes, k, t, float(morph))
    if problem:
        raise EditRefused(problem)
    shapes.insert(k, {"time": t, "morph": float(morph), **spec})
    return k


def _set_key_time(d: Draft, gid, k: int, t: float) -> None:
    key, shapes = d.key(gid, k)
    rest = shapes[:k] + shapes[k + 1 :]
    problem = _timing_problem(d.group(gid)["name"], rest, k, float(t), key["morph"])
    if problem:
        raise EditRefused(problem)
    key["time"] = float(t)


def _set_key_morph(d: Draft, gid, k: int, morph: float) -> None:
    key, shapes = d.key(gid, k)
    rest = shapes[:k] + shapes[k + 1 :]
    problem = _timing_problem(d.group(gid)["name"], rest, k, key["time"], float(morph))
    if problem:
        raise EditRefused(problem)
    key["morph"] = float(morph)


def _set_key_shape(d: Draft, gid, k: int, shape) -> None:
    key, shapes = d.key(gid, k, first=True)
    spec = shape_spec(shape)
    if k == 0:
        spec = _first_key_spec(spec, len(d.group(gid)["formation"]))
        d.group(gid).pop("formation")  # the first key is the formation now
    for kind in SHAPE_KINDS:
        key.pop(kind, None)
    key.update(spec)


def _move_key(d: Draft, gid, k: int, to: int) -> None:
    """Move shape k to place ``to``: the shapes between shift by one, the times and morph durations stay
    with their places (so times stay in order and morphs cannot overlap)."""
    _, shapes = d.key(gid, k, first=True)
    d.key(gid, to, first=True)
    if k == to:
        return
    g = d.group(gid)
    m = len(g["formation"])
    specs = [{kind: key[kind] for kind in SHAPE_KINDS if kind in key} for key in shapes]
    specs.insert(to, specs.pop(k))
    for i, (key, spec) in enumerate(zip(shapes, specs, strict=True)):
        for kind in SHAPE_KINDS:
            key.pop(kind, None)
        key.update(_first_key_spec(spec, m) if i == 0 else spec)
    if 0 in (k, to):
        g.pop("formation")  # the first key is the formation now


def _delete_key(d: Draft, gid, k: int) -> None:
    _, shapes = d.key(gid, k)
    shapes.pop(k)
