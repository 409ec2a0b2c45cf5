"""A format-2 document's storyboard keys made into offsets: explicit and captured points as given, text and
templates made by ``core.geometry.shapes``."""

from __future__ import annotations

import numpy as np

from core.errors import Problem
from core.files.scenario_file.limits import MAX_ROBOTS
from core.files.scenario_file.schema import ScenarioModel2, ShapeModel, points_array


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
        return points_array(key.points)
    if key.captured is not None:
        return points_array(key.captured)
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
