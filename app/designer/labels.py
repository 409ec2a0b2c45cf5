"""The designer's words for the document's places and commands: the labels of the fields people see.

- ``PARAMS``: every controller parameter's field (key, label, step), as the Parameters tab shows them.
- ``in_words(place, message, doc)``: a refusal as a person reads it, by the field's label: pydantic's
  ``params.control_period: Input should be greater than 0`` as ``Ts, control period (s) must be greater
  than 0`` (the schema path only for what no field shows).
- ``command_words(command, before, name)``: what an edit did, for Undo's and Redo's notices ("control
  period (Ts) 0.1 -> 0.05 s", "moved waypoint 2 of red").

``tests/app/designer/test_newcomer5_fixes.py`` checks that every label here is one the designer shows.
"""

from __future__ import annotations

import re
from typing import Any

PARAMS = (
    ("robot_radius", "r, robot radius (m)", 0.01),
    ("safe_radius", "R_safe (m)", 0.01),
    ("sense_radius", "R_sense (m)", 0.1),
    ("epsilon", "eps, mix-up bound (m)", 0.01),
    ("c1z", "c1z, formation position", 0.001),
    ("c1v", "c1v, formation velocity", 0.01),
    ("c2z", "c2z, collision position", 1e-7),
    ("c2v", "c2v, collision velocity", 1e-5),
    ("c3z", "c3z, tracking position", 0.0005),
    ("c3v", "c3v, tracking velocity", 0.01),
    ("control_period", "Ts, control period (s)", 0.01),
)
"""(key in the file's ``params``, the field's label, its +/- step) of the Parameters tab."""

SETTINGS = {
    "duration": "Duration (s)",
    "settle_time": "Settle time for A6 (s)",
    "integration.method": "Integration",
    "integration.substeps": "RK4 sub-steps",
    "name": "Save as",  # the program's name is what "Save on server" names it
}
"""The Parameters tab's other fields (and the program's name), by the document's place."""

GROUP_FIELDS = {
    "name": "Name",
    "color": "Colour",
    "start": "Start x, y (m)",
    "formation": "Robot x, y at t = 0 (m)",
    "graph": "Graph",
    "waypoints.t": "Waypoint time (s)",
    "waypoints.at": "Waypoint x, y (m)",
    "interpolation": "Interpolation",
    "shapes.time": "Reached at (s)",
    "shapes.morph": "Morph (s)",
}
"""A group's fields (Groups, Path and Storyboard tabs), by their place under ``groups[i]`` (indices dropped)."""

_PART = re.compile(r"(\w+)(?:\[(\d+)\])?")
_INDEXED = {"waypoints": "waypoint", "shapes": "shape", "formation": "robot", "points": "point"}
_MESSAGES = (
    (re.compile(r"^Input should be (.*)$"), r"must be \1"),
    (re.compile(r"^String should have at least 1 character$"), "must not be empty"),
    (re.compile(r"^String should match pattern '\^#\[0-9a-fA-F\]\{6\}\$'$"), "must be a colour like #1f77b4"),
    (re.compile(r"^String should (.*)$"), r"must \1"),
    (re.compile(r"^Value error, (.*)$"), r"\1"),
    (re.compile(r"^expected \[x, y\] of finite numbers(.*)$"), r"must be two finite numbers\1"),
)


def param_label(key: str) -> str | None:
    return next((label for k, label, _ in PARAMS if k == key), None)


def plain(message: str) -> str:
    """pydantic's "Input should be greater than 0" as "must be greater than 0"."""
    for pattern, replacement in _MESSAGES:
        if pattern.match(message):
            return pattern.sub(replacement, message)
    return message


def label_of(place: str) -> tuple[str | None, list[tuple[str, int]]]:
    """(the label of the field at a document place, or None; the indexed parts before it: [("groups", 1)...])."""
    parts = [(m.group(1), int(m.group(2)) if m.group(2) is not None else -1)
             for m in (_PART.fullmatch(p) for p in place.split(".")) if m is not None]  # fmt: skip
    names = [n for n, _ in parts]
    if len(names) == 2 and names[0] == "params":
        return param_label(names[1]), []
    if ".".join(names) in SETTINGS:
        return SETTINGS[".".join(names)], []
    if names and names[0] == "groups":
        rest = [n for n in names[1:] if n != "path"]
        label = GROUP_FIELDS.get(".".join(rest[:2])) or (GROUP_FIELDS.get(rest[0]) if len(rest) == 1 else None)
        if label is not None:
            return label, [(n, i) for n, i in parts if i >= 0]
    return None, []


def in_words(place: str, message: str, doc: dict[str, Any], before: dict[str, Any] | None = None) -> str | None:
    """A refusal by the field's label ("group 'red', waypoint 1: Waypoint time (s) must be ..."); None when
    no field shows the place (the caller says the place in the document's terms). Groups are named as in
    ``before`` (the document before the edit: a group renamed to "" is still 'red') when it has as many."""
    label, indexed = label_of(place)
    if label is None:
        return None
    where = []
    groups = doc.get("groups") or []
    if before is not None and len(before.get("groups") or []) == len(groups):
        groups = before["groups"]
    for name, index in indexed:
        if name == "groups":
            where.append(f"group {groups[index].get('name', index)!r}" if index < len(groups) else f"group {index}")
        elif name in _INDEXED:
            where.append(f"{_INDEXED[name]} {index}")
    said = plain(message)
    glue = " " if said.startswith("must ") else ": "
    return (", ".join(where) + ": " if where else "") + label + glue + said


def _short(label: str) -> tuple[str, str]:
    """("control period (Ts)", "s") from "Ts, control period (s)"; ("R_safe", "m") from "R_safe (m)"."""
    unit = ""
    match = re.fullmatch(r"(.*) \(([^)]*)\)", label)
    if match:
        label, unit = match.group(1), match.group(2)
    if ", " in label:
        symbol, words = label.split(", ", 1)
        label = f"{words} ({symbol})"
    return label, unit


def _change(label: str, old: Any, new: Any) -> str:
    words, unit = _short(label)
    unit = f" {unit}" if unit and unit not in ("periods",) else ""
    fmt = (lambda v: f"{v:g}") if all(isinstance(v, (int, float)) for v in (old, new)) else repr
    return f"{words} {fmt(old)} -> {fmt(new)}{unit}"


def command_words(command: Any, before: Any, name: str | None) -> str:
    """What a command did, in the designer's words (``name``: its group's name before it)."""
    op, args, doc = command.op, command.args, before.doc
    of = f" of {name}" if name else ""
    group = before.group(command.group) if name else {}
    if op == "set_param":
        key, value = args
        return _change(param_label(key) or key, doc["params"].get(key), value)
    if op == "set_setting":
        key, value = args
        if key == "name":
            return f"named the program {value!r} (Save as)"
        if key == "description":
            return "changed the description"
        old = doc["integration"].get(key.split(".", 1)[1]) if key.startswith("integration.") else doc.get(key)
        return _change(SETTINGS.get(key, key), old, value)
    if op == "rename_group":
        return f"renamed {name} to {args[0].strip()!r}"
    if op == "set_waypoint_time":
        w, t = args
        old = group["path"]["waypoints"][w]["t"] if w < len(group.get("path", {}).get("waypoints", [])) else None
        return f"waypoint {w}{of}: time {old:g} -> {t:g} s" if old is not None else f"waypoint {w}{of}: time {t:g} s"
    if op in ("set_key_time", "set_key_morph"):
        k, value = args
        field = "reached at" if op == "set_key_time" else "morph"
        shapes = group.get("shapes") or []
        old = shapes[k].get("time" if op == "set_key_time" else "morph") if k < len(shapes) else None
        return (
            f"shape {k}{of}: {field} {old:g} -> {value:g} s"
            if old is not None
            else f"shape {k}{of}: {field} {value:g} s"
        )
    if op == "set_interpolation":
        return f"path{of}: {group.get('path', {}).get('interpolation')} -> {args[0]}"
    if op == "add_group":
        return f"added group {dict(command.kwargs).get('name') or ''}".rstrip() + f" ({args[0] if args else 'grid'})"
    words = {
        "set_template": "rebuilt {name} from a template", "recolor_group": "recoloured {name}",
        "delete_group": "deleted group {name}", "set_graph": "changed the graph{of}",
        "toggle_edge": "added or removed an edge{of}", "add_robot": "added a robot to {name}",
        "move_robot": "moved a robot{of}", "delete_robot": "deleted a robot{of}", "set_start": "moved the start{of}",
        "append_waypoint": "added a waypoint to {name}'s path", "move_waypoint": "moved a waypoint{of}",
        "delete_waypoint": "deleted a waypoint{of}", "add_key": "added a shape to {name}",
        "set_key_shape": "replaced a shape{of}", "move_key": "moved a shape{of} in the order",
        "delete_key": "deleted a shape{of}",
    }  # fmt: skip
    if op in words:
        return words[op].format(name=name or "a group", of=of)
    return op.replace("_", " ") + of
