"""The tracking gain schedule (core/control/schedule.py, applied by core/sim/loop.py): off when the block is
absent, a faster arrival when on, Table 1's gains wherever a robot senses another group, u continuous."""

from __future__ import annotations

import json

import numpy as np
import pytest

from core.control import schedule
from core.control.controller import CrossingController
from core.control.perception import PerceivingController, Perturbation, Streams
from core.files import scenario_file
from core.model.scenario import Swarm
from core.sim import stepper
from core.sim.loop import Loop
from tests.helpers import TRIANGLE, group, scenario

BLOCK = {"arrival_c3z": 0.05, "arrival_c3v": 0.6, "blend_s": 10.0}
GRID_2X4 = [[x, y] for y in (0.0, 1.0) for x in (0.0, 1.0, 2.0, 3.0)]


def step_program(duration, gain_schedule=None):
    """One group of 8 robots whose place jumps 30 m at t = 0; no other group anywhere."""
    extra = {} if gain_schedule is None else {"gain_schedule": gain_schedule}
    return scenario([group("solo", GRID_2X4, [0.0, 0.0], [30.0, 0.0])], duration=duration, **extra)


def crossing(gain_schedule=None, duration=90.0):
    """Two triangles 12 m apart passing each other 1.5 m side by side (R_sense = 3 m): apart at first,
    then each senses the other group, then apart again."""
    extra = {} if gain_schedule is None else {"gain_schedule": gain_schedule}
    return scenario(
        [group("a", TRIANGLE, [0.0, 0.0], [12.0, 0.0]), group("b", TRIANGLE, [12.0, 1.5], [0.0, 1.5])],
        duration=duration, params={"sense_radius": 3.0}, **extra,
    )  # fmt: skip


def gains_run(sc, controller=None):
    """The run and, per state, the (N,) c3z and c3v the loop used for the input of that state."""
    swarm = Swarm.from_scenario(sc)
    loop = Loop(sc, swarm, controller or CrossingController(sc.params, swarm, sc.robot))
    c3z, c3v, sensing = [], [], []

    def on_step(info):
        c3z.append(loop.schedule.c3z[:, 0].copy())
        c3v.append(loop.schedule.c3v[:, 0].copy())
        sensing.append(loop.schedule.sensing.copy())

    run = loop.run(on_step)
    return run, np.array(c3z), np.array(c3v), np.array(sensing)


def true_sensing(run, sc, radius=None):
    """(S, N) whether each robot has a robot of another group within radius (default R_sense) at each state."""
    group_of = Swarm.from_scenario(sc).group_of
    d = np.linalg.norm(run.z[:, :, None, :] - run.z[:, None, :, :], axis=3)
    cross = group_of[:, None] != group_of[None, :]
    return ((d < (sc.params.sense_radius if radius is None else radius)) & cross).any(axis=2)


def settled_at(run, tolerance):
    """The first time after which the worst robot stays within tolerance of its place (s), or inf."""
    worst = np.linalg.norm(run.z - run.z_d, axis=2).max(axis=1)
    out = np.flatnonzero(worst > tolerance)
    if out.size == 0:
        return float(run.t[0])
    return float(run.t[out[-1] + 1]) if out[-1] + 1 < len(run.t) else float("inf")


ARRAYS = ("t", "z", "v", "u", "z_d", "v_d", "u_d", "tracking_error", "min_distance", "mixup_per_group")


def test_absent_block_changes_nothing_and_a_neutral_schedule_is_bit_identical():
    off = crossing(duration=20.0)
    assert off.gain_schedule is None
    swarm = Swarm.from_scenario(off)
    assert Loop(off, swarm, CrossingController(off.params, swarm)).schedule is None
    assert "gain_schedule" not in scenario_file.to_document(off)
    # A schedule whose arrival gains are Table 1's runs the whole machinery (per-robot gain arrays,
    # the blend, the sensing) and must give the same run to the last bit as no schedule at all.
    neutral = crossing({"arrival_c3z": off.params.c3z, "arrival_c3v": off.params.c3v}, duration=20.0)
    on = crossing(BLOCK, duration=20.0)
    base, same, changed = stepper.simulate(off), stepper.simulate(neutral), stepper.simulate(on)
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(same, name), getattr(base, name), err_msg=name)
    assert not np.array_equal(changed.z, base.z)  # the comparison can tell a schedule that acts


def test_block_round_trips_through_the_file_and_is_range_checked():
    sc = crossing(BLOCK, duration=5.0)
    doc = scenario_file.to_document(sc)
    assert doc["gain_schedule"] == BLOCK
    again = scenario_file.scenario_from_data(json.loads(json.dumps(doc)))
    assert again.gain_schedule == sc.gain_schedule
    with pytest.raises(Exception, match="blend_s"):
        crossing({**BLOCK, "blend_s": 0.0})


def test_one_group_step_arrives_much_sooner_with_the_schedule():
    without = settled_at(stepper.simulate(step_program(300.0)), 0.02)
    with_schedule = settled_at(stepper.simulate(step_program(300.0, BLOCK)), 0.02)
    # Table 1's centre time constant is ~34 s (poles -0.029, -0.171 1/s): a 30 m step needs ~256 s.
    assert 200.0 < without < 300.0, without
    assert with_schedule < 0.5 * without, (with_schedule, without)


def test_robots_that_sense_another_group_use_table_1_gains():
    sc = crossing(BLOCK)
    run, c3z, c3v, sensing = gains_run(sc)
    assert run.stop is None, run.stop
    p = sc.params
    # Both phases happen: arrival gains while apart, sensing while crossing.
    assert c3z.max() > 0.9 * BLOCK["arrival_c3z"] and sensing.any()
    # Sensed from the recorded positions, independently of the schedule's own test.
    senses = true_sensing(run, sc)
    np.testing.assert_array_equal(senses, sensing)
    # A robot that has sensed another group for a whole fall (a tenth of the blend) is at Table 1's gains.
    fall = int(round(schedule.DROP_FRACTION * BLOCK["blend_s"] / p.control_period))
    held = np.array([senses[max(k - fall, 0) : k + 1].all(axis=0) & (k >= fall) for k in range(len(senses))])
    assert held.any()
    np.testing.assert_array_equal(c3z[held], p.c3z)
    np.testing.assert_array_equal(c3v[held], p.c3v)
    # And inside R_safe of another group every robot is at Table 1's gains.
    close = true_sensing(run, sc, p.safe_radius)
    np.testing.assert_array_equal(c3z[close], p.c3z)


def test_the_blend_changes_u_only_by_its_rate():
    sc = crossing(BLOCK)
    run, c3z, c3v, _ = gains_run(sc)
    ts = sc.params.control_period
    e, ev = run.z - run.z_d, run.v - run.v_d
    # The change of u at state k+1 caused by the gains alone: the new gains against the old at one state.
    dz, dv = np.diff(c3z, axis=0), np.diff(c3v, axis=0)
    caused = np.linalg.norm(dz[:, :, None] * e[1:] + dv[:, :, None] * ev[1:], axis=2)
    # The smooth step's slope is at most 1.5; the fastest blend is the fall, over a tenth of blend_s.
    rate = 1.5 * ts / (schedule.DROP_FRACTION * BLOCK["blend_s"])
    span_z, span_v = BLOCK["arrival_c3z"] - sc.params.c3z, BLOCK["arrival_c3v"] - sc.params.c3v
    bound = rate * (span_z * np.linalg.norm(e[1:], axis=2) + span_v * np.linalg.norm(ev[1:], axis=2))
    assert caused.max() > 0.0  # the gains did change
    # rate = 0.15: a step of u at most 15 % of the jump a switch of gains at once would make.
    assert np.all(caused <= bound + 1e-15), float((caused - bound).max())


def test_perceiving_robots_schedule_on_what_they_perceive():
    sc = crossing(BLOCK)
    # Perception without noise or delay: each robot sees the true state, and steps its blend on what
    # it perceived at its last input, one period old (the first period: the state itself).
    run, c3z, _, sensing = gains_run(sc, PerceivingController(sc, Perturbation(), Streams.of(0, 0)))
    assert run.stop is None
    truth = true_sensing(run, sc)
    np.testing.assert_array_equal(sensing[1:], truth[:-1])
    assert (truth[1:] != truth[:-1]).any()  # the lag shows: robots start and stop sensing in this run
    assert c3z.max() > 0.9 * BLOCK["arrival_c3z"] and c3z.min() == sc.params.c3z
