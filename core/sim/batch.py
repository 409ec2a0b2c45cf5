"""The stepping loop's batched form: K runs of one program stepped as one swarm, each run as if alone.

``simulate_batch`` steps the runs of a study (a robustness study's placements and perceptions) in one
array (``core.control.batch.BatchController``): one evaluation of eq. (57), one zero-order hold, one
between-samples screen per period for the whole batch. Each run keeps its own recorder and checks
(``core.sim.recorder.Recorder``), its own stop and its own length: a run that meets a barrier, or
reaches its duration, leaves the batch and the others go on. A run's numbers are those of
``core.sim.loop.Loop`` running it alone (ZOH), to the last bit: the batch test compares runs.csv.

What can be batched (``batchable``): the crossing controller under ZOH (from the true state, or
perceiving), no gain schedule, at most ``SMALL_SWARM`` robots a run; anything else runs alone.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.checks import between_samples
from core.control.batch import BatchController, unordered_pairs
from core.control.controller import ControlOutput, CrossingController
from core.control.law import Plan
from core.control.perception import PerceivingController
from core.errors import BarrierError
from core.geometry.desired import DesiredTrajectory
from core.geometry.neighbors import SMALL_SWARM
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.run import Run, Stop
from core.sim.batch_recorder import BatchLimits
from core.sim.loop import Zoh, barrier_stop, non_finite, zoh_step
from core.sim.recorder import Recorder

Array = npt.NDArray[np.float64]


@dataclasses.dataclass
class Member:
    """One run of a batch: its scenario as run (its placement drawn) and its perception (None: exact)."""

    scenario: Scenario
    perception: PerceivingController | None = None


def batchable(scenario: Scenario) -> bool:
    """Whether runs of ``scenario`` can share a batch: the crossing controller under ZOH, no gain schedule,
    1..SMALL_SWARM robots."""
    n = sum(g.size for g in scenario.groups)
    return (
        scenario.controller == "crossing" and scenario.integration.method == "zoh"
        and scenario.gain_schedule is None and 0 < n <= SMALL_SWARM
    )  # fmt: skip


def simulate_batch(
    members: list[Member], *, record: bool = False, cancelled: Callable[[], bool] | None = None
) -> list[Run]:
    """Step the members (runs of one program, each ``batchable`` and able to start) as one swarm.

    Args:
        members: the runs; every one the same program but for its initial positions, every perception
            with the same magnitudes.
        record: False (the default): no timeline, the summary and measurements only (a study's runs);
            True: a temporary record each.
        cancelled: asked once a period; True ends every run still going ("cancelled").

    Returns:
        Each member's run, in order, as ``core.sim.loop.Loop`` would return it for that member alone.
    """
    first = members[0].scenario
    swarms = [Swarm.from_scenario(m.scenario) for m in members]
    swarm = swarms[0]
    n = swarm.n_robots
    controllers = [m.perception or CrossingController(m.scenario.params, swarms[i], m.scenario.robot)
                   for i, m in enumerate(members)]  # fmt: skip
    batch = BatchController(first.params, swarm, controllers)
    desired = DesiredTrajectory(first, swarm)
    formation = None if desired.formation.static else desired.formation
    ts = first.params.control_period
    recs = [Recorder(m.scenario, swarms[i], None if record else False) for i, m in enumerate(members)]
    batch_limits = BatchLimits([r.limits for r in recs], n)  # every run's limit tracker, fed at once
    steps = [m.scenario.n_steps for m in members]
    runs: list[Run | None] = [None] * len(members)
    integrator = Zoh(first, controllers[0], desired.formation)
    groups = len(swarm.group_names)

    def end(m: int, stop: Stop | None) -> None:
        batch_limits.settle(m)
        runs[m] = recs[m].finish(members[m].scenario, stop)

    def stop_at(m: int, t: float, err: BarrierError) -> None:
        end(m, barrier_stop(swarms[m], integrator, ts, t, err))

    last_plan: dict[tuple[float, int], Plan] = {}

    def plan_at(t: float) -> Plan:
        """The plan at t tiled over the alive runs (the same for every run), kept for the next call at t."""
        k = len(batch.alive)
        if (t, k) in last_plan:
            return last_plan[t, k]
        one = Plan.at(desired, t)

        def tile(x: Array | None) -> Array | None:
            return None if x is None else np.tile(x, (k, 1))

        last_plan.clear()
        last_plan[t, k] = Plan(t, tile(one.z_d), tile(one.v_d), tile(one.u_d), tile(one.sigma), tile(one.sigma_dot))
        return last_plan[t, k]

    def evaluate(k: int, z: Array, v: Array) -> tuple[Array, Array, dict[int, ControlOutput], dict[int, BarrierError]]:
        """The outputs at state k; the failed runs leave the batch (z, v returned for the rest)."""
        failed: dict[int, BarrierError] = {}
        finite = (np.isfinite(z).all(axis=1) & np.isfinite(v).all(axis=1)).reshape(-1, n).all(axis=1)
        if not finite.all():
            for a in np.flatnonzero(~finite).tolist():
                failed[batch.alive[a]] = non_finite(z[a * n : (a + 1) * n], v[a * n : (a + 1) * n], None)
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in failed])
        before = list(batch.alive)
        result = batch.control(k, z, v, plan_at(k * ts)) if before else None
        outs = result.outputs if result else {}
        if result is not None and result.failed:
            failed.update(result.failed)
            rows = _rows(before, batch.alive, n)
            z, v = z[rows], v[rows]
        bad = []
        if outs and not np.isfinite(np.concatenate([out.u for out in outs.values()])).all():
            bad = [m for m, out in outs.items() if non_finite(None, None, out.u) is not None]
        for m in bad:
            failed[m] = non_finite(None, None, outs.pop(m).u)
        if bad:
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in failed])
        return z, v, outs, failed

    z, v = (np.concatenate(x) for x in zip(*(initial_state(m.scenario) for m in members), strict=True))
    z, v, outs, failed = evaluate(0, z, v)
    for m, err in failed.items():  # A1 passed, so only an overflow lands here
        stop_at(m, 0.0, err)
    k = 0
    while batch.alive:
        t = k * ts
        plan = plan_at(t)
        desired_rows = []
        for a, m in enumerate(batch.alive):
            rows = slice(a * n, (a + 1) * n)
            desired_rows.append(batch.desired(m, (plan.z_d[rows], plan.v_d[rows], plan.u_d[rows])))
        measured = _measure(batch, z, [d[0] for d in desired_rows], [outs[m].mixup for m in batch.alive], groups)
        for a, m in enumerate(batch.alive):
            rows = slice(a * n, (a + 1) * n)
            z_d, v_d, u_d = desired_rows[a]
            recs[m].add_state(t, z[rows], v[rows], z_d, v_d, u_d, outs[m], measured[a])
        if cancelled is not None and cancelled():
            for m in batch.alive:
                end(m, Stop("cancelled", t, "", [], float("nan"), f"cancelled at t = {t:.6g} s"))
            break
        done = [m for m in batch.alive if steps[m] == k]
        for m in done:
            end(m, None)
        if done:
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in done])
            if not batch.alive:
                break
        u = np.concatenate([outs[m].u for m in batch.alive])
        over = _screen(batch, z, v, u, outs, formation, t, ts)
        if over:
            for m, err in over.items():
                stop_at(m, t + err.tau if err.tau is not None else (k + 1) * ts, err)
            rows = _rows(batch.alive, [m for m in batch.alive if m not in over], n)
            z, v, u = z[rows], v[rows], u[rows]
            batch.keep([m for m in batch.alive if m not in over])
            if not batch.alive:
                break
        z_next, v_next = zoh_step(z, v, u, ts)
        before = list(batch.alive)
        z_next, v_next, outs_next, failed = evaluate(k + 1, z_next, v_next)
        for m, err in failed.items():
            stop_at(m, t + err.tau if err.tau is not None else (k + 1) * ts, err)
        applied = [m for m in before if m not in failed]
        for m in applied:
            recs[m].add_input(outs[m].u, limits=False)
        if applied:
            rows = _rows(before, applied, n)
            batch_limits.add_step(k, t, applied, v[rows], u[rows], [recs[m].saturated for m in applied])
        z, v, outs = z_next, v_next, outs_next
        k += 1
    return [r for r in runs if r is not None]


def _measure(
    batch: BatchController, z: Array, z_d: list[Array], mix: list[Array], groups: int
) -> list[tuple[Array, int, float]]:
    """Each alive run's (mix-up per group, robot of the largest entry, tracking error) at one state, measured
    for the whole batch at once; each the value ``core.results.measures`` gives the run alone (maxima,
    and each run's own sum over its own robots in their order)."""
    k, n = len(batch.alive), batch.n
    per_robot = np.abs(np.concatenate(mix)).max(axis=1)
    per_group = np.zeros(k * groups)
    np.maximum.at(per_group, batch.swarm.group_of[None, :] + groups * np.arange(k)[:, None], per_robot.reshape(k, n))
    per_group = per_group.reshape(k, groups)
    worst = per_robot.reshape(k, n).argmax(axis=1).tolist()
    err = z - np.concatenate(z_d)
    tracking = np.sqrt(np.sum((err * err).reshape(k, 2 * n), axis=1)).tolist()
    return [(per_group[a], worst[a], tracking[a]) for a in range(k)]


def _rows(before: list[int], after: list[int], n: int) -> npt.NDArray[np.int64]:
    where = {m: a for a, m in enumerate(before)}
    base = np.array([where[m] for m in after], np.int64) * n
    return (base[:, None] + np.arange(n)[None, :]).ravel()


def _keep(batch: BatchController, z: Array, v: Array, n: int, members: list[int]) -> tuple[Array, Array]:
    rows = _rows(batch.alive, members, n)
    batch.keep(members)
    return z[rows], v[rows]


def _screen(batch: BatchController, z: Array, v: Array, u: Array, outs: dict[int, ControlOutput], formation,
            t: float, ts: float) -> dict[int, BarrierError]:  # fmt: skip
    """The between-samples check of every run (``core.sim.loop.Zoh.advance``): screened for the batch at once,
    and judged by the alone check (``between_samples.check_period``) for the runs that may meet a barrier."""
    p, n = batch.params, batch.n
    alive = batch.alive
    k = len(alive)
    maybe = np.zeros(k, bool)
    if n >= 2:
        reach = ts * np.hypot(v[:, 0], v[:, 1]) + 0.5 * ts**2 * np.hypot(u[:, 0], u[:, 1])
        radius = p.collision_distance + 2.0 * reach.reshape(k, n).max(axis=1)
        closest = np.array([outs[m].nearest[0] for m in alive])
        search = np.flatnonzero(~(radius < closest * (1.0 - 1e-9)))
        if search.size:
            i0, j0 = unordered_pairs(n)
            base = np.repeat(search * n, i0.size)
            ib, jb = np.tile(i0, search.size) + base, np.tile(j0, search.size) + base
            dist, _ = between_samples.closest_approach(z[jb] - z[ib], v[jb] - v[ib], 0.5 * (u[jb] - u[ib]), ts)
            maybe[search] = dist.reshape(search.size, -1).min(axis=1) <= p.collision_distance
    if formation is not None and formation.moving_within(t, ts):
        maybe[:] = True
    else:
        mix = np.concatenate([outs[m].mixup for m in alive])
        rate = np.concatenate([outs[m].mixup_rate for m in alive])
        _, values = between_samples.swept_mixup_values(mix, rate, np.asarray(batch.laplacian @ u), ts)
        maybe |= values.max(axis=0).reshape(k, -1).max(axis=1) >= p.epsilon
    found: dict[int, BarrierError] = {}
    for a in np.flatnonzero(maybe).tolist():
        m, rows = alive[a], slice(a * n, (a + 1) * n)
        out = outs[m]
        try:
            between_samples.check_period(
                z[rows], v[rows], out.u, ts,
                collision_distance=p.collision_distance, mix=out.mixup, laplacian=batch.members[m].laplacian,
                mix_rate=out.mixup_rate, epsilon=p.epsilon, tree=scipy.spatial.cKDTree(z[rows]),
                closest=out.nearest[0], formation=formation, t=t,
            )  # fmt: skip
        except BarrierError as err:
            found[m] = err
    return found


__all__ = ["Member", "batchable", "simulate_batch"]
