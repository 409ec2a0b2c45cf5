"""The perceiving controller (core/control/perception.py) on a storyboard (format 2): each robot's formation terms use
sigma(t) and sigmadot(t), which every robot knows (the choreography, not sensed, never delayed)."""

from __future__ import annotations

import numpy as np
import pytest

from core.checks.summary import summarize
from core.control.controller import CrossingController
from core.control.law import Plan
from core.control.perception import PerceivingController, Perturbation, Streams
from core.files import scenario_file
from core.geometry.desired import DesiredTrajectory
from core.geometry.storyboard import Formation
from core.model.scenario import Swarm
from core.sim import stepper
from core.studies.robustness import simulate_one
from tests.helpers import TRIANGLE, random_state

WIDE = [[-0.5, -0.3], [0.5, -0.3], [0.0, 0.55]]
TURNED = [[0.2, -0.35], [0.25, 0.3], [-0.35, 0.0]]


def _group(name, shapes, start, goal, graph="complete", **extra):
    return {
        "name": name,
        "shapes": shapes,
        "graph": graph,
        "start": list(map(float, start)),
        "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": list(map(float, goal))}]},
        **extra,
    }


def program(duration=8.0, params=None, groups=None):
    """Two triangles that pass each other while both morph (a: t 1-4 s, b: t 2-6 s)."""
    if groups is None:
        groups = [
            _group("a", [{"time": 0, "morph": 0, "points": TRIANGLE}, {"time": 4, "morph": 3, "points": WIDE}],
                   [0.0, 0.0], [2.0, 1.6]),
            _group("b", [{"time": 0, "morph": 0, "points": TRIANGLE}, {"time": 6, "morph": 4, "points": TURNED}],
                   [2.0, 0.0], [0.0, 1.6]),
        ]  # fmt: skip
    doc = {"format": "massgame.scenario/2", "name": "morphing crossing", "duration": duration, "groups": groups,
           "params": {"sense_radius": 2.0, **(params or {})}}  # fmt: skip
    return scenario_file.scenario_from_data(doc)


def test_the_per_robot_kernel_is_the_central_controller_on_a_morphing_state():
    """Mid-morph (sigma != S_0, sigmadot != 0), the per-observer kernel with nothing perturbed gives
    the central controller's input with sigma(t) and sigmadot(t), row by row, to rounding."""
    rng = np.random.default_rng(8)
    sc = program(params={"epsilon": 100.0})
    swarm = Swarm.from_scenario(sc)
    controller = CrossingController(sc.params, swarm)
    desired = DesiredTrajectory(sc, swarm)
    for trial, t in enumerate((2.5, 3.0, 3.7)):
        sigma, sigma_dot, _ = desired.formation(t)
        assert np.abs(sigma - swarm.sigma).max() > 0.05 and np.abs(sigma_dot).max() > 0.02, "a morph is under way"
        z_d, v_d, u_d = desired(t)
        for _ in range(200):  # a state with pairs inside R_safe and in the velocity cone
            z, v = random_state(rng, swarm.n_robots, spread=0.8, min_gap=0.27)
            expected = controller(z, v, z_d, v_d, u_d, sigma=sigma, sigma_dot=sigma_dot)
            if len(expected.nz_pairs) and len(expected.nv_active_pairs):
                break
        assert len(expected.nz_pairs) and len(expected.nv_active_pairs), "the state exercises both collision terms"
        got = PerceivingController(sc, Perturbation(), Streams.of(0, trial)).control(z, v, Plan.at(desired, t))
        np.testing.assert_allclose(got.u, expected.u, rtol=1e-11, atol=1e-14)
        np.testing.assert_allclose(got.terms["formation"], expected.terms["formation"], rtol=1e-11, atol=1e-14)
        np.testing.assert_array_equal(got.mixup, expected.mixup)
        np.testing.assert_array_equal(got.mixup_rate, expected.mixup_rate)
        # The constant S_0 would be another input: the test sees the difference.
        fixed = controller(z, v, z_d, v_d, u_d)
        assert np.abs(fixed.u - got.u).max() > 1e-4


def test_zero_perturbation_on_a_storyboard_is_the_exact_run_bit_for_bit():
    sc = program()
    exact = stepper.simulate(sc)
    assert exact.completed and exact.stop is None
    for index in (0, 2):
        placed, run, perception = simulate_one(sc, Perturbation(), seed=4, index=index, record=None)
        assert perception is None and placed is sc
        for name in ("z", "v", "u", "z_d", "v_d", "u_d"):
            np.testing.assert_array_equal(getattr(run, name), getattr(exact, name))
        assert summarize(run) == summarize(exact)


def test_an_unperturbed_perception_follows_the_exact_run_through_the_morphs():
    """The perception hook with nothing perturbed (every robot computing eq. 57 itself) runs the same
    morphing program as the central controller, to rounding, and is judged the same."""
    sc = program()
    exact = stepper.simulate(sc)
    run = stepper.simulate(sc, perception=PerceivingController(sc, Perturbation(), Streams.of(0, 0)))
    assert run.completed and run.stop is None
    np.testing.assert_allclose(run.z, exact.z, rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.u, exact.u, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(run.z_d, exact.z_d)
    np.testing.assert_allclose(run.mixup, exact.mixup, rtol=0, atol=1e-10)
    a, b = summarize(run)["conditions"], summarize(exact)["conditions"]
    assert a["mixup"]["holds"] and a["min_distance"]["holds"]
    assert [a[c]["holds"] for c in a] == [b[c]["holds"] for c in b]


def _dsc(mix, eps):
    angle = np.pi / (2 * eps) * mix
    return np.sin(angle) / np.cos(angle) ** 2


@pytest.mark.parametrize("k", [1, 3])
def test_a_delay_on_a_morph_feeds_old_states_and_dsc_but_sigma_now(k):
    """Robots a and a' (group A, a line that stretches and turns over t 0.5-1.8 s), b (group B) inside
    R_safe of a; c2v = 1e-300 so the input is written out by hand from the recorded states: a sees a'
    and b as they were k periods ago, against sigma(t) and sigmadot(t) NOW, and receives the D^sc a'
    computed k periods ago (from a as it was 2k periods ago, against sigma then)."""
    line = [[0.0, 0.0], [0.5, 0.0]]
    turned = [[0.0, 0.0], [0.53, 0.08]]
    sc = program(
        duration=2.0, params={"c2v": 1e-300},
        groups=[
            _group("A", [{"time": 0, "morph": 0, "points": line}, {"time": 1.8, "morph": 1.3, "points": turned}],
                   [0.0, 0.0], [0.4, 0.3], graph="path",
                   initial_positions=[[0.0, 0.0], [0.52, 0.01]], initial_velocities=[[0.02, 0.05], [-0.03, 0.0]]),
            _group("B", [{"time": 0, "morph": 0, "points": [[0.0, 0.0]]}], [-0.1, 0.3], [-0.6, 0.3],
                   initial_positions=[[-0.1, 0.3]], initial_velocities=[[-0.01, 0.02]]),
        ],
    )  # fmt: skip
    p = sc.params
    _, run, _ = simulate_one(sc, Perturbation(delay=k), 0, 0, record=None)
    assert run.completed, run.stop
    swarm = Swarm.from_scenario(sc)
    formation = Formation(sc, swarm)
    desired = DesiredTrajectory(sc, swarm)
    ts = p.control_period
    z, v = run.z, run.v

    def expected_a(step, lag, sigma_lag=0):
        """a's input at ``step``: others seen ``lag`` periods old, the choreography ``sigma_lag`` periods old."""
        old, older = max(step - lag, 0), max(step - 2 * lag, 0)
        sig, sig_dot, _ = formation(max(step - sigma_lag, 0) * ts)
        sig_then, _, _ = formation(max(old - sigma_lag, 0) * ts)
        mix_a = (z[step, 0] - sig[0]) - (z[old, 1] - sig[1])
        mix_a1_then = (z[old, 1] - sig_then[1]) - (z[older, 0] - sig_then[0])
        u = -p.c1z * (_dsc(mix_a, p.epsilon) - _dsc(mix_a1_then, p.epsilon))
        u = u - p.c1v * ((v[step, 0] - sig_dot[0]) - (v[old, 1] - sig_dot[1]))
        for other in (1, 2):
            gap = z[step, 0] - z[old, other]
            dist = np.hypot(*gap)
            if dist < p.safe_radius:
                c = (p.safe_radius**2 - dist**2) / (dist**2 - p.collision_distance**2) ** 3
                u = u + p.c2z * c * gap
        z_d, v_d, u_d = desired(step * ts)
        return u - p.c3z * (z[step, 0] - z_d[0]) - p.c3v * (v[step, 0] - v_d[0]) + u_d[0]

    assert np.hypot(*(z[2 * k, 0] - z[k, 2])) < p.safe_radius, "b is inside a's R_safe as a sees it"
    for step in (2 * k, 8, 11, 15):  # t = 0.8, 1.1, 1.5 s: mid-morph (sigmadot != 0)
        mid_morph = formation.moving(step * ts)
        assert mid_morph or step == 2 * k
        np.testing.assert_allclose(run.u[step, 0], expected_a(step, k), rtol=1e-12, atol=1e-16)
        # Not the same formula with the current states, nor (mid-morph) with a delayed choreography.
        for wrong in [{"lag": 0}] + ([{"lag": k, "sigma_lag": k}] if mid_morph else []):
            with pytest.raises(AssertionError):
                np.testing.assert_allclose(run.u[step, 0], expected_a(step, **wrong), rtol=1e-6, atol=0)


def test_a_perturbed_storyboard_run_is_reproducible_and_judged_on_the_true_moving_formation():
    sc = program()
    p = Perturbation(sense_position=0.003, sense_velocity=0.003, actuation=0.005, delay=1)
    _, a, perception = simulate_one(sc, p, 9, 1, record=None)
    _, b, _ = simulate_one(sc, p, 9, 1, record=None)
    np.testing.assert_array_equal(a.z, b.z)
    np.testing.assert_array_equal(a.u, b.u)
    assert a.completed, a.stop
    # The recorded mix-up is the true state's L'(z - sigma(t)), with the morphing sigma.
    swarm = Swarm.from_scenario(sc)
    formation = Formation(sc, swarm)
    for step in (0, 25, 40, 79):
        true_mix = np.abs(swarm.laplacian @ (a.z[step] - formation(float(a.t[step]))[0]))
        np.testing.assert_allclose(a.mixup[step], true_mix.max(), rtol=1e-12, atol=1e-15)


def test_a_robot_that_drops_out_before_a_picture_leaves_6_and_is_flagged_for_the_picture():
    """a/2 drops out at t = 0.5 s, before group a's morph (t 1-4 s): it rests where it stopped, the
    rest of a morphs and moves on without it ((6) over the remaining edge holds), and a's picture 1
    is flagged as not reached (the dropped robot is still one of a's robots there)."""
    sc = program(duration=12.0)
    drop_at = np.full(6, -1)
    drop_at[2] = 5
    perception = PerceivingController(sc, Perturbation(dropout=1.0), Streams.of(0, 0), drop_at)
    run = stepper.simulate(sc, perception=perception)
    assert run.completed, run.stop
    assert perception.events.dropped == [(2, pytest.approx(0.5))]
    np.testing.assert_allclose(run.z[-1, 2], perception.rest[2], rtol=0, atol=1e-12)
    summary = summarize(run)
    assert summary["conditions"]["mixup"]["holds"]
    swarm = Swarm.from_scenario(sc)
    sigma = Formation(sc, swarm)(float(run.t[-1]))[0]
    with_it = np.abs(swarm.laplacian @ (run.z[-1] - sigma))[:3].max()
    assert with_it >= sc.params.epsilon > run.mixup[-1], "with the dropped robot in the graph (6) would fail"
    pictures = [f for f in summary["flags"] if f["check"] == "picture"]
    assert len(pictures) == 1 and "group 'a'" in pictures[0]["detail"], pictures
