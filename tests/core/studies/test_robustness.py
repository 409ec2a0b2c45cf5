"""Robustness studies (core/studies/robustness.py): the Wilson interval, the study's summary and figures."""

from __future__ import annotations

import pytest
import scipy.stats

from core.studies.robustness import wilson_interval


@pytest.mark.parametrize(
    "successes, trials, low, high",
    # Newcombe (1998), Statistics in Medicine 17: 857-872, Table I, method 3 (Wilson score, no correction).
    [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)],
)
def test_wilson_interval_matches_published_values(successes, trials, low, high):
    got = wilson_interval(successes, trials)
    assert got == pytest.approx((low, high), abs=5e-5)


@pytest.mark.parametrize("trials", [1, 6, 20, 100])
def test_wilson_interval_matches_scipy_on_every_count(trials):
    for successes in range(trials + 1):
        ci = scipy.stats.binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
        assert wilson_interval(successes, trials) == pytest.approx((ci.low, ci.high), abs=1e-12)


def test_wilson_interval_edges():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    low, high = wilson_interval(6, 6)
    assert high == 1.0 and low == pytest.approx(0.6097, abs=1e-4)
    with pytest.raises(ValueError, match="successes"):
        wilson_interval(7, 6)


def test_run_study_in_process_and_in_a_pool_agree():
    from core.control.perception import Perturbation
    from core.studies.robustness import run_study
    from tests.helpers import TRIANGLE, group, scenario

    sc = scenario([group("a", TRIANGLE, [0.0, 0.0], [1.0, 1.0]), group("b", TRIANGLE, [3.0, 0.0])], duration=5.0)
    p = Perturbation(placement=0.004, actuation=0.01)
    alone, rows_alone = run_study(sc, p, runs=3, seed=2)
    pooled, rows_pooled = run_study(sc, p, runs=3, seed=2, workers=2)
    assert alone == pooled and alone["runs"] == 3

    def strip(rows):
        return sorted(({k: v for k, v in r.items() if k != "wall_s"} for r in rows), key=lambda r: r["run"])

    assert strip(rows_alone) == strip(rows_pooled)
