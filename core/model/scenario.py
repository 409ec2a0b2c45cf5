"""The scenario model: groups with formations, graphs and desired paths, and the swarm arrays.

A ``Scenario`` is what a designer edits and a file holds (see ``core.files.scenario_file`` for the file format).
A ``Swarm`` flattens it into the arrays the controller works on: every robot of every group in one
(N, 2) array, in group order, then robot index.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import numpy as np
import numpy.typing as npt
import scipy.sparse

from core.model import graphs
from core.model.desired_path import DesiredPath
from core.model.params import (
    BOOLEAN,
    POSITIVE_OR_NONE,
    GainSchedule,
    OrcaParams,
    Params,
    RobotLimits,
    Rule,
    check_settings,
    setting,
)

IntegrationMethod = Literal["zoh", "rk4"]
ControllerName = Literal["crossing", "orca"]
CONTROLLERS: tuple[str, ...] = ("crossing", "orca")
TRACKING_FRACTION = 0.1
"""The default tolerance of condition (8), as a fraction of R_safe (0.036 m with Table 1): a robot
this close to its place is well inside the repulsion radius of its neighbours' places."""
PICTURE_FRACTION = 0.25
"""The default tolerance of a picture, as a fraction of R_safe (0.09 m with Table 1)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Integration:
    """How the closed loop is integrated.

    Attributes:
        method: ``"zoh"``: the input is held over each control period and integrated exactly
            (what a robot with a Ts controller does). ``"rk4"``: the controller is re-evaluated at
            ``substeps`` RK4 sub-steps of Ts/substeps, approximating the continuous-time system of
            the proof; the timeline is still reported at Ts.
        substeps: number of RK4 sub-steps per control period (ignored for ``zoh``).
    """

    method: IntegrationMethod = setting("zoh", "zoh: input held, exact; rk4: sub-stepped", Rule(choices=("zoh", "rk4")))
    substeps: int = setting(10, "RK4 sub-steps per control period", Rule(ge=1, le=1000, integer=True))

    def __post_init__(self) -> None:
        check_settings(self, "integration")


@dataclasses.dataclass(frozen=True, kw_only=True)
class ShapeKey:
    """One picture of a group's storyboard (format 2): shape S_k, reached at ``time`` after a morph.

    The morph into key k occupies [time - morph, time]; key 0 is the group's starting picture
    (``Group.formation``, time 0, no morph). See ``core.geometry.storyboard`` for sigma(t).

    Attributes:
        time: t_k, s: the picture is reached at this time.
        morph: d_k, s: the morph into it lasts this long (0: a jump, refused when it would push
            the mix-up past eps).
        offsets: (m, 2) the shape's offsets S_k in slot order, as given (or resolved from a
            template or text), m; which robot takes which slot is ``core.geometry.storyboard``'s assignment.
        spec: the key as the file writes it, without time and morph: ``{"points": [...]}``,
            ``{"captured": [...]}``, ``{"template": {...}}`` or ``{"text": {...}}`` (for saving).
        transit: a shape the group passes through on its way (the lanes of a pass-through,
            ``core.studies.passthrough``), not a picture promised at its time: being late to it is a warning.
    """

    time: float = setting(0.0, "t_k, s: the picture is reached at this time", Rule(ge=0))
    morph: float = setting(0.0, "d_k, s: the morph into the picture lasts this long", Rule(ge=0))
    transit: bool = setting(
        False, "a shape passed through on the way (a pass-through's lanes), not a picture due at its time", BOOLEAN
    )
    offsets: npt.NDArray[np.float64] = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    spec: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        check_settings(self, "shape")
        if self.offsets.ndim != 2 or self.offsets.shape[1] != 2:
            raise ValueError(f"shape.offsets: expected an (m, 2) array, got shape {self.offsets.shape}")

    @property
    def start(self) -> float:
        """t_k - d_k, s: when the morph into this picture starts."""
        return self.time - self.morph


@dataclasses.dataclass(frozen=True, kw_only=True)
class Group:
    """One swarm.

    Attributes:
        name: unique name; robot ids are ``name/index``.
        color: display colour (``#rrggbb``) or None.
        formation: (m, 2) offsets sigma_ij from the representative point, m.
        graph: the graph as written in the file: a named kind or an explicit edge list.
        edges: (E, 2) resolved in-group edges over robot indices (a < b).
        start: (2,) initial representative position, m.
        path: the desired representative path zbar_i^d(t).
        initial_positions: (m, 2) explicit initial positions, or None for start + formation.
        initial_velocities: (m, 2) explicit initial velocities, or None for zero.
        keys: the storyboard (format 2): key 0 is ``formation`` at time 0, then the pictures in
            time order. Empty: format 1, the formation is constant.
    """

    name: str
    color: str | None
    formation: npt.NDArray[np.float64]
    graph: str | list[list[int]]
    edges: npt.NDArray[np.int64]
    start: npt.NDArray[np.float64]
    path: DesiredPath
    initial_positions: npt.NDArray[np.float64] | None = None
    initial_velocities: npt.NDArray[np.float64] | None = None
    keys: tuple[ShapeKey, ...] = ()

    @property
    def size(self) -> int:
        return int(self.formation.shape[0])

    def initial_state(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(z0, v0), each (m, 2)."""
        z0 = self.initial_positions if self.initial_positions is not None else self.start + self.formation
        v0 = self.initial_velocities if self.initial_velocities is not None else np.zeros_like(self.formation)
        return np.array(z0, dtype=np.float64), np.array(v0, dtype=np.float64)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Scenario:
    """A choreography: groups, their formations and paths, and the controller parameters.

    Attributes:
        name: scenario name.
        description: free text (for presets: what a run shows).
        duration: run length, s.
        params: controller parameters.
        groups: the swarms, in order.
        settle_time: A6 looks for interactions within this many seconds before the end, and (8)
            asks every robot to stay near its place over them, s.
        tracking_tolerance: (8) holds when every robot stays within this distance of its desired
            position over the last ``settle_time`` seconds, m; None: ``TRACKING_FRACTION`` R_safe.
        picture_tolerance: a storyboard's picture stands when every robot of the group is within
            this distance of its place in it, m; None: ``PICTURE_FRACTION`` R_safe.
        integration: how the closed loop is integrated.
        controller: ``"crossing"`` (eq. 57, the default) or ``"orca"`` (the RVO2 baseline).
        orca: settings of the ORCA baseline.
        robot: the real robots' limits (flags, and optional saturation).
        gain_schedule: the tracking gain schedule (``core.control.schedule``); None (the default): Table 1's
            gains throughout, as in the paper.
    """

    name: str
    description: str
    duration: float
    params: Params
    groups: tuple[Group, ...]
    settle_time: float = setting(
        20.0, "s: the final window of the run: A6 looks for interactions in it, (8) for every robot near its place",
        Rule(ge=0),
    )
    tracking_tolerance: float | None = setting(
        None, "m: (8) holds when every robot stays this close to its desired position over the settle time; "
        "null: 0.1 R_safe", POSITIVE_OR_NONE,
    )
    picture_tolerance: float | None = setting(
        None, "m: a picture stands when every robot of the group is this close to its place in it; "
        "null: 0.25 R_safe", POSITIVE_OR_NONE,
    )
    integration: Integration = dataclasses.field(default_factory=Integration)
    controller: ControllerName = setting(
        "crossing", "crossing: eq. (57); orca: the RVO2 baseline", Rule(choices=CONTROLLERS)
    )
    orca: OrcaParams = dataclasses.field(default_factory=OrcaParams)
    robot: RobotLimits = dataclasses.field(default_factory=RobotLimits)
    gain_schedule: GainSchedule | None = None

    def __post_init__(self) -> None:
        check_settings(self, "scenario")

    @property
    def tracking_tolerance_m(self) -> float:
        """The tolerance of condition (8), m: ``tracking_tolerance``, or TRACKING_FRACTION R_safe."""
        if self.tracking_tolerance is not None:
            return float(self.tracking_tolerance)
        return TRACKING_FRACTION * self.params.safe_radius

    @property
    def picture_tolerance_m(self) -> float:
        """The tolerance of a picture, m: ``picture_tolerance``, or PICTURE_FRACTION R_safe."""
        if self.picture_tolerance is not None:
            return float(self.picture_tolerance)
        return PICTURE_FRACTION * self.params.safe_radius

    @property
    def n_steps(self) -> int:
        """K: number of control steps in the run (t = k Ts for k = 0..K-1 carry an input)."""
        return int(round(self.duration / self.params.control_period))


@dataclasses.dataclass(frozen=True)
class Swarm:
    """All robots of a scenario flattened to arrays (group order, then robot index).

    Attributes:
        group_of: (N,) group index of each robot.
        index_in_group: (N,) robot index j within its group.
        sigma: (N, 2) formation offsets, m.
        edges: (E, 2) in-group graph edges over global robot indices.
        laplacian: (N, N) sparse graph Laplacian L' (block diagonal over groups).
        group_names: names of the groups, in order.
        group_start: (n + 1,) first robot index of each group, then N.
    """

    group_of: npt.NDArray[np.int64]
    index_in_group: npt.NDArray[np.int64]
    sigma: npt.NDArray[np.float64]
    edges: npt.NDArray[np.int64]
    laplacian: scipy.sparse.csr_matrix
    group_names: tuple[str, ...]
    group_start: npt.NDArray[np.int64]

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Swarm:
        sizes = np.array([g.size for g in scenario.groups], dtype=np.int64)
        group_start = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        n = int(group_start[-1])
        group_of = np.repeat(np.arange(len(sizes)), sizes)
        index_in_group = np.arange(n) - group_start[group_of]
        sigma = np.concatenate([g.formation for g in scenario.groups]) if n else np.zeros((0, 2))
        edge_blocks = [g.edges + group_start[i] for i, g in enumerate(scenario.groups)]
        edges = np.concatenate(edge_blocks).astype(np.int64) if edge_blocks else np.zeros((0, 2), np.int64)
        return cls(
            group_of=group_of,
            index_in_group=index_in_group,
            sigma=np.asarray(sigma, dtype=np.float64),
            edges=edges,
            laplacian=graphs.laplacian(n, edges),
            group_names=tuple(g.name for g in scenario.groups),
            group_start=group_start,
        )

    @property
    def n_robots(self) -> int:
        return int(self.group_of.shape[0])

    def robot_id(self, index: int) -> str:
        """``group/index`` id of a global robot index."""
        return f"{self.group_names[self.group_of[index]]}/{self.index_in_group[index]}"

    def robot_ids(self, indices: npt.ArrayLike) -> list[str]:
        return [self.robot_id(int(i)) for i in np.unique(np.asarray(indices, dtype=np.int64))]


def initial_state(scenario: Scenario) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(z0, v0) of all robots, each (N, 2)."""
    states = [g.initial_state() for g in scenario.groups]
    if not states:
        return np.zeros((0, 2)), np.zeros((0, 2))
    return np.concatenate([s[0] for s in states]), np.concatenate([s[1] for s in states])
