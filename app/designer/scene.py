"""The stage: ground, robots, desired rings, velocities, graphs, paths, labels, all as viser nodes.

Robots, rings and halos are batched meshes (one node each, however many robots), velocities and
graph edges are line segments, so a thousand robots stay fluid. ``rebuild`` runs after an edit;
``draw_frame`` after every new frame, and touches only the arrays that move.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import trimesh
import viser

from core import storyboard
from core.model import DesiredTrajectory, Swarm, initial_state

Array = npt.NDArray[np.float64]
ALERT = (255, 0, 0)
HIGHLIGHT = (255, 215, 0)
VELOCITY_HORIZON = 1.0
"""s: velocity segments show where a robot would be after this long."""
ALERT_CHECKS = ("A1", "A2", "A3", "A4", "barrier", "morph", "picture")
"""The flags whose robots the stage rings (the storyboard's among them: a jump, a picture not reached)."""
NEXT_SHAPE_OPACITY = 0.3
"""How strongly the ghosts of each group's next picture are drawn."""


def hex_rgb(color: str | None) -> tuple[int, int, int]:
    if not color:
        return (120, 120, 120)
    return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))


def ring_mesh(radius: float, width: float, segments: int = 32) -> tuple[Array, npt.NDArray[np.int32]]:
    """A flat annulus in the xy plane: (vertices, faces)."""
    angle = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    outer = np.stack([np.cos(angle), np.sin(angle), np.zeros(segments)], axis=1) * radius
    inner = outer * max(radius - width, 1e-3) / radius
    vertices = np.concatenate([outer, inner]).astype(np.float32)
    k = np.arange(segments)
    nxt = (k + 1) % segments
    faces = np.concatenate([np.stack([k, nxt, k + segments], 1), np.stack([nxt, nxt + segments, k + segments], 1)])
    return vertices, faces.astype(np.int32)


def ground_point(client: viser.ClientHandle | None, point: npt.ArrayLike, height: float = 0.0) -> tuple[float, float]:
    """Where the ray from the client's camera through ``point`` meets the plane z = height."""
    p = np.asarray(point, dtype=np.float64)
    if client is None:
        return float(p[0]), float(p[1])
    c = np.asarray(client.camera.position, dtype=np.float64)
    d = p - c
    if abs(d[2]) < 1e-9:
        return float(p[0]), float(p[1])
    s = (height - c[2]) / d[2]
    hit = c + s * d
    return float(hit[0]), float(hit[1])


class Stage:
    """Draws the shared part of the designer (ground, robots, rings, graphs, paths, labels) from a
    :class:`~app.designer.session.Snapshot`, and each person's gizmos into their own scene.

    Only the render thread calls ``draw`` and ``draw_selection``; the pointer callbacks registered
    here never draw: they turn an instance index into a command through the mapping that was drawn
    (kept as one immutable tuple) and hand it to ``act``.

    Args:
        server: the viser server.
        act: ``act(client_id, client)`` returns the person (a ``Person``) who clicked.
    """

    def __init__(self, server: viser.ViserServer, act) -> None:
        self.server = server
        self.act = act
        self.scene = server.scene
        self.show_trails = False
        self.show_safe_circles = False
        self.show_next_shape = True
        self.show_assignment = False
        self.extent = 10.0
        self.centre = (0.0, 0.0)
        self._force = True
        self._revision = -1
        self._n = -1
        self._robots: viser.BatchedMeshHandle | None = None
        self._rings: viser.BatchedMeshHandle | None = None
        self._safe: viser.BatchedMeshHandle | None = None
        self._halo: viser.BatchedMeshHandle | None = None
        self._ghosts: viser.BatchedMeshHandle | None = None
        self._next_shape: viser.BatchedMeshHandle | None = None
        self._next: tuple[tuple[int, ...], NextShapes | None] = ((), None)
        self._swarm: Swarm | None = None
        self._initial: tuple[Array, Array, Array] | None = None
        self._drawn: tuple[int, tuple[int, ...], Array, Array] = (-1, (), np.zeros(0, int), np.zeros(0, int))
        self._markers: tuple[int, tuple[tuple[int, int], ...]] = (-1, ())
        self._trail: list[Array] = []
        self._index: dict[str, int] = {}
        self._labels: list[viser.LabelHandle] = []
        self._segments: dict[str, tuple[viser.LineSegmentsHandle, tuple[int, ...]]] = {}
        self.scene.set_up_direction("+z")

    @property
    def revision(self) -> int:
        """The revision drawn last."""
        return self._revision

    @property
    def forced(self) -> bool:
        return self._force

    def rebuild_soon(self) -> None:
        """Ask the next draw to rebuild the geometry (a view option changed)."""
        self._force = True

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

    # -- the one entry point of the render thread ---------------------------------------------

    def draw(self, snap) -> None:
        """Draw this snapshot: rebuild after an edit, then the frame on view."""
        if snap.revision != self._revision or self._force:
            self._rebuild(snap)
        self._draw_frame(snap)

    def _rebuild(self, snap) -> None:
        document = snap.document
        scenario = document.scenario
        self._force = False
        self._revision = snap.revision
        self._swarm = swarm = Swarm.from_scenario(scenario)
        z0, v0 = initial_state(scenario)
        self._initial = (z0, v0, DesiredTrajectory(scenario, swarm)(0.0)[0])
        r = scenario.params.robot_radius
        self._draw_ground(scenario)
        self._draw_paths(document, snap.revision)
        n = swarm.n_robots
        sphere = trimesh.creation.icosphere(subdivisions=1, radius=r)
        ring_v, ring_f = ring_mesh(r * 1.15, r * 0.35)
        safe_v, safe_f = ring_mesh(scenario.params.safe_radius, 0.01, 48)
        halo_v, halo_f = ring_mesh(r * 2.0, r * 0.5)
        identity = np.tile([1.0, 0.0, 0.0, 0.0], (max(n, 1), 1))
        zeros = np.zeros((max(n, 1), 3))
        visible = n > 0
        self._robots = self.scene.add_batched_meshes_simple(
            "/robots", sphere.vertices, sphere.faces, batched_wxyzs=identity, batched_positions=zeros, visible=visible
        )
        self._rings = self.scene.add_batched_meshes_simple(
            "/desired", ring_v, ring_f, batched_wxyzs=identity, batched_positions=zeros, visible=visible,
            batched_colors=(90, 90, 90), cast_shadow=False, receive_shadow=False, side="double",
        )  # fmt: skip
        self._safe = self.scene.add_batched_meshes_simple(
            "/safe_radius", safe_v, safe_f, batched_wxyzs=identity, batched_positions=zeros,
            visible=visible and self.show_safe_circles, batched_colors=(150, 150, 150), side="double",
        )  # fmt: skip
        self._halo = self.scene.add_batched_meshes_simple(
            "/alerts", halo_v, halo_f, batched_wxyzs=identity[:1], batched_positions=zeros[:1], visible=False,
            batched_colors=ALERT, side="double", cast_shadow=False,
        )  # fmt: skip
        self._ghosts = self.scene.add_batched_meshes_simple(
            "/orca_ghosts", sphere.vertices, sphere.faces, batched_wxyzs=identity, batched_positions=zeros,
            visible=False, opacity=0.35, cast_shadow=False,
        )  # fmt: skip
        self._next_shape = self.scene.add_batched_meshes_simple(
            "/next_shape", sphere.vertices, sphere.faces, batched_wxyzs=identity[:1], batched_positions=zeros[:1],
            visible=False, opacity=NEXT_SHAPE_OPACITY, cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        self._next = ((), None)
        self._n = n
        self._index = {swarm.robot_id(i): i for i in range(n)}
        # What a pointer event on instance i means, for this revision: read once, as one tuple.
        self._drawn = (snap.revision, document.ids, swarm.group_of.copy(), swarm.index_in_group.copy())
        self.scene.remove_by_name("/names")
        self._labels = [
            self.scene.add_label(f"/names/{gi}", g.name, position=(*g.start, 0.6), anchor="bottom-center")
            for gi, g in enumerate(scenario.groups)
        ]
        self._trail = []
        for name in list(self._segments):
            self._remove_lines(name)

        @self._robots.on_drag("left")
        def _(event: viser.SceneNodeDragEvent) -> None:
            if event.phase != "end" or event.instance_index is None:
                return
            revision, ids, group_of, index_in_group = self._drawn
            i = int(event.instance_index)
            if i >= len(group_of):
                return
            at = ground_point(event.client, event.end_position, r)
            person = self.act(event.client_id, event.client)
            gid, j = ids[int(group_of[i])], int(index_in_group[i])
            person.try_edit(event.client, "move_robot", gid, j, at, base=revision)

        @self._robots.on_click
        def _(event: viser.SceneNodePointerEvent) -> None:
            revision, ids, group_of, index_in_group = self._drawn
            if event.instance_index is not None and int(event.instance_index) < len(group_of):
                i = int(event.instance_index)
                person = self.act(event.client_id, event.client)
                person.select(group=ids[int(group_of[i])], robot=int(index_in_group[i]))

    def _draw_ground(self, scenario) -> None:
        lo, hi = program_box(scenario)
        lo, hi = lo - 2.0, hi + 2.0
        size = float(np.ceil(max(hi - lo) + 1))
        self.extent = size
        centre = np.round((lo + hi) / 2)
        self.centre = (float(centre[0]), float(centre[1]))
        self.scene.add_grid(
            "/ground", width=size, height=size, cell_size=1.0, section_size=5.0, position=(centre[0], centre[1], 0.0),
            plane_color=(245, 245, 245), plane_opacity=1.0,
        )  # fmt: skip
        position, look_at = framing(scenario)
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = look_at

    def _draw_paths(self, document, revision: int) -> None:
        scenario = document.scenario
        self.scene.remove_by_name("/paths")
        markers, owners = [], []
        for gi, g in enumerate(scenario.groups):
            color = hex_rgb(g.color)
            pts = np.concatenate([g.start[None], g.path.points])
            pts3 = np.concatenate([pts, np.full((len(pts), 1), 0.02)], axis=1)
            if len(pts3) > 1:
                segs = np.stack([pts3[:-1], pts3[1:]], axis=1)
                self.scene.add_line_segments(
                    f"/paths/{gi}/curve", segs, colors=color, thickness=2.0, thickness_units="screen"
                )
            for w, (t, p) in enumerate(zip(g.path.times, g.path.points, strict=True)):
                markers.append([p[0], p[1], 0.05])
                owners.append((document.ids[gi], w))
                self.scene.add_label(
                    f"/paths/{gi}/t{w}", f"{g.name} t={t:g}s", position=(p[0], p[1], 0.3), font_screen_scale=0.7
                )
            self.scene.add_box(
                f"/paths/{gi}/start",
                color=color,
                dimensions=(0.25, 0.25, 0.05),
                position=(g.start[0], g.start[1], 0.025),
            )
        self._markers = (revision, tuple(owners))
        if markers:
            sphere = trimesh.creation.icosphere(subdivisions=1, radius=0.12)
            colors = np.array([hex_rgb(scenario.groups[gi].color) for gi in range(len(scenario.groups))
                               for _ in scenario.groups[gi].path.times], dtype=np.uint8)  # fmt: skip
            handle = self.scene.add_batched_meshes_simple(
                "/paths/waypoints", sphere.vertices, sphere.faces,
                batched_wxyzs=np.tile([1.0, 0, 0, 0], (len(markers), 1)), batched_positions=np.array(markers),
                batched_colors=colors,
            )  # fmt: skip

            @handle.on_click
            def _(event: viser.SceneNodePointerEvent) -> None:
                _, owners_now = self._markers
                if event.instance_index is not None and int(event.instance_index) < len(owners_now):
                    gid, w = owners_now[int(event.instance_index)]
                    self.act(event.client_id, event.client).select(group=gid, waypoint=w)

    # -- one person's gizmos, in their own scene ------------------------------------------------

    def draw_selection(self, scene: viser.SceneApi, person, snap, gizmos: list) -> list:
        """The selected group's path drawn thick and gizmos at its start and selected waypoint, in
        ``scene`` (the person's own). Returns the new gizmo handles (the old ones are removed)."""
        for gizmo in gizmos:
            gizmo.remove()
        gizmos = []
        document = snap.document
        state = person.state
        gid = state.group
        scene.remove_by_name("/selection")
        if gid is None or gid not in document.ids:
            return gizmos
        gi = document.ids.index(gid)
        g = document.scenario.groups[gi]
        pts = np.concatenate([g.start[None], g.path.points])
        if len(pts) > 1:
            pts3 = np.concatenate([pts, np.full((len(pts), 1), 0.025)], axis=1)
            scene.add_line_segments(
                "/selection/curve", np.stack([pts3[:-1], pts3[1:]], axis=1), colors=hex_rgb(g.color), thickness=5.0,
                thickness_units="screen",
            )  # fmt: skip
        w = state.waypoint
        if 0 <= w < len(g.path.points):
            gizmos.append(self._gizmo(scene, person, "/selection/gizmo_wp", g.path.points[w], snap.revision,
                                      "move_waypoint", gid, w))  # fmt: skip
        gizmos.append(self._gizmo(scene, person, "/selection/gizmo_start", g.start, snap.revision, "set_start", gid))
        return gizmos

    def _gizmo(self, scene, person, name: str, at: Array, revision: int, method: str, *args: int):
        gizmo = scene.add_transform_controls(
            name, scale=0.8, active_axes=(True, True, False), disable_rotations=True, position=(at[0], at[1], 0.05),
            depth_test=False,
        )  # fmt: skip

        @gizmo.on_update
        def _(event: viser.TransformControlsEvent) -> None:
            if event.phase == "end":
                pos = event.target.position
                person.try_edit(event.client, method, *args, (float(pos[0]), float(pos[1])), base=revision)

        return gizmo

    # -- after every frame ---------------------------------------------------------------------

    def positions(self, snap) -> tuple[Array, Array, Array, float]:
        """(z, v, z_d, t) of the frame on view, or of the initial state when nothing is computed."""
        frame = snap.frame
        if frame is not None and frame.z.shape[0] == self._n:
            return frame.z, frame.v, frame.z_d, frame.t
        z0, v0, z_d = self._initial
        return z0, v0, z_d, 0.0

    def _draw_frame(self, snap) -> None:
        swarm, robots = self._swarm, self._robots
        if swarm is None or robots is None or self._n <= 0:
            return
        scenario = snap.document.scenario
        z, v, z_d, t = self.positions(snap)
        n = self._n
        r = scenario.params.robot_radius
        pos = np.concatenate([z, np.full((n, 1), r)], axis=1)
        colors = np.array([hex_rgb(g.color) for g in scenario.groups], dtype=np.uint8)[swarm.group_of]
        highlight = set(snap.highlight)
        alerts = {r for f in snap.flags if f.check in ALERT_CHECKS for r in f.robots}
        ringed = highlight or alerts  # a clicked flag shows only its own robots
        marked = np.array(sorted(self._index[r] for r in ringed if r in self._index), dtype=np.int64)
        if highlight:
            colors[[self._index[r] for r in highlight if r in self._index]] = HIGHLIGHT
        if draw_level_of_detail(self, pos, colors, marked, r):  # a big program: robots as points
            if self._next_shape is not None and self._next_shape.visible:
                self._next_shape.visible = False
            self._remove_lines("/assignment")
            return
        velocity = np.stack([pos, pos + np.concatenate([v * VELOCITY_HORIZON, np.zeros((n, 1))], axis=1)], axis=1)
        edges = swarm.edges
        with self.server.atomic():
            robots.batched_positions = pos
            robots.batched_colors = colors
            self._rings.batched_positions = np.concatenate([z_d, np.full((n, 1), 0.01)], axis=1)
            self._rings.batched_colors = colors
            if self.show_safe_circles:
                self._safe.batched_positions = np.concatenate([z, np.full((n, 1), 0.015)], axis=1)
            if marked.size:
                self._halo.batched_wxyzs = np.tile([1.0, 0, 0, 0], (marked.size, 1))
                self._halo.batched_positions = np.concatenate([z[marked], np.full((marked.size, 1), 0.02)], axis=1)
                self._halo.visible = True
            else:
                self._halo.visible = False
            self._lines("/velocity", velocity, np.full((n, 2, 3), 20), 2.0)
            if len(edges):
                segs = np.stack([pos[edges[:, 0]], pos[edges[:, 1]]], axis=1)
                edge_colors = np.tile(np.array([[150, 150, 150]], dtype=np.uint8), (len(edges), 2, 1))
                a, b = edges[:, 0], edges[:, 1]
                short = np.linalg.norm(swarm.sigma[a] - swarm.sigma[b], axis=1) <= scenario.params.safe_radius
                if short.any():
                    edge_colors[short] = ALERT
                self._lines("/graph", segs, edge_colors, 1.5)
            else:
                self._remove_lines("/graph")
            self._draw_trails(pos)
            self._draw_next_shapes(scenario, z, t, colors)
            ghost = snap.ghost
            if ghost is None or ghost.z.shape[0] != n:
                self._ghosts.visible = False
            else:
                self._ghosts.batched_positions = np.concatenate([ghost.z, np.full((n, 1), r)], axis=1)
                self._ghosts.batched_colors = colors
                self._ghosts.visible = True
            for gi, label in enumerate(self._labels):  # names follow their group
                members = swarm.group_start[gi], swarm.group_start[gi + 1]
                if members[1] > members[0]:
                    centre = z[members[0] : members[1]].mean(axis=0)
                    label.position = (float(centre[0]), float(centre[1]), 0.6)

    def _draw_next_shapes(self, scenario, z: Array, t: float, colors: npt.NDArray[np.uint8]) -> None:
        """Ghosts of each group's next picture, and (a toggle) a line from each robot to its place there."""
        handle = self._next_shape
        if handle is None:
            return
        keys = tuple(next_key(g, t) for g in scenario.groups)
        if not self.show_next_shape and not self.show_assignment or not any(keys):
            handle.visible = False
            self._remove_lines("/assignment")
            return
        if self._next[0] != keys or self._next[1] is None:
            self._next = (keys, next_shapes(scenario, self._swarm, keys))
        found = self._next[1]
        if self.show_next_shape:
            r = scenario.params.robot_radius
            handle.batched_wxyzs = np.tile([1.0, 0, 0, 0], (len(found.rows), 1))
            handle.batched_positions = np.concatenate([found.targets, np.full((len(found.rows), 1), r)], axis=1)
            handle.batched_colors = colors[found.rows]
            handle.visible = True
        else:
            handle.visible = False
        if self.show_assignment:
            here = np.concatenate([z[found.rows], np.full((len(found.rows), 1), 0.03)], axis=1)
            there = np.concatenate([found.targets, np.full((len(found.rows), 1), 0.03)], axis=1)
            line_colors = np.repeat(colors[found.rows][:, None, :], 2, axis=1)
            self._lines("/assignment", np.stack([here, there], axis=1), line_colors, 1.5)
        else:
            self._remove_lines("/assignment")

    def _draw_trails(self, pos: Array) -> None:
        if not self.show_trails:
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


def next_key(group, t: float) -> int:
    """The key a group heads for at t: the first reached after t (0: none, the storyboard is over)."""
    return next((k for k, key in enumerate(group.keys) if k > 0 and key.time > t), 0)


class NextShapes:
    """Where the robots of every group with a next picture will be when it is reached.

    Attributes:
        rows: (M,) global robot indices (group order) of the robots drawn.
        targets: (M, 2) robot j's place in its group's next picture: zbar_i^d(t_k) + P_k[j], m
            (P_k from ``core.storyboard.composed_offsets``: which robot takes which slot).
    """

    def __init__(self, rows: npt.NDArray[np.int64], targets: Array) -> None:
        self.rows = rows
        self.targets = targets


def next_shapes(scenario, swarm: Swarm, keys: tuple[int, ...]) -> NextShapes:
    """The places of each group's key ``keys[i]`` (0: the group is left out)."""
    rows, targets = [np.zeros(0, np.int64)], [np.zeros((0, 2))]
    for gi, (g, k) in enumerate(zip(scenario.groups, keys, strict=True)):
        if k <= 0:
            continue
        offsets = storyboard.composed_offsets(g)[k]  # made once per group by the loader's checks
        centre = np.asarray(g.path.evaluate(g.keys[k].time)[0], dtype=np.float64).reshape(2)
        rows.append(np.arange(swarm.group_start[gi], swarm.group_start[gi + 1], dtype=np.int64))
        targets.append(centre + offsets)
    return NextShapes(np.concatenate(rows), np.concatenate(targets))


def program_box(scenario) -> tuple[Array, Array]:
    """(lo, hi) corners of every robot's start and every path point, m (the origin when empty)."""
    points = [np.zeros((0, 2))]
    for g in scenario.groups:
        points += [g.start + g.formation, g.path.points + g.formation.mean(axis=0)]
    allp = np.concatenate(points)
    if not len(allp):
        return np.zeros(2) - 5.0, np.zeros(2) + 5.0
    return allp.min(axis=0), allp.max(axis=0)


def framing(scenario, fov: float = 1.309) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """A camera (position, look_at) that shows the whole program from the south, tilted about 50
    degrees, with a margin: the distance grows with the box so a stadium and a six-robot
    experiment both fill the view."""
    lo, hi = program_box(scenario)
    centre = (lo + hi) / 2
    half = max(float(np.max(hi - lo)) / 2 + 1.0, 2.0)
    distance = half / np.tan(fov / 2) * 1.3
    elevation = np.radians(50.0)
    position = (float(centre[0]), float(centre[1] - distance * np.cos(elevation)), float(distance * np.sin(elevation)))
    return position, (float(centre[0]), float(centre[1]), 0.0)


POINTS_ABOVE = 2000
"""robots: above this many the stage draws robots as one point cloud and hides the edges, the desired
rings, the velocities, the R_safe circles, the alert halos and the ORCA ghosts (see
``level_of_detail``)."""


def level_of_detail(n_robots: int) -> str:
    """``"meshes"`` (every robot a sphere with its ring, velocity and graph edges) or ``"points"``.

    Per frame the mesh view sends the positions of spheres and rings, two points per velocity
    segment and two per graph edge, and the browser draws 80 triangles per sphere plus each ring;
    as points it sends 12 bytes per robot (float32 x, y, z) and draws one point each. bench/live.py
    prints the server's frames/s and bytes/s of both; what a GPU browser makes of them could not be
    measured here (software WebGL only).
    """
    return "points" if n_robots > POINTS_ABOVE else "meshes"


def draw_level_of_detail(
    stage: Stage, pos: Array, colors: npt.NDArray[np.uint8], marked: npt.NDArray[np.int64], robot_radius: float
) -> bool:
    """Draw the frame as points when the program is big; True if it did (the caller draws nothing more).

    Robots flagged (``marked``) are shown red instead of ringed. Below the threshold it removes the
    point cloud, if any, and returns False: the meshes of the last ``rebuild`` show again.
    """
    points = getattr(stage, "_lod_points", None)
    if level_of_detail(len(pos)) == "meshes":
        if points is not None:
            stage.scene.remove_by_name("/robot_points")
            stage._lod_points = None
        return False
    colors = colors.copy()
    if marked.size:
        colors[marked] = ALERT
    r = robot_radius
    with stage.server.atomic():
        if points is None or len(points.points) != len(pos):
            stage._lod_points = stage.scene.add_point_cloud(
                "/robot_points", pos.astype(np.float32), colors, point_size=2.5 * r, point_shape="circle",
                precision="float32",
            )  # fmt: skip
        else:
            points.points = pos.astype(np.float32)
            points.colors = colors
        for handle in (stage._robots, stage._rings, stage._safe, stage._halo, stage._ghosts):
            if handle is not None and handle.visible:
                handle.visible = False
        for name in ("/velocity", "/graph", "/trails"):
            stage._remove_lines(name)
    return True


def notify(client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False) -> None:
    """A notification in the browser of the client that acted (or in none, from Python)."""
    if client is None:
        return
    client.add_notification(title, body, auto_close_seconds=6.0, color="red" if error else None)
