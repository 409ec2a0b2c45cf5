"""The stepping loop's batched form: K runs stepped as one swarm, each run as if alone.

``simulate_batch`` steps the runs of a study (a robustness study's placements and perceptions, a
sweep's parameter sets) in one array (``core.control.batch.BatchController``): one evaluation of
eq. (57), one zero-order hold, one between-samples screen per period for the whole batch. Each run
keeps its own parameters (gains, radii, eps, limits), its own plan (waypoints, storyboard, duration),
its own graphs, recorder and checks (``core.sim.recorder.Recorder``), its own stop and its own length:
a run that meets a barrier, or reaches its duration, leaves the batch and the others go on. A run's
numbers are those of ``core.sim.loop.Loop`` running it alone (ZOH), to the last bit: the batch tests
compare runs.csv and every recorded state.

What can share a batch (``share_key``): the crossing controller under ZOH (from the true state, or
perceiving), no gain schedule, at most ``SMALL_SWARM`` robots a run, and between runs the same control
period and the same group sizes (the batch's rows and its zero-order hold); anything else runs alone.
Perceiving runs must moreover share their parameters and limits (a robustness study's do).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Hashable

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.checks import between_samples
from core.control.batch import BatchController, BatchOutput, RowOutput
from core.control.batch_search import unordered_pairs
from core.control.controller import ControlOutput, CrossingController
from core.control.law import Plan
from core.control.perception import PerceivingController
from core.errors import BarrierError
from core.geometry import sparse_product
from core.geometry.desired import DesiredTrajectory
from core.geometry.neighbors import SMALL_SWARM
from core.model.scenario import Scenario, Swarm, initial_state
from core.results.run import Run, Stop
from core.results.words import at_time
from core.sim.batch_recorder import BatchRecorder
from core.sim.loop import Zoh, barrier_stop, non_finite, zoh_step
from core.sim.recorder import Recorder

Array = npt.NDArray[np.float64]


@dataclasses.dataclass
class Member:
    """One run of a batch: its scenario as run (its placement drawn), its perception (None: exact) and what is
    called with (t, z) at each state it records, as ``simulate``'s ``on_step`` sees them (repair keeps the
    positions to say where a run broke)."""

    scenario: Scenario
    perception: PerceivingController | None = None
    on_state: Callable[[float, Array], None] | None = None
    end_once_raised: bool = False
    """End the run at the first state at which it raises A3, A5, (6) or (7) (``RunChecker.raised``), as a cancel
    there (repair's verifying runs: such a run cannot hold); ``simulate``'s ``on_step`` does it alone."""


def share_key(scenario: Scenario) -> Hashable | None:
    """What runs must have in common to share a batch, or None when ``scenario`` cannot be batched at all.

    None unless the crossing controller under ZOH, no gain schedule, 1..SMALL_SWARM robots. Otherwise the
    control period (one zero-order hold for the batch) and the group sizes (the batch's rows: a run's
    robots and their groups): runs with equal keys may share a batch whatever their parameters, graphs,
    plans and durations.
    """
    sizes = tuple(g.size for g in scenario.groups)
    if not (
        scenario.controller == "crossing" and scenario.integration.method == "zoh"
        and scenario.gain_schedule is None and 0 < sum(sizes) <= SMALL_SWARM
    ):  # fmt: skip
        return None
    return (float(scenario.params.control_period), sizes)


def batchable(scenario: Scenario) -> bool:
    """Whether runs of ``scenario`` can be batched at all (``share_key`` is not None)."""
    return share_key(scenario) is not None


def _plan_key(scenario: Scenario) -> tuple:
    """Runs with equal keys have the same desired trajectory (``DesiredTrajectory``: each group's path, its
    formation and its storyboard's pictures, times and morphs), so the plan is evaluated once for them."""

    def key(k) -> tuple:
        return (float(k.time), float(k.morph), bool(k.transit), np.asarray(k.offsets, np.float64).tobytes())

    return tuple(
        (g.path.interpolation, g.path.times.tobytes(), g.path.points.tobytes(), g.formation.tobytes(),
         tuple(key(k) for k in g.keys))
        for g in scenario.groups
    )  # fmt: skip


def simulate_batch(
    members: list[Member], *, record: bool = False, cancelled: Callable[[], bool] | None = None
) -> list[Run]:
    """Step the members (each ``batchable`` and able to start, all with one ``share_key``) as one swarm.

    Args:
        members: the runs; each with its own parameters, graphs, plan and duration; perceiving members
            with the same parameters, limits and perturbation magnitudes.
        record: False (the default): no timeline, the summary and measurements only (a study's runs);
            True: a temporary record each.
        cancelled: asked once a period; True ends every run still going ("cancelled").

    Returns:
        Each member's run, in order, as ``core.sim.loop.Loop`` would return it for that member alone.

    Raises:
        ValueError: members that cannot share a batch (``share_key`` None or different).
    """
    first = members[0].scenario
    keys = {share_key(m.scenario) for m in members}
    if None in keys or len(keys) > 1:
        raise ValueError(f"these runs cannot share a batch (share_key: {sorted(map(str, keys))})")
    swarms = [Swarm.from_scenario(m.scenario) for m in members]
    swarm = swarms[0]
    n = swarm.n_robots
    controllers = [m.perception or CrossingController(m.scenario.params, swarms[i], m.scenario.robot)
                   for i, m in enumerate(members)]  # fmt: skip
    batch = BatchController(swarm, controllers, keep_pair_order=record)  # without a record, any order of N^z
    plans: dict[tuple, int] = {}
    desireds: list[DesiredTrajectory] = []
    plan_of: list[int] = []
    for i, m in enumerate(members):
        key = _plan_key(m.scenario)
        if key not in plans:
            plans[key] = len(desireds)
            desireds.append(DesiredTrajectory(m.scenario, swarms[i]))
        plan_of.append(plans[key])
    formations = [None if d.formation.static else d.formation for d in desireds]
    plan_index = np.array(plan_of, np.int64)
    ts = first.params.control_period
    recs = [Recorder(m.scenario, swarms[i], None if record else False) for i, m in enumerate(members)]
    steps = [m.scenario.n_steps for m in members]
    recorder = BatchRecorder(recs, swarm, max(steps) + 1)  # every run's measurements, checks and limits at once
    runs: list[Run | None] = [None] * len(members)
    integrator = Zoh(first, controllers[0], desireds[0].formation)  # its label and remedy, for the stops
    watched = any(m.on_state is not None for m in members)
    ends = any(m.end_once_raised for m in members)

    def end(m: int, stop: Stop | None) -> None:
        runs[m] = recorder.finish(m, members[m].scenario, stop)

    def stop_at(m: int, t: float, err: BarrierError) -> None:
        end(m, barrier_stop(swarms[m], integrator, ts, t, err))

    last_plan: dict[tuple[float, tuple[int, ...]], Plan] = {}
    sigma_tiled: dict[int, tuple[Array, Array]] = {}  # the last sigma tiled over the alive runs, by its id

    def plan_at(t: float) -> Plan:
        """The plan at t of the alive runs, each its own (``Plan.at`` once per distinct desired trajectory,
        tiled when one is shared by all), kept for the next call at t."""
        alive = tuple(batch.alive)
        if (t, alive) in last_plan:
            return last_plan[t, alive]
        used = sorted({plan_of[m] for m in alive})
        at = {d: Plan.at(desireds[d], t) for d in used}
        if len(used) == 1:
            one, k = at[used[0]], len(alive)

            def tile(x: Array | None) -> Array | None:
                """x repeated for the k alive runs, (k n, 2); the same array again for the same x (a still
                formation's sigma is one array at every t: tiled once, the source kept so its id stays its)."""
                if x is None:
                    return None
                kept = sigma_tiled.get(id(x))
                if kept is not None and kept[0] is x and kept[1].shape[0] == k * x.shape[0]:
                    return kept[1]
                out = np.empty((k, *x.shape))
                out[:] = x
                out = out.reshape(k * x.shape[0], *x.shape[1:])
                if x is one.sigma:
                    sigma_tiled.clear()
                    sigma_tiled[id(x)] = (x, out)
                return out

            plan = Plan(t, tile(one.z_d), tile(one.v_d), tile(one.u_d), tile(one.sigma), tile(one.sigma_dot))
        else:

            def stack(field: str) -> Array:
                return np.concatenate([getattr(at[plan_of[m]], field) for m in alive])

            moving = any(at[d].sigma_dot is not None for d in used)  # a still one's sigmadot is zero: v - 0 is v
            rates = [at[plan_of[m]].sigma_dot for m in alive]
            sigma_dot = np.concatenate([np.zeros((n, 2)) if r is None else r for r in rates]) if moving else None
            plan = Plan(t, stack("z_d"), stack("v_d"), stack("u_d"), stack("sigma"), sigma_dot)
        last_plan.clear()
        last_plan[t, alive] = plan
        return plan

    def evaluate(k: int, z: Array, v: Array) -> tuple[Array, Array, BatchOutput | None, dict[int, BarrierError]]:
        """The outputs at state k, stacked (None: no run goes on); the failed runs leave the batch (z, v
        returned for the rest)."""
        failed: dict[int, BarrierError] = {}
        if not (np.isfinite(z).all() and np.isfinite(v).all()):  # the runs at fault only when some value is not
            finite = (np.isfinite(z).all(axis=1) & np.isfinite(v).all(axis=1)).reshape(-1, n).all(axis=1)
            for a in np.flatnonzero(~finite).tolist():
                failed[batch.alive[a]] = non_finite(z[a * n : (a + 1) * n], v[a * n : (a + 1) * n], None)
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in failed])
        before = list(batch.alive)
        result = batch.control(k, z, v, plan_at(k * ts)) if before else None
        outs = result.stacked if result else None
        if result is not None and result.failed:
            failed.update(result.failed)
            rows = _rows(before, batch.alive, n)
            z, v = z[rows], v[rows]
        if outs is not None and not np.isfinite(outs.u).all():
            finite_u = np.isfinite(outs.u).all(axis=1).reshape(-1, n).all(axis=1)
            for a in np.flatnonzero(~finite_u).tolist():
                failed[outs.runs[a]] = non_finite(None, None, outs.u[a * n : (a + 1) * n])
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in failed])
            outs = _stacked(outs, batch.alive, n) if batch.alive else None
        return z, v, outs, failed

    z, v = (np.concatenate(x) for x in zip(*(initial_state(m.scenario) for m in members), strict=True))
    z, v, outs, failed = evaluate(0, z, v)
    for m, err in failed.items():  # A1 passed, so only an overflow lands here
        stop_at(m, 0.0, err)
    k = 0
    while batch.alive:
        t = k * ts
        plan = plan_at(t)
        z_d, v_d, u_d = _desired(batch, plan)
        out = outs = _stacked(outs, batch.alive, n)
        recorder.add_state(k, t, batch.alive, z=z, v=v, z_d=z_d, v_d=v_d, u_d=u_d, mix=out.mixup,
                           nz_pairs=out.nz_pairs, nv_pairs=out.nv_active_pairs, nearest=out.nearest,
                           saturated=out.saturated, mix_max=out.mix_max)  # fmt: skip
        if watched:
            for a, m in enumerate(batch.alive):
                if members[m].on_state is not None:
                    members[m].on_state(t, z[a * n : (a + 1) * n])
        ending = [m for m in batch.alive if members[m].end_once_raised and recorder.checks.raised(m)] if ends else []
        if ending:
            for m in ending:
                end(m, Stop("cancelled", t, "", [], float("nan"), f"cancelled at {at_time(t)}"))
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in ending])
            if not batch.alive:
                break
        if cancelled is not None and cancelled():
            for m in batch.alive:
                end(m, Stop("cancelled", t, "", [], float("nan"), f"cancelled at {at_time(t)}"))
            break
        done = [m for m in batch.alive if steps[m] == k]
        for m in done:
            end(m, None)
        if done:
            z, v = _keep(batch, z, v, n, [m for m in batch.alive if m not in done])
            if not batch.alive:
                break
        outs = _stacked(outs, batch.alive, n)
        u = outs.u
        over = _screen(batch, z, v, u, outs, formations, plan_index[batch.alive_members], t, ts)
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
        if not failed:
            recorder.add_input(k, t, before, v, u)
        elif applied := [m for m in before if m not in failed]:
            rows = _rows(before, applied, n)
            recorder.add_input(k, t, applied, v[rows], u[rows])
        z, v, outs = z_next, v_next, outs_next
        k += 1
    return [r for r in runs if r is not None]


def _stacked(outs: BatchOutput | dict[int, ControlOutput], alive: list[int], n: int) -> BatchOutput:
    """The alive runs' outputs stacked in their order (``alive``): the batch's own when they are its rows (no
    run left since), else each run's (``core.control.batch.RowOutput``, or any ``ControlOutput`` by member)
    moved to its rows."""
    if isinstance(outs, BatchOutput):
        if outs.runs == tuple(alive):
            return outs
        outs = {m: RowOutput(outs, a) for a, m in enumerate(outs.runs)}
    each = [outs[m] for m in alive]
    saturated = np.zeros(len(alive) * n, bool)
    clipped = [o.saturated + a * n for a, o in enumerate(each) if len(o.saturated)]
    if clipped:
        saturated[np.concatenate(clipped)] = True
    nz = [o.nz_pairs.reshape(-1, 2) + a * n for a, o in enumerate(each)]
    nv = [o.nv_active_pairs.reshape(-1, 2) + a * n for a, o in enumerate(each)]

    def starts(pairs: list) -> npt.NDArray[np.int64]:  # run a's pairs are [at[a], at[a + 1]): rows of it again
        return np.concatenate([[0], np.cumsum([len(x) for x in pairs])]).astype(np.int64)

    return BatchOutput(
        runs=tuple(alive), n=n, u=np.concatenate([o.u for o in each]), mixup=np.concatenate([o.mixup for o in each]),
        mixup_rate=np.concatenate([o.mixup_rate for o in each]), nz_pairs=np.concatenate(nz),
        nv_active_pairs=np.concatenate(nv),
        nearest=np.array([o.nearest for o in each], dtype=np.float64).reshape(-1, 3), saturated=saturated,
        terms={}, nz_at=starts(nz), nv_at=starts(nv), nearest_of=[o.nearest for o in each],
    )  # fmt: skip


def _desired(batch: BatchController, plan: Plan) -> tuple[Array, Array, Array]:
    """(z_d, v_d, u_d) of the alive runs as recorded, (A n, 2): the plan's, a dropped robot's where it rests
    (``PerceivingController.desired``)."""
    if not batch.perceiving or not batch.any_dropped:
        return plan.z_d, plan.v_d, plan.u_d
    dropped, rest = batch.dropped, batch.rest
    z_d, v_d, u_d = plan.z_d.copy(), plan.v_d.copy(), plan.u_d.copy()
    z_d[dropped] = rest[dropped]
    v_d[dropped] = 0.0
    u_d[dropped] = 0.0
    return z_d, v_d, u_d


def _rows(before: list[int], after: list[int], n: int) -> npt.NDArray[np.int64]:
    where = {m: a for a, m in enumerate(before)}
    base = np.array([where[m] for m in after], np.int64) * n
    return (base[:, None] + np.arange(n)[None, :]).ravel()


def _keep(batch: BatchController, z: Array, v: Array, n: int, members: list[int]) -> tuple[Array, Array]:
    rows = _rows(batch.alive, members, n)
    batch.keep(members)
    return z[rows], v[rows]


def _screen(batch: BatchController, z: Array, v: Array, u: Array, outs: BatchOutput, formations: list,
            plan_of: npt.NDArray[np.int64], t: float, ts: float) -> dict[int, BarrierError]:  # fmt: skip
    """The between-samples check of every run (``core.sim.loop.Zoh.advance``): screened for the batch at once,
    and judged by the alone check (``between_samples.check_period``) for the runs that may meet a barrier.
    ``outs``: the alive runs' outputs, stacked in their order; ``formations``: each desired trajectory's
    sigma(t) (None: static), ``plan_of`` (A,) each alive run's."""
    n = batch.n
    alive = batch.alive
    assert outs.runs == tuple(alive), (outs.runs, alive)
    each = [batch.member_params[m] for m in alive]
    collision_distance, epsilon = batch.run_params.collision_distance_run, batch.run_params.epsilon_run
    k = len(alive)
    maybe = np.zeros(k, bool)
    if n >= 2:
        reach = ts * np.hypot(v[:, 0], v[:, 1]) + 0.5 * ts**2 * np.hypot(u[:, 0], u[:, 1])
        radius = collision_distance + 2.0 * reach.reshape(k, n).max(axis=1)
        closest = outs.nearest[:, 0]
        search = (~(radius < closest * (1.0 - 1e-9))).nonzero()[0]
        if search.size:
            # The alone check follows the pairs within its radius (``between_samples.swept_collision``): those,
            # and any a hair beyond (the trees' rounding), are followed here; a pair farther apart cannot
            # come within 2r in the period.
            i0, j0 = unordered_pairs(n)
            base = np.repeat(search * n, i0.size)
            ib, jb = np.tile(i0, search.size) + base, np.tile(j0, search.size) + base
            gap = z[jb] - z[ib]
            bound = np.repeat(radius[search], i0.size)
            near = np.flatnonzero(gap[:, 0] * gap[:, 0] + gap[:, 1] * gap[:, 1] <= bound * bound * (1.0 + 1e-6))
            ib, jb = ib[near], jb[near]
            dist, _ = between_samples.closest_approach(gap[near], v[jb] - v[ib], 0.5 * (u[jb] - u[ib]), ts)
            maybe[np.unique(ib[dist <= collision_distance[ib // n]] // n)] = True
    moving = np.array([f is not None and f.moving_within(t, ts) for f in formations], bool)[plan_of]
    maybe |= moving  # sigma moves within the period: the alone check follows it
    if not moving.all():
        mix, rate, accel = outs.mixup, outs.mixup_rate, sparse_product.matmul(batch.laplacian, u)
        # |m + tau m' + tau^2/2 m''| <= |m| + T |m'| + T^2/2 |m''| on [0, T] (``between_samples.swept_mixup``'s
        # own bound, its margin far above rounding): the candidates are evaluated only when it reaches an eps.
        bound = np.abs(mix) + ts * np.abs(rate) + (0.5 * ts * ts) * np.abs(accel)
        reached = bound.max(axis=1).reshape(k, n).max(axis=1) * (1.0 + 1e-9) >= epsilon
        if reached.any():
            _, values = between_samples.swept_mixup_values(mix, rate, accel, ts)
            maybe |= values.max(axis=0).reshape(k, -1).max(axis=1) >= epsilon
    found: dict[int, BarrierError] = {}
    for a in maybe.nonzero()[0].tolist():
        m, rows, p = alive[a], slice(a * n, (a + 1) * n), each[a]
        out = RowOutput(outs, a)
        try:
            between_samples.check_period(
                z[rows], v[rows], out.u, ts,
                collision_distance=p.collision_distance, mix=out.mixup, laplacian=batch.members[m].laplacian,
                mix_rate=out.mixup_rate, epsilon=p.epsilon, tree=scipy.spatial.cKDTree(z[rows]),
                closest=out.nearest[0], formation=formations[plan_of[a]], t=t,
            )  # fmt: skip
        except BarrierError as err:
            found[m] = err
    return found


__all__ = ["Member", "batchable", "share_key", "simulate_batch"]
