"""Where a person's camera goes to show the whole program: inside the visible stage, between the panels.

The "Run" panel (flags and plots) is docked at the window's left edge, and the canvas takes the rest
of the window; the main panel floats over the canvas's right edge. A program centred on the canvas
sits partly under the main panel, so the camera is placed for the stage left of it: the program's box (every robot's
start and every path point) projected through the camera fills about ``FILL`` of that stage's width
or height, whichever binds, centred in it. The panels' widths are the page's own settings (the
theme's ``control_width``, the run panel's ``set_width``), so the server knows them; the canvas size
comes with the browser's camera messages.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

CONTROL_WIDTH = "large"
"""The main panel's width setting (viser's theme): 24 em of 16 px."""
CONTROL_PANEL_PX = 24 * 16
"""px: the main panel's width at ``CONTROL_WIDTH``."""
CONTROL_MARGIN_PX = 16
"""px: the gap viser leaves between the floating main panel and the window's right edge."""
RUN_PANEL_PX = 380
"""px: the width asked of the left-docked "Run" panel (flags, plots); the canvas starts right of it."""
MIN_STAGE_PX = 240
"""px: below this width left of the main panel (a narrow window) the whole canvas is framed."""
FILL = 0.8
"""How much of the stage the program's box fills in its binding direction."""
ELEVATION = np.radians(50.0)
"""The camera looks from the south, this far above the ground plane."""
LABEL_HEIGHT = 0.6
"""m: the group names float this high; the box includes them."""
DEFAULT_VIEWPORT = (1016, 900)
"""px: the canvas assumed before a browser has said its size (the initial camera, "Reset View"): a
1400 x 900 window less the run panel's dock region."""


@dataclasses.dataclass(frozen=True)
class Viewport:
    """A person's canvas and the part of it the main panel leaves visible.

    Attributes:
        width, height: the canvas, px (as the browser's camera messages say: the docked run panel is
            not part of it).
        left, right: the visible stage's edges, px from the canvas's left edge.
        fov: the camera's vertical field of view, rad.
    """

    width: float
    height: float
    left: float
    right: float
    fov: float = np.radians(75.0)

    @classmethod
    def between_panels(cls, width: float, height: float, fov: float = np.radians(75.0)) -> Viewport:
        """The stage the floating main panel leaves on a canvas of this size."""
        left = 0.0
        right = width - CONTROL_PANEL_PX - CONTROL_MARGIN_PX
        if right - left < MIN_STAGE_PX:
            left, right = 0.0, width
        return cls(float(width), float(height), float(left), float(right), float(fov))


def program_box(scenario) -> tuple[Array, Array]:
    """(lo, hi) corners of every robot's start and every path point, m (a 10 m square about the origin when empty)."""
    points = [np.zeros((0, 2))]
    for g in scenario.groups:
        points += [g.start + g.formation, g.path.points + g.formation.mean(axis=0)]
    allp = np.concatenate(points)
    if not len(allp):
        return np.zeros(2) - 5.0, np.zeros(2) + 5.0
    return allp.min(axis=0), allp.max(axis=0)


def _basis() -> tuple[Array, Array, Array]:
    """The camera's right, up and forward unit vectors (looking north, tilted down by ELEVATION)."""
    c, s = np.cos(ELEVATION), np.sin(ELEVATION)
    return np.array([1.0, 0.0, 0.0]), np.array([0.0, s, c]), np.array([0.0, c, -s])


def project(points: Array, look_at: Array, distance: float, view: Viewport) -> Array:
    """(n, 3) world points -> (n, 2) canvas pixels (x right, y down) for the camera ``distance`` m from ``look_at``."""
    right, up, forward = _basis()
    rel = points - (look_at - distance * forward)
    depth = np.maximum(rel @ forward, 1e-6)
    focal = view.height / 2 / np.tan(view.fov / 2)
    return np.stack(
        [view.width / 2 + focal * (rel @ right) / depth, view.height / 2 - focal * (rel @ up) / depth], axis=1
    )


def framing(scenario, view: Viewport | None = None) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera (position, look_at) that shows the whole program inside ``view``'s stage (``framing_box``)."""
    return framing_box(*program_box(scenario), view)


def framing_box(lo: Array, hi: Array, view: Viewport | None = None, *, min_half: float = 1.0
                ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:  # fmt: skip
    """A camera (position, look_at) that shows the ground box (lo, hi) (m) inside ``view``'s stage, as
    ``framing`` does for the whole program (``min_half``: the least half-width of ground shown, m).

    The box's corners (on the ground and at label height) are projected; the distance is scaled until
    the projected box fills FILL of the stage's width or height, and the point looked at is moved so
    the box is centred in the stage (a few rounds: perspective makes each step approximate).
    """
    view = view or Viewport.between_panels(*DEFAULT_VIEWPORT)
    half = np.maximum((hi - lo) / 2, min_half)  # a lone robot still gets a 2 m square of ground around it
    centre = (lo + hi) / 2
    corners = np.array(
        [[centre[0] + sx * half[0], centre[1] + sy * half[1], z] for sx in (-1, 1) for sy in (-1, 1)
         for z in (0.0, LABEL_HEIGHT)]
    )  # fmt: skip
    right, up, forward = _basis()
    focal = view.height / 2 / np.tan(view.fov / 2)
    stage_w, stage_h = view.right - view.left, view.height
    target = np.array([(view.left + view.right) / 2, view.height / 2])
    look_at = np.array([centre[0], centre[1], 0.0])
    distance = float(np.max(half)) / np.tan(view.fov / 2) * 2.0
    for _ in range(12):
        px = project(corners, look_at, distance, view)
        size = px.max(axis=0) - px.min(axis=0)
        distance *= float(max(size[0] / (FILL * stage_w), size[1] / (FILL * stage_h)))
        px = project(corners, look_at, distance, view)
        shift = (px.max(axis=0) + px.min(axis=0)) / 2 - target  # where the box's centre is, from the stage's
        look_at = look_at + right * shift[0] * distance / focal
        look_at = look_at - np.array([0.0, 1.0, 0.0]) * shift[1] * distance / (focal * up[1])
    position = look_at - distance * forward
    return (float(position[0]), float(position[1]), float(position[2])), (float(look_at[0]), float(look_at[1]), 0.0)


def group_box(snap, frame, person) -> tuple[Array, Array] | None:
    """(lo, hi) corners of the selected group's robots as they stand in ``frame`` (the person's, or their
    start when nothing is computed): its picture, for "Frame group". None when no group is selected."""
    document = snap.document
    gi = person.index_in(document)
    if gi is None:
        return None
    groups = document.scenario.groups
    first = sum(g.size for g in groups[:gi])
    g = groups[gi]
    if frame is not None and g.size:
        z = np.asarray(frame.z[first : first + g.size], dtype=float)
    else:
        z = g.initial_positions if g.initial_positions is not None else g.start + g.formation
    if not len(z):
        return g.start - 1.0, g.start + 1.0
    return z.min(axis=0), z.max(axis=0)
