"""The stage: what every person sees alike (ground, paths, waypoint markers, start boxes) as viser
nodes of the shared scene, rebuilt after an edit. What moves with the time slider (robots, rings,
velocities, graphs, names) is each person's own :class:`~app.designer.layer.FrameLayer`, drawn at
the frame their slider shows; the stage holds what those layers share (the swarm, the initial
state, the instance-to-robot mapping, the view options).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import dataclasses

import numpy as np
import numpy.typing as npt
import trimesh
import viser

from app import viser_compat
from app.designer import placing
from app.designer.framing import framing, program_box
from app.designer.lighting import light_stage
from core.geometry import storyboard
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Swarm, initial_state
from core.results import words

Array = npt.NDArray[np.float64]
ALERT = (255, 0, 0)
HIGHLIGHT = (255, 215, 0)
VELOCITY_HORIZON = 1.0
"""s: velocity segments show where a robot would be after this long."""
ALERT_CHECKS = ("A1", "A2", "A3", "A4", "barrier", "morph", "picture")
"""The flags whose robots the stage rings (the storyboard's among them: a jump, a picture not reached)."""
NEXT_SHAPE_OPACITY = 0.3
"""How strongly the ghosts of each group's next picture are drawn."""
PATHS_SEND_WAIT_S = 0.05
"""s: the longest the stage's draw waits for its paths' batch to leave before it draws the rest."""


PALETTE = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
"""The colours groups are given by their place in the program: a new group, and a group whose file gives none."""


def hex_rgb(color: str | None) -> tuple[int, int, int]:
    if not color:
        return (120, 120, 120)
    return (int(color[1:3], 16), int(color[3:5], 16), int(color[5:7], 16))


NAMED_COLORS = dict(zip(("red", "blue", "green", "orange", "purple", "brown", "pink", "cyan", "olive", "grey"),
                        PALETTE, strict=True)) | {"gray": PALETTE[9]}  # fmt: skip
"""The palette's shade of each colour a group may be named after."""


def default_color(name: str, gi: int) -> str:
    """The colour of group ``gi`` named ``name`` when its file gives none: the palette's shade of the colour it
    is named after (a group "green" is green), else the palette's by its place (the colour a new group is given)."""
    return NAMED_COLORS.get(name.strip().lower(), PALETTE[gi % len(PALETTE)])


def group_color(scenario, gi: int) -> str:
    """Group ``gi``'s colour on the stage and in the plots: its own, else ``default_color``, so that groups
    without a ``color`` are told apart."""
    group = scenario.groups[gi]
    return group.color or default_color(group.name, gi)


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


@dataclasses.dataclass(frozen=True)
class Drawn:
    """What the stage drew last, as one value (the layers and the pointer callbacks read it once).

    Attributes:
        revision: the document revision drawn.
        swarm: its swarm.
        initial: (z0, v0, z_d(0)): the initial state and the desired positions at t = 0, (N, 2) each.
        index: robot id -> instance index.
        ids: the stable group id of each group, in order.
        group_of, index_in_group: (N,) each robot instance's group and place in it.
        geometry: what the layers' meshes depend on (robot count and radius, R_safe, the groups'
            sizes, names and colours, the R_safe circles' toggle): a layer rebuilds its meshes only
            when this changes, and otherwise moves them.
        serial: counts the stage's draws (a forced one too): a layer draws again after each.
    """

    revision: int
    swarm: Swarm
    initial: tuple[Array, Array, Array]
    index: dict[str, int]
    ids: tuple[int, ...]
    group_of: npt.NDArray[np.int64]
    index_in_group: npt.NDArray[np.int64]
    geometry: tuple
    serial: int = 0


class Stage:
    """Draws the shared part of the designer (ground, paths, waypoints) from a
    :class:`~app.designer.session.Snapshot`, and each person's gizmos into their own scene.

    Only the render thread calls ``draw`` and ``draw_selection``; the pointer callbacks registered
    here (and by the layers) never draw: they turn an instance index into a command through the
    mapping that was drawn (``current``, one immutable value) and hand it to ``act``.

    An edit moves what it can in place (a path's points, a label's text, the markers' positions)
    and adds nodes only where their number changed: every node added costs the server a few
    milliseconds and the browser a new mesh to build.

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
        self.current: Drawn | None = None
        self._ground: tuple | None = None  # (size, centre) of the grid drawn
        self._camera: tuple | None = None  # the initial camera set
        self._paths: tuple | None = None  # the structure of the paths drawn (see _path_structure)
        self._path_nodes: dict[str, object] = {}
        self._markers: tuple[int, tuple[tuple[int, int], ...]] = (-1, ())
        self.spots: tuple[tuple[str, Array, placing.Placed], ...] = ()
        # (group name, place, where its time label stands) of every time label drawn: Preview fix's go next to them
        self.scene.set_up_direction("+z")
        # No shadows (viser's default light renders three cascaded shadow maps every 3D frame) and no
        # environment map: on a machine without a GPU these are a good part of each frame the page waits
        # for after an edit (bench/ui_latency.py; app/designer/lighting.py).
        light_stage(self.scene)

    # the parts of ``current``, for the callers that read one
    swarm = property(lambda self: None if self.current is None else self.current.swarm)
    initial = property(lambda self: None if self.current is None else self.current.initial)
    index = property(lambda self: {} if self.current is None else self.current.index)

    @property
    def drawn(self) -> tuple[int, tuple[int, ...], Array, Array]:
        """(revision, ids, group_of, index_in_group) of the revision drawn: what robot instance i means."""
        c = self.current
        if c is None:
            return (-1, (), np.zeros(0, int), np.zeros(0, int))
        return (c.revision, c.ids, c.group_of, c.index_in_group)

    @property
    def revision(self) -> int:
        """The revision drawn last."""
        return self._revision

    @property
    def forced(self) -> bool:
        return self._force

    def rebuild_soon(self) -> None:
        """Ask the next draw to draw again (a view option changed)."""
        self._force = True

    # -- the one entry point of the render thread ---------------------------------------------

    def draw(self, snap) -> None:
        """Draw this snapshot's still part, after an edit or a change of view options."""
        if snap.revision != self._revision or self._force:
            self._rebuild(snap)

    def _rebuild(self, snap) -> None:
        document = snap.document
        scenario = document.scenario
        # The paths (curves, time labels, waypoint markers: what an edit of a waypoint shows) first, and sent
        # on their own before the rest of the stage and each person's nodes are computed (``_send_paths``).
        swarm = Swarm.from_scenario(scenario)
        self._draw_paths(document, snap.revision, swarm)
        self._send_paths()
        z0, v0 = initial_state(scenario)
        initial = (z0, v0, DesiredTrajectory(scenario, swarm)(0.0)[0])
        self._draw_ground(scenario)
        p = scenario.params
        geometry = (swarm.n_robots, p.robot_radius, p.safe_radius, self.show_safe_circles,
                    tuple((g.name, g.color, g.size) for g in scenario.groups))  # fmt: skip
        self.current = Drawn(
            snap.revision, swarm, initial, {swarm.robot_id(i): i for i in range(swarm.n_robots)}, document.ids,
            swarm.group_of.copy(), swarm.index_in_group.copy(), geometry,
            0 if self.current is None else self.current.serial + 1,
        )  # fmt: skip
        # Only now: a draw that failed half-way (a node of a browser that left) is tried again next frame.
        self._force = False
        self._revision = snap.revision

    def _send_paths(self) -> None:
        """Flush what the paths' draw queued for every page and wait (at most PATHS_SEND_WAIT_S) until it has
        left. viser's window for the shared scene waits up to 1/60 s after a message and for as long as its
        event loop is busy (a person's panels refresh there): the markers' move left 30 to 50 ms after it was
        queued, behind the person's own selection nodes, and the page then drew a frame without it
        (``bench/waypoint_trace.py``). A page applies a scene batch at its next 3D frame: sent first, the
        markers are in the first frame after the edit."""
        if not self.server.get_clients():
            return
        wait = viser_compat.broadcast_sent(self.server, PATHS_SEND_WAIT_S)
        try:
            asyncio.run_coroutine_threadsafe(wait, self.server.get_event_loop()).result(1.0)
        except (RuntimeError, concurrent.futures.TimeoutError, concurrent.futures.CancelledError):
            pass  # the server is stopping (its loop is gone) or stalled: the rest is drawn all the same

    def _draw_ground(self, scenario) -> None:
        lo, hi = program_box(scenario)
        lo, hi = lo - 2.0, hi + 2.0
        size = float(np.ceil(max(hi - lo) + 1))
        self.extent = size
        centre = np.round((lo + hi) / 2)
        self.centre = (float(centre[0]), float(centre[1]))
        if self._ground != (size, self.centre):
            self.scene.add_grid(
                "/ground", width=size, height=size, cell_size=1.0, section_size=5.0,
                position=(centre[0], centre[1], 0.0), plane_color=(245, 245, 245), plane_opacity=1.0,
            )  # fmt: skip
            self._ground = (size, self.centre)
        camera = framing(scenario)
        if self._camera != camera:
            position, look_at = camera
            self.server.initial_camera.position = position
            self.server.initial_camera.look_at = look_at
            self._camera = camera

    @staticmethod
    def _path_structure(scenario) -> tuple:
        """What decides which path nodes exist: each group's waypoint count and colour."""
        return tuple((len(g.path.times), g.color) for g in scenario.groups)

    def _draw_paths(self, document, revision: int, swarm: Swarm) -> None:
        scenario = document.scenario
        places = WaypointPlaces(scenario, swarm)
        owners = tuple((document.ids[gi], w) for gi, g in enumerate(scenario.groups) for w in range(len(g.path.times)))
        structure = self._path_structure(scenario)
        if structure != self._paths:
            self.scene.remove_by_name("/paths")
            self._path_nodes = {}
            self._paths = None
        nodes = self._path_nodes
        markers = []
        spots = []
        for gi, g in enumerate(scenario.groups):
            color = hex_rgb(group_color(scenario, gi))
            pts = np.concatenate([g.start[None], g.path.points])
            pts3 = np.concatenate([pts, np.full((len(pts), 1), 0.02)], axis=1)
            if len(pts3) > 1:
                segs = np.stack([pts3[:-1], pts3[1:]], axis=1).astype(np.float32)
                name = f"/paths/{gi}/curve"
                if name in nodes:
                    nodes[name].points = segs
                else:
                    nodes[name] = self.scene.add_line_segments(
                        name, segs, colors=color, thickness=2.0, thickness_units="screen"
                    )
            texts = waypoint_labels(g.name, g.path.times, g.path.points)  # a label a place (a hold: "t = 0.0, 10.0 s")
            for w, (text, p) in enumerate(zip(texts, g.path.points, strict=True)):
                markers.append([p[0], p[1], 0.05])
                # beside the group's robots as they stand there, not on them (a letter held at its start)
                spot = places.label(gi, w, text) if text else None
                if spot is not None:
                    spots.append((g.name, np.asarray(p, dtype=np.float64), spot))
                name = f"/paths/{gi}/t{w}"
                at = spot.position if spot is not None else (float(p[0]), float(p[1]), 0.05)
                anchor = spot.anchor if spot is not None else "top-center"
                if name in nodes:
                    nodes[name].text = text or "-"
                    nodes[name].position = at
                    if nodes[name].anchor != anchor:
                        nodes[name].anchor = anchor
                    nodes[name].visible = bool(text)
                else:
                    nodes[name] = self.scene.add_label(
                        name, text or "-", position=at, anchor=anchor, font_screen_scale=WAYPOINT_LABEL_SCALE,
                        visible=bool(text),
                    )  # fmt: skip
            name, at = f"/paths/{gi}/start", (float(g.start[0]), float(g.start[1]), 0.025)
            if name in nodes:
                nodes[name].position = at
            else:
                nodes[name] = self.scene.add_box(name, color=color, dimensions=(0.25, 0.25, 0.05), position=at)
        self._markers = (revision, owners)
        self.spots = tuple(spots)
        if markers and "/paths/waypoints" in nodes:
            nodes["/paths/waypoints"].batched_positions = np.array(markers, dtype=np.float32)
        elif markers:
            sphere = trimesh.creation.icosphere(subdivisions=1, radius=0.12)
            colors = np.array([hex_rgb(group_color(scenario, gi)) for gi in range(len(scenario.groups))
                               for _ in scenario.groups[gi].path.times], dtype=np.uint8)  # fmt: skip
            handle = self.scene.add_batched_meshes_simple(
                "/paths/waypoints", sphere.vertices, sphere.faces,
                batched_wxyzs=np.tile([1.0, 0, 0, 0], (len(markers), 1)), batched_positions=np.array(markers),
                batched_colors=colors,
            )  # fmt: skip
            nodes["/paths/waypoints"] = handle

            @handle.on_click
            def _(event: viser.SceneNodePointerEvent) -> None:
                _, owners_now = self._markers
                if event.instance_index is not None and int(event.instance_index) < len(owners_now):
                    gid, w = owners_now[int(event.instance_index)]
                    person = self.act(event.client_id, event.client)
                    person.queue(lambda: person.select(group=gid, waypoint=w))

        self._paths = structure

    # -- one person's gizmos, in their own scene ------------------------------------------------

    def draw_selection(self, scene: viser.SceneApi, person, snap, drawn: SelectionNodes) -> None:
        """The selected group's path drawn thick and gizmos at its start and selected waypoint, in
        ``scene`` (the person's own); ``drawn`` holds that person's nodes, moved in place while the
        selection keeps its shape, added again when it changes."""
        document = snap.document
        state = person.state
        gid = state.group
        if gid is None or gid not in document.ids:
            drawn.clear(scene)
            return
        gi = document.ids.index(gid)
        g = document.scenario.groups[gi]
        w = state.waypoint if 0 <= state.waypoint < len(g.path.points) else None
        pts = np.concatenate([g.start[None], g.path.points])
        # Another group of as many points is the same nodes moved and recoloured: a new node costs the
        # page a mesh (and gizmo) to build, and a select would wait for that.
        shape = (len(pts), w is not None)
        if drawn.shape != shape:
            drawn.clear(scene)
            drawn.shape = shape
        drawn.targets["/selection/gizmo_start"] = ("set_start", (gid,), snap.revision)
        if w is not None:
            drawn.targets["/selection/gizmo_wp"] = ("move_waypoint", (gid, w), snap.revision)
        if len(pts) > 1:
            rgb = hex_rgb(group_color(document.scenario, gi))
            pts3 = np.concatenate([pts, np.full((len(pts), 1), 0.025)], axis=1)
            segs = np.stack([pts3[:-1], pts3[1:]], axis=1).astype(np.float32)
            if "/selection/curve" in drawn.nodes:
                curve = drawn.nodes["/selection/curve"]
                curve.points = segs
                # one colour (3,), as the curve was made with: per-vertex colours draw it near white on the page
                curve.colors = np.array(rgb, dtype=np.uint8)
            else:
                drawn.nodes["/selection/curve"] = scene.add_line_segments(
                    "/selection/curve", segs, colors=rgb, thickness=5.0, thickness_units="screen"
                )
        if w is not None:
            self._gizmo(scene, person, drawn, "/selection/gizmo_wp", g.path.points[w])
        self._gizmo(scene, person, drawn, "/selection/gizmo_start", g.start)

    def _gizmo(self, scene, person, drawn: SelectionNodes, name: str, at: Array) -> None:
        position = (float(at[0]), float(at[1]), 0.05)
        if name in drawn.nodes:
            drawn.nodes[name].position = position
            return
        gizmo = scene.add_transform_controls(
            name, scale=0.8, active_axes=(True, True, False), disable_rotations=True, position=position,
            depth_test=False,
        )  # fmt: skip
        drawn.nodes[name] = gizmo

        @gizmo.on_update
        def _(event: viser.TransformControlsEvent) -> None:
            if event.phase == "end":
                pos = event.target.position
                at = (float(pos[0]), float(pos[1]))
                method, args, revision = drawn.targets[name]  # what the gizmo stands for now
                person.queue(lambda: person.try_edit(event.client, method, *args, at, base=revision))


class SelectionNodes:
    """One person's selection nodes (thick path, gizmos) and what each gizmo edits, for ``draw_selection``."""

    def __init__(self) -> None:
        self.nodes: dict[str, object] = {}
        self.targets: dict[str, tuple[str, tuple, int]] = {}  # gizmo -> (method, its arguments, revision)
        self.shape: tuple | None = None

    def clear(self, scene: viser.SceneApi) -> None:
        if self.nodes or self.shape is not None:
            scene.remove_by_name("/selection")
        self.nodes, self.targets, self.shape = {}, {}, None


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


MERGE_LABEL_M = 0.3
"""m: waypoints of one group closer than this share one time label (a hold's two waypoints would overlap)."""


def waypoint_labels(name: str, times, points) -> list[str]:
    """Each waypoint's time label ("red t = 0.0 s", to 0.1 s as every time of the page, ``core.results.words``);
    a waypoint at the place of an earlier one of the group gets "" (no label) and its time joins the earlier
    one's ("red t = 0.0, 10.0 s")."""
    times_at: list[list[float]] = []
    owner: list[int] = []  # the waypoint whose label each one's time joins
    for w, p in enumerate(points):
        j = next((i for i in range(w) if owner[i] == i and np.hypot(*(points[i] - p)) < MERGE_LABEL_M), w)
        owner.append(j)
        times_at.append([])
        times_at[j].append(float(times[w]))
    return [f"{name} {words.times(times_at[w])}" if owner[w] == w else "" for w in range(len(owner))]


WAYPOINT_LABEL_SCALE = 0.7
"""The waypoints' time labels' font scale (viser's ``font_screen_scale``)."""


def drawn_radius(params) -> float:
    """m: the radius the stage draws robots at: R_safe / 2 (two robots' balls touch when they come within
    R_safe of each other, A3), or the robot's own radius when that is larger. To scale (0.12 m) a robot of a
    40-robot letter framed 40 px wide was 2 px across, and the letter did not read."""
    return max(float(params.robot_radius), float(params.safe_radius) / 2)


class WaypointPlaces:
    """Where each waypoint's time label goes: beside the box of its group's desired places at the label's
    times (every time the label names; the picture the group holds there), clear of every group's desired
    places at those times (``placing.place``), as seen in the framing a page starts with."""

    def __init__(self, scenario, swarm: Swarm) -> None:
        self.scenario = scenario
        self.swarm = swarm
        self.m_per_px = placing.metres_per_px(scenario)
        self.margin = drawn_radius(scenario.params)
        self._desired = DesiredTrajectory(scenario, swarm) if swarm.n_robots else None
        self._at: dict[float, Array] = {}

    def desired(self, t: float) -> Array:
        if t not in self._at:
            self._at[t] = np.asarray(self._desired(t)[0], dtype=np.float64)
        return self._at[t]

    def times(self, gi: int, w: int) -> list[float]:
        """The times label ``w`` of group ``gi`` names: its waypoint's and those of the later ones there."""
        g = self.scenario.groups[gi]
        p = g.path.points[w]
        return [float(t) for t, q in zip(g.path.times[w:], g.path.points[w:], strict=True)
                if np.hypot(*(q - p)) < MERGE_LABEL_M]  # fmt: skip

    def spot_of(self, stage: Stage, name: str, p) -> placing.Placed | None:
        """Where the stage's own time label of group ``name``'s place ``p`` stands, if it has one there."""
        p = np.asarray(p, dtype=np.float64)
        return next((spot for n, q, spot in stage.spots if n == name and np.hypot(*(q - p)) < MERGE_LABEL_M), None)

    def label(self, gi: int, w: int, text: str) -> placing.Placed:
        """Where waypoint ``w``'s label of group ``gi`` (``text``) goes."""
        return self.at_place(gi, self.scenario.groups[gi].path.points[w], self.times(gi, w), text)

    def at_place(self, gi: int, p, times: list[float], text: str,
                 scale: float = WAYPOINT_LABEL_SCALE) -> placing.Placed:  # fmt: skip
        """Where a label of ``text`` naming group ``gi``'s place ``p`` (m) at ``times`` (s) goes."""
        g = self.scenario.groups[gi]
        size = placing.label_size(text, scale, self.m_per_px)
        gap = placing.GAP_PX * self.m_per_px
        p = np.asarray(p, dtype=np.float64).reshape(1, 2)
        if self._desired is None or g.size == 0 or not times:
            return placing.place(size, p, np.zeros((0, 2)), gap=gap, margin=self.margin)
        rows = slice(int(self.swarm.group_start[gi]), int(self.swarm.group_start[gi + 1]))
        times = [t for t in times if t <= self.scenario.duration] or times[:1]
        everyone = np.concatenate([self.desired(t) for t in times])
        named = np.concatenate([self.desired(t)[rows] for t in times] + [p])
        return placing.place(size, named, everyone, gap=gap, margin=self.margin)


def notify(client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False) -> None:
    """A notification in the browser of the client that acted (or in none, from Python)."""
    if client is None:
        return
    client.add_notification(title, body, auto_close_seconds=6.0, color="red" if error else None)
