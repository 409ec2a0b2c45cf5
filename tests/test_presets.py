"""Every preset in scenarios/ is loaded and simulated; the paper's claims are reproduced by running them.

Each preset's description states what a run shows at 10 Hz and in the fine mode. These tests rerun
each mode, write the run with ``massgame``'s own writer, and verify every part of the statement and
the description's prose claims from the written timeline by independent code (tests/preset_claims.py:
its own reader, the mix-up index from positions and the Laplacian, distances from positions, (8) in
metres, a barrier stop from the ZOH formula), comparing robots and times, not only check names.
"""

from __future__ import annotations

import dataclasses
import re
from functools import cache
from itertools import combinations
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial

from core.checks import static, summary
from core.control.controller import CrossingController
from core.files import scenario_file
from core.files.run_writer import write_run
from core.geometry.desired import DesiredTrajectory
from core.model.scenario import Integration, Swarm
from core.sim import stepper
from tests import preset_claims as claims

Array = np.ndarray

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
PRESETS = sorted(p.stem for p in SCENARIOS.glob("*.json"))
PAPER = ("experiment", "simulation1", "simulation2", "fig2-crossing", "four-swarms-centre")
# Storyboard presets (format 2): their statements are verified by tests/test_storyboard_presets.py.
STORYBOARD = [n for n in PRESETS if '"massgame.scenario/2"' in (SCENARIOS / f"{n}.json").read_text()[:200]]
PASS_THROUGH = ("letters-pass-through", "three-through-one-point")
"""Presets planned by the pass-through planner (scenarios/make_pass_through.py; tests/test_passthrough_presets.py)."""
STATIC_VIOLATIONS = {"morph-breaks-a4": {"A4"}}
"""Presets built to break an assumption: the static checks' violations they must show (no others)."""
STATEMENT = re.compile(r"at 10 Hz \(ZOH\): (?P<zoh>[^.]*)\. Fine mode \(RK4 x(?P<n>\d+)\): (?P<fine>[^.]*)\.")


def load(name: str):
    return scenario_file.load_scenario(SCENARIOS / f"{name}.json")


@cache
def zoh_run(name: str):
    return stepper.simulate(load(name))


def stated(name: str) -> re.Match[str]:
    match = STATEMENT.search(load(name).description)
    assert match, f"{name}: the description must state what a run shows in each mode"
    return match


def test_the_paper_presets_and_the_showcase_are_there():
    assert set(PAPER) <= set(PRESETS)
    showcase = load("stadium-showcase")
    assert sum(g.size for g in showcase.groups) >= 1000 and len(showcase.groups) >= 8


@pytest.mark.parametrize("name", PRESETS)
def test_preset_is_canonical_and_statically_clean(name):
    path = SCENARIOS / f"{name}.json"
    sc = scenario_file.load_scenario(path)
    assert scenario_file.dumps(sc) == path.read_text()  # saving it back changes nothing
    if name in PAPER:
        assert sc.params == type(sc.params)()  # Table 1
    else:  # the showcase: Table 1 but for a realistic sensing radius
        assert dataclasses.replace(sc.params, sense_radius=10.0) == type(sc.params)()
    # Fixed desired positions; mass-game walks on timed paths, a pass-through's groups on smooth paths.
    if name not in STORYBOARD and name not in PASS_THROUGH:
        assert all(g.path.interpolation == "step" for g in sc.groups)
    violations = {f.check for f in static.static_checks(sc) if f.severity == "violation"}
    assert violations == STATIC_VIOLATIONS.get(name, set())


def segments_cross(p1, p2, q1, q2) -> bool:
    def orient(a, b, c):
        return np.sign((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))

    return orient(p1, p2, q1) != orient(p1, p2, q2) and orient(q1, q2, p1) != orient(q1, q2, p2)


@pytest.mark.parametrize("name", [n for n in PRESETS if n != "morph-breaks-a4"])  # one group: a morph, no crossing
def test_preset_is_a_real_crossing(name):
    sc = load(name)
    legs = [(g.start, g.path.points[-1]) for g in sc.groups]
    crossing = [(a, b) for a, b in combinations(range(len(legs)), 2) if segments_cross(*legs[a], *legs[b])]
    if name in STORYBOARD:  # pairs cross (a crossing of all at once breaks at 10 Hz): every path crosses one
        assert {g for pair in crossing for g in pair} == set(range(len(legs))), f"{name}: {crossing}"
    else:
        assert len(crossing) >= len(sc.groups) - 1, f"{name}: group paths must intersect ({crossing})"
    run = zoh_run(name)
    group_of = run.swarm.group_of
    closest = np.inf
    for z in run.z:
        pairs = scipy.spatial.cKDTree(z).query_pairs(1.0, output_type="ndarray")
        other = pairs[group_of[pairs[:, 0]] != group_of[pairs[:, 1]]]
        if len(other):
            closest = min(closest, float(np.linalg.norm(z[other[:, 0]] - z[other[:, 1]], axis=1).min()))
    assert closest < 1.0, f"{name}: robots of different groups never came within 1 m"


# ---------------------------------------------------------------------------------------------------
# What each description says a run shows, verified from the run's timeline.csv and scenario.json by
# tests/preset_claims.py (its own reader and its own arithmetic; no summary, no run checks).

FLAG_WORDS = re.compile(r"\(6\) (?P<m>holds|violated), \(7\) (?P<c>holds|violated), \(8\) (?P<t>holds|violated); "
                        r"stop: (?P<stop>[a-z-]+); flags: (?P<flags>.*)")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """name, mode -> the folder of a fresh run written by core.files.run_writer.write_run (once per module)."""
    done: dict[tuple[str, str], Path] = {}

    def get(name: str, mode: str = "zoh") -> Path:
        if (name, mode) not in done:
            if mode == "zoh":
                run = zoh_run(name)
            else:
                fine = Integration(method="rk4", substeps=int(stated(name)["n"]))
                run = stepper.simulate(load(name), integration=fine)
            folder = tmp_path_factory.mktemp(f"{name}-{mode}")
            write_run(run, folder)
            done[name, mode] = folder
        return done[name, mode]

    return get


def verify_statement(name: str, folder: Path, statement: str, *, exact_end: bool) -> claims.RunFiles:
    """Every part of one mode's statement, from the files; returns the run read back."""
    said = FLAG_WORDS.fullmatch(statement)
    assert said, f"{name}: cannot read the statement {statement!r}"
    run = claims.read_run(folder)
    tl, doc = run.timeline, run.doc
    p = {**claims.TABLE1, **doc["params"]}
    group_of = claims.group_index(run)
    z, v = claims.states(run) if exact_end else (tl.z, tl.v)
    t = np.append(tl.t, tl.t[-1] + run.ts) if exact_end else tl.t
    z_d = np.concatenate([tl.z_d, tl.z_d[-1:]]) if exact_end else tl.z_d
    found: set[str] = set()
    if exact_end:  # the rows follow each other by the ZOH formula, so the state after the last row is known
        z_next, v_next = claims.zoh_next(tl.z[:-1], tl.v[:-1], tl.u[:-1], run.ts)
        np.testing.assert_allclose(z_next, tl.z[1:], rtol=0, atol=1e-9)
        np.testing.assert_allclose(v_next, tl.v[1:], rtol=0, atol=1e-9)

    # Where the run stops and why: a ZOH run that stops has its last valid state after the last row;
    # the input at that state (the controller's; the timeline ends with the last command that kept
    # the barriers) breaks a barrier along the held-input parabola, for the robots the stop names.
    ends_early = tl.t[-1] < run.duration - run.ts - 1e-9
    assert ends_early == (said["stop"] != "none"), (name, tl.t[-1], said["stop"])
    if said["stop"] != "none":
        assert run.stop is not None and run.stop["condition"] == said["stop"], run.stop
        found.add("barrier")
        if exact_end:
            sc = load(name)
            swarm = Swarm.from_scenario(sc)
            z_d_now, v_d_now, u_d_now = DesiredTrajectory(sc, swarm)(t[-1])
            u = CrossingController(sc.params, swarm)(z[-1], v[-1], z_d_now, v_d_now, u_d_now).u
            broke = claims.parabola_breaks(run, z[-1], v[-1], u)
            assert broke is not None, f"{name}: the input at t = {t[-1]:g} s keeps every barrier"
            tau, condition, robots = broke
            assert condition == said["stop"]
            # The stop names the worst robot (symmetric swarms may break it in pairs at one instant).
            breaking = [tl.ids[i] for i in robots]
            assert set(run.stop["robots"]) <= set(breaking) and breaking[0] in run.stop["robots"], (breaking, run.stop)
            # The stop reports the worst point of the period (its time and value), at or after the first
            # crossing of the barrier and inside that period.
            assert t[-1] + tau - 1e-9 <= run.stop["t"] <= t[-1] + run.ts + 1e-9, (t[-1] + tau, run.stop["t"])
            if condition == "formation":
                taus = np.linspace(0.0, run.ts, 401)
                path = z[-1][None] + taus[:, None, None] * v[-1][None] + 0.5 * (taus**2)[:, None, None] * u[None]
                named = tl.ids.index(run.stop["robots"][0])
                entry = claims.mixup_entries(run, path)[:, named]
                assert abs(entry.max() - run.stop["value"]) < 1e-6, (entry.max(), run.stop["value"])
                assert abs(t[-1] + taus[int(np.argmax(entry))] - run.stop["t"]) <= run.ts / 100

    # (6) and (7) on every state, from positions and the Laplacian.
    mix = claims.mixup_entries(run, z)
    dist, _ = claims.closest_pairs(z)
    if mix.max() > run.eps:
        found.add("(6)")
    if dist.min() < run.two_r - 1e-6:
        found.add("(7)")
    six = "holds" if mix.max() < run.eps and said["stop"] != "formation" else "violated"
    seven = "holds" if dist.min() >= run.two_r and said["stop"] != "collision" else "violated"
    assert (six, seven) == (said["m"], said["c"]), f"{name}: max mix-up {mix.max():.4g}, min distance {dist.min():.4g}"

    # (8): every robot near its desired position over the final settle window, only for a run that reached its end.
    holds, far, settled = claims.tracking_holds(t, z, z_d, settle_time=doc.get("settle_time", 20.0),
                                                tolerance=claims.tracking_tolerance(doc, p))  # fmt: skip
    eight = "holds" if holds and said["stop"] == "none" else "violated"
    assert eight == said["t"], f"{name}: a robot is {far:.4g} m from its place in the final window (settled {settled})"
    if eight == "violated":
        found.add("(8)")

    # A3: step paths only, so v^d = 0 throughout and A3 cannot arise. A5: a same-group pair inside
    # R_safe at any state. A6: a pair inside R_safe or in an active velocity cone in the last settle_time.
    assert not np.any(tl.columns["vxd"]) and not np.any(tl.columns["vyd"])
    if any(len(claims.same_group_within(zk, group_of, p["safe_radius"])) for zk in z):
        found.add("A5")
    settle = doc.get("settle_time", 20.0)
    for k in np.flatnonzero(t >= t[-1] - settle - 1e-9):
        near = scipy.spatial.cKDTree(z[k]).query_pairs(p["safe_radius"], output_type="ndarray")
        if len(near) or len(claims.cone_active(z[k], v[k], group_of, p["safe_radius"], p["sense_radius"])):
            found.add("A6")
            break
    listed = set() if said["flags"] == "none" else {f.strip() for f in said["flags"].split(",")}
    assert found == listed, f"{name}: recomputed flags {sorted(found)}, the description lists {sorted(listed)}"
    return run


SMALL = [n for n in PRESETS if n != "stadium-showcase" and n not in STORYBOARD]


@pytest.mark.parametrize("name", SMALL)
def test_statement_at_10_hz_holds_on_the_timeline(name, written):
    verify_statement(name, written(name), stated(name)["zoh"], exact_end=True)


@pytest.mark.slow
@pytest.mark.parametrize("name", SMALL)
def test_statement_in_the_fine_mode_holds_on_the_timeline(name, written):
    # The fine mode's u is the mean acceleration over a period, so the state after the last row is
    # not exactly known: the checks run on the rows (up to t = duration - Ts).
    verify_statement(name, written(name, "rk4"), stated(name)["fine"], exact_end=False)


def centroids(run: claims.RunFiles, z: Array) -> Array:
    """(K, n, 2) centroid of each group."""
    return np.stack([z[:, run.timeline.members(g)].mean(axis=1) for g in run.groups], axis=1)


def test_simulation1_every_pair_of_paths_intersects_at_a_different_point(written):
    run = claims.read_run(written("simulation1"))
    start, goal = centroids(run, run.timeline.z)[0], centroids(run, run.timeline.z_d)[-1]
    points = []
    for a, b in combinations(range(len(run.groups)), 2):
        # start_a + s (goal_a - start_a) = start_b + q (goal_b - start_b), 0 <= s, q <= 1
        m = np.column_stack([goal[a] - start[a], start[b] - goal[b]])
        s, q = np.linalg.solve(m, start[b] - start[a])
        assert 0 < s < 1 and 0 < q < 1, f"paths {run.groups[a]} and {run.groups[b]} do not intersect"
        points.append(start[a] + s * (goal[a] - start[a]))
    gaps = scipy.spatial.distance.pdist(np.array(points))
    # Literally true, and no more: three of the six points lie within 0.16 m of each other (the
    # green/blue, green/orange and blue/orange crossings), so three paths nearly meet at one point.
    assert len(points) == 6 and gaps.min() > 0.01, f"two intersections {gaps.min():.3g} m apart"
    spread = np.ptp(np.array(points), axis=0)
    assert np.hypot(*spread) > 1.0, "all six intersections in one place: the swarms meet at one point"
    # and the swarms did cross: each centroid ends beyond every intersection on its path, near its goal
    final = centroids(run, claims.states(run)[0])[-1]
    assert np.linalg.norm(final - goal, axis=1).max() < 0.05


def test_four_swarms_centre_breaks_as_the_swarms_meet_at_10_hz(written):
    run = claims.read_run(written("four-swarms-centre"))
    z, _ = claims.states(run)
    group_of = claims.group_index(run)
    named = [run.timeline.ids.index(r) for r in run.stop["robots"]]
    others = np.flatnonzero(group_of != group_of[named[0]])
    gap = np.linalg.norm(z[-1][others] - z[-1][named[0]], axis=1).min()
    assert gap < 1.0, f"the robot the stop names is {gap:.3g} m from other swarms: they have not met"
    c = np.linalg.norm(centroids(run, z), axis=2)
    assert np.all(c[-1] < 0.5 * c[0]), c[[0, -1]]  # all four more than half way to the centre


CENTRE_CONTACT = 0.5
"""m: the closest robots of two different swarms at the end of the fine-mode centre run are nearer than this."""


@pytest.fixture(scope="module")
def centre_fine(written):
    run = claims.read_run(written("four-swarms-centre", "rk4"))
    c = centroids(run, run.timeline.z)
    return run, c, c[0], centroids(run, run.timeline.z_d)[-1]


@pytest.mark.slow
def test_four_swarms_centre_does_not_get_through_in_the_fine_mode(centre_fine):
    run, c, start, goal = centre_fine
    progress = np.sum((c[-1] - start) * (goal - start), axis=1) / np.sum((goal - start) ** 2, axis=1)
    # Every swarm is into or past the centre, none is home (0.6 to 0.94 of the way at 200 s), and the
    # swarms are still close to each other at the end.
    assert np.all((progress > 0.5) & (progress < 0.97)), progress
    assert np.linalg.norm(c[-1] - goal, axis=1).min() > 0.3
    group_of = claims.group_index(run)
    z = run.timeline.z[-1]
    gap = min(
        scipy.spatial.distance.cdist(z[group_of == a], z[group_of == b]).min()
        for a, b in combinations(range(len(run.groups)), 2)
    )
    assert gap < CENTRE_CONTACT, f"the swarms are {gap:.3g} m apart at the end"


def stadium_crossings(run: claims.RunFiles):
    """Per swarm: when its target moves, its closest robot to the centre, and its closest approach to
    any robot of another swarm from then until the run ends (every 0.5 s), all from the timeline."""
    tl = run.timeline
    c, c_d = centroids(run, tl.z), centroids(run, tl.z_d)
    group_of = claims.group_index(run)
    out = []
    for g in range(len(run.groups)):
        moved = tl.t[np.flatnonzero(np.linalg.norm(c_d[:, g] - c[0, g], axis=1) > 1.0)[0]]
        mine, others = np.flatnonzero(group_of == g), np.flatnonzero(group_of != g)
        window = np.flatnonzero(tl.t >= moved)
        centre = np.linalg.norm(tl.z[window][:, mine], axis=2).min()
        closest = min(
            scipy.spatial.cKDTree(tl.z[k, others]).query(tl.z[k, mine])[0].min() for k in window[::5]
        )
        out.append((moved, centre, closest))
    return c, out


@pytest.fixture(scope="module")
def stadium(written):
    name = "stadium-showcase"
    run = verify_statement(name, written(name), stated(name)["zoh"], exact_end=True)
    return run, *stadium_crossings(run)


@pytest.mark.slow
def test_stadium_one_crossing_every_45_s_through_the_centre(stadium):
    run, c, crossings = stadium
    tl = run.timeline
    assert len(tl.ids) == 1024 and len(run.groups) == 8
    assert all(len(tl.members(g)) == 128 for g in run.groups)
    assert np.allclose(np.linalg.norm(c[0], axis=1), 30.0, atol=0.5)  # waiting on a 30 m circle
    moves = sorted(m for m, _, _ in crossings)
    assert np.allclose(np.diff(moves), 45.0, atol=run.ts) and moves[0] == 0.0, moves  # one every 45 s
    for g, (_, centre, closest) in enumerate(crossings):
        # "through the centre": the paths are chords 5.85 m off the centre; the swarm's body (8 x 16 robots
        # 0.8 m apart) sweeps to within 1.94 m of it.
        assert centre < 2.5, f"{run.groups[g]} never comes within 2.5 m of the centre ({centre:.3g} m)"
        assert closest > run.two_r
        # to the gap beside the opposite swarm
        turn = np.degrees(np.angle(np.exp(1j * (np.arctan2(*c[-1, g][::-1]) - np.arctan2(*c[0, g][::-1])))))
        assert 135 < abs(turn) <= 180 and abs(np.linalg.norm(c[-1, g]) - 30.0) < 2.0, (run.groups[g], turn)
    # one swarm in the centre at a time (centroids within 10 m of it)
    assert (np.linalg.norm(c, axis=2) < 10.0).sum(axis=1).max() == 1
    # "the closest, 0.31 m, at t = 282 s, during the seventh crossing": every state, every pair
    nearest = np.array([scipy.spatial.cKDTree(z).query(z, k=2)[0][:, 1].min() for z in tl.z])
    k = int(np.argmin(nearest))
    assert nearest[k] == pytest.approx(0.31, abs=0.005) and abs(tl.t[k] - 282.0) < 1.0, (nearest[k], tl.t[k])
    assert moves[6] <= tl.t[k] < moves[7]


@pytest.mark.slow
def test_stadium_fine_mode_regression_record():
    """A regression record, not a check: the fine-mode outcome line as the summary prints it (the
    1,024-robot RK4 run is too long to write out and verify from its timeline in the suite)."""
    match = stated("stadium-showcase")
    run = stepper.simulate(load("stadium-showcase"), integration=Integration(method="rk4", substeps=int(match["n"])))
    assert summary.outcome(summary.summarize(run)) == match["fine"]
