"""The motion predicted without interaction is the run's until groups interact; meetings and contacts."""

from __future__ import annotations

import numpy as np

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
