"""One person's moving part of the stage: robots, desired rings, velocities, graph edges, alert
halos, ORCA ghosts, trails and group names, at the frame *their* time slider shows, with *their*
highlighted flag, drawn into their own scene (``client.scene``). The still part (ground, paths,
waypoints) is the shared :class:`~app.designer.scene.Stage`.

Robots, rings and halos are batched meshes (one node each, however many robots), velocities and
graph edges are line segments, so a thousand robots stay fluid; above ``scene.POINTS_ABOVE`` robots
the layer draws points (``scene.level_of_detail``). Only the render thread draws; the pointer
callbacks turn an instance index into a command through the mapping the stage drew.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import trimesh
import viser

from app.designer import placing
from app.designer import scene as stage_module
from app.designer.scene import (
    ALERT,
    ALERT_CHECKS,
    HIGHLIGHT,
    NEXT_SHAPE_OPACITY,
    VELOCITY_HORIZON,
    NextShapes,
    drawn_radius,
    ground_point,
    group_color,
    hex_rgb,
    next_key,
    next_shapes,
    ring_mesh,
)

Array = npt.NDArray[np.float64]

NEXT_SHAPE_SIDES = 4
"""The next picture's marks are hollow polygons of this many sides (diamonds), the desired positions round rings."""
NAME_SCALE = 1.0
"""The group names' font scale (viser's ``font_screen_scale``)."""
NAME_Z = 0.05
"""m: the group names' height (near the ground, so that they stand where ``placing`` put them on screen)."""
OUTLINE_DARK = 0.45
"""How far the desired positions' rings are mixed from the group's colour towards black."""
EDGE_GREY = (195, 195, 195)
"""The graph edges' colour: light, so that a picture's robots, not the lines between them, give it its colour."""
NEXT_SHAPE_PALE = 0.6
"""How far the next picture's marks are mixed from the group's colour towards white."""


def outline(colors: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """Group colours OUTLINE_DARK of the way to black: the desired positions' rings, which rim each robot
    standing at its place (a letter's dots read against the white ground)."""
    return np.round(np.asarray(colors, dtype=np.float64) * (1.0 - OUTLINE_DARK)).astype(np.uint8)


def pale(colors: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    """Group colours mixed NEXT_SHAPE_PALE of the way to white: the next picture's marks."""
    c = np.asarray(colors, dtype=np.float64)
    return np.round(c + (255.0 - c) * NEXT_SHAPE_PALE).astype(np.uint8)


class FrameLayer:
    """The frame-dependent nodes of one person's view.

    Args:
        scene: where to draw (the person's ``client.scene``; ``server.scene`` for the Python view).
        atomic: a context manager factory that sends a frame's updates together (``client.atomic``).
        stage: the shared stage (its swarm, initial state, drawn mapping and view options).
    """

    def __init__(self, scene: viser.SceneApi, atomic: Callable[[], Any], stage) -> None:
        self.scene = scene
        self.atomic = atomic
        self.stage = stage
        self._geometry: tuple | None = None  # the stage's geometry the meshes were built for
        self._drawn_key: tuple = ()
        self._n = -1
        self._robots: viser.BatchedMeshHandle | None = None
        self._rings: viser.BatchedMeshHandle | None = None
        self._safe: viser.BatchedMeshHandle | None = None
        self._halo: viser.BatchedMeshHandle | None = None
        self._ghosts: viser.BatchedMeshHandle | None = None
        self._next_shape: viser.BatchedMeshHandle | None = None
        self._next: tuple[tuple[int, ...], NextShapes | None] = ((), None)
        self._lod_points: viser.PointCloudHandle | None = None
        self._labels: list[viser.LabelHandle] = []
        self._segments: dict[str, tuple[viser.LineSegmentsHandle, tuple]] = {}
        self._trail: list[Array] = []
        self._revision = -1
        self.draws = 0
        self.drawn_k = -1  # the frame drawn last (-1: the initial state)

    # -- geometry, after the stage rebuilt -----------------------------------------------------

    def _build(self, snap, current) -> None:
        stage = self.stage
        scenario = snap.document.scenario
        swarm = current.swarm
        self._geometry = current.geometry
        self._drawn_key = ()
        r = drawn_radius(scenario.params)  # the robots as drawn (R_safe / 2): a letter of them reads when framed
        n = swarm.n_robots
        sphere = trimesh.creation.icosphere(subdivisions=1, radius=r)
        ring_v, ring_f = ring_mesh(r * 1.3, r * 0.45)
        safe_v, safe_f = ring_mesh(scenario.params.safe_radius, 0.01, 48)
        halo_v, halo_f = ring_mesh(r * 2.0, r * 0.5)
        identity = np.tile([1.0, 0.0, 0.0, 0.0], (max(n, 1), 1))
        zeros = np.zeros((max(n, 1), 3))
        visible = n > 0
        s = self.scene
        self._robots = s.add_batched_meshes_simple(
            "/robots", sphere.vertices, sphere.faces, batched_wxyzs=identity, batched_positions=zeros, visible=visible
        )
        self._rings = s.add_batched_meshes_simple(
            "/desired", ring_v, ring_f, batched_wxyzs=identity, batched_positions=zeros, visible=visible,
            batched_colors=(90, 90, 90), cast_shadow=False, receive_shadow=False, side="double",
        )  # fmt: skip
        self._safe = s.add_batched_meshes_simple(
            "/safe_radius", safe_v, safe_f, batched_wxyzs=identity, batched_positions=zeros,
            visible=visible and stage.show_safe_circles, batched_colors=(150, 150, 150), side="double",
        )  # fmt: skip
        self._halo = s.add_batched_meshes_simple(
            "/alerts", halo_v, halo_f, batched_wxyzs=identity[:1], batched_positions=zeros[:1], visible=False,
            batched_colors=ALERT, side="double", cast_shadow=False,
        )  # fmt: skip
        self._ghosts = s.add_batched_meshes_simple(
            "/orca_ghosts", sphere.vertices, sphere.faces, batched_wxyzs=identity, batched_positions=zeros,
            visible=False, opacity=0.35, cast_shadow=False,
        )  # fmt: skip
        # The next picture's places: hollow pale diamonds flat on the ground, so that they cannot be taken for
        # the desired positions (round rings in the group's colour) nor for robots (balls).
        next_v, next_f = ring_mesh(r * 1.6, r * 0.3, NEXT_SHAPE_SIDES)
        self._next_shape = s.add_batched_meshes_simple(
            "/next_shape", next_v, next_f, batched_wxyzs=identity[:1], batched_positions=zeros[:1],
            visible=False, opacity=NEXT_SHAPE_OPACITY, cast_shadow=False, receive_shadow=False, side="double",
        )  # fmt: skip
        self._next = ((), None)
        self._n = n
        # Per build, not per frame: the group colours of every robot and the velocity segments' grey.
        rgb = [hex_rgb(group_color(scenario, gi)) for gi in range(len(scenario.groups))]
        self._colors = np.array(rgb or [(0, 0, 0)], dtype=np.uint8)[
            swarm.group_of
        ]
        self._velocity_colors = np.full((n, 2, 3), 20, dtype=np.uint8)
        s.remove_by_name("/names")
        self._labels = [
            s.add_label(f"/names/{gi}", g.name, position=(*g.start, NAME_Z), anchor="bottom-center")
            for gi, g in enumerate(scenario.groups)
        ]
        m_per_px = placing.metres_per_px(scenario)
        self._name_sizes = [placing.label_size(g.name, NAME_SCALE, m_per_px) for g in scenario.groups]
        self._name_gap = placing.GAP_PX * m_per_px
        self._trail = []
        for name in list(self._segments):
            self._remove_lines(name)
        if self._lod_points is not None:
            s.remove_by_name("/robot_points")
            self._lod_points = None

        @self._robots.on_drag("left")
        def _(event: viser.SceneNodeDragEvent) -> None:
            if event.phase != "end" or event.instance_index is None:
                return
            revision, ids, group_of, index_in_group = stage.drawn
            i = int(event.instance_index)
            if i >= len(group_of):
                return
            at = ground_point(event.client, event.end_position, r)
            person = stage.act(event.client_id, event.client)
            gid, j = ids[int(group_of[i])], int(index_in_group[i])
            person.queue(lambda: person.try_edit(event.client, "move_robot", gid, j, at, base=revision))

        @self._robots.on_click
        def _(event: viser.SceneNodePointerEvent) -> None:
            revision, ids, group_of, index_in_group = stage.drawn
            if event.instance_index is not None and int(event.instance_index) < len(group_of):
                i = int(event.instance_index)
                person = stage.act(event.client_id, event.client)
                gid, j = ids[int(group_of[i])], int(index_in_group[i])
                person.queue(lambda: person.select(group=gid, robot=j))

    def _lines(self, name: str, segs: Array, colors, thickness: float) -> None:
        """Line segments under ``name``: updated in place while their count stays, re-added otherwise."""
        colors = np.asarray(colors, dtype=np.uint8)
        cached = self._segments.get(name)
        if cached is not None and cached[1] == (segs.shape, colors.shape):
            cached[0].points = segs.astype(np.float32)
            cached[0].colors = colors
            return
        handle = self.scene.add_line_segments(name, segs, colors=colors, thickness=thickness, thickness_units="screen")
        self._segments[name] = (handle, (segs.shape, colors.shape))

    def _remove_lines(self, name: str) -> None:
        if self._segments.pop(name, None) is not None:
            self.scene.remove_by_name(name)

    # -- every frame -----------------------------------------------------------------------------

    def positions(self, frame, current=None) -> tuple[Array, Array, Array, float]:
        """(z, v, z_d, t) of ``frame``, or of the initial state when it is None or of another program."""
        if frame is not None and frame.z.shape[0] == self._n:
            return frame.z, frame.v, frame.z_d, frame.t
        z0, v0, z_d = (current or self.stage.current).initial
        return z0, v0, z_d, 0.0

    def draw(self, snap, frame, ghost, highlight: tuple[str, ...]) -> bool:
        """Draw ``frame`` (None: the initial state) of the snapshot's program with this person's
        highlight, and ``ghost`` (the ORCA run's frame, or None). Returns False when nothing changed
        since the last draw (nothing is sent then)."""
        stage = self.stage
        current = stage.current  # read once: the stage's swarm, initial state and mapping, of one revision
        if current is None or current.revision != snap.revision:
            return False  # the stage has not drawn this revision (yet): nothing of it to move
        if self._geometry != current.geometry:
            self._build(snap, current)
        if self._revision != current.revision:
            self._revision = current.revision
            self._next = ((), None)  # the next pictures' places follow the paths of this revision
        alerts = tuple(sorted({r for f in snap.flags if f.check in ALERT_CHECKS for r in f.robots}))
        key = (current.serial, self._geometry, id(snap.frames), frame.k if frame is not None else -1,
               None if ghost is None else (id(snap.ghosts), ghost.k), tuple(highlight), alerts,
               stage.show_trails, stage.show_next_shape, stage.show_assignment)  # fmt: skip
        if key == self._drawn_key:
            return False
        self._drawn_key = key
        self.drawn_k = frame.k if frame is not None else -1
        self.draws += 1
        if self._n > 0:
            self._draw(snap, current, frame, ghost, set(highlight), alerts)
        return True

    def _draw(self, snap, current, frame, ghost, highlight: set[str], alerts: tuple[str, ...]) -> None:
        stage = self.stage
        swarm = current.swarm
        scenario = snap.document.scenario
        z, v, z_d, t = self.positions(frame, current)
        n = self._n
        r = drawn_radius(scenario.params)
        index = current.index
        pos = np.concatenate([z, np.full((n, 1), r)], axis=1)
        colors = self._colors.copy()
        ringed = highlight or set(alerts)  # a clicked flag shows only its own robots
        marked = np.array(sorted(index[r] for r in ringed if r in index), dtype=np.int64)
        if highlight:
            colors[[index[r] for r in highlight if r in index]] = HIGHLIGHT
        if self._draw_points(pos, colors, marked, scenario.params.robot_radius):  # a big program: robots as points
            if self._next_shape is not None and self._next_shape.visible:
                self._next_shape.visible = False
            self._remove_lines("/assignment")
            return
        velocity = np.stack([pos, pos + np.concatenate([v * VELOCITY_HORIZON, np.zeros((n, 1))], axis=1)], axis=1)
        edges = swarm.edges
        with self.atomic():
            self._robots.batched_positions = pos
            self._robots.batched_colors = colors
            self._rings.batched_positions = np.concatenate([z_d, np.full((n, 1), 0.01)], axis=1)
            self._rings.batched_colors = outline(colors)
            if stage.show_safe_circles:
                self._safe.batched_positions = np.concatenate([z, np.full((n, 1), 0.015)], axis=1)
            if marked.size:
                self._halo.batched_wxyzs = np.tile([1.0, 0, 0, 0], (marked.size, 1))
                self._halo.batched_positions = np.concatenate([z[marked], np.full((marked.size, 1), 0.02)], axis=1)
                self._halo.visible = True
            else:
                self._halo.visible = False
            self._lines("/velocity", velocity, self._velocity_colors, 2.0)
            if len(edges):
                segs = np.stack([pos[edges[:, 0]], pos[edges[:, 1]]], axis=1)
                edge_colors = np.tile(np.array([EDGE_GREY], dtype=np.uint8), (len(edges), 2, 1))
                a, b = edges[:, 0], edges[:, 1]
                short = np.linalg.norm(swarm.sigma[a] - swarm.sigma[b], axis=1) <= scenario.params.safe_radius
                if short.any():
                    edge_colors[short] = ALERT
                self._lines("/graph", segs, edge_colors, 1.0)
            else:
                self._remove_lines("/graph")
            self._draw_trails(pos)
            self._draw_next_shapes(scenario, z, t, colors)
            if ghost is None or ghost.z.shape[0] != n:
                self._ghosts.visible = False
            else:
                self._ghosts.batched_positions = np.concatenate([ghost.z, np.full((n, 1), r)], axis=1)
                self._ghosts.batched_colors = colors
                self._ghosts.visible = True
            self._draw_names(swarm, z, r)

    def _draw_names(self, swarm, z: Array, r: float) -> None:
        """Each group's name beside its robots where they stand now (above them, else below, right, left: the
        first side where it covers no robot of any group), not on them."""
        for gi, label in enumerate(self._labels):
            members = swarm.group_start[gi], swarm.group_start[gi + 1]
            if members[1] <= members[0]:
                continue
            spot = placing.place(self._name_sizes[gi], z[members[0] : members[1]], z, gap=self._name_gap, margin=r,
                                 order=("above", "below", "right", "left"), z=NAME_Z)  # fmt: skip
            label.position = spot.position
            if label.anchor != spot.anchor:
                label.anchor = spot.anchor

    def _draw_next_shapes(self, scenario, z: Array, t: float, colors: npt.NDArray[np.uint8]) -> None:
        """Ghosts of each group's next picture, and (a toggle) a line from each robot to its place there."""
        handle, stage = self._next_shape, self.stage
        if handle is None:
            return
        keys = tuple(next_key(g, t) for g in scenario.groups)
        if not stage.show_next_shape and not stage.show_assignment or not any(keys):
            handle.visible = False
            self._remove_lines("/assignment")
            return
        # While a picture holds on a moving path its places move with it: the key alone does not settle them.
        moving = any(k and not g.path.is_static_everywhere() for g, k in zip(scenario.groups, keys, strict=True))
        if self._next[0] != keys or self._next[1] is None or moving:
            self._next = (keys, next_shapes(scenario, stage.current.swarm, keys, t))
        found = self._next[1]
        if stage.show_next_shape:
            handle.batched_wxyzs = np.tile([1.0, 0, 0, 0], (len(found.rows), 1))
            handle.batched_positions = np.concatenate([found.targets, np.full((len(found.rows), 1), 0.012)], axis=1)
            handle.batched_colors = pale(colors[found.rows])
            handle.visible = True
        else:
            handle.visible = False
        if stage.show_assignment:
            here = np.concatenate([z[found.rows], np.full((len(found.rows), 1), 0.03)], axis=1)
            there = np.concatenate([found.targets, np.full((len(found.rows), 1), 0.03)], axis=1)
            line_colors = np.repeat(colors[found.rows][:, None, :], 2, axis=1)
            self._lines("/assignment", np.stack([here, there], axis=1), line_colors, 1.5)
        else:
            self._remove_lines("/assignment")

    def _draw_trails(self, pos: Array) -> None:
        if not self.stage.show_trails:
            self._trail = []
            self._remove_lines("/trails")
            return
        self._trail.append(pos.copy())
        self._trail = self._trail[-30:]
        if len(self._trail) < 2:
            return
        hist = np.stack(self._trail)  # (L, N, 3)
        segs = np.stack([hist[:-1], hist[1:]], axis=2).reshape(-1, 2, 3)
        fade = np.repeat(np.linspace(230, 80, len(self._trail) - 1)[::-1], self._n).astype(np.uint8)
        colors = np.repeat(np.stack([fade, fade, fade], axis=1)[:, None, :], 2, axis=1)
        self._lines("/trails", segs, colors, 1.0)

    def _draw_points(self, pos: Array, colors: npt.NDArray[np.uint8], marked: npt.NDArray[np.int64],
                     robot_radius: float) -> bool:  # fmt: skip
        """Draw the frame as points when the program is big; True if it did (the caller draws nothing more).

        Robots flagged (``marked``) are shown red instead of ringed. Below the threshold it removes the
        point cloud, if any, and returns False: the meshes of the last build show again.
        """
        points = self._lod_points
        if stage_module.level_of_detail(len(pos)) == "meshes":
            if points is not None:
                self.scene.remove_by_name("/robot_points")
                self._lod_points = None
                for handle in (self._robots, self._rings):
                    handle.visible = True
            return False
        colors = colors.copy()
        if marked.size:
            colors[marked] = ALERT
        r = robot_radius
        with self.atomic():
            if points is None or len(points.points) != len(pos):
                self._lod_points = self.scene.add_point_cloud(
                    "/robot_points", pos.astype(np.float32), colors, point_size=2.5 * r, point_shape="circle",
                    precision="float32",
                )  # fmt: skip
            else:
                points.points = pos.astype(np.float32)
                points.colors = colors
            for handle in (self._robots, self._rings, self._safe, self._halo, self._ghosts, self._next_shape):
                if handle is not None and handle.visible:
                    handle.visible = False
            for name in ("/velocity", "/graph", "/trails"):
                self._remove_lines(name)
        return True
