"""The batch's between-samples screen (core/sim/batch.py ``_screen``): a run whose pair dips below 2r only
between two samples is stopped with the alone check's error (``between_samples.check_period``), the other
runs of the batch go on."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.spatial

from core.checks import between_samples
from core.control.batch import BatchController, RowOutput
from core.control.controller import ControlOutput, CrossingController
from core.control.law import Plan
from core.errors import BarrierError
from core.model.scenario import Swarm
from core.sim.batch import _screen, _stacked
from tests.core.checks.test_between_samples import dipping_pair
from tests.helpers import group, scenario


def held(out: ControlOutput, u: np.ndarray) -> ControlOutput:
    """A run's output (a view into the batch's, ``RowOutput``) as a plain ``ControlOutput`` with input u."""
    fields = {f.name: getattr(out, f.name) for f in dataclasses.fields(ControlOutput) if f.init}
    return ControlOutput(**(fields | {"u": u}))


@pytest.mark.parametrize("shift", [0.0, 37.5])
def test_a_pair_that_dips_below_2r_between_samples_stops_its_run_alone(shift):
    sc = scenario([group("a", [[0.0, 0.0]], [0.0, 0.0]), group("b", [[0.0, 0.0]], [5.0, 0.0])],
                  params={"control_period": 1.0, "robot_radius": 0.12})  # fmt: skip
    swarm = Swarm.from_scenario(sc)
    z_dip, v_dip, a_dip = dipping_pair()
    z_dip = z_dip + shift
    # run 0 and run 2 dip; run 1 is the same pair a little further apart (0.20 m at its closest: 2r = 0.24)
    far = dataclasses.replace(sc.params, robot_radius=0.10)
    members = [CrossingController(p, swarm) for p in (sc.params, far, sc.params)]
    batch = BatchController(swarm, members)
    z, v, u = np.tile(z_dip, (3, 1)), np.tile(v_dip, (3, 1)), np.tile(a_dip, (3, 1))
    zeros = np.zeros_like(z)
    result = batch.control(0, z, v, Plan(0.0, z, zeros, zeros, z.copy()))
    assert not result.failed
    # the input held over the period: the dipping pair's (the screen and the alone check both follow it)
    outs = {m: held(out, a_dip) for m, out in result.outputs.items()}
    found = _screen(batch, z, v, u, _stacked(outs, batch.alive, 2), [None], np.zeros(3, np.int64), 0.0, 1.0)
    assert sorted(found) == [0, 2]
    with pytest.raises(BarrierError) as alone:
        between_samples.check_period(
            z_dip, v_dip, a_dip, 1.0, collision_distance=0.24, mix=np.zeros((2, 2)), laplacian=swarm.laplacian,
            mix_rate=np.zeros((2, 2)), epsilon=sc.params.epsilon, tree=scipy.spatial.cKDTree(z_dip),
            closest=result.outputs[0].nearest[0],
        )  # fmt: skip
    for m in (0, 2):
        err = found[m]
        assert (err.condition, err.robots, err.value, err.tau) == (alone.value.condition, alone.value.robots,
                                                                   alone.value.value, alone.value.tau)  # fmt: skip


def test_outputs_restacked_twice_keep_each_runs_rows():
    """Runs leave twice between two evaluations (a non-finite input, then a run's end): the outputs stacked again
    from stacked-again outputs are still each run's own rows and pairs."""
    sc = scenario([group("a", [[0.0, 0.0], [0.3, 0.0]], [0.0, 0.0]), group("b", [[1.0, 0.0]], [5.0, 0.0])],
                  params={"control_period": 0.1})  # fmt: skip
    swarm = Swarm.from_scenario(sc)
    rng = np.random.default_rng(5)
    members = [CrossingController(sc.params, swarm) for _ in range(3)]
    z = np.concatenate([np.array([[0.0, 0.0], [0.32, 0.0], [0.64, 0.0]]) + rng.uniform(-0.02, 0.02, (3, 2))
                        for _ in range(3)])  # fmt: skip
    v = rng.normal(scale=0.1, size=z.shape)
    zeros = np.zeros_like(z)
    stacked = BatchController(swarm, members).control(0, z, v, Plan(0.0, z, zeros, zeros, z.copy())).stacked
    once = _stacked(stacked, [0, 2], 3)
    twice = _stacked(once, [2], 3)
    alone = {m: out for m, out in zip(stacked.runs, (RowOutput(stacked, a) for a in range(3)), strict=True)}
    assert len(alone[2].nz_pairs) and twice.nz_pairs.tobytes() == alone[2].nz_pairs.tobytes()
    assert twice.nv_active_pairs.tobytes() == alone[2].nv_active_pairs.reshape(-1, 2).tobytes()
    assert twice.u.tobytes() == alone[2].u.tobytes() and twice.nearest_of == [alone[2].nearest]
    assert RowOutput(once, 1).nz_pairs.tobytes() == alone[2].nz_pairs.tobytes()
