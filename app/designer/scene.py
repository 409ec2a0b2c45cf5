"""The stage: what every person sees alike (ground, paths, waypoint markers, start boxes) as viser
nodes of the shared scene, rebuilt after an edit. What moves with the time slider (robots, rings,
velocities, graphs, names) is each person's own :class:`~app.designer.layer.FrameLayer`, drawn at
the frame their slider shows; the stage holds what those layers share (the swarm, the initial
state, the instance-to-robot mapping, the view options).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import trimesh
import viser

from core.geometry import storyboard
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm, initial_state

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
    """Draws the shared part of the designer (ground, paths, waypoints) from a
    :class:`~app.designer.session.Snapshot`, and each person's gizmos into their own scene.

    Only the render thread calls ``draw`` and ``draw_selection``; the pointer callbacks registered
    here (and by the layers) never draw: they turn an instance index into a command through the
    mapping that was drawn (``drawn``, one immutable tuple) and hand it to ``act``.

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
        self.generation = 0  # increases with every rebuild: the layers rebuild their nodes then
        self.swarm: Swarm | None = None
        self.initial: tuple[Array, Array, Array] | None = None  # z0, v0, z_d(0)
        # What a pointer event on robot instance i means, for the revision drawn: (revision, ids,
        # group_of, index_in_group), read once, as one tuple.
        self.drawn: tuple[int, tuple[int, ...], Array, Array] = (-1, (), np.zeros(0, int), np.zeros(0, int))
        self.index: dict[str, int] = {}  # robot id -> instance
        self._markers: tuple[int, tuple[tuple[int, int], ...]] = (-1, ())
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

    # -- the one entry point of the render thread ---------------------------------------------

    def draw(self, snap) -> None:
        """Draw this snapshot's still part: rebuilt after an edit or a change of view options."""
        if snap.revision != self._revision or self._force:
            self._rebuild(snap)

    def _rebuild(self, snap) -> None:
        document = snap.document
        scenario = document.scenario
        self._force = False
        self._revision = snap.revision
        swarm = Swarm.from_scenario(scenario)
        z0, v0 = initial_state(scenario)
        self.initial = (z0, v0, DesiredTrajectory(scenario, swarm)(0.0)[0])
        self._draw_ground(scenario)
        self._draw_paths(document, snap.revision)
        self.index = {swarm.robot_id(i): i for i in range(swarm.n_robots)}
        self.drawn = (snap.revision, document.ids, swarm.group_of.copy(), swarm.index_in_group.copy())
        self.swarm = swarm
        self.generation += 1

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

def next_key(group, t: float) -> int:
    """The picture a group heads for or holds at t: the first whose hold has not ended (the hold of key
    k lasts to the next morph's start; the last key's to the end), 0 before none (no storyboard)."""
    keys = group.keys
    return next((k for k in range(1, len(keys)) if k + 1 == len(keys) or keys[k + 1].start > t), 0)


class NextShapes:
    """Where the robots of every group with a next picture will be when it is reached.

    Attributes:
        rows: (M,) global robot indices (group order) of the robots drawn.
        targets: (M, 2) robot j's place in its group's next picture: zbar_i^d(t_k) + P_k[j], m
            (P_k from ``core.geometry.storyboard.composed_offsets``: which robot takes which slot).
    """

    def __init__(self, rows: npt.NDArray[np.int64], targets: Array) -> None:
        self.rows = rows
        self.targets = targets


def next_shapes(scenario, swarm: Swarm, keys: tuple[int, ...], t: float = 0.0) -> NextShapes:
    """The places of each group's key ``keys[i]`` (0: the group is left out): zbar^d(t_k) + P_k
    before the picture is due, zbar^d(t) + P_k while it holds (where the picture should be now)."""
    rows, targets = [np.zeros(0, np.int64)], [np.zeros((0, 2))]
    for gi, (g, k) in enumerate(zip(scenario.groups, keys, strict=True)):
        if k <= 0:
            continue
        offsets = storyboard.composed_offsets(g)[k]  # made once per group by the loader's checks
        centre = np.asarray(g.path.evaluate(max(t, g.keys[k].time))[0], dtype=np.float64).reshape(2)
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
    as points it sends 12 bytes per robot (float32 x, y, z) and draws one point each
    (``FrameLayer._draw_points``). bench/live.py
    prints the server's frames/s and bytes/s of both; what a GPU browser makes of them could not be
    measured here (software WebGL only).
    """
    return "points" if n_robots > POINTS_ABOVE else "meshes"


def notify(client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False) -> None:
    """A notification in the browser of the client that acted (or in none, from Python)."""
    if client is None:
        return
    client.add_notification(title, body, auto_close_seconds=6.0, color="red" if error else None)
