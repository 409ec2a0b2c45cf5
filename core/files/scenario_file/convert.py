"""A validated file model converted to the core ``Scenario`` (the other way is ``dump.to_document``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from core.errors import ScenarioError
from core.files.scenario_file.resolve import resolve_shapes
from core.files.scenario_file.schema import ScenarioModel, ScenarioModel2, ShapeModel, point_list, points_array
from core.model import graphs
from core.model.desired_path import DesiredPath
from core.model.params import GainSchedule, OrcaParams, Params, RobotLimits
from core.model.scenario import Group, Integration, Scenario, ShapeKey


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
        tracking_tolerance=model.tracking_tolerance,
        picture_tolerance=model.picture_tolerance,
        integration=Integration(method=model.integration.method, substeps=model.integration.substeps),
        controller=model.controller,
        orca=OrcaParams(**model.orca.model_dump()),
        robot=RobotLimits(**model.robot.model_dump()),
        gain_schedule=None if model.gain_schedule is None else GainSchedule(**model.gain_schedule.model_dump()),
    )


def _key_spec(key: ShapeModel) -> dict[str, Any]:
    """A key's shape as the file writes it, without time and morph (``ShapeKey.spec``)."""
    kind = key.kind
    if kind in ("points", "captured"):
        return {kind: point_list(points_array(getattr(key, kind)))}
    spec = getattr(key, kind)
    return {kind: {k: v for k, v in spec.model_dump().items() if v is not None}}
