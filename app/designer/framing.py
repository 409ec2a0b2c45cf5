"""Where a person's camera goes to show the whole program: inside the visible stage, between the panels.

The "Run" panel (flags and plots) is docked at the window's left edge, and the canvas takes the rest
of the window; the main panel floats over the canvas's right edge. A program centred on the canvas
sits partly under the main panel, so the camera is placed for the stage left of it: the program's
points (every robot's start, every path point, every storyboard picture) projected through the camera
fill about ``FILL`` of that stage's width or height, whichever binds, centred in it. After an edit a
person's camera frames again only when the program no longer fits their stage (``shows``): an edit
inside the view keeps the camera. The panels' widths are the page's own settings (the theme's
``control_width``, the run panel's ``set_width``), so the server knows them; the canvas size comes
with the browser's camera messages.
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
FILL = 0.9
"""How much of the stage the program's points fill in its binding direction (the labels' height is counted)."""
ELEVATION = np.radians(70.0)
"""The camera looks from the south, this far above the ground plane: high, so that the pictures on the ground
(letters) are not squashed north to south (at 50 degrees mass-game's letters stood 20 px tall for 31 px wide)."""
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


def program_points(scenario) -> Array:
    """(n, 2) the ground points the program uses, m: every path point (with the formation's mean offset: the
    waypoint markers), and every picture of the storyboard (the formation first) around each place its group's
    path has while the picture is on stage (from its morph's start to the next picture's time)."""
    points = [np.zeros((0, 2))]
    for g in scenario.groups:
        points.append(g.path.points + g.formation.mean(axis=0))
        keys = g.keys or ()
        pictures = [(0.0, np.asarray(g.formation, dtype=float))] + [
            (float(key.time) - float(key.morph), np.asarray(key.offsets, dtype=float)) for key in keys[1:]
        ]
        ends = [float(key.time) for key in keys[1:]] + [max(float(scenario.duration), float(g.path.times[-1]))]
        for (t0, offsets), t1 in zip(pictures, ends, strict=True):
            if not len(offsets):
                continue
            inside = g.path.points[(g.path.times > t0) & (g.path.times < t1)]
            places = np.concatenate([[g.path.evaluate(t0)[0], g.path.evaluate(t1)[0]], inside])
            lo, hi = offsets.min(axis=0), offsets.max(axis=0)  # the picture's box about each place
            points += [places + lo, places + hi, places + [lo[0], hi[1]], places + [hi[0], lo[1]]]
        points.append(g.start + g.formation)  # where the robots stand at t = 0
    return np.concatenate(points)


def program_box(scenario) -> tuple[Array, Array]:
    """(lo, hi) corners of ``program_points``, m (a 10 m square about the origin when empty)."""
    allp = program_points(scenario)
    if not len(allp):
        return np.zeros(2) - 5.0, np.zeros(2) + 5.0
    return allp.min(axis=0), allp.max(axis=0)


def lifted(ground: Array) -> Array:
    """(2n, 3) the ground points (n, 2) on the ground and at LABEL_HEIGHT: what a framing must show."""
    ground = np.asarray(ground, dtype=float).reshape(-1, 2)
    return np.concatenate([np.c_[ground, np.zeros(len(ground))], np.c_[ground, np.full(len(ground), LABEL_HEIGHT)]])


def stage_points(scenario) -> Array:
    """(n, 3) the program's points a framing shows (``program_points`` lifted; a 10 m square when empty)."""
    ground = program_points(scenario)
    if not len(ground):
        ground = np.array([[-5.0, -5.0], [5.0, 5.0], [-5.0, 5.0], [5.0, -5.0]])
    return lifted(ground)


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


def camera_pixels(points: Array, position, look_at, up_direction, view: Viewport) -> Array:
    """(n, 3) world points -> (n, 2) canvas pixels through a person's camera (its position, the point it
    looks at and its up direction, as viser's camera messages give them); a point behind the camera is inf."""
    position, look_at = np.asarray(position, dtype=float), np.asarray(look_at, dtype=float)
    forward = look_at - position
    forward = forward / max(float(np.linalg.norm(forward)), 1e-12)
    right = np.cross(forward, np.asarray(up_direction, dtype=float))
    right = right / max(float(np.linalg.norm(right)), 1e-12)
    up = np.cross(right, forward)
    rel = points - position
    depth = rel @ forward
    focal = view.height / 2 / np.tan(view.fov / 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        px = np.stack([view.width / 2 + focal * (rel @ right) / depth, view.height / 2 - focal * (rel @ up) / depth],
                      axis=1)  # fmt: skip
    px[depth <= 1e-6] = np.inf
    return px


def shows(points: Array, position, look_at, up_direction, view: Viewport) -> bool:
    """Whether every point (n, 3) lies inside ``view``'s stage through this camera (``camera_pixels``)."""
    px = camera_pixels(points, position, look_at, up_direction, view)
    return bool(np.all(np.isfinite(px)) and np.all(px[:, 0] >= view.left) and np.all(px[:, 0] <= view.right)
                and np.all(px[:, 1] >= 0.0) and np.all(px[:, 1] <= view.height))  # fmt: skip


def framing(scenario, view: Viewport | None = None) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera (position, look_at) that shows the whole program inside ``view``'s stage (``framing_points``)."""
    return framing_points(stage_points(scenario), view)


def framing_box(lo: Array, hi: Array, view: Viewport | None = None, *, min_half: float = 1.0
                ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:  # fmt: skip
    """A camera (position, look_at) that shows the ground box (lo, hi) (m) inside ``view``'s stage, as
    ``framing`` does for the whole program (``min_half``: the least half-width of ground shown, m)."""
    half = np.maximum((hi - lo) / 2, min_half)  # a lone robot still gets a 2 m square of ground around it
    centre = (lo + hi) / 2
    corners = np.array([[centre[0] + sx * half[0], centre[1] + sy * half[1]] for sx in (-1, 1) for sy in (-1, 1)])
    return framing_points(lifted(corners), view)


def framing_points(points: Array, view: Viewport | None = None
                   ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:  # fmt: skip
    """A camera (position, look_at) that shows the points (n, 3) (m) inside ``view``'s stage.

    The points are projected; the distance is scaled until their projected box fills FILL of the stage's
    width or height, and the point looked at is moved so the box is centred in the stage (a few rounds:
    perspective makes each step approximate). The points themselves, not their ground box, are fitted: the
    corners of the box of a program shaped like an X are empty ground, and would take room from it.
    """
    view = view or Viewport.between_panels(*DEFAULT_VIEWPORT)
    points = np.asarray(points, dtype=float)
    lo, hi = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
    half = np.maximum((hi - lo) / 2, 1e-3)
    centre = (lo + hi) / 2
    right, up, forward = _basis()
    focal = view.height / 2 / np.tan(view.fov / 2)
    stage_w, stage_h = view.right - view.left, view.height
    target = np.array([(view.left + view.right) / 2, view.height / 2])
    look_at = np.array([centre[0], centre[1], 0.0])
    distance = float(np.max(half)) / np.tan(view.fov / 2) * 2.0
    for _ in range(12):
        px = project(points, look_at, distance, view)
        size = px.max(axis=0) - px.min(axis=0)
        distance *= float(max(size[0] / (FILL * stage_w), size[1] / (FILL * stage_h)))
        px = project(points, look_at, distance, view)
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
