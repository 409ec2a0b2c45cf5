"""Assumption and condition checks: which robots, when, and by how much.

Static checks (before running): A1 (conditions (6) and (7) at t = 0), A2 (finite, bounded initial
values), A4 (graph neighbours farther apart than R_safe in the desired formation), graph
connectivity, and the radii guideline 2r < R_safe < R_sense (a warning).

Dynamic checks (on a run): A3 (strict reading: a robot in an interacting pair whose desired
velocity is not zero), A5 (two robots of the same group inside R_safe), A6 (interactions within
the last ``settle_time`` seconds), conditions (6)-(8), and a barrier stop. Consecutive flagged
control steps merge into one interval.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from core import graphs
from core.model import DesiredTrajectory, Scenario, Swarm, initial_state
from core.neighbors import pairs_within
from core.run import Run
from core.terms import formation

A3_SPEED_TOLERANCE = 1e-9
"""m/s: a desired speed above this counts as moving for A3."""

A2_BOUND = 1e6
"""Initial positions (m), velocities (m/s) and tracking errors (m) above this count as unbounded."""

TRACKING_TOLERANCE = 0.01
"""Condition (8) holds when the final tracking error is at most this fraction of its peak."""


@dataclasses.dataclass(frozen=True)
class Flag:
    """One finding of a check.

    Attributes:
        check: ``A1``..``A6``, ``graph``, ``radii``, ``(6)``, ``(7)``, ``(8)`` or ``barrier``.
        t_start, t_end: the interval in which it holds, s (0 for static checks).
        robots: robot ids ``group/index``.
        detail: a readable sentence with the amount.
        value: the worst amount (m, m/s, m^2; see the detail), nan where none applies.
        severity: ``"violation"`` or ``"warning"``.
    """

    check: str
    t_start: float
    t_end: float
    robots: tuple[str, ...]
    detail: str
    value: float = float("nan")
    severity: str = "violation"

    def as_dict(self) -> dict[str, object]:
        value = None if not np.isfinite(self.value) else float(self.value)
        return {
            "check": self.check,
            "t_start": float(self.t_start),
            "t_end": float(self.t_end),
            "robots": list(self.robots),
            "detail": self.detail,
            "value": value,
            "severity": self.severity,
        }


def _ids(swarm: Swarm, indices: npt.ArrayLike) -> tuple[str, ...]:
    return tuple(swarm.robot_ids(indices))


# ---------------------------------------------------------------------------------------------
# Static checks


def static_checks(scenario: Scenario) -> list[Flag]:
    """Checks of a scenario before it runs (A1, A2, A4, connectivity, radii guideline)."""
    swarm = Swarm.from_scenario(scenario)
    flags: list[Flag] = []
    warning = scenario.params.radii_warning()
    if warning:
        flags.append(Flag("radii", 0.0, 0.0, (), warning, severity="warning"))
    flags += check_connectivity(scenario)
    a2 = check_a2(scenario, swarm)
    flags += a2
    if not a2:  # A1 and A4 need finite numbers
        flags += check_a1(scenario, swarm)
        flags += check_a4(scenario, swarm)
    return flags


def check_connectivity(scenario: Scenario) -> list[Flag]:
    """Every group's graph must be connected (the theory needs it)."""
    flags = []
    for g in scenario.groups:
        parts = graphs.component_count(g.size, g.edges)
        if parts > 1:
            flags.append(
                Flag(
                    "graph",
                    0.0,
                    0.0,
                    tuple(f"{g.name}/{j}" for j in range(g.size)),
                    f"group {g.name!r}: the communication graph has {parts} separate parts; it must be connected",
                    float(parts),
                )
            )
    return flags


def check_a2(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A2: ||v(0)|| and ||z(0) - z^d(0)|| are finite and bounded."""
    z0, v0 = initial_state(scenario)
    z_d0, _, _ = DesiredTrajectory(scenario, swarm)(0.0)
    flags = []
    for what, values in (("initial position", z0), ("initial velocity", v0), ("initial tracking error", z0 - z_d0)):
        with np.errstate(invalid="ignore", over="ignore"):
            bad = ~np.isfinite(values).all(axis=1) | (np.abs(values).max(axis=1, initial=0.0) > A2_BOUND)
        if np.any(bad):
            flags.append(
                Flag("A2", 0.0, 0.0, _ids(swarm, np.flatnonzero(bad)), f"{what} is not finite or exceeds {A2_BOUND:g}")
            )
    return flags


def check_a1(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A1: conditions (6) and (7) hold at t = 0 (strictly: the barriers are undefined on the bound)."""
    p = scenario.params
    z0, _ = initial_state(scenario)
    flags = []
    mix = np.abs(formation.mixup(swarm.laplacian, z0, swarm.sigma)).max(axis=1)
    over = np.flatnonzero(mix >= p.epsilon)
    if over.size:
        worst = float(mix.max())
        flags.append(
            Flag(
                "A1",
                0.0,
                0.0,
                _ids(swarm, over),
                f"formation mix-up at t = 0 is {worst:.4g} m, not below eps = {p.epsilon:g} m (condition (6))",
                worst,
            )
        )
    if swarm.n_robots >= 2:
        pairs = pairs_within(z0, p.collision_distance)
        if len(pairs):
            worst = float(pairs.dist.min())
            robots = np.concatenate([pairs.i, pairs.j])
            flags.append(
                Flag(
                    "A1",
                    0.0,
                    0.0,
                    _ids(swarm, robots),
                    f"{len(pairs)} pair(s) of robots overlap at t = 0: closest {worst:.4g} m apart, "
                    f"not more than 2r = {p.collision_distance:g} m (condition (7))",
                    worst,
                )
            )
    return flags


def check_a4(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A4: graph neighbours are more than R_safe apart in the desired formation."""
    p = scenario.params
    if not len(swarm.edges):
        return []
    a, b = swarm.edges[:, 0], swarm.edges[:, 1]
    length = np.linalg.norm(swarm.sigma[a] - swarm.sigma[b], axis=1)
    short = length <= p.safe_radius
    if not np.any(short):
        return []
    worst = float(length[short].min())
    return [
        Flag(
            "A4",
            0.0,
            0.0,
            _ids(swarm, np.concatenate([a[short], b[short]])),
            f"{int(short.sum())} graph edge(s) are not longer than R_safe = {p.safe_radius:g} m in the formation: "
            f"shortest {worst:.4g} m",
            worst,
        )
    ]


# ---------------------------------------------------------------------------------------------
# Dynamic checks


def _merge(
    t: npt.NDArray[np.float64],
    flagged_steps: Sequence[int],
    robots_at: dict[int, npt.NDArray[np.int64]],
    value_at: dict[int, float],
    worst: str = "max",
) -> list[tuple[float, float, npt.NDArray[np.int64], float]]:
    """Merge consecutive flagged steps into intervals: (t_start, t_end, robots, worst value)."""
    steps = sorted(set(int(k) for k in flagged_steps))
    out = []
    run: list[int] = []
    for k in steps + [-2]:
        if run and k != run[-1] + 1:
            robots = np.unique(np.concatenate([robots_at[s] for s in run]))
            values = [value_at[s] for s in run]
            out.append((float(t[run[0]]), float(t[run[-1]]), robots, max(values) if worst == "max" else min(values)))
            run = []
        if k >= 0:
            run.append(k)
    return out


def _pairs_by_step(step: npt.NDArray[np.int64], pairs: npt.NDArray[np.int64], mask: npt.NDArray[np.bool_]):
    sel_step, sel_pairs = step[mask], pairs[mask]
    robots_at: dict[int, list] = {}
    for k in np.unique(sel_step):
        robots_at[int(k)] = np.unique(sel_pairs[sel_step == k])
    return robots_at


def check_a3(run: Run) -> list[Flag]:
    """A3 (strict): every robot in an interacting pair (N^z, or active N^v) has v^d = 0."""
    speed = np.linalg.norm(run.v_d, axis=2)  # (S, N)
    step = np.concatenate([run.nz_step, run.nv_step])
    pairs = np.concatenate([run.nz_pairs, run.nv_pairs])
    if not len(step):
        return []
    moving = (speed[step, pairs[:, 0]] > A3_SPEED_TOLERANCE) | (speed[step, pairs[:, 1]] > A3_SPEED_TOLERANCE)
    robots_at: dict[int, npt.NDArray[np.int64]] = {}
    value_at: dict[int, float] = {}
    for k in np.unique(step[moving]):
        members = np.unique(pairs[step == k])
        offenders = members[speed[k, members] > A3_SPEED_TOLERANCE]
        if offenders.size:
            robots_at[int(k)] = offenders
            value_at[int(k)] = float(speed[k, offenders].max())
    flags = []
    for t0, t1, robots, value in _merge(run.t, list(robots_at), robots_at, value_at):
        flags.append(
            Flag(
                "A3",
                t0,
                t1,
                _ids(run.swarm, robots),
                f"robots interact (inside R_safe or the velocity cone) while their desired path moves, "
                f"at up to {value:.4g} m/s: Theorem 1 no longer guarantees (6) and (7)",
                value,
            )
        )
    return flags


def check_a5(run: Run) -> list[Flag]:
    """A5: no two robots of the same group come inside R_safe of each other."""
    if not len(run.nz_step):
        return []
    group_of = run.swarm.group_of
    same = group_of[run.nz_pairs[:, 0]] == group_of[run.nz_pairs[:, 1]]
    robots_at = _pairs_by_step(run.nz_step, run.nz_pairs, same)
    value_at = {}
    for k in robots_at:
        zk = run.z[k]
        sel = same & (run.nz_step == k)
        a, b = run.nz_pairs[sel, 0], run.nz_pairs[sel, 1]
        value_at[k] = float(np.linalg.norm(zk[a] - zk[b], axis=1).min())
    flags = []
    radius = run.scenario.params.safe_radius
    for t0, t1, robots, value in _merge(run.t, list(robots_at), robots_at, value_at, worst="min"):
        flags.append(
            Flag(
                "A5",
                t0,
                t1,
                _ids(run.swarm, robots),
                f"robots of the same group come within {value:.4g} m of each other, inside R_safe = {radius:g} m",
                value,
            )
        )
    return flags


def last_interaction_time(run: Run) -> float | None:
    """Time of the last state with a pair in N^z or in the active velocity cone, or None."""
    steps = np.concatenate([run.nz_step, run.nv_step])
    return float(run.t[steps.max()]) if steps.size else None


def check_a6(run: Run) -> list[Flag]:
    """A6: the crossing is finished by ``settle_time`` seconds before the end of the run."""
    last = last_interaction_time(run)
    if last is None or run.n_states == 0:
        return []
    t_end = float(run.t[-1])
    window_start = t_end - run.scenario.settle_time
    if last < window_start:
        return []
    step = np.concatenate([run.nz_step, run.nv_step])
    pairs = np.concatenate([run.nz_pairs, run.nv_pairs])
    in_window = run.t[step] >= window_start
    first = float(run.t[step[in_window]].min())
    return [
        Flag(
            "A6",
            first,
            last,
            _ids(run.swarm, pairs[in_window].ravel()),
            f"robots still interact within the last {run.scenario.settle_time:g} s of the run "
            f"(last at t = {last:.6g} s "
            f"of {t_end:.6g} s): the crossing is not finished, so convergence (8) is not guaranteed",
            last,
        )
    ]


def check_conditions(run: Run) -> list[Flag]:
    """Conditions (6) and (7) at every recorded state, and (8) at the end."""
    p = run.scenario.params
    swarm = run.swarm
    flags = []
    if run.n_states and swarm.n_robots:
        s, n = run.z.shape[0], swarm.n_robots
        # L'(z - sigma) for every state at once: (N, N) @ (N, 2 S).
        shifted = (run.z - swarm.sigma).transpose(1, 0, 2).reshape(n, 2 * s)
        mix = np.abs(np.asarray(swarm.laplacian @ shifted)).reshape(n, s, 2).max(axis=2).T  # (S, N)
        over = mix > p.epsilon
        robots_at = {int(k): np.flatnonzero(over[k]) for k in np.flatnonzero(over.any(axis=1))}
        value_at = {k: float(mix[k].max()) for k in robots_at}
        for t0, t1, robots, value in _merge(run.t, list(robots_at), robots_at, value_at):
            flags.append(
                Flag(
                    "(6)",
                    t0,
                    t1,
                    _ids(swarm, robots),
                    f"formation mix-up {value:.4g} m exceeds eps = {p.epsilon:g} m",
                    value,
                )
            )
        close = np.flatnonzero(run.min_distance < p.collision_distance)
        robots_at = {int(k): run.min_pair[k] for k in close}
        value_at = {int(k): float(run.min_distance[k]) for k in close}
        for t0, t1, robots, value in _merge(run.t, list(robots_at), robots_at, value_at, worst="min"):
            flags.append(
                Flag(
                    "(7)",
                    t0,
                    t1,
                    _ids(swarm, robots),
                    f"robots collide: {value:.4g} m apart, below 2r = {p.collision_distance:g} m",
                    value,
                )
            )
        tracking = tracking_summary(run)
        if not tracking["holds"]:
            worst_robots = np.argsort(-np.sum((run.z[-1] - run.z_d[-1]) ** 2, axis=1))[:3]
            flags.append(
                Flag(
                    "(8)",
                    float(run.t[-1]),
                    float(run.t[-1]),
                    _ids(swarm, worst_robots),
                    f"tracking has not converged: final ||z - z^d||^2 = {tracking['final']:.4g} m^2 is "
                    f"{tracking['ratio_to_peak']:.3g} of its peak (needs <= {TRACKING_TOLERANCE:g})",
                    float(tracking["final"]),
                )
            )
    return flags


def tracking_summary(run: Run) -> dict[str, object]:
    """Initial, peak and final tracking error and whether (8) is taken to hold."""
    err = run.tracking_error
    initial, peak, final = float(err[0]), float(err.max()), float(err[-1])
    ratio = final / peak if peak > 0 else 0.0
    return {
        "initial": initial,
        "peak": peak,
        "final": final,
        "ratio_to_initial": final / initial if initial > 0 else 0.0,
        "ratio_to_peak": ratio,
        "holds": bool(ratio <= TRACKING_TOLERANCE or peak < 1e-12) and run.completed,
    }


def check_stop(run: Run) -> list[Flag]:
    """A barrier stop as a flag."""
    if run.stop is None or run.stop.reason != "barrier":
        return []
    value = run.stop.value if np.isfinite(run.stop.value) else float("nan")
    return [Flag("barrier", run.stop.t, run.stop.t, tuple(run.stop.robots), run.stop.message, value)]


def dynamic_checks(run: Run) -> list[Flag]:
    """Every check that needs the simulation, in time order within each check."""
    return check_a3(run) + check_a5(run) + check_a6(run) + check_conditions(run) + check_stop(run)
