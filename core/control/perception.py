"""Perturbed runs: what real robots get wrong, and each robot's input computed from what it perceives.

The model (every magnitude off by default; ``Perturbation``):

- **placement** (m): each coordinate of each robot's initial position gets an error, the robots start
  at rest there. A placement that breaks A1 at t = 0 is a run that "could not start".
- **sensing** (m, m/s): at every control step, every robot i perceives every other robot j at
  z_j + n and v_j + w, with n and w drawn afresh for each ordered pair (i, j) and each step: two
  robots looking at the same third one see it in different places, and i's view of j is not j's
  view of i (reciprocity is lost: that is the point). A robot knows its own state exactly.
- **delay** (k control periods): what robot i perceives of robot j is j's state k periods ago
  (plus the sensing noise), and the D^sc value it receives from a graph neighbour l is the one l
  computed k periods ago from l's own perception then. Before t = k Ts the state at t = 0 is seen.
- **actuation** (m/s^2): the input applied is the computed one (after saturation, when the
  scenario saturates) plus a noise drawn per robot per step.
- **dropout** (probability per robot): a robot drops out with this probability, at a time drawn
  uniformly over the run (it acts from the first control step at or after it). It brakes to rest
  (in one period, or at max_accel when the robots have that limit) and stays there: an obstacle
  the others still sense, in N^z and N^v. It leaves its group's graph at that moment (its edges
  are gone from the formation term, from the mix-up and from its group's (6)); its desired
  position becomes where it comes to rest, so it is out of (8); it still counts for (7). The run
  says when a dropout split a group's remaining graph.

A storyboard (format 2) is the choreography: every robot knows sigma(t) and sigmadot(t) exactly
and at the current time (they are planned, not sensed). A robot's formation terms use them as the
central controller does (its mix-up entry from (z_i - sigma_i(t)) - (z_j seen - sigma_j(t)), its
velocity term from (v_i - sigmadot_i(t)) - (v_j seen - sigmadot_j(t))), and its desired values are
the loop's (``DesiredTrajectory``: sigma's derivatives in v^d and u^d). With a delay, only what
is perceived of the other robots (their states, their D^sc) is old, never sigma.

Every noise is Gaussian with the magnitude as its standard deviation per coordinate, clipped at
``TRUNCATE`` (4) standard deviations (so a robot's candidate neighbours can be found exactly with a
search radius widened by 4 sqrt(2) sigma). Each kind of noise has its own random stream, spawned
from ``(seed, run index)``: the same seed gives the same runs, and turning one perturbation on
does not change the draws of another.

Each robot computes eq. (57) from its own perception (``core.control.law`` on a perceived snapshot),
and the whole swarm is evaluated in one pass over the ordered pairs (i observes j): every pairwise
term is computed per ordered pair from i's view and summed onto i alone. That is exact per-robot
perception at the cost of twice the unordered pairs. A robot whose perception puts one of its own
pairs at or below 2r, or its own mix-up entry at or beyond eps, cannot evaluate eq. (57): it brakes
for that period (to rest, within max_accel) and the event is counted; it keeps broadcasting the
last D^sc it could compute. Conditions (6)-(8) and the barriers are judged on the true state (the
loop's between-samples check and, at every state, the barrier checks the exact run makes:
``core.control.controller.true_state``), so a true collision or a true mix-up at eps still stops the
run, naming every robot at the barrier.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.control import law
from core.control.controller import ControlOutput, true_state
from core.control.law import Plan
from core.control.saturation import saturate
from core.control.terms import collision_velocity
from core.geometry.neighbors import Pairs
from core.model import graphs
from core.model.params import Params
from core.model.scenario import Scenario, Swarm, initial_state

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

TRUNCATE = 4.0
"""Every noise is clipped at this many standard deviations per coordinate."""

MAX_DELAY = 1000
"""The largest delay, in control periods."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class Perturbation:
    """Magnitudes of the perturbations of one robustness study; zero (the default) is off.

    Attributes:
        placement: m, standard deviation of each coordinate of the initial position error.
        sense_position: m, standard deviation of each coordinate of a perceived position.
        sense_velocity: m/s, standard deviation of each coordinate of a perceived velocity.
        actuation: m/s^2, standard deviation of each coordinate of the input error.
        delay: control periods by which perceived states and received D^sc values are old.
        dropout: probability that a robot drops out during the run (0..1).
    """

    placement: float = 0.0
    sense_position: float = 0.0
    sense_velocity: float = 0.0
    actuation: float = 0.0
    delay: int = 0
    dropout: float = 0.0

    def __post_init__(self) -> None:
        for name in ("placement", "sense_position", "sense_velocity", "actuation", "dropout"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value < 0:
                raise ValueError(f"perturbation {name}: expected a finite number >= 0, got {value!r}")
        if self.dropout > 1:
            raise ValueError(f"perturbation dropout: a probability, expected 0..1, got {self.dropout!r}")
        if not isinstance(self.delay, int) or isinstance(self.delay, bool) or not 0 <= self.delay <= MAX_DELAY:
            raise ValueError(f"perturbation delay: expected whole periods 0..{MAX_DELAY}, got {self.delay!r}")

    @property
    def perceives(self) -> bool:
        """Whether the robots' inputs differ from the exact controller's (anything but placement)."""
        return bool(self.sense_position or self.sense_velocity or self.actuation or self.delay or self.dropout)

    @property
    def is_random(self) -> bool:
        """Whether runs differ from each other (a delay alone gives the same run every time)."""
        return bool(self.placement or self.sense_position or self.sense_velocity or self.actuation or self.dropout)

    @property
    def is_zero(self) -> bool:
        return not self.perceives and not self.placement

    def as_dict(self) -> dict[str, float | int]:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Streams:
    """The random streams of one run, one per kind of noise (spawned from (seed, run index))."""

    placement: np.random.Generator
    dropout: np.random.Generator
    sensing: np.random.Generator
    actuation: np.random.Generator

    @classmethod
    def of(cls, seed: int, index: int) -> Streams:
        children = np.random.SeedSequence([int(seed), int(index)]).spawn(4)
        return cls(*(np.random.default_rng(c) for c in children))


def noise(rng: np.random.Generator, shape: tuple[int, ...], scale: float) -> Array:
    """Gaussian noise of standard deviation ``scale``, clipped at TRUNCATE standard deviations."""
    return scale * np.clip(rng.standard_normal(shape), -TRUNCATE, TRUNCATE)


def place(scenario: Scenario, perturbation: Perturbation, rng: np.random.Generator) -> Scenario:
    """The scenario with every robot's initial position displaced by the placement error.

    The draw is made whatever the magnitude (so runs at different magnitudes share their normals);
    with a zero magnitude the scenario is returned unchanged.
    """
    z0, _ = initial_state(scenario)
    error = noise(rng, z0.shape, perturbation.placement)
    if not perturbation.placement:
        return scenario
    groups, start = [], 0
    for g in scenario.groups:
        z_g, _ = g.initial_state()
        groups.append(dataclasses.replace(g, initial_positions=z_g + error[start : start + g.size]))
        start += g.size
    return dataclasses.replace(scenario, groups=tuple(groups))


def dropout_steps(scenario: Scenario, perturbation: Perturbation, rng: np.random.Generator) -> IndexArray:
    """(N,) the control step at which each robot drops out, -1 for none.

    Each robot drops out with probability ``dropout`` at a time uniform over [0, duration); it acts
    from the first control step at or after that time.
    """
    n = sum(g.size for g in scenario.groups)
    chance, when = rng.random(n), rng.random(n) * scenario.duration
    ts = scenario.params.control_period
    steps = np.minimum(np.ceil(when / ts - 1e-9), scenario.n_steps).astype(np.int64)
    return np.where(chance < perturbation.dropout, steps, -1)


@dataclasses.dataclass
class Events:
    """What happened to the robots' perception in one run.

    Attributes:
        brakes_collision: robot-periods braking because a perceived own pair was at or below 2r.
        brakes_formation: robot-periods braking because the perceived own mix-up reached eps.
        braking_robots: robots that braked at least once.
        first_brake_t: time of the first brake, s.
        dropped: (robot, t) of each dropout.
        graph_split_t: when a dropout first split a group's remaining graph, s (None: never).
        graph_split_groups: the groups split.
    """

    brakes_collision: int = 0
    brakes_formation: int = 0
    braking_robots: set[int] = dataclasses.field(default_factory=set)
    first_brake_t: float | None = None
    dropped: list[tuple[int, float]] = dataclasses.field(default_factory=list)
    graph_split_t: float | None = None
    graph_split_groups: list[str] = dataclasses.field(default_factory=list)

    @property
    def brakes(self) -> int:
        return self.brakes_collision + self.brakes_formation


def _member(keys: IndexArray, sorted_keys: IndexArray) -> npt.NDArray[np.bool_]:
    """Mask of the keys found in ``sorted_keys`` (sorted, unique)."""
    if not sorted_keys.size:
        return np.zeros(keys.shape, dtype=bool)
    at = np.minimum(np.searchsorted(sorted_keys, keys), sorted_keys.size - 1)
    return sorted_keys[at] == keys


class PerceivingController:
    """A controller from perceived states: every robot's input from what it perceives (``core.sim.loop``).

    Called once per state, in order (the loop evaluates each control step's state once, under
    ZOH), it keeps a ring buffer of the last ``delay`` + 1 true states and broadcast D^sc values.

    Args:
        scenario: the scenario as run (its placement already perturbed).
        perturbation: the magnitudes.
        streams: the run's random streams.
        drop_at: (N,) control step of each robot's dropout, -1 for none (``dropout_steps``).
    """

    integrator = None  # the loop's zero-order hold

    def __init__(
        self, scenario: Scenario, perturbation: Perturbation, streams: Streams, drop_at: IndexArray | None = None
    ) -> None:
        self.scenario = scenario
        self.swarm = Swarm.from_scenario(scenario)
        self.perturbation = perturbation
        self.streams = streams
        self.ts = scenario.params.control_period
        n = self.swarm.n_robots
        self.drop_at = np.full(n, -1, np.int64) if drop_at is None else np.asarray(drop_at, np.int64)
        assert self.drop_at.shape == (n,), (self.drop_at.shape, n)
        self.dropped = np.zeros(n, dtype=bool)
        self.rest = np.zeros((n, 2))  # where each dropped robot comes to rest
        self.laplacian = self.swarm.laplacian
        self._edges = self.swarm.edges
        self._set_edges(self.swarm.edges)
        self._states: dict[int, tuple[Array, Array]] = {}
        self._broadcast: dict[int, Array] = {}
        self._last_dsc = np.zeros((n, 2))
        self.events = Events()
        # (N,) whether each robot perceived a robot of another group within R_sense at the last input
        # (None before the first): what the gain schedule (core.control.schedule) steps on.
        self.senses_other_group: npt.NDArray[np.bool_] | None = None

    # -- the graph ------------------------------------------------------------------------------

    def _set_edges(self, edges: IndexArray) -> None:
        n = self.swarm.n_robots
        self._edges = edges.reshape(-1, 2)
        self.laplacian = graphs.laplacian(n, self._edges)
        both = np.concatenate([self._edges, self._edges[:, ::-1]]) if len(self._edges) else np.zeros((0, 2), np.int64)
        self._edge_keys = np.unique(both[:, 0] * n + both[:, 1]).astype(np.int64)

    def _drop(self, robots: IndexArray, z: Array, v: Array, t: float) -> None:
        self.dropped[robots] = True
        for r in robots.tolist():
            self.rest[r] = self._rest_position(z[r], v[r])
            self.events.dropped.append((int(r), float(t)))
        keep = ~(self.dropped[self._edges[:, 0]] | self.dropped[self._edges[:, 1]])
        self._set_edges(self._edges[keep])
        split = []
        for g, name in enumerate(self.swarm.group_names):
            lo, hi = int(self.swarm.group_start[g]), int(self.swarm.group_start[g + 1])
            alive = np.flatnonzero(~self.dropped[lo:hi]) + lo
            if alive.size < 2:
                continue
            relabel = np.full(self.swarm.n_robots, -1, np.int64)
            relabel[alive] = np.arange(alive.size)
            inside = self._edges[(self.swarm.group_of[self._edges[:, 0]] == g)]
            if graphs.component_count(int(alive.size), relabel[inside].reshape(-1, 2)) > 1:
                split.append(name)
        if split and self.events.graph_split_t is None:
            self.events.graph_split_t = float(t)
        self.events.graph_split_groups = sorted(set(self.events.graph_split_groups) | set(split))

    # -- braking --------------------------------------------------------------------------------

    def _brake(self, v: Array) -> Array:
        """(R, 2) the input that brings each velocity to rest in one period, within max_accel."""
        u = -v / self.ts
        limit = self.scenario.robot.max_accel
        if limit is not None:
            size = np.hypot(u[:, 0], u[:, 1])
            u = u * np.minimum(1.0, limit / np.where(size > 0, size, 1.0))[:, None]
        return u

    def _rest_position(self, z: Array, v: Array) -> Array:
        """Where a robot at (z, v) comes to rest under ``_brake`` (the ZOH steps, as the loop takes them)."""
        z, v = z[None, :].copy(), v[None, :].copy()
        for _ in range(100_000):
            if not np.any(v):
                break
            u = self._brake(v)
            z, v = z + self.ts * v + (0.5 * self.ts * self.ts) * u, v + self.ts * u
            if np.hypot(v[0, 0], v[0, 1]) < 1e-12:
                break
        return z[0]

    # -- the controller -------------------------------------------------------------------------

    def desired(self, plan: Plan) -> Plan:
        """The desired values as recorded and checked: a dropped robot's is where it rests, still."""
        if not self.dropped.any():
            return plan
        z_d, v_d, u_d = plan.z_d.copy(), plan.v_d.copy(), plan.u_d.copy()
        z_d[self.dropped] = self.rest[self.dropped]
        v_d[self.dropped] = 0.0
        u_d[self.dropped] = 0.0
        return dataclasses.replace(plan, z_d=z_d, v_d=v_d, u_d=u_d)

    def control(self, z: Array, v: Array, plan: Plan) -> ControlOutput:
        """The input every robot applies at the true state (z, v), time plan.t, and the true state's checks.

        Args:
            z, v: (N, 2) the true state.
            plan: the desired values and sigma(t) at plan.t (a multiple of Ts).

        Returns:
            u: the input applied; mixup, mixup_rate, pairs and nearest: of the TRUE state (what the
            conditions and the between-samples check judge), the mix-up over the graph without
            the robots that dropped out.

        Raises:
            BarrierError: the true state is at or beyond a barrier.
        """
        t = plan.t
        k = int(round(t / self.ts))
        delay = self.perturbation.delay
        self._states[k] = (z, v)
        self._states.pop(k - delay - 1, None)
        newly = np.flatnonzero((self.drop_at == k) & ~self.dropped)
        if newly.size:
            self._drop(newly, z, v, t)
        truth = true_state(z, v, plan, self.laplacian, self.swarm, self.scenario.params)
        z_seen, v_seen = self._states[max(k - delay, 0)]
        u, terms = self._perceived_input(k, z, v, z_seen, v_seen, plan)
        limits = self.scenario.robot
        saturated = np.zeros(0, np.int64)
        if limits.saturate and (limits.max_speed is not None or limits.max_accel is not None):
            u, changed = saturate(u, v, limits, self.ts)
            saturated = np.flatnonzero(changed)
        if self.dropped.any():
            u[self.dropped] = self._brake(v[self.dropped])
        shake = noise(self.streams.actuation, u.shape, self.perturbation.actuation)
        if self.perturbation.actuation:
            u = u + np.where(self.dropped[:, None], 0.0, shake)
        return truth.output(u, terms, saturated)

    def _observed_pairs(self, z: Array, z_seen: Array) -> tuple[IndexArray, IndexArray]:
        """Every ordered pair (observer i, observed j != i) that can enter i's terms: within the
        largest interaction radius (widened by the largest position noise) as perceived, or graph
        neighbours. Sorted by i, then j."""
        p, n = self.scenario.params, self.swarm.n_robots
        if n < 2:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        reach = max(p.sense_radius, p.safe_radius, p.collision_distance)
        reach += TRUNCATE * math.sqrt(2.0) * self.perturbation.sense_position
        found = scipy.spatial.cKDTree(z).sparse_distance_matrix(
            scipy.spatial.cKDTree(z_seen), reach, output_type="ndarray"
        )
        # A sorted union (np.union1d hashes, several times slower on these sizes).
        keys = np.sort(np.concatenate([found["i"].astype(np.int64) * n + found["j"].astype(np.int64), self._edge_keys]))
        keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])] if keys.size else keys
        obs, tgt = keys // n, keys % n
        keep = obs != tgt
        return obs[keep], tgt[keep]

    def _perceived_input(
        self, k: int, z: Array, v: Array, z_seen: Array, v_seen: Array, plan: Plan
    ) -> tuple[Array, dict[str, Array]]:
        """Every robot's eq. (57) from its own view of the others (delayed, noisy) and the choreography
        sigma(t), sigmadot(t) at the current time (known to every robot, not sensed: never delayed)."""
        pert, n = self.perturbation, self.swarm.n_robots
        obs, tgt = self._observed_pairs(z, z_seen)
        z_hat = z_seen.take(tgt, axis=0)
        v_hat = v_seen.take(tgt, axis=0)
        if pert.sense_position:
            z_hat = z_hat + noise(self.streams.sensing, z_hat.shape, pert.sense_position)
        if pert.sense_velocity:
            v_hat = v_hat + noise(self.streams.sensing, v_hat.shape, pert.sense_velocity)

        def received(sent: Array) -> Array:  # D^sc received k periods old
            self._broadcast[k] = sent
            self._broadcast.pop(k - pert.delay - 1, None)
            return self._broadcast[max(k - pert.delay, 0)]

        on_edge = _member(obs * n + tgt, self._edge_keys)
        result = perceived_law(z, v, plan, obs, tgt, on_edge, z_hat, v_hat, self.swarm.group_of,
                               self.scenario.params, self.laplacian, self._last_dsc, received)  # fmt: skip
        self._last_dsc = result.sent
        self.senses_other_group = result.senses_other_group
        u = result.u
        braking = (result.brake_formation | result.brake_collision) & ~self.dropped
        if braking.any():
            u[braking] = self._brake(v[braking])
            self.count_brakes(result.brake_formation, result.brake_collision, plan.t)
        return u, result.terms

    def count_brakes(
        self, brake_formation: npt.NDArray[np.bool_], brake_collision: npt.NDArray[np.bool_], t: float
    ) -> None:
        """Count one period's brakes (N,) masks of the robots that could not evaluate eq. (57)) in ``events``."""
        braking = (brake_formation | brake_collision) & ~self.dropped
        ev = self.events
        ev.brakes_formation += int((brake_formation & ~self.dropped).sum())
        ev.brakes_collision += int((brake_collision & ~brake_formation & ~self.dropped).sum())
        ev.braking_robots |= set(np.flatnonzero(braking).tolist())
        if ev.first_brake_t is None:
            ev.first_brake_t = float(t)


@dataclasses.dataclass(frozen=True)
class Perceived:
    """Eq. (57) from every robot's perception, before the brakes (``perceived_law``).

    Attributes:
        u: (N, 2) the input, m/s^2; terms: each term's (N, 2) contribution.
        brake_formation: (N,) robots whose perceived own mix-up reached eps.
        brake_collision: (N,) robots that perceive one of their own pairs at or below 2r.
        sent: (N, 2) the D^sc each robot broadcasts (its last computable one where it brakes).
        senses_other_group: (N,) whether each robot perceives a robot of another group within R_sense.
    """

    u: Array
    terms: dict[str, Array]
    brake_formation: npt.NDArray[np.bool_]
    brake_collision: npt.NDArray[np.bool_]
    sent: Array
    senses_other_group: npt.NDArray[np.bool_]


def perceived_law(
    z: Array, v: Array, plan: Plan, obs: IndexArray, tgt: IndexArray, on_edge: npt.NDArray[np.bool_],
    z_hat: Array, v_hat: Array, group_of: IndexArray, p: Params, laplacian, last_dsc: Array,
    received: Callable[[Array], Array], cross: npt.NDArray[np.bool_] | None = None,
) -> Perceived:  # fmt: skip
    """Eq. (57) of every robot from its perception of the others: the ordered pairs (obs, tgt) sorted by
    observer, and what each observer perceives of each target (z_hat, v_hat: (P, 2)).

    Every step is elementwise or a sum onto the observer of its own pairs in their order, so a batch of
    runs (``core.control.batch``: the runs' robots in one array, each run's pairs within it) gives each
    run the numbers it gets alone.

    Args:
        z, v: (N, 2) the true state (each robot knows its own exactly).
        plan: sigma(t), sigmadot(t) and the desired values.
        obs, tgt: (P,) observer and observed robot of each ordered pair.
        on_edge: (P,) whether the pair is a graph edge.
        z_hat, v_hat: (P, 2) the observed robot as the observer perceives it.
        group_of: (N,) group of each robot (distinct per run in a batch).
        p: the parameters.
        laplacian: (N, N) L' of the robots still in their graphs.
        last_dsc: (N, 2) the D^sc each robot broadcast last.
        received: from the D^sc broadcast now, the D^sc heard (``delay`` periods old).
        cross: (P,) whether the pair's robots are of different groups, if known (else from ``group_of``).
    """
    n = z.shape[0]
    sigma, sigma_dot = plan.sigma, plan.sigma_dot
    d = z_hat - z.take(obs, axis=0)  # z_j - z_i as i sees it
    dx, dy = d[:, 0], d[:, 1]
    dist = np.hypot(dx, dy)
    rel_vel = v.take(obs, axis=0) - v_hat  # v_i - v_j as i sees it

    # Formation: i's own mix-up from its view of its neighbours against sigma(t) (the choreography
    # now, whatever the delay); D^sc received k periods old. The mix-up and its rate summed at once
    # (``law.sum_onto``: each entry's sum in the pairs' order, as one column at a time).
    edge = on_edge.nonzero()[0]
    e_obs, e_tgt = obs.take(edge), tgt.take(edge)
    own = z - sigma
    seen = np.empty((edge.size, 4))
    seen[:, :2] = own.take(e_obs, axis=0) - (z_hat.take(edge, axis=0) - sigma.take(e_tgt, axis=0))
    if sigma_dot is None:
        seen[:, 2:] = v.take(e_obs, axis=0) - v_hat.take(edge, axis=0)
    else:  # L(v - sigmadot), as i sees it
        own_v = v - sigma_dot
        seen[:, 2:] = own_v.take(e_obs, axis=0) - (v_hat.take(edge, axis=0) - sigma_dot.take(e_tgt, axis=0))
    both = law.sum_onto(e_obs, seen, n)
    mix, mix_rate = both[:, :2], both[:, 2:]
    brake_formation = law.over_eps(mix, p.epsilon)
    if brake_formation.any():
        d_sc = law.d_sc(mix, p.epsilon, blocked=brake_formation)
        sent = np.where(brake_formation[:, None], last_dsc, d_sc)
    else:  # nothing blocked: the same D^sc, and the same sent
        d_sc = sent = law.d_sc(mix, p.epsilon)
    heard = law.Heard(e_obs, e_tgt, d_sc, received(sent))

    # Collisions, from i's view of every robot (any group for N^z, other groups for N^v).
    touching = dist <= p.collision_distance
    if touching.any():
        brake_collision = np.bincount(obs[touching], minlength=n) > 0
        clear = ~touching
        within_safe = clear & (dist < p.safe_radius)
    else:  # every pair clear
        brake_collision = np.zeros(n, bool)
        clear, within_safe = True, dist < p.safe_radius
    near = within_safe.nonzero()[0]
    cross = group_of.take(obs) != group_of.take(tgt) if cross is None else cross
    approaching = dx * rel_vel[:, 0] + dy * rel_vel[:, 1] > 0.0
    sensing = cross & (dist < p.sense_radius)
    sensed = (sensing & approaching & clear).nonzero()[0]
    senses_other_group = np.bincount(obs[sensing], minlength=n) > 0
    s_d, s_dist, s_rel = d.take(sensed, axis=0), dist.take(sensed), rel_vel.take(sensed, axis=0)
    snapshot = law.Snapshot(
        z, v, plan, mix, mix_rate, laplacian,
        near=Pairs(obs.take(near), tgt.take(near), d.take(near, axis=0), dist.take(near)),
        sensed=Pairs(obs.take(sensed), tgt.take(sensed), s_d, s_dist),
        cone=collision_velocity.cone(s_d, s_dist, s_rel, safe_radius=p.safe_radius),
        heard=heard, observed=True,
    )  # fmt: skip
    u, terms = law.crossing_input(snapshot, p)
    return Perceived(u, terms, brake_formation, brake_collision, sent, senses_other_group)
