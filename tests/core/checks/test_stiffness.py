"""Stiffness known before the run (issue 22): a graph too stiff for the control period is flagged from
the graph and the gains alone, and the default graph does not fail on its own.

The prediction is recomputed here from first principles (the Laplacian's largest eigenvalue from the
edge list, the linearised mode's one-period ZOH map written out) and confirmed by runs: the flagged
program stops at a formation barrier, the one with the default graph does not."""

from __future__ import annotations

import copy
import dataclasses
import subprocess
import sys

import numpy as np
import pytest
import scipy.spatial
from hypothesis import given, settings
from hypothesis import strategies as st

from core.checks import static, stiffness
from core.files import scenario_file
from core.model import graphs
from core.sim import stepper


def circle_program(graph=None, m=40, goal=(10.0, 0.0), duration=20.0, **params):
    group = {"name": "ring", "shapes": [{"time": 0.0, "morph": 0.0, "template": {"kind": "circle", "count": m,
             "spacing": 0.6}}], "start": [0.0, 0.0],
             "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": list(goal)}]}}  # fmt: skip
    if graph is not None:
        group["graph"] = graph
    doc = {"format": "massgame.scenario/2", "name": "circle", "duration": duration, "groups": [group]}
    if params:
        doc["params"] = params
    return scenario_file.scenario_from_data(copy.deepcopy(doc))


def growth_from_first_principles(edges, m, p) -> tuple[float, float]:
    """(lambda_max, the spectral radius of one ZOH period's map of that Laplacian mode)."""
    lap = np.zeros((m, m))
    for a, b in edges:
        lap[a, b] = lap[b, a] = -1.0
    lap[np.diag_indices(m)] = -lap.sum(axis=1)
    lam = float(np.linalg.eigvalsh(lap).max())
    a = p.c1z * np.pi / (2 * p.epsilon) * lam**2 + p.c3z  # position: c1z L Dsc, Dsc ~ (pi / 2 eps) L e
    b = p.c1v * lam + p.c3v  # velocity: c1v L v
    ts = p.control_period
    step = np.array([[1 - a * ts**2 / 2, ts - b * ts**2 / 2], [-a * ts, 1 - b * ts]])  # z += Ts v + Ts^2/2 u
    return lam, float(np.abs(np.linalg.eigvals(step)).max())


def test_a_delaunay_circle_is_flagged_before_the_run_and_the_run_stops_as_predicted():
    sc = circle_program("delaunay")
    edges = sc.groups[0].edges
    degree = np.bincount(edges.ravel(), minlength=40)
    assert degree.max() == 39  # Qhull's fan on co-circular points
    lam, rho = growth_from_first_principles(edges.tolist(), 40, sc.params)
    assert lam == pytest.approx(40.0) and rho > 3.0
    (flag,) = [f for f in static.static_checks(sc) if f.check == "stiffness"]
    hub = f"ring/{int(np.argmax(degree))}"
    assert flag.severity == "violation" and flag.robots[0] == hub and flag.value == pytest.approx(rho, rel=1e-9)
    assert "group 'ring'" in flag.detail and "(degree 39)" in flag.detail
    predicted = stiffness.time_to_eps(rho, sc.params, stiffness.ROUNDING_M)
    run = stepper.simulate(sc)
    assert run.stop is not None and run.stop.condition == "formation"
    assert run.stop.t == pytest.approx(predicted, rel=0.1)  # calibrated: bench/stiffness.py


def test_the_default_graph_of_the_same_circle_keeps_its_formation():
    sc = circle_program()  # graph omitted
    assert sc.groups[0].graph == "mesh"
    edges = sc.groups[0].edges
    lam, rho = growth_from_first_principles(edges.tolist(), 40, sc.params)
    assert np.bincount(edges.ravel()).max() <= graphs.MESH_MAX_DEGREE and rho < 1.0
    assert not [f for f in static.static_checks(sc) if f.check == "stiffness"]
    run = stepper.simulate(sc)
    assert run.completed and run.mixup.max() < sc.params.epsilon


def test_a_shorter_control_period_or_a_smaller_c1v_is_what_the_flag_says_and_it_is_right():
    assert not [f for f in static.static_checks(circle_program("delaunay", control_period=0.04))
                if f.check == "stiffness"]  # fmt: skip
    flag = next(f for f in static.static_checks(circle_program("delaunay")) if f.check == "stiffness")
    bound = float(flag.detail.split("Stable up to an eigenvalue of ")[1].split()[0])
    p = circle_program("delaunay").params
    # b Ts < 2 at the bound: (c1v lam + c3v) Ts = 2 (the other Jury condition holds there).
    assert bound == pytest.approx((2 / p.control_period - p.c3v) / p.c1v, rel=1e-3)


def test_orca_has_no_formation_term_to_be_stiff():
    sc = circle_program("delaunay")
    assert not stiffness.check_stiffness(dataclasses.replace(sc, controller="orca"))


def test_massgame_check_is_no_longer_all_clear_on_the_stiff_circle(tmp_path):
    path = tmp_path / "circle.json"
    path.write_text(scenario_file.dumps(circle_program("delaunay")))
    out = subprocess.run([sys.executable, "-m", "app.cli", "check", str(path)], capture_output=True, text=True)
    assert out.returncode == 1 and "stiffness" in out.stdout and "all clear" not in out.stdout


def test_a_picture_that_stretches_the_graph_is_warned():
    line = [[0.6 * j, 0.0] for j in range(8)]
    swapped = [[0.6 * j, 3.0 * (j % 2)] for j in range(8)]  # neighbours 0.6 m apart end 3.06 m apart
    group = {"name": "a", "graph": "path", "start": [0.0, 0.0], "path": {"waypoints": [{"t": 0.0, "at": [0, 0]}]},
             "shapes": [{"time": 0, "morph": 0, "points": line}, {"time": 20, "morph": 10, "points": swapped}]}
    sc = scenario_file.scenario_from_data({"format": "massgame.scenario/2", "name": "s", "duration": 30.0,
                                           "groups": [group]})  # fmt: skip
    (flag,) = [f for f in static.static_checks(sc) if f.check == "graph"]
    assert flag.severity == "warning" and "in shape 1 (t = 20.0 s) 7 of its 7 graph edges" in flag.detail
    assert flag.value == pytest.approx(np.hypot(0.6, 3.0) / 0.6)


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=3, max_value=120), st.integers(min_value=0, max_value=2**32 - 1))
def test_the_mesh_is_connected_short_and_of_bounded_degree(m, seed):
    rng = np.random.default_rng(seed)
    points = rng.uniform(0.0, np.sqrt(m) * 1.2, size=(m, 2))
    edges = graphs.build_edges("mesh", points)
    assert graphs.component_count(m, edges) == 1
    assert np.bincount(edges.ravel(), minlength=m).max() <= graphs.MESH_MAX_DEGREE
    delaunay = {tuple(e) for e in graphs.build_edges("delaunay", points).tolist()}
    assert {tuple(e) for e in edges.tolist()} <= delaunay
    # Every edge is short, or one of the minimum spanning tree's (what keeps the graph connected).
    tree = scipy.sparse.csgraph.minimum_spanning_tree(scipy.spatial.distance_matrix(points, points)).tocoo()
    tree_edges = {tuple(sorted(e)) for e in zip(tree.row.tolist(), tree.col.tolist(), strict=True)}
    nearest = np.sort(scipy.spatial.distance_matrix(points, points), axis=1)[:, 1]
    for a, b in edges.tolist():
        length = np.linalg.norm(points[a] - points[b])
        assert length <= graphs.MESH_LONG_EDGE * min(nearest[a], nearest[b]) + 1e-12 or (a, b) in tree_edges
