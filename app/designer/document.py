"""The scenario a designer edits, as its JSON document, with one method per edit.

Every edit is applied to a copy and validated by the core loader; an edit that would make the
scenario invalid is refused with the loader's message and changes nothing. The document is the
canonical file form, so it can be saved, autosaved and downloaded as it is.
"""

from __future__ import annotations

import copy
from typing import Any

from app.designer import templates
from core import scenario_file
from core.errors import ScenarioError
from core.model import Scenario
from core.params import Params

PALETTE = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
DEFAULT_SEGMENT_TIME = 20.0
"""s: time given to a new waypoint after the previous one."""
SMOOTH_SPEED = 0.15
"""m/s: the mean speed a one-waypoint path is timed for when it is made smooth."""


class EditRefused(ValueError):
    """An edit would make the scenario invalid; the message says why and where."""


def empty_document(name: str = "untitled") -> dict[str, Any]:
    return scenario_file.to_document(Scenario(name=name, description="", duration=120.0, params=Params(), groups=()))


class Document:
    """A scenario document under edit.

    Args:
        doc: a valid scenario document (``massgame.scenario/1``).
    """

    def __init__(self, doc: dict[str, Any] | None = None) -> None:
        doc = empty_document() if doc is None else doc
        self.scenario = scenario_file.scenario_from_data(doc)
        self.doc = scenario_file.to_document(self.scenario)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Document:
        return cls(scenario_file.to_document(scenario))

    # -- the edit mechanism ------------------------------------------------------------------

    def _apply(self, change) -> None:
        candidate = copy.deepcopy(self.doc)
        change(candidate)
        try:
            scenario = scenario_file.scenario_from_data(candidate)
        except ScenarioError as err:
            raise EditRefused("; ".join(str(p) for p in err.problems)) from None
        self.scenario = scenario
        self.doc = scenario_file.to_document(scenario)

    def replace(self, doc: dict[str, Any]) -> None:
        """Replace the whole document (a loaded file); refused if invalid."""
        self._apply(lambda d: (d.clear(), d.update(copy.deepcopy(doc))))

    def _group(self, doc: dict[str, Any], index: int) -> dict[str, Any]:
        if not 0 <= index < len(doc["groups"]):
            raise EditRefused(f"there is no group {index}")
        return doc["groups"][index]

    @property
    def group_names(self) -> list[str]:
        return [g["name"] for g in self.doc["groups"]]

    # -- groups and formations ---------------------------------------------------------------

    def add_group(
        self, template: str = "grid", *, start: tuple[float, float] = (0.0, 0.0), name: str | None = None, **shape: Any
    ) -> int:
        """Add a group built from a template at ``start``; its path holds it there. Returns its index."""
        try:
            offsets = templates.formation(template, **shape)
        except ValueError as err:
            raise EditRefused(str(err)) from None
        taken = set(self.group_names)
        if name is None:
            name = next(f"group{k}" for k in range(1, len(taken) + 2) if f"group{k}" not in taken)
        color = PALETTE[len(self.doc["groups"]) % len(PALETTE)]
        group = {
            "name": name,
            "color": color,
            "formation": offsets,
            "graph": "delaunay",
            "start": [float(start[0]), float(start[1])],
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [float(start[0]), float(start[1])]}]},
        }
        self._apply(lambda d: d["groups"].append(group))
        return len(self.doc["groups"]) - 1

    def set_template(self, index: int, template: str, **shape: Any) -> None:
        """Rebuild a group's formation from a template (its graph becomes Delaunay)."""
        try:
            offsets = templates.formation(template, **shape)
        except ValueError as err:
            raise EditRefused(str(err)) from None

        def change(d):
            g = self._group(d, index)
            g["formation"], g["graph"] = offsets, "delaunay"
            g.pop("initial_positions", None)
            g.pop("initial_velocities", None)

        self._apply(change)

    def rename_group(self, index: int, name: str) -> None:
        self._apply(lambda d: self._group(d, index).update(name=name.strip()))

    def recolor_group(self, index: int, color: str) -> None:
        self._apply(lambda d: self._group(d, index).update(color=color))

    def delete_group(self, index: int) -> None:
        self._apply(lambda d: (self._group(d, index), d["groups"].pop(index)))

    def set_graph(self, index: int, graph: str | list[list[int]]) -> None:
        self._apply(lambda d: self._group(d, index).update(graph=graph))

    def toggle_edge(self, index: int, a: int, b: int) -> None:
        """Add or remove one edge; the graph becomes an explicit edge list."""
        edges = (
            [list(e) for e in self.scenario.groups[index].edges.tolist()] if index < len(self.scenario.groups) else []
        )
        edge = sorted([int(a), int(b)])
        edges = [e for e in edges if e != edge] if edge in edges else edges + [edge]
        self.set_graph(index, edges)

    def _explicit_offsets(self, d: dict[str, Any], index: int) -> dict[str, Any]:
        g = self._group(d, index)
        if "initial_positions" in g:
            raise EditRefused(f"group {g['name']!r} has explicit initial positions; edit them in the file")
        return g

    def add_robot(self, index: int, at: tuple[float, float]) -> None:
        """Place a robot of the group at a ground point (at t = 0)."""

        def change(d):
            g = self._explicit_offsets(d, index)
            g["formation"].append([float(at[0]) - g["start"][0], float(at[1]) - g["start"][1]])
            g.pop("initial_velocities", None)

        self._apply(change)

    def move_robot(self, index: int, robot: int, at: tuple[float, float]) -> None:
        def change(d):
            g = self._explicit_offsets(d, index)
            if not 0 <= robot < len(g["formation"]):
                raise EditRefused(f"group {g['name']!r} has no robot {robot}")
            g["formation"][robot] = [float(at[0]) - g["start"][0], float(at[1]) - g["start"][1]]

        self._apply(change)

    def delete_robot(self, index: int, robot: int) -> None:
        def change(d):
            g = self._explicit_offsets(d, index)
            if not 0 <= robot < len(g["formation"]):
                raise EditRefused(f"group {g['name']!r} has no robot {robot}")
            if len(g["formation"]) == 1:
                raise EditRefused(f"robot {robot} is the last of group {g['name']!r}: delete the group instead")
            g["formation"].pop(robot)
            g.pop("initial_velocities", None)
            if isinstance(g["graph"], list):  # drop its edges and renumber the robots after it
                g["graph"] = [[a - (a > robot), b - (b > robot)] for a, b in g["graph"] if robot not in (a, b)]

        self._apply(change)

    # -- paths -------------------------------------------------------------------------------

    def set_start(self, index: int, at: tuple[float, float]) -> None:
        self._apply(lambda d: self._group(d, index).update(start=[float(at[0]), float(at[1])]))

    def append_waypoint(self, index: int, at: tuple[float, float], t: float | None = None) -> int:
        """Append a waypoint to the group's path; its time defaults to the last one plus 20 s."""

        def change(d):
            waypoints = self._group(d, index)["path"]["waypoints"]
            when = t if t is not None else (waypoints[-1]["t"] + DEFAULT_SEGMENT_TIME if waypoints else 0.0)
            waypoints.append({"t": float(when), "at": [float(at[0]), float(at[1])]})

        self._apply(change)
        return len(self.doc["groups"][index]["path"]["waypoints"]) - 1

    def _waypoint(self, d: dict[str, Any], index: int, w: int) -> dict[str, Any]:
        waypoints = self._group(d, index)["path"]["waypoints"]
        if not 0 <= w < len(waypoints):
            raise EditRefused(f"group {index} has no waypoint {w}")
        return waypoints[w]

    def move_waypoint(self, index: int, w: int, at: tuple[float, float]) -> None:
        self._apply(lambda d: self._waypoint(d, index, w).update(at=[float(at[0]), float(at[1])]))

    def set_waypoint_time(self, index: int, w: int, t: float) -> None:
        self._apply(lambda d: self._waypoint(d, index, w).update(t=float(t)))

    def delete_waypoint(self, index: int, w: int) -> None:
        def change(d):
            self._waypoint(d, index, w)
            waypoints = d["groups"][index]["path"]["waypoints"]
            if len(waypoints) == 1:
                raise EditRefused("a path needs at least one waypoint")
            waypoints.pop(w)

        self._apply(change)

    def set_interpolation(self, index: int, interpolation: str) -> str:
        """Set step or smooth. A one-waypoint path made smooth would hold still, so it becomes a move
        from the group's start (t = 0) to that waypoint, timed for about 0.15 m/s. Returns a note."""
        note = ""

        def change(d):
            nonlocal note
            g = self._group(d, index)
            path = g["path"]
            path["interpolation"] = interpolation
            if interpolation == "smooth" and len(path["waypoints"]) == 1:
                goal = path["waypoints"][0]["at"]
                distance = ((goal[0] - g["start"][0]) ** 2 + (goal[1] - g["start"][1]) ** 2) ** 0.5
                if distance > 1e-9:
                    arrive = float(max(DEFAULT_SEGMENT_TIME, round(distance / SMOOTH_SPEED)))
                    path["waypoints"] = [{"t": 0.0, "at": list(g["start"])}, {"t": arrive, "at": goal}]
                    note = (
                        f"the path of {g['name']} now starts at its start position (t = 0) and reaches the waypoint "
                        f"at t = {arrive:g} s; change the times in the Path panel"
                    )

        self._apply(change)
        return note

    # -- program settings --------------------------------------------------------------------

    def set_param(self, name: str, value: float) -> None:
        if name not in self.doc["params"]:
            raise EditRefused(f"unknown parameter {name!r}")
        self._apply(lambda d: d["params"].update({name: float(value)}))

    def set_setting(self, name: str, value: Any) -> None:
        """``name``, ``description``, ``duration``, ``settle_time``, ``integration.method``/``substeps``."""
        if name.startswith("integration."):
            key = name.split(".", 1)[1]
            self._apply(lambda d: d["integration"].update({key: value}))
        elif name in ("name", "description", "duration", "settle_time"):
            self._apply(lambda d: d.update({name: value}))
        else:
            raise EditRefused(f"unknown setting {name!r}")
