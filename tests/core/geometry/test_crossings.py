"""The motion predicted without interaction is the run's until groups interact; meetings and contacts."""

from __future__ import annotations

import numpy as np
import pytest

from core.geometry import crossings
from core.sim.stepper import simulate
from tests.core.studies import crossing_programs as programs
from tests.helpers import group, scenario

SQUARE = [[-0.5, -0.5], [0.5, -0.5], [-0.5, 0.5], [0.5, 0.5]]


def test_prediction_is_the_run_while_no_group_interacts():
    # Two groups far apart (30 m, beyond R_sense): nothing but the tracking loop acts, step paths and a smooth one.
    sc = scenario(
        [
            group("red", SQUARE, [0, 0], [20, 5], graph="ring"),
            group("blue", SQUARE, [0, 30], graph="ring", interpolation="smooth",
                  waypoints=[{"t": 0.0, "at": [0, 30]}, {"t": 20.0, "at": [-15, 40]}]),
        ],
        duration=40.0,
    )  # fmt: skip
    prediction = crossings.predict(sc)
    run = simulate(sc)
    try:
        assert len(run.nz_pairs) == 0 and len(run.nv_pairs) == 0
        worst = max(float(np.abs(prediction.positions(k) - run.z[k]).max()) for k in range(len(run.t)))
        assert worst < 1e-5
        # The step path's group (its robots' ZOH loop is the prediction's): to rounding.
        assert max(float(np.abs(prediction.positions(k)[:4] - run.z[k, :4]).max()) for k in range(len(run.t))) < 1e-9
        assert crossings.meetings(sc, prediction) == []
    finally:
        run.close()


def test_prediction_parts_from_the_run_at_the_first_interaction():
    sc = programs.letters(90.0, due=60.0)
    prediction = crossings.predict(sc)
    run = simulate(sc)
    try:
        first = min(int(run.nv_step.min()) if len(run.nv_step) else len(run.t),
                    int(run.nz_step.min()) if len(run.nz_step) else len(run.t))  # fmt: skip
        assert 0 < first < len(run.t)
        before = max(float(np.abs(prediction.positions(k) - run.z[k]).max()) for k in range(first + 1))
        assert before < 1e-4  # the interaction acts on the input of state `first`, seen in state first + 1
        (meeting,) = crossings.meetings(sc, prediction)
        c = meeting.contact
        # The first interaction the prediction sees is the run's.
        assert abs(c.t_interact - run.t[first]) < 1e-9
        assert c.closest < programs.R_SAFE and c.t_sense <= c.t_interact <= c.t_inside <= c.t_closest
    finally:
        run.close()


def test_contact_cone_is_the_line_of_relative_motion_passing_within_r_safe():
    t = np.array([0.0])
    one = np.zeros((1, 1, 2))

    def seen(offset, velocity):
        zb = np.array(offset, dtype=float).reshape(1, 1, 2)
        va = np.array(velocity, dtype=float).reshape(1, 1, 2)
        return crossings.contact(one, zb, va, one, t, safe_radius=0.36, sense_radius=10.0,
                                 rows_a=np.array([0]), rows_b=np.array([1]))  # fmt: skip

    assert seen([5.0, 0.35], [1.0, 0.0]).interacts  # passes 0.35 m from it: inside the cone
    assert not seen([5.0, 0.37], [1.0, 0.0]).interacts  # 0.37 m: outside
    assert not seen([-5.0, 0.1], [1.0, 0.0]).interacts  # moving away
    assert not seen([11.0, 0.0], [1.0, 0.0]).meets  # beyond R_sense
    assert seen([0.3, 0.0], [0.0, 0.0]).interacts  # inside R_safe, at rest
    assert not seen([5.0, 0.0], [1e-6, 0.0]).interacts  # at rest (relative speed below the tolerance)


def test_desired_series_is_the_path_evaluated_time_by_time():
    from core.model.desired_path import DesiredPath

    rng = np.random.default_rng(3)
    t = np.arange(0.0, 40.0, 0.1)
    for interpolation in ("step", "smooth"):
        times = np.sort(rng.uniform(2.0, 35.0, size=5))
        path = DesiredPath(interpolation=interpolation, times=times, points=rng.normal(size=(5, 2)) * 5)
        series = crossings.desired_series(path, t)
        for k, x in enumerate(t):
            for got, want in zip((s[k] for s in series), path.evaluate(float(x)), strict=True):
                assert np.allclose(got, want, rtol=1e-12, atol=1e-12)  # the same formulas, to rounding


def _row_of_groups(n: int, spacing: float):
    from core.files import scenario_file

    groups = [{"name": f"g{k}", "formation": [[0.0, 0.0], [0.3, 0.0]], "graph": "path", "start": [spacing * k, 0.0],
               "path": {"waypoints": [{"t": 0, "at": [spacing * k, 0.0]}]}} for k in range(n)]  # fmt: skip
    return scenario_file.scenario_from_data({"format": "massgame.scenario/1", "name": "row", "duration": 10.0,
                                             "groups": groups})  # fmt: skip


@pytest.mark.parametrize("name", ["mass-game", "stadium-showcase", "three-through-one-point", "simulation1"])
def test_the_pairs_found_at_once_are_the_pairs_found_one_by_one(name):
    """``window_pairs`` (all pairs of groups at once) finds exactly the pairs and samples that comparing every
    pair of groups' circles, one pair at a time, finds."""
    from core.files import scenario_file

    sc = scenario_file.load_scenario(f"scenarios/{name}.json")
    prediction = crossings.predict(sc)
    reach = sc.params.sense_radius
    one_by_one = {}
    for a in range(len(sc.groups)):
        for b in range(a + 1, len(sc.groups)):
            samples = crossings._window_samples(prediction, a, b, reach)
            if len(samples):
                one_by_one[(a, b)] = samples
    at_once = crossings.window_pairs(prediction, reach)
    assert at_once.keys() == one_by_one.keys() and one_by_one
    for pair, samples in one_by_one.items():
        np.testing.assert_array_equal(at_once[pair], samples)


def test_too_many_pairs_near_each_other_are_refused_early():
    sc = _row_of_groups(400, 0.5)  # every group within R_sense of dozens of others
    prediction = crossings.predict(sc)
    with pytest.raises(ValueError, match="more than 1000 pairs of groups come within"):
        crossings.window_pairs(prediction, sc.params.sense_radius, max_pairs=1000)
    assert len(crossings.window_pairs(prediction, sc.params.sense_radius)) > 1000
