"""Static checks of a scenario, before it runs: which robots, and by how much.

A1 (conditions (6) and (7) at t = 0), A2 (finite, bounded initial values), A4 (every two robots of a
group farther apart than R_safe in the desired formation; with a storyboard at every key and exactly
along every morph; a warning when desired end positions of different groups are not, as A6 then
fails), a zero-length morph that jumps the mix-up index (refused), graph connectivity, and the radii
guideline 2r < R_safe < R_sense (a warning); a graph too stiff for the control period, and a picture
that stretches the graph's edges (``core.checks.stiffness``); a text picture with too few robots to read and a
picture over another group's place (warnings, ``core.checks.places``). The checks that need a run are in
``core.checks.dynamic``.
"""

from __future__ import annotations

import threading
import weakref

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.checks import places, stiffness
from core.checks.flag import Flag
from core.control.terms import formation
from core.geometry.desired import DesiredTrajectory
from core.geometry.neighbors import close_robots
from core.model import graphs
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.words import at_time

LISTED_PAIRS = 200_000
"""Pairs within R_safe that A4 and the end-position check list (to name the closest); beyond it they
are counted, never listed (50,000 robots inside a large R_safe are 1.25e9 pairs, tens of GB)."""

A2_BOUND = 1e6
"""Initial positions (m), velocities (m/s) and tracking errors (m) above this count as unbounded."""


def _ids(swarm: Swarm, indices: npt.ArrayLike) -> tuple[str, ...]:
    return tuple(swarm.robot_ids(indices))


# ---------------------------------------------------------------------------------------------
# Static checks


_checked: dict[int, tuple[Flag, ...]] = {}
_checked_lock = threading.Lock()


def static_checks(scenario: Scenario) -> list[Flag]:
    """Checks of a scenario before it runs (A1, A2, A4, connectivity, stiffness, radii guideline).

    They run once per scenario object (scenarios are immutable: an edit makes a new one) and are
    kept while it lives: the designer's load, the stepper's refusal of a bad start and the summary
    all ask for them, for one edit.
    """
    found = _checked.get(id(scenario))
    if found is None:
        found = tuple(_static_checks(scenario))
        with _checked_lock:
            if id(scenario) not in _checked:
                _checked[id(scenario)] = found
                weakref.finalize(scenario, _checked.pop, id(scenario), None)
    return list(found)


def _static_checks(scenario: Scenario) -> list[Flag]:
    swarm = Swarm.from_scenario(scenario)
    flags: list[Flag] = []
    warning = scenario.params.radii_warning()
    if warning:
        flags.append(Flag("radii", 0.0, 0.0, (), warning, severity="warning"))
    flags += check_connectivity(scenario)
    flags += stiffness.check_stiffness(scenario)
    a2 = check_a2(scenario, swarm)
    flags += a2
    if not a2:  # A1 and A4 need finite numbers
        flags += check_a1(scenario, swarm)
        flags += check_a4(scenario, swarm)
        flags += check_storyboard(scenario, swarm)
        flags += check_jumps(scenario)
        flags += stiffness.check_stretch(scenario)
        flags += check_end_positions(scenario, swarm)
        flags += places.check_picture_overlaps(scenario, swarm)
        flags += places.check_text_counts(scenario)
    return flags


def check_jumps(scenario: Scenario) -> list[Flag]:
    """A zero-length morph whose jump of sigma moves the mix-up index by eps or more (refused: (6))."""
    from core.geometry import storyboard

    flags = []
    for jump in storyboard.jumps(scenario):
        g = scenario.groups[jump.group]
        key = g.keys[jump.key]
        flags.append(
            Flag(
                "morph",
                key.time,
                key.time,
                tuple(f"{g.name}/{j}" for j in range(g.size)),
                f"group {g.name!r} jumps to shape {jump.key} at {at_time(key.time)} with no morph: the formation "
                f"mix-up index jumps by {jump.value:.4g} m, not below eps = {scenario.params.epsilon:g} m "
                "(condition (6)); give the key a morph duration",
                jump.value,
            )
        )
    return flags


def check_storyboard(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A4 with a storyboard: at every key after the first (as ``check_a4`` for the first), and exactly
    along every morph (``core.geometry.storyboard.close_approaches``: the pair, the time, the distance)."""
    from core.geometry import storyboard

    p = scenario.params
    flags: list[Flag] = []
    formation_of = storyboard.Formation(scenario, swarm)
    for gi, g in enumerate(scenario.groups):
        if len(g.keys) < 2:
            continue
        first = int(swarm.group_start[gi])
        offsets = formation_of.offsets[gi]
        for k in range(1, len(g.keys)):
            close = _key_pairs(offsets[k], p.safe_radius)
            if close is not None:
                pairs, length, total = close
                flags.append(
                    Flag(
                        "A4",
                        g.keys[k].time,
                        g.keys[k].time,
                        _ids(swarm, first + np.unique(pairs)),
                        f"{total} pair(s) of robots of group {g.name!r} are not farther apart than R_safe = "
                        f"{p.safe_radius:g} m in shape {k} (reached at {at_time(g.keys[k].time)}): "
                        f"{_pair_list(swarm, first + pairs, length, total=total)}",
                        float(length.min()),
                    )
                )
    for morph in formation_of.morphs:
        if morph.duration <= 0:
            continue  # a jump: z does not move with it (check_jumps)
        found = storyboard.close_approaches(morph, p.safe_radius)
        g = scenario.groups[morph.group]
        where = f"group {g.name!r}'s morph into shape {morph.key} ({morph.t_start:g} s to {morph.t_end:g} s)"
        if found.candidates > storyboard.CANDIDATE_PAIRS:
            flags.append(
                Flag(
                    "A4",
                    morph.t_start,
                    morph.t_end,
                    (),
                    f"{where} was not tested: {found.candidates} pairs of its shapes are within sqrt(2) R_safe, over "
                    f"{storyboard.CANDIDATE_PAIRS} (shapes this dense break A4 at the keys)",
                )
            )
            continue
        if not len(found.pairs):
            continue
        first = morph.rows[0]
        worst = int(np.argmin(found.distance))
        order = np.argsort(found.distance, kind="stable")[:5]
        listed = ", ".join(
            f"{swarm.robot_id(first + int(found.pairs[i, 0]))} - {swarm.robot_id(first + int(found.pairs[i, 1]))} "
            f"({found.distance[i]:.4g} m at {at_time(found.time[i])})"
            for i in order
        )
        more = f" and {len(found.pairs) - len(order)} more" if len(found.pairs) > len(order) else ""
        flags.append(
            Flag(
                "A4",
                float(found.t_in.min()),
                float(found.t_out.max()),
                _ids(swarm, first + np.unique(found.pairs)),
                f"{len(found.pairs)} pair(s) of robots come within R_safe = {p.safe_radius:g} m of each other in the "
                f"desired formation during {where}: {listed}{more}",
                float(found.distance[worst]),
                first_robots=_ids(swarm, first + found.pairs[worst]),
            )
        )
    return flags


def _key_pairs(points: npt.NDArray[np.float64], radius: float):
    """(pairs (P, 2), their lengths, how many in all) of a shape's points within ``radius``, or None."""
    if len(points) < 2:
        return None
    close = _few_pairs(points, radius)
    if close is not None:
        if not close.pairs:
            return None
        pair = np.array([close.closest[1:]], dtype=np.int64)
        return pair, np.array([close.closest[0]]), close.pairs
    pairs = scipy.spatial.cKDTree(points).query_pairs(radius, output_type="ndarray")
    if not len(pairs):
        return None
    return pairs, np.linalg.norm(points[pairs[:, 0]] - points[pairs[:, 1]], axis=1), len(pairs)


def check_connectivity(scenario: Scenario) -> list[Flag]:
    """Every group's graph must be connected (the theory needs it)."""
    flags = []
    counts = graphs.parts_per_group([g.size for g in scenario.groups], [g.edges for g in scenario.groups])
    for g, parts in zip(scenario.groups, counts, strict=True):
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
        close = close_robots(z0, p.collision_distance)  # counted, not listed: bounded however many
        if close.pairs:
            worst = close.closest[0]
            flags.append(
                Flag(
                    "A1",
                    0.0,
                    0.0,
                    _ids(swarm, close.robots),
                    f"{close.pairs} pair(s) of robots overlap at t = 0: closest {worst:.4g} m apart, "
                    f"not more than 2r = {p.collision_distance:g} m (condition (7))",
                    worst,
                )
            )
    return flags


def check_a4(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """A4: every two robots of a group are more than R_safe apart in the desired formation.

    The paper's A4 quantifies over every other robot of the group (l != j), not only graph
    neighbours: N^z counts every robot within R_safe, so a same-group pair inside it at the desired
    formation keeps a collision term alive at the goal and (8) cannot hold. The pairs within R_safe
    are counted first (``close_robots``, O(m) memory) and listed with a k-d tree only when there are
    at most LISTED_PAIRS of them: a group of 50,000 robots inside a large R_safe has 1.25e9 pairs.
    """
    p = scenario.params
    found: list[npt.NDArray[np.int64]] = []
    robots: list[npt.NDArray[np.int64]] = []
    total = 0
    for members in _group_members(swarm):
        if members.size < 2:
            continue
        points = swarm.sigma[members]
        close = _few_pairs(points, p.safe_radius)
        if close is None:  # at most LISTED_PAIRS: list them
            local = scipy.spatial.cKDTree(points).query_pairs(p.safe_radius, output_type="ndarray")
            if len(local):
                total += len(local)
                found.append(members[local])
                robots.append(members[np.unique(local)])
        elif close.pairs:  # too many to list: the closest pair stands for them
            total += close.pairs
            robots.append(members[close.robots])
            found.append(members[np.array([close.closest[1:]], dtype=np.int64)])
    if not total:
        return []
    pairs = np.concatenate(found)
    length = np.linalg.norm(swarm.sigma[pairs[:, 0]] - swarm.sigma[pairs[:, 1]], axis=1)
    worst = float(length.min())
    return [
        Flag(
            "A4",
            0.0,
            0.0,
            _ids(swarm, np.unique(np.concatenate(robots))),
            f"{total} pair(s) of robots of the same group are not farther apart than R_safe = "
            f"{p.safe_radius:g} m in the desired formation: {_pair_list(swarm, pairs, length, total=total)}",
            worst,
        )
    ]


def check_end_positions(scenario: Scenario, swarm: Swarm) -> list[Flag]:
    """Warning: desired positions of robots of different groups within R_safe at the end of the run.

    Such a pair keeps a collision term active at the goal, so A6 (the crossing finishes) and hence
    (8) cannot be met; the desired positions are z^d at t = duration.
    """
    p = scenario.params
    if swarm.n_robots < 2:
        return []
    z_end, _, _ = DesiredTrajectory(scenario, swarm)(scenario.duration)
    close = _few_pairs(z_end, p.safe_radius)  # counted first: listing could be 1.25e9 pairs
    if close is not None:
        same = sum(_pair_count(z_end[members], p.safe_radius) for members in _group_members(swarm))
        if close.pairs - same <= 0:
            return []
        return [
            Flag(
                "A6",
                0.0,
                0.0,
                (),
                f"{close.pairs - same} pair(s) of robots of different groups have desired end positions (t = "
                f"{scenario.duration:g} s) not farther apart than R_safe = {p.safe_radius:g} m, so the crossing "
                f"cannot finish and (8) cannot hold (too many pairs to name the robots: more than {LISTED_PAIRS:,} "
                "within R_safe)",
                severity="warning",
            )
        ]
    pairs = scipy.spatial.cKDTree(z_end).query_pairs(p.safe_radius, output_type="ndarray")
    if not len(pairs):
        return []
    pairs = pairs[swarm.group_of[pairs[:, 0]] != swarm.group_of[pairs[:, 1]]]
    if not len(pairs):
        return []
    length = np.linalg.norm(z_end[pairs[:, 0]] - z_end[pairs[:, 1]], axis=1)
    return [
        Flag(
            "A6",
            0.0,
            0.0,
            _ids(swarm, np.unique(pairs)),
            f"{len(pairs)} pair(s) of robots of different groups have desired end positions (t = "
            f"{scenario.duration:g} s) not farther apart than R_safe = {p.safe_radius:g} m, so the crossing "
            f"cannot finish and (8) cannot hold: {_pair_list(swarm, pairs, length)}",
            float(length.min()),
            severity="warning",
        )
    ]


def _few_pairs(points: npt.NDArray[np.float64], radius: float):
    """None when ``points`` have at most LISTED_PAIRS pairs within ``radius`` (list them), else their
    ``close_robots`` count (O(N) memory however many)."""
    m = len(points)
    if m * (m - 1) // 2 <= LISTED_PAIRS:
        return None
    close = close_robots(points, radius)
    return None if close.pairs <= LISTED_PAIRS else close


def _pair_count(points: npt.NDArray[np.float64], radius: float) -> int:
    close = _few_pairs(points, radius)
    if close is not None:
        return close.pairs
    return len(scipy.spatial.cKDTree(points).query_pairs(radius, output_type="ndarray")) if len(points) > 1 else 0


def _group_members(swarm: Swarm) -> list[npt.NDArray[np.int64]]:
    """Robot indices of each group."""
    return [np.flatnonzero(swarm.group_of == g) for g in range(len(swarm.group_names))]


def _pair_list(
    swarm: Swarm,
    pairs: npt.NDArray[np.int64],
    length: npt.NDArray[np.float64],
    shown: int = 5,
    total: int | None = None,
) -> str:
    """The closest pairs, ``red/0 - red/2 (0.2 m)``, and how many more (of ``total``, default all listed)."""
    order = np.argsort(length, kind="stable")
    text = ", ".join(
        f"{swarm.robot_id(int(pairs[k, 0]))} - {swarm.robot_id(int(pairs[k, 1]))} ({length[k]:.4g} m)"
        for k in order[:shown]
    )
    total = len(pairs) if total is None else total
    listed = min(shown, len(pairs))
    return text + (f" and {total - listed} more" if total > listed else "")
