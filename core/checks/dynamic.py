"""Checks that need the simulation, fed one state at a time so a live view can show them as they appear.

A3 (strict reading: a robot in an interacting pair, N^z or the active part of N^v, whose desired
path velocity is not zero, or whose formation morphs while it meets another group: sigmadot not
zero), A5 (two robots of the same group inside R_safe), A6 (interactions within the last
``settle_time`` seconds of the run), conditions (6)-(8), a storyboard's pictures reached
("picture"), and a barrier stop. Consecutive flagged control steps merge into one interval.
"""

from __future__ import annotations

import collections

import numpy as np
import numpy.typing as npt

from core.checks.conditions import (
    COLLISION_TOLERANCE,
    TrackingVerdict,
    TrackingWatch,
    picture_watches,
    robot_errors,
)
from core.checks.intervals import Intervals
from core.checks.static import Flag
from core.control.terms import formation
from core.model.scenario import Scenario, Swarm
from core.results.run import Run, Stop
from core.results.words import at_time, seconds, span

Array = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

A3_SPEED_TOLERANCE = 1e-9
"""m/s: a desired speed above this counts as moving for A3."""

INTERACTION_SPEED_TOLERANCE = 1e-5
"""m/s: a pair in the velocity cone whose relative speed is at most this is at rest, not interacting
(the cone's direction is meaningless there and the term is negligible); counts for A3, A6 and the time
the crossing finished. The controller itself uses the exact active set."""

def _robots_in(pairs: IndexArray, n: int) -> IndexArray:
    """The robots of some pairs of robot indices in [0, n), sorted, each once: ``np.unique(pairs)`` by a count
    (no sort; the same array)."""
    return np.bincount(pairs.ravel(), minlength=n).nonzero()[0]


def a3_findings(
    members: IndexArray, interacting: IndexArray, v_d: Array, formation, t: float, group_of: IndexArray
) -> tuple[tuple[IndexArray, float] | None, tuple[IndexArray, float] | None]:
    """A3 at one state of a run: (robots, worst speed) of the interacting robots whose desired path moves, and
    of those whose formation morphs while they meet another group (None: nothing flagged).

    Args:
        members: the robots of the interacting pairs, sorted, each once.
        interacting: (P, 2) the interacting pairs (N^z and the moving part of the active cone).
        v_d: (N, 2) desired velocities, m/s.
        formation: the run's sigma(t) (``core.geometry.storyboard.Formation``).
        t: time, s.
        group_of: (N,) each robot's group.
    """
    path_v = v_d[members]
    morphed = None
    if not formation.static and formation.moving(t):  # the path's part of v^d = vbar^d + sigmadot
        sigma_dot_all = formation(t)[1]
        path_v = path_v - sigma_dot_all[members]
        # A morph that meets another group (a pair within one group during a morph is A4's and A5's).
        cross = interacting[group_of[interacting[:, 0]] != group_of[interacting[:, 1]]]
        if len(cross):
            met = _robots_in(cross, len(group_of))
            rate = np.hypot(sigma_dot_all[met, 0], sigma_dot_all[met, 1])
            changing = rate > A3_SPEED_TOLERANCE
            if changing.any():
                morphed = (met[changing], float(rate[changing].max()))
    speed = np.hypot(path_v[:, 0], path_v[:, 1])
    moving = speed > A3_SPEED_TOLERANCE
    return ((members[moving], float(speed[moving].max())) if moving.any() else None), morphed


class RunChecker:
    """Accumulates the dynamic checks state by state.

    Args:
        scenario: the scenario being run.
        swarm: its robots.
    """

    def __init__(self, scenario: Scenario, swarm: Swarm) -> None:
        self.scenario = scenario
        self.swarm = swarm
        self.a3 = Intervals()
        self.a5 = Intervals(worst="min")
        self.mixup = Intervals()
        self.collision = Intervals(worst="min")
        self.last_interaction: float | None = None
        self._recent: collections.deque[tuple[float, IndexArray]] = collections.deque()
        self.tracking_watch = TrackingWatch(scenario, swarm.n_robots)
        self.t = 0.0
        from core.geometry.storyboard import Formation

        self.formation = Formation(scenario, swarm)
        self.a3_morph = Intervals()
        self.pictures = picture_watches(scenario, swarm, self.formation.offsets)

    def add_state(
        self,
        k: int,
        t: float,
        *,
        z: Array,
        v: Array,
        z_d: Array,
        v_d: Array,
        mix: Array,
        nz_pairs: IndexArray,
        nv_pairs: IndexArray,
        min_distance: float,
        min_pair: tuple[int, int],
    ) -> None:
        """Check state k (time t): positions z, velocities v, desired positions z_d and velocities v_d,
        mix-up entries mix (all (N, 2)), the pairs in N^z and in the active cone, the closest pair."""
        p = self.scenario.params
        self.t = t
        errors = robot_errors(z, z_d)
        self.tracking_watch.add(t, errors)

        nv_pairs = nv_pairs.reshape(-1, 2)
        if len(nv_pairs):
            rel = v[nv_pairs[:, 0]] - v[nv_pairs[:, 1]]
            nv_pairs = nv_pairs[np.hypot(rel[:, 0], rel[:, 1]) > INTERACTION_SPEED_TOLERANCE]
        interacting = np.concatenate([nz_pairs.reshape(-1, 2), nv_pairs])
        if len(interacting):
            members = _robots_in(interacting, self.swarm.n_robots)
            self.last_interaction = t
            self._recent.append((t, members))
            moved, morphed = a3_findings(members, interacting, v_d, self.formation, t, self.swarm.group_of)
            if morphed is not None:
                self.a3_morph.add(k, t, *morphed)
            if moved is not None:
                self.a3.add(k, t, *moved)
        while self._recent and self._recent[0][0] < t - self.scenario.settle_time:
            self._recent.popleft()

        if len(nz_pairs):
            group_of = self.swarm.group_of
            same = nz_pairs[group_of[nz_pairs[:, 0]] == group_of[nz_pairs[:, 1]]]
            if len(same):
                gap = z[same[:, 1]] - z[same[:, 0]]
                self.a5.add(k, t, same, float(np.hypot(gap[:, 0], gap[:, 1]).min()))

        per_robot = np.abs(mix).max(axis=1) if mix.size else np.zeros(0)
        over = (per_robot > p.epsilon).nonzero()[0]
        if over.size:
            self.mixup.add(k, t, over, float(per_robot.max()))
        if min_distance < p.collision_distance - COLLISION_TOLERANCE:
            self.collision.add(k, t, np.array(min_pair), min_distance)
        for picture in self.pictures:
            picture.add(t, z)

    def restore_interactions(self, t: float, last_interaction: float | None,
                             recent: collections.deque[tuple[float, IndexArray]]) -> None:  # fmt: skip
        """The time of the last state, of the last interaction, and the interactions of the last ``settle_time``
        seconds, as ``add_state`` of each state would have left them (a batch feeds its runs' at once,
        ``core.checks.batch_checks``)."""
        self.t, self.last_interaction, self._recent = t, last_interaction, recent

    def raised(self) -> bool:
        """Whether A3, A5, (6) or (7) has been raised at a state so far: final once raised (a run that raised one
        cannot hold whatever follows; ``core.studies.repair`` ends such a run there)."""
        return any(x.items for x in (self.a3, self.a3_morph, self.a5, self.mixup, self.collision))

    def _ids(self, robots: set[int]) -> tuple[str, ...]:
        return tuple(self.swarm.robot_ids(sorted(robots)))

    def flags_so_far(self) -> list[Flag]:
        """A3, A5, (6) and (7) up to the last state added (open intervals included), and the pictures
        whose hold is over and that did not hold."""
        p = self.scenario.params
        explain = (
            (self.a3, "A3", lambda w: f"robots interact (inside R_safe or the velocity cone) while their desired path "
             f"moves, at up to {w:.4g} m/s: Theorem 1 no longer guarantees (6) and (7)"),
            (self.a3_morph, "A3", lambda w: f"robots interact (inside R_safe or the velocity cone) while their "
             f"formation morphs, at up to {w:.4g} m/s: Theorem 1 no longer guarantees (6) and (7); morph while "
             "clear of other groups"),
            (self.a5, "A5", lambda w: f"robots of the same group come within {w:.4g} m of each other, "
             f"inside R_safe = {p.safe_radius:g} m"),
            (self.mixup, "(6)", lambda w: f"formation mix-up {w:.4g} m exceeds eps = {p.epsilon:g} m"),
            (self.collision, "(7)", lambda w: f"robots collide: {w:.4g} m apart, "
             f"below 2r = {p.collision_distance:g} m"),
        )  # fmt: skip
        found = [
            Flag(check, it.t_start, it.t_end, self._ids(it.robots), detail(it.worst), it.worst,
                 first_robots=self._ids(it.first))
            for intervals, check, detail in explain
            for it in intervals.items
        ]
        return found + self._picture_flags(completed=False, final=False)

    def _picture_flags(self, *, completed: bool, final: bool) -> list[Flag]:
        flags = [w.flag(self.scenario, self.swarm, self.t, completed, final) for w in self.pictures]
        return [f for f in flags if f is not None]

    def tracking(self, completed: bool) -> TrackingVerdict:
        """Condition (8) over the states added so far (``core.checks.conditions.tracking_condition``)."""
        return self.tracking_watch.verdict(completed)

    def finish(self, stop: Stop | None) -> list[Flag]:
        """Every flag of the run, once its last state has been added.

        Args:
            stop: why the run ended early, or None.
        """
        flags = [f for f in self.flags_so_far() if f.check != "picture"]
        flags += self._picture_flags(completed=stop is None, final=True)
        settle = self.scenario.settle_time
        if self.last_interaction is not None and self.last_interaction >= self.t - settle and self._recent:
            robots = np.unique(np.concatenate([m for _, m in self._recent]))
            flags.append(
                Flag(
                    "A6",
                    self._recent[0][0],
                    self.last_interaction,
                    self._ids(set(robots.tolist())),
                    f"robots still interact within the last {settle:g} s of the run "
                    f"(last at {at_time(self.last_interaction)} of {seconds(self.t)}): the crossing is not finished, "
                    f"so convergence (8) is not guaranteed",
                    self.last_interaction,
                    first_robots=self._ids(set(self._recent[0][1].tolist())),
                )
            )
        tracking = self.tracking(completed=stop is None)
        if not tracking.holds:
            flags.append(self._tracking_flag(tracking, stop))
        if stop is not None and stop.reason == "barrier":
            value = stop.value if np.isfinite(stop.value) else float("nan")
            a3 = [f for f in flags if f.check == "A3"]
            flags.append(Flag("barrier", stop.t, stop.t, tuple(stop.robots), explain_stop(stop, a3), value))
        return order_flags(flags)


    def _tracking_flag(self, tracking: TrackingVerdict, stop: Stop | None) -> Flag:
        a, b = tracking.window
        robots = self._ids(set(tracking.robots or ((tracking.robot,) if tracking.robot >= 0 else ())))
        who = self.swarm.robot_id(tracking.robot) if tracking.robot >= 0 else "no robot"
        if stop is not None:
            detail = (
                f"the run stopped early ({at_time(stop.t)} of {self.scenario.duration:g} s), so (8) cannot be shown: "
                f"at the last state kept ({at_time(self.t)}) robot {who} is {tracking.final_m:.4g} m from its desired "
                "position"
            )
        else:
            settled = (
                f"; every robot is within it only from {at_time(tracking.settled_at)}, less than the settle time "
                f"of {self.scenario.settle_time:g} s before the end"
                if tracking.settled_at is not None
                else "; still beyond it at the end"
            )
            detail = (
                f"tracking has not settled: over the last {self.scenario.settle_time:g} s ({span(a, b)}) "
                f"robot {who} is up to {tracking.worst_m:.4g} m from its desired position (at {at_time(tracking.t)}), "
                f"over the tolerance of {tracking.tolerance_m:.4g} m{settled}"
            )
        return Flag("(8)", a if stop is None else self.t, self.t, robots, detail, tracking.worst_m)


FLAG_ORDER: tuple[str, ...] = (
    "A1", "A2", "morph", "stiffness", "barrier", "A3", "A4", "A5", "A6", "graph", "(6)", "(7)", "(8)", "picture"
)  # fmt: skip
"""The order flags are listed in: what keeps a run from starting (A1, A2, a jump), what makes it stop
(a graph too stiff for Ts), what stopped it (the barrier), the assumptions that explain it (A3-A6, the
graph), then the conditions they guard ((6)-(8)) and the pictures; any other check (radii, robot
limits) after them. Within a check, by start time."""

KEPT = "The run up to the last valid state is kept."
"""The sentence of a barrier stop's message after which the stepper's generic hint follows."""


def order_flags(flags: list[Flag]) -> list[Flag]:
    """Flags in their explaining order (``FLAG_ORDER``), violations before warnings of a check."""
    rank = {check: i for i, check in enumerate(FLAG_ORDER)}
    return sorted(
        flags, key=lambda f: (rank.get(f.check, len(FLAG_ORDER)), f.severity != "violation", f.t_start)
    )


def explain_stop(stop: Stop, a3: list[Flag]) -> str:
    """A barrier stop's sentence, its hint naming the cause.

    The stepper's hint (a shorter control period, the fine mode) fits a controller that overshoots
    on its own. When A3 was violated before the stop (robots interacting while their desired path
    moves), that is the cause Theorem 1 names: the hint says so instead, with where and when.

    Args:
        stop: the barrier stop.
        a3: the run's A3 flags.
    """
    before = [f for f in a3 if f.t_start <= stop.t + 1e-9]
    if stop.condition not in ("collision", "formation") or not before or KEPT not in stop.message:
        return stop.message
    stopped = set(stop.robots)
    cause = next((f for f in before if stopped & set(f.robots)), before[0])
    ids = cause.ringed  # the set the flag's own list counts (``Flag.counted``)
    listed = ", ".join(ids[:4]) + (f" and {len(ids) - 4} more" if len(ids) > 4 else "")
    shown = f"{cause.counted()} ({listed})" if cause.says_count(4) else f"robots {listed}"
    return (
        stop.message.split(KEPT)[0] + KEPT + f" Cause: A3 from {at_time(cause.t_start)}: {shown} interact "
        "while their desired path moves (a path that crosses another group while moving), so Theorem 1 no "
        "longer guarantees (6) and (7); hold the path still while the groups meet (step targets or a waypoint "
        "held until the crossing is over) or route it clear of the other group."
    )


def _steps_index(step: IndexArray, n_states: int) -> IndexArray:
    """Offsets such that the entries of state k are [offsets[k], offsets[k + 1])."""
    return np.searchsorted(step, np.arange(n_states + 1))


def iter_states(run: Run):
    """(k, z, v, z_d, v_d) of every recorded state, read from the record block by block (memory: one block)."""
    k = 0
    for block in run.blocks():
        for j in range(len(block.t)):
            yield k, block.z[j], block.v[j], block.z_d[j], block.v_d[j]
            k += 1
    last = run.record.last_state()
    if last is not None and k < run.n_states:
        yield k, last["z"], last["v"], last["z_d"], last["v_d"]


def check_run(run: Run) -> RunChecker:
    """The run's checker: the one fed as it ran, or a new one fed every recorded state (block by block)."""
    if run.aggregates is not None:
        return run.aggregates.checker
    checker = RunChecker(run.scenario, run.swarm)
    sigma_of = checker.formation
    nz_at = _steps_index(run.nz_step, run.n_states)
    nv_at = _steps_index(run.nv_step, run.n_states)
    for k, z, v, z_d, v_d in iter_states(run):
        checker.add_state(
            k,
            float(run.t[k]),
            z=z,
            v=v,
            z_d=z_d,
            v_d=v_d,
            mix=formation.mixup(run.swarm.laplacian, z, sigma_of(float(run.t[k]))[0]),
            nz_pairs=run.nz_pairs[nz_at[k] : nz_at[k + 1]],
            nv_pairs=run.nv_pairs[nv_at[k] : nv_at[k + 1]],
            min_distance=float(run.min_distance[k]),
            min_pair=(int(run.min_pair[k, 0]), int(run.min_pair[k, 1])),
        )
    return checker


def dynamic_checks(run: Run, checker: RunChecker | None = None) -> list[Flag]:
    """Every check that needs the simulation, for a finished (or stopped) run."""
    return (checker or check_run(run)).finish(run.stop)


def last_interaction_time(run: Run) -> float | None:
    """Time of the last state with a pair in N^z or moving in the active velocity cone, or None."""
    return check_run(run).last_interaction
