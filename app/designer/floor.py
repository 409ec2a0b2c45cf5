"""The stage's floor and light: a plain plane with its metre lines, lit by viser's default lights alone.

A frame of the page is what an edit shown on the stage waits for (``bench/ui_latency.py``), and on a
machine without a GPU (software WebGL) two parts of the stage cost most of it: viser's shader grid
(a full-canvas fragment shader with fading and shadow masks) and the default environment map
(image-based light sampled by every lit pixel). Here the floor is one plain image (drawn unlit) and two sets of
line segments (1 m cells, 5 m sections darker, where viser's grid drew them), and the light is the
default directional lights with no environment map: robots stay shaded and in their group colours.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import viser

AMBIENT = 1.0
PLANE_COLOR = (245, 245, 245)
CELL_COLOR = (200, 200, 200)
SECTION_COLOR = (150, 150, 150)
CELL_M = 1.0
SECTION_M = 5.0
LINE_Z = 0.002
"""m: the lines just above the plane (no depth fight with it; paths are drawn at 0.02 m)."""


def light_stage(scene: viser.SceneApi) -> None:
    """viser's default lights without shadows and without the environment map (see the module's note)."""
    scene.configure_default_lights(enabled=True, cast_shadow=False)
    scene.configure_environment_map(None)
    scene.add_light_ambient("/light/ambient", intensity=AMBIENT)  # what the map gave: no black sides


def floor_lines(
    size: float, centre: tuple[float, float], step: float, *, skip: float | None = None
) -> npt.NDArray[np.float32]:
    """(L, 2, 3) segments: the lines of a ``size`` m square floor about ``centre``, every ``step`` m from
    the centre (as viser's grid places its cells and sections), both ways; ``skip``: not those every
    ``skip`` m (drawn by another set)."""
    half = size / 2.0
    n = int(np.floor(half / step + 1e-9))
    k = np.arange(-n, n + 1) * step
    if skip is not None:
        k = k[np.abs(np.remainder(k / skip + 0.5, 1.0) - 0.5) > 1e-6]
    cx, cy = centre
    across = [[[cx + x, cy - half, LINE_Z], [cx + x, cy + half, LINE_Z]] for x in k]
    along = [[[cx - half, cy + y, LINE_Z], [cx + half, cy + y, LINE_Z]] for y in k]
    return np.array(across + along, dtype=np.float32).reshape(-1, 2, 3)


def draw_floor(scene: viser.SceneApi, size: float, centre: tuple[float, float]) -> None:
    """The floor under ``/ground`` (replaced when called again)."""
    plain = np.full((2, 2, 3), PLANE_COLOR, dtype=np.uint8)  # an image: viser draws it unlit, in its own colour
    scene.add_image("/ground/plane", plain, render_width=size, render_height=size, format="png",
                    position=(centre[0], centre[1], 0.0))  # fmt: skip
    cells = floor_lines(size, centre, CELL_M, skip=SECTION_M)
    sections = floor_lines(size, centre, SECTION_M)
    scene.add_line_segments("/ground/cells", cells, colors=CELL_COLOR, thickness=1.0, thickness_units="screen")
    scene.add_line_segments("/ground/sections", sections, colors=SECTION_COLOR, thickness=1.5, thickness_units="screen")
