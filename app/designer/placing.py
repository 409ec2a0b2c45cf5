"""Where the stage's labels go: beside what they name, never on the robots.

A label (viser's, drawn on top of everything on a white box) put at a group's centre or at a waypoint where the
group stands covers the group's picture: mass-game's starting letters, 40 px wide on a fresh page, were hidden
under "red" and "red t=20s". A label is put beside the box of the robots it names instead (``place``): below it,
above it, right or left of it, the first side where the label's box, estimated in metres from the camera's
scale, holds no robot of any group at that place and time (the side with the fewest when none is clear).

viser sizes a screen label at 12 px x ``font_screen_scale`` an em whatever the zoom, so its size on the ground
depends on the camera; ``metres_per_px`` gives the scale of the framing every page starts with (and Frame all
returns to), which is what the shared stage's labels are placed for.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from app.designer.framing import DEFAULT_VIEWPORT, ELEVATION, Viewport, framing

Array = npt.NDArray[np.float64]

EM_PX = 12.0
"""px: a screen label's em at ``font_screen_scale`` 1 (viser's client/src/label/LabelRenderer.tsx)."""
CHAR_EM = 0.6
"""em: a character's width, a little more than the system sans font's average (wide enough to be safe)."""
LINE_EM = 1.45
"""em: a line's height with viser's padding around the block (0.2 of a line)."""
GAP_PX = 3.0
"""px: the room left between the robots' box and a label."""
SIDES = {
    "below": ("top-center", (0.0, -1.0)),
    "above": ("bottom-center", (0.0, 1.0)),
    "right": ("center-left", (1.0, 0.0)),
    "left": ("center-right", (-1.0, 0.0)),
}
"""A side of the robots' box -> (viser's anchor of a label there, the direction away from the box)."""


@dataclasses.dataclass(frozen=True)
class Placed:
    """A label's place.

    Attributes:
        position: (x, y, z) m, the point viser anchors the label at.
        anchor: viser's anchor ("top-center": the label hangs below the point).
        side: the side of the robots' box it is on ("below", "above", "right", "left").
        size: (width, height) of the label's box on the ground, m (estimated).
    """

    position: tuple[float, float, float]
    anchor: str
    side: str
    size: tuple[float, float]

    def further(self, size: tuple[float, float], gap: float) -> Placed:
        """A label of ``size`` (m) put just outside this one, on the same side (a second label of the same place)."""
        step = self.size[1] if self.side in ("below", "above") else self.size[0]
        dx, dy = SIDES[self.side][1]
        x, y, z = self.position
        return Placed((x + dx * (step + gap), y + dy * (step + gap), z), self.anchor, self.side, size)


def metres_per_px(scenario, view: Viewport | None = None) -> float:
    """m per px near the middle of the program, seen through the camera ``framing`` gives it."""
    view = view or Viewport.between_panels(*DEFAULT_VIEWPORT)
    position, look_at = framing(scenario, view)
    distance = float(np.linalg.norm(np.subtract(position, look_at)))
    focal = view.height / 2 / np.tan(view.fov / 2)
    return distance / focal


def label_size(text: str, scale: float, m_per_px: float) -> tuple[float, float]:
    """(width, height) m of a screen label of ``text`` at ``font_screen_scale`` ``scale`` on the ground (the
    height stretched for the camera's tilt: the ground is seen at ``framing.ELEVATION``)."""
    lines = text.split("\n") or [""]
    em = EM_PX * scale * m_per_px
    width = (max(len(line) for line in lines) * CHAR_EM + 0.3) * em
    return width, len(lines) * LINE_EM * em / np.sin(ELEVATION)


def _rect(side: str, lo: Array, hi: Array, size: tuple[float, float], gap: float) -> tuple[Array, Array, Array]:
    """(anchor point, rect lo, rect hi) of a label of ``size`` on ``side`` of the box (lo, hi)."""
    w, h = size
    cx, cy = (lo + hi) / 2
    if side == "below":
        at = np.array([cx, lo[1] - gap])
        return at, np.array([cx - w / 2, at[1] - h]), np.array([cx + w / 2, at[1]])
    if side == "above":
        at = np.array([cx, hi[1] + gap])
        return at, np.array([cx - w / 2, at[1]]), np.array([cx + w / 2, at[1] + h])
    if side == "right":
        at = np.array([hi[0] + gap, cy])
        return at, np.array([at[0], cy - h / 2]), np.array([at[0] + w, cy + h / 2])
    at = np.array([lo[0] - gap, cy])
    return at, np.array([at[0] - w, cy - h / 2]), np.array([at[0], cy + h / 2])


def place(size: tuple[float, float], named: Array, robots: Array, *, gap: float, margin: float,
          order: tuple[str, ...] = ("below", "above", "right", "left"), z: float = 0.05) -> Placed:  # fmt: skip
    """The place of a label of ``size`` (m) naming the robots at ``named`` (n, 2): on the first side (in
    ``order``) of their box where the label holds none of ``robots`` (m, 2; every group's at that time), each
    counted with ``margin`` (m: the robots as drawn) around it; on the side with the fewest when none is clear.

    Args:
        size: the label's (width, height) on the ground, m (``label_size``).
        named: the places of the robots it names, m; one point (a waypoint) when it names a place.
        robots: every robot's place at that time, m.
        gap: m left between the box and the label.
        margin: m around each robot counted as its (a robot's drawn radius).
        order: the sides tried, best first.
        z: m, the label's height.
    """
    named = np.asarray(named, dtype=float).reshape(-1, 2)
    robots = np.asarray(robots, dtype=float).reshape(-1, 2)
    lo, hi = named.min(axis=0) - margin, named.max(axis=0) + margin
    best: tuple[int, str, Array] | None = None
    for side in order:
        at, rlo, rhi = _rect(side, lo, hi, size, gap)
        inside = np.all((robots >= rlo - margin) & (robots <= rhi + margin), axis=1)
        count = int(inside.sum())
        if best is None or count < best[0]:
            best = (count, side, at)
        if count == 0:
            break
    assert best is not None
    _, side, at = best
    return Placed((float(at[0]), float(at[1]), z), SIDES[side][0], side, size)
