"""The storyboard presets (format 2): what each description says a 10 Hz run shows, verified from
the run's timeline.csv and scenario.json by the suite's own reader and arithmetic.

Nothing here asks core.checks.dynamic or the summary whether a condition holds: the mix-up index is
L (z - z^d) from the timeline's positions and a Laplacian built here from the graph names (with a
formation that moves, z^d = zbar^d + sigma(t) and L 1 = 0, so L (z - z^d) = L (z - sigma(t))), the
distances from positions, (8) in metres, A3/A5/A6 from positions and velocities (tests/preset_claims.py),
A4 from the desired positions, a picture standing from the positions against its place on the field
(the key's shape made from the file's own spec, at the path's point), and the graph stretched by a
picture from the desired positions at each key. The summary's flags are compared with the recomputed
ones afterwards.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize
import scipy.sparse
import scipy.spatial

from core.files import scenario_file
from core.files.run_writer import write_run
from core.geometry import shapes
from core.model.scenario import PICTURE_FRACTION as PICTURE_FRACTION_OF_THE_MODEL
from core.sim import stepper
from tests import preset_claims as claims
from tests.test_presets import segments_cross
from tests.timeline_reader import read_timeline

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
STORYBOARD = sorted(p.stem for p in SCENARIOS.glob("*.json") if '"massgame.scenario/2"' in p.read_text()[:200])
STATEMENT = re.compile(
    r"at 10 Hz \(ZOH\): \(6\) (?P<m>holds|violated), \(7\) (?P<c>holds|violated), \(8\) (?P<t>holds|violated); "
    r"stop: (?P<stop>[a-z-]+); flags: (?P<flags>[^.;]*)(?P<pictures>; every picture stands at its place on time)?\."
)
STRETCH = 3.0
"""A graph edge more than this times its length in the first shape is stretched by a picture (a warning)."""
PICTURE_FRACTION = 0.25
"""A picture stands when every robot is within this fraction of R_safe (the file's ``picture_tolerance``
overrides it) of its place zbar^d(t) + P_k on the field (issue 22, stated here again)."""


def written(name: str, folder: Path) -> Path:
    write_run(stepper.simulate(scenario_file.load_scenario(SCENARIOS / f"{name}.json")), folder)
    return folder


@pytest.fixture(scope="module")
def run_files(tmp_path_factory):
    done: dict[str, dict] = {}

    def get(name: str) -> dict:
        if name not in done:
            done[name] = read(written(name, tmp_path_factory.mktemp(name)))
        return done[name]

    return get


def edges(graph, m: int) -> list[tuple[int, int]]:
    if isinstance(graph, list):
        return [(int(a), int(b)) for a, b in graph]
    if graph == "path":
        return [(j, j + 1) for j in range(m - 1)]
    if graph == "ring":
        return [(j, (j + 1) % m) for j in range(m)]
    raise ValueError(f"graph {graph!r}: these tests read path, ring and explicit graphs only")


def read(folder: Path) -> dict:
    """The run folder: timeline arrays, the scenario as run, its groups, the Laplacian, the summary's claims."""
    doc = json.loads((folder / "scenario.json").read_text())
    tl = read_timeline(folder / "timeline.csv")
    params = {**claims.TABLE1, **doc.get("params", {})}
    names = [g["name"] for g in doc["groups"]]
    group_of = np.array([names.index(g) for g in tl.group])
    rows, cols = [], []
    for gi, g in enumerate(doc["groups"]):
        members = np.flatnonzero(group_of == gi)
        for a, b in edges(g["graph"], len(members)):
            rows += [members[a], members[b]]
            cols += [members[b], members[a]]
    n = len(tl.ids)
    adj = scipy.sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    adj.data[:] = 1.0
    lap = (scipy.sparse.diags(np.asarray(adj.sum(axis=1)).ravel()) - adj).tocsr()
    ts = params["control_period"]
    # Every state: the rows, and the state after the last row by the ZOH formula.
    z = np.concatenate([tl.z, (tl.z[-1] + ts * tl.v[-1] + 0.5 * ts * ts * tl.u[-1])[None]])
    v = np.concatenate([tl.v, (tl.v[-1] + ts * tl.u[-1])[None]])
    summary = json.loads((folder / "summary.json").read_text())
    return {"tl": tl, "doc": doc, "p": params, "group_of": group_of, "lap": lap, "z": z, "v": v, "summary": summary}


def mixup(run: dict, z: np.ndarray, z_d: np.ndarray) -> np.ndarray:
    """|L (z - z^d)|_inf per robot for states (K, N, 2) -> (K, N), m."""
    k, n, _ = z.shape
    x = (z - z_d).transpose(1, 0, 2).reshape(n, 2 * k)
    return np.abs(np.asarray(run["lap"] @ x).reshape(n, k, 2)).max(axis=2).T


def key_shapes(group: dict, m: int) -> list[np.ndarray]:
    """Each key's shape (m, 2) from the file's own spec, centred."""
    out = []
    for key in group["shapes"]:
        if "points" in key or "captured" in key:
            s = np.array(key.get("points", key.get("captured")), dtype=float)
        elif "template" in key:
            spec = dict(key["template"])
            kind, spacing = spec.pop("kind"), spec.pop("spacing")
            count = spec.pop("count", None) or m
            s = shapes.template(kind, count, spacing, **spec)
        else:
            spec = key["text"]
            s = shapes.text_points(spec["text"], spacing=spec["spacing"], count=spec.get("count") or m,
                                   height=spec.get("height"))  # fmt: skip
        out.append(s - s.mean(axis=0))
    return out


def path_point(group: dict, t: float) -> np.ndarray:
    """zbar^d(t) of a group's path from the file where the file alone says it: a step path's last waypoint at
    or before t (the first before them); a smooth or timed path is at rest at its first waypoint up to its time
    and at its last from its time on."""
    waypoints = group["path"]["waypoints"]
    if group["path"]["interpolation"] != "step":
        if t <= waypoints[0]["t"] + 1e-9:
            return np.array(waypoints[0]["at"], dtype=float)
        assert t >= waypoints[-1]["t"] - 1e-9, f"{group['name']}: a picture due while its path still moves"
        return np.array(waypoints[-1]["at"], dtype=float)
    reached = [w for w in waypoints if w["t"] <= t + 1e-9] or waypoints[:1]
    return np.array(reached[-1]["at"], dtype=float)


def same_set(a: np.ndarray, b: np.ndarray) -> float:
    """The largest distance between matched points of two equal-size point sets (best matching)."""
    d = scipy.spatial.distance.cdist(a, b)
    i, j = scipy.optimize.linear_sum_assignment(d)
    return float(d[i, j].max())


def recompute(run: dict) -> tuple[dict[str, str], set[str], dict]:
    """The conditions and the flags from the arrays alone (once per run)."""
    if "recomputed" not in run:
        run["recomputed"] = _recompute(run)
    return run["recomputed"]


def _recompute(run: dict) -> tuple[dict[str, str], set[str], dict]:
    tl, p, group_of, z, v = run["tl"], run["p"], run["group_of"], run["z"], run["v"]
    z_d_rows = tl.z_d
    z_d = np.concatenate([z_d_rows, z_d_rows[-1:]])  # z^d after the last row: held (no morph ends there)
    t = np.append(tl.t, tl.t[-1] + p["control_period"])
    found: set[str] = set()
    mix = mixup(run, z, z_d)
    dist, _ = claims.closest_pairs(z)
    conditions = {
        "m": "holds" if mix.max() < p["epsilon"] else "violated",
        "c": "holds" if dist.min() >= 2 * p["robot_radius"] else "violated",
    }
    holds, final, peak = claims.tracking_holds(t, z, z_d, settle_time=run["doc"].get("settle_time", 20.0),
                                               tolerance=claims.tracking_tolerance(run["doc"], p))  # fmt: skip
    conditions["t"] = "holds" if holds else "violated"
    found |= {name for name, key in (("(6)", "m"), ("(7)", "c"), ("(8)", "t")) if conditions[key] == "violated"}
    # A3: a robot whose desired velocity is not zero (its path or its morph) interacts with another group
    # (inside R_safe or the velocity cone; a pair of one group inside R_safe is A5's, its desired pair A4's).
    v_d_rows = tl.pair("vxd", "vyd")
    v_d = np.concatenate([v_d_rows, v_d_rows[-1:] * 0])
    moving = np.hypot(v_d[..., 0], v_d[..., 1]) > 1e-9
    for k in np.flatnonzero(moving.any(axis=1)):
        cone = claims.cone_active(z[k], v[k], group_of, p["safe_radius"], p["sense_radius"])
        near = scipy.spatial.cKDTree(z[k]).query_pairs(p["safe_radius"], output_type="ndarray").reshape(-1, 2)
        near = near[group_of[near[:, 0]] != group_of[near[:, 1]]]
        pairs = np.concatenate([cone.reshape(-1, 2), near])
        if len(pairs) and moving[k, pairs.ravel()].any():
            found.add("A3")
            break
    # A4: two robots of a group within R_safe in the desired formation, at any row.
    r_safe = p["safe_radius"]
    a4 = [(k, pair) for k, zk in enumerate(z_d_rows) for pair in claims.same_group_within(zk, group_of, r_safe)]
    if a4:
        found.add("A4")
    if any(len(claims.same_group_within(zk, group_of, p["safe_radius"])) for zk in z):
        found.add("A5")
    settle = run["doc"].get("settle_time", 20.0)
    for k in np.flatnonzero(t >= t[-1] - settle - 1e-9):
        near = scipy.spatial.cKDTree(z[k]).query_pairs(p["safe_radius"], output_type="ndarray")
        if len(near) or len(claims.cone_active(z[k], v[k], group_of, p["safe_radius"], p["sense_radius"])):
            found.add("A6")
            break
    # Pictures: each key's z^d at t_k is the key's shape at the path's point, and from t_k to the next
    # morph's start (the end for the last) every robot is within the tolerance of it, at every state.
    pictures = {}
    given = run["doc"].get("picture_tolerance")
    tolerance = float(given) if given is not None else PICTURE_FRACTION * p["safe_radius"]
    for gi, g in enumerate(run["doc"]["groups"]):
        members = np.flatnonzero(group_of == gi)
        targets = key_shapes(g, len(members))
        for k, key in enumerate(g["shapes"]):
            at = int(np.argmax(t >= key["time"] - 1e-9))
            wanted = z_d[at, members]
            assert same_set(wanted - wanted.mean(axis=0), targets[k]) < 1e-6, f"{g['name']} key {k}: not its shape"
            if not key.get("transit"):  # a pass-through's lanes are passed through while the path moves
                np.testing.assert_allclose(wanted.mean(axis=0), path_point(g, t[at]), atol=1e-9)
            if k == 0:
                first = wanted
                continue
            pairs = np.array(edges(g["graph"], len(members)))
            stretch = np.linalg.norm(wanted[pairs[:, 0]] - wanted[pairs[:, 1]], axis=1) / np.linalg.norm(
                first[pairs[:, 0]] - first[pairs[:, 1]], axis=1)  # fmt: skip
            if stretch.max() > STRETCH:  # the graph is fixed: a picture that pulls neighbours apart is warned of
                found.add("graph")
            end = g["shapes"][k + 1]["time"] - g["shapes"][k + 1]["morph"] if k + 1 < len(g["shapes"]) else t[-1]
            window = np.flatnonzero((t >= key["time"] - 1e-9) & (t <= end + 1e-9))
            error = np.linalg.norm(z[window][:, members] - z_d[window][:, members], axis=2).max(axis=1)
            pictures[g["name"], k] = float(error.max())
            if error.max() > tolerance:
                found.add("picture")
    return conditions, found, {"a4": a4, "pictures": pictures, "mix": mix, "final": final, "peak": peak}


def test_the_storyboard_presets_are_there():
    assert {"mass-game", "morph-breaks-a4"} <= set(STORYBOARD)
    assert PICTURE_FRACTION == PICTURE_FRACTION_OF_THE_MODEL


@pytest.mark.slow
@pytest.mark.parametrize("name", STORYBOARD)
def test_statement_at_10_hz_holds_on_the_timeline(name, run_files):
    run = run_files(name)
    said = STATEMENT.search(run["doc"]["description"])
    assert said, f"{name}: the description must state what a 10 Hz run shows"
    assert run["summary"]["stop"] is None and said["stop"] == "none"
    assert len(run["tl"].t) == round(run["doc"]["duration"] / run["p"]["control_period"])
    conditions, found, seen = recompute(run)
    assert conditions == {k: said[k] for k in "mct"}, (conditions, seen["final"], seen["peak"], seen["mix"].max())
    listed = set() if said["flags"] == "none" else {f.strip() for f in said["flags"].split(",")}
    assert found == listed, f"{name}: recomputed flags {sorted(found)}, the description lists {sorted(listed)}"
    if said["pictures"]:
        assert "picture" not in found and seen["pictures"]
    # The run's own checker agrees (a regression record of core.checks.dynamic, after the checks above).
    assert {f["check"] for f in run["summary"]["flags"]} == listed


@pytest.mark.slow
def test_mass_game_crosses_as_letters_in_lanes_spells_mass_and_forms_circles(run_files):
    run = run_files("mass-game")
    tl, doc, group_of, z, p = run["tl"], run["doc"], run["group_of"], run["z"], run["p"]
    groups = doc["groups"]
    sizes = np.bincount(group_of)
    pictures = [[k for k in g["shapes"] if not k.get("transit")] for g in groups]
    assert len(groups) >= 4 and sizes.min() >= 24 and all(len(shown) >= 3 for shown in pictures)
    # They cross as letters: the picture each group stands in when it sets off is a letter, and the crossing
    # is a pass-through (a transit key into lanes between that letter and the next picture).
    assert all("text" in shown[0] for shown in pictures)
    starts = np.array([g["start"] for g in groups])
    rows = sorted(range(len(groups)), key=lambda i: (-starts[i, 1], starts[i, 0]))
    assert "".join(pictures[i][0]["text"]["text"] for i in rows) == "GAME"
    for g, shown in zip(groups, pictures, strict=True):
        lanes = [k for k in g["shapes"] if k.get("transit")]
        assert lanes and all(shown[0]["time"] < k["time"] < shown[1]["time"] for k in lanes), g["name"]
    # The pairs cross: their legs intersect and their robots meet (within 1 m) on the way.
    legs = {g["name"]: (np.array(g["start"]), np.array(g["path"]["waypoints"][-1]["at"])) for g in groups}
    for a, b in (("red", "green"), ("blue", "orange")):
        assert segments_cross(*legs[a], *legs[b]), (a, b)
        ia, ib = (np.flatnonzero(group_of == [g["name"] for g in groups].index(n)) for n in (a, b))
        closest = min(scipy.spatial.distance.cdist(z[k, ia], z[k, ib]).min() for k in range(0, len(z), 5))
        assert 2 * p["robot_radius"] <= closest < 1.0, (a, b, closest)
    # Morphs only while the groups are more than R_sense apart (A3 by construction, not by luck).
    t = tl.t
    for g in groups:
        for key in g["shapes"][1:]:
            window = np.flatnonzero((t >= key["time"] - key["morph"]) & (t <= key["time"]))
            for k in window[::10]:
                mine = z[k, group_of == [x["name"] for x in groups].index(g["name"])]
                others = z[k, group_of != [x["name"] for x in groups].index(g["name"])]
                assert scipy.spatial.distance.cdist(mine, others).min() > p["sense_radius"]
    # The word: from left to right the groups' letters spell MASS, on the centre line, at the end.
    centres = np.array([z[-1, group_of == gi].mean(axis=0) for gi in range(len(groups))])
    letters = [next(k["text"]["text"] for k in reversed(g["shapes"]) if "text" in k) for g in groups]
    assert "".join(letters[i] for i in np.argsort(centres[:, 0])) == "MASS"
    assert np.abs(centres[:, 1]).max() < 0.05 and np.allclose(np.diff(np.sort(centres[:, 0])), 20.0, atol=0.1)
    # The program keeps its promise: every picture at its place on time and through its hold, with room to
    # spare, and the description says so.
    _, found, seen = recompute(run)
    assert STATEMENT.search(doc["description"])["pictures"], "mass-game's description must promise its pictures"
    assert "picture" not in found and "A3" not in found  # in lanes no collision term acts
    assert max(seen["pictures"].values()) < 0.5 * PICTURE_FRACTION * p["safe_radius"], seen["pictures"]


@pytest.mark.slow
def test_morph_breaks_a4_halfway_and_the_flag_says_when(run_files):
    run = run_files("morph-breaks-a4")
    tl, doc, p = run["tl"], run["doc"], run["p"]
    (group,) = doc["groups"]
    first, turned = (np.array(k["points"]) for k in group["shapes"])
    d = float(np.linalg.norm(np.diff(first, axis=0), axis=1).min())
    assert p["safe_radius"] < d < 1.3 * p["safe_radius"]
    cross = first[-1] - first[0]
    along = turned[-1] - turned[0]
    angle = np.degrees(np.arccos(np.dot(cross, along) / np.linalg.norm(cross) / np.linalg.norm(along)))
    assert angle == pytest.approx(80.0, abs=1e-4)  # the file keeps 6 decimals
    # From the desired positions: neighbours closest halfway through the morph, d cos 40 deg apart.
    start, end = group["shapes"][1]["time"] - group["shapes"][1]["morph"], group["shapes"][1]["time"]
    gaps = np.array([scipy.spatial.distance.pdist(zk).min() for zk in tl.z_d])
    k = int(np.argmin(gaps))
    assert tl.t[k] == pytest.approx((start + end) / 2, abs=1e-9)
    assert gaps[k] == pytest.approx(d * np.cos(np.radians(40.0)), rel=1e-5) and gaps[k] < p["safe_radius"]
    assert gaps[tl.t <= start].min() >= d - 1e-6 and gaps[tl.t >= end].min() >= d - 1e-6  # 6 decimals
    # The run's A4 flag names that time and that distance.
    (a4,) = [f for f in run["summary"]["flags"] if f["check"] == "A4"]
    assert a4["value"] == pytest.approx(gaps[k], rel=1e-6)
    assert "at t = 20.0 s" in a4["detail"] and a4["t_start"] < 20.0 < a4["t_end"]
