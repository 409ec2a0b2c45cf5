"""A picture stands where and when the program says (issue 22): picture k of a group holds when, at t_k
and through its hold (to the next morph's start or the run's end), every robot is within
``picture_tolerance`` (default 0.25 R_safe) of its absolute place zbar^d(t) + P_k[j].

The places are recomputed here from the file alone: the path's waypoints (a step path's point, or the
quintic blend written out below), the shapes' points, and the robots' slots by the same rule the notes
give (min sum of squared distances, solved here with scipy); the distances from the run's positions."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import scipy.optimize

import core
from core.checks import conditions, dynamic, summary
from core.files import scenario_file
from core.model.scenario import Swarm
from core.sim import stepper

GRID = [[float(x), float(y)] for y in (-0.5, 0.5) for x in (-1.5, -0.5, 0.5, 1.5)]  # 2 x 4, 1 m apart
RING = [[1.3 * np.cos(a), 1.3 * np.sin(a)] for a in np.linspace(0.0, 2 * np.pi, 8, endpoint=False)]
FIELDS = ("group", "key", "time", "tolerance_m", "holds", "worst_m", "worst_hold_m", "stood_at", "late_s")


def program(waypoints, *, interpolation="step", duration=100.0, due=60.0, morph=20.0, more_keys=(), **extra):
    """One group of 8: a 2 x 4 grid at t = 0, a ring due at ``due`` after a morph of ``morph`` s."""
    keys = [{"time": 0.0, "morph": 0.0, "points": GRID}, {"time": due, "morph": morph, "points": RING}, *more_keys]
    group = {"name": "g", "graph": "path", "shapes": keys, "start": [0.0, 0.0],
             "path": {"interpolation": interpolation, "waypoints": waypoints}}  # fmt: skip
    doc = {"format": "massgame.scenario/2", "name": "pictures", "duration": duration, "groups": [group], **extra}
    return doc, scenario_file.scenario_from_data(copy.deepcopy(doc))


def path_point(doc, t: float) -> np.ndarray:
    """zbar^d(t) from the file: a step path holds the last waypoint at or before t; a smooth one
    blends consecutive waypoints with s = 10 u^3 - 15 u^4 + 6 u^5."""
    path = doc["groups"][0]["path"]
    times = [w["t"] for w in path["waypoints"]]
    points = [np.array(w["at"], dtype=float) for w in path["waypoints"]]
    k = max([i for i, ti in enumerate(times) if ti <= t], default=0)
    if path["interpolation"] == "step" or k == len(times) - 1 or t < times[0]:
        return points[k]
    u = (t - times[k]) / (times[k + 1] - times[k])
    return points[k] + (points[k + 1] - points[k]) * (10 * u**3 - 15 * u**4 + 6 * u**5)


def slots(doc) -> list[np.ndarray]:
    """P_0, P_1, ...: each key's points in robot order (each robot's slot chosen from the previous key's)."""
    out = [np.array(doc["groups"][0]["shapes"][0]["points"], dtype=float)]
    for key in doc["groups"][0]["shapes"][1:]:
        shape = np.array(key["points"], dtype=float)
        cost = ((out[-1][:, None, :] - shape[None]) ** 2).sum(axis=2)
        rows, cols = scipy.optimize.linear_sum_assignment(cost)
        out.append(shape[cols[np.argsort(rows)]])
    return out


def farthest_from_places(doc, run, k: int, t0: float, t1: float):
    """(times, the farthest robot's distance from its place zbar^d(t) + P_k[j]) over [t0, t1]."""
    places = slots(doc)[k]
    inside = np.flatnonzero((run.t >= t0 - 1e-9) & (run.t <= t1 + 1e-9))
    far = [np.linalg.norm(run.z[i] - (path_point(doc, run.t[i]) + places), axis=1).max() for i in inside]
    return run.t[inside], np.array(far)


def entry(run) -> dict:
    (found,) = summary.summarize(run)["pictures"]
    assert tuple(found) == FIELDS  # exactly the fields the issue names
    return found


def test_a_smooth_path_with_feed_forward_stands_on_time():
    doc, sc = program([{"t": 0.0, "at": [0.0, 0.0]}, {"t": 50.0, "at": [30.0, 0.0]}], interpolation="smooth")
    run = stepper.simulate(sc)
    t, far = farthest_from_places(doc, run, 1, 60.0, 100.0)
    assert far.max() < 0.25 * 0.36  # independent: every robot at its place from t_k to the end
    found = entry(run)
    assert found["holds"] is True and found["stood_at"] == 60.0 and found["late_s"] == 0.0
    assert (found["group"], found["key"], found["time"]) == ("g", 1, 60.0)
    assert found["worst_m"] == pytest.approx(far[0], abs=1e-9)
    assert found["worst_hold_m"] == pytest.approx(far.max(), abs=1e-9)
    assert not [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]


def test_a_30_m_step_with_table_1_gains_stands_late_and_says_by_how_much():
    doc, sc = program([{"t": 0.0, "at": [30.0, 0.0]}], duration=300.0)
    run = stepper.simulate(sc)
    t, far = farthest_from_places(doc, run, 1, 60.0, 300.0)
    stood = float(t[np.argmax(far <= 0.09)])  # independent: the first state it stands
    assert far[0] > 5.0 and 120.0 < stood < 280.0
    found = entry(run)
    assert found["holds"] is False and found["worst_m"] == pytest.approx(far[0], abs=1e-9)
    assert found["stood_at"] == stood and found["late_s"] == pytest.approx(stood - 60.0)
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]
    assert f"stands late by {stood - 60.0:g} s" in flag.detail and f"{far[0]:.4g} m from its place" in flag.detail
    assert flag.severity == "violation" and flag.t_start == 60.0
    # The shape about the group's own centre is another measure: it is nearly made at t_k, 6 m away.
    k = int(np.argmax(run.t >= 60.0 - 1e-9))
    assert conditions.shape_error(run.z[k], slots(doc)[1]) < 0.25 * 0.36 < far[0]


def test_a_late_transit_key_is_a_warning_and_leaves_the_pictures_verdict_alone():
    """A key a pass-through inserts (``"transit": true``) is judged like a picture, but only warns."""
    doc, sc = program([{"t": 0.0, "at": [30.0, 0.0]}], duration=300.0)
    doc["groups"][0]["shapes"][1]["transit"] = True
    sc = scenario_file.scenario_from_data(copy.deepcopy(doc))
    run = stepper.simulate(sc)
    t, far = farthest_from_places(doc, run, 1, 60.0, 300.0)
    assert far[0] > 5.0  # independent: late, as the same key without "transit" above
    s = summary.summarize(run)
    (found,) = s["pictures"]
    assert found["holds"] is False and found["transit"] is True
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]
    assert flag.severity == "warning" and "transit key 1" in flag.detail
    assert conditions.verdicts(s).pictures is True
    doc["groups"][0]["shapes"][1]["transit"] = False  # the same key as a picture: a violation, the verdict fails
    run = stepper.simulate(scenario_file.scenario_from_data(copy.deepcopy(doc)))
    assert conditions.verdicts(summary.summarize(run)).pictures is False


def test_a_picture_never_reached_is_missed():
    doc, sc = program([{"t": 0.0, "at": [30.0, 0.0]}], duration=100.0)
    run = stepper.simulate(sc)
    _, far = farthest_from_places(doc, run, 1, 60.0, 100.0)
    assert far.min() > 0.09
    found = entry(run)
    assert found["holds"] is False and found["stood_at"] is None and found["late_s"] is None
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]
    assert "is missed" in flag.detail and f"at best (t = 100.0 s) a robot is {far.min():.4g} m" in flag.detail


def test_a_picture_that_leaves_its_place_during_its_hold_does_not_hold():
    # Fast tracking stands on time; a waypoint during the hold moves the group 2 m: the picture breaks.
    waypoints = [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 70.0, "at": [2.0, 0.0]}]
    doc, sc = program(waypoints, duration=90.0, params={"c3z": 1.0, "c3v": 2.0})
    run = stepper.simulate(sc)
    t, far = farthest_from_places(doc, run, 1, 60.0, 90.0)
    assert far[0] < 0.09 and far.max() > 1.0
    found = entry(run)
    assert found["holds"] is False and found["late_s"] == 0.0 and found["worst_hold_m"] == pytest.approx(far.max())
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]
    assert "stands on time but leaves its place during the hold: at t = 70.0 s" in flag.detail


def test_the_hold_ends_where_the_next_morph_starts_and_each_key_has_its_entry():
    later = {"time": 90.0, "morph": 10.0, "points": GRID}
    doc, sc = program([{"t": 0.0, "at": [0.0, 0.0]}, {"t": 82.0, "at": [2.0, 0.0]}], duration=100.0,
                      more_keys=[later], params={"c3z": 1.0, "c3v": 2.0})  # fmt: skip
    run = stepper.simulate(sc)
    first, second = summary.summarize(run)["pictures"]
    # The move at 82 s lies after the ring's hold (60 to 80 s, the next morph's start): the ring holds.
    assert (first["key"], first["holds"], second["key"], second["time"]) == (1, True, 2, 90.0)
    _, far = farthest_from_places(doc, run, 1, 60.0, 80.0)
    assert first["worst_hold_m"] == pytest.approx(far.max())


def test_the_tolerance_is_the_files_and_defaults_to_a_quarter_of_r_safe():
    waypoints = [{"t": 0.0, "at": [30.0, 0.0]}]
    _, sc = program(waypoints, duration=300.0)
    assert sc.picture_tolerance is None and sc.picture_tolerance_m == pytest.approx(0.09)
    doc, loose = program(waypoints, duration=300.0, picture_tolerance=7.0)
    found = entry(stepper.simulate(loose))
    assert found["tolerance_m"] == 7.0 and found["holds"] is True and found["late_s"] == 0.0
    assert json.loads(core.dumps(loose))["picture_tolerance"] == 7.0


def test_a_picture_due_after_the_run_ends_is_a_warning():
    _, sc = program([{"t": 0.0, "at": [0.0, 0.0]}], duration=30.0)
    run = stepper.simulate(sc)
    found = entry(run)
    assert found["holds"] is False and found["worst_m"] is None and found["stood_at"] is None
    (flag,) = [f for f in dynamic.dynamic_checks(run) if f.check == "picture"]
    assert flag.severity == "warning" and "due after the end of the run" in flag.detail


def test_a_closed_hold_is_flagged_while_the_run_goes_on():
    # The designer shows flags as the states come: a picture that broke is flagged once its hold is over.
    waypoints = [{"t": 0.0, "at": [0.0, 0.0]}, {"t": 70.0, "at": [2.0, 0.0]}]
    later = {"time": 95.0, "morph": 10.0, "points": GRID}
    _, sc = program(waypoints, duration=100.0, more_keys=[later], params={"c3z": 1.0, "c3v": 2.0})
    live = dynamic.RunChecker(sc, Swarm.from_scenario(sc))
    first_flagged = []

    def feed(info):
        live.add_state(info.k, info.t, z=info.z, v=info.v, z_d=info.z_d, v_d=info.v_d, mix=info.output.mixup,
                       nz_pairs=info.output.nz_pairs, nv_pairs=info.output.nv_active_pairs,
                       min_distance=info.measurement.min_distance, min_pair=info.measurement.min_pair)  # fmt: skip
        if not first_flagged and [f for f in live.flags_so_far() if f.check == "picture"]:
            first_flagged.append(info.t)

    stepper.simulate(sc, on_step=feed)
    assert first_flagged and 85.0 < first_flagged[0] < 85.2  # the ring's hold ends at 85 s, the next morph's start
