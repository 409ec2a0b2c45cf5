"""Where groups will meet: the motion predicted without interaction, and the pairs of groups it brings together.

Without interaction every robot of a group follows the same linear loop: the formation term vanishes
(L (z - sigma) = L zhat = 0 when all robots of the group lag their places alike), the collision terms
vanish, and the tracking term (55) drives the common lag zhat = z - z^d as the double integrator under
u = -c3z zhat - c3v zhat' (+ u^d, exact feed-forward). So robot j of group g stands at
p_g(t) + sigma_gj(t), where p_g is one point that obeys the sampled loop (zero-order hold at Ts, as the
robots do) with the group's path zbar^d as its reference. A step path is then followed with the slow
response of Table 1's gains (poles -0.029 and -0.171 1/s), a smooth path closely. ``predict`` computes
p_g and its velocity at every control step; ``meetings`` finds, for every pair of groups, when their
robots come within R_sense of each other, how close they come, and with which relative velocity: what a
pass-through is planned from (``core.studies.passthrough``) and what the crossing forecast judges.

The prediction is exact until the groups interact; what the interaction then changes is what a run shows.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import numpy.typing as npt
import scipy.spatial

from core.geometry.storyboard import Formation
from core.model.desired_path import DesiredPath
from core.model.scenario import Scenario, Swarm

Array = npt.NDArray[np.float64]

MAX_PREDICTION_SAMPLES = 2_000_000
"""Group-samples of one prediction (groups x control steps); beyond it the prediction is refused."""
MAX_PAIR_SAMPLES = 20_000_000
"""Robot pairs x samples that ``meetings`` measures exactly (the rest is bounded by the groups' circles)."""
CONTACT_CHUNK = 1_000_000
"""Robot pairs x samples ``contact`` holds in one array (about 8 MB each)."""
DENSE_SHARE = 0.25
"""``contact`` tests every pair-sample of a chunk when at least this share of them are within R_sense."""


@dataclasses.dataclass(frozen=True)
class Prediction:
    """The motion of every group without interaction, at every control step.

    Attributes:
        t: (T,) times k Ts, s.
        reference: (n, T, 2) p_g(t): robot j of group g is predicted at p_g(t) + sigma_gj(t), m.
        velocity: (n, T, 2) dp_g/dt, m/s (robot j moves at that + sigmadot_gj).
        formation: the scenario's sigma(t).
        swarm: the flattened robots.
    """

    t: Array
    reference: Array
    velocity: Array
    formation: Formation
    swarm: Swarm

    @functools.cached_property
    def circles(self) -> tuple[Array, Array]:
        """``group_circles`` of this prediction (computed once)."""
        return group_circles(self)

    def states(self, samples: npt.NDArray[np.int64], rows: npt.NDArray[np.int64] | None = None) -> tuple[Array, Array]:
        """((S, R, 2) positions, m; (S, R, 2) velocities, m/s) of robots ``rows`` (default all N) at these samples.

        sigma(t) is evaluated once per phase between morph boundaries, sample by sample only during morphs.
        """
        samples = np.asarray(samples, dtype=np.int64)
        rows = np.arange(self.swarm.n_robots) if rows is None else np.asarray(rows, dtype=np.int64)
        t = self.t[samples]
        groups, of = np.unique(self.swarm.group_of[rows], return_inverse=True)  # only these groups' samples
        z = self.reference[groups][:, samples].transpose(1, 0, 2)[:, of.reshape(-1)]
        v = self.velocity[groups][:, samples].transpose(1, 0, 2)[:, of.reshape(-1)]
        formation = self.formation
        if formation.static:
            return z + self._static_sigma[rows], v
        moving = np.zeros(len(t), dtype=bool)
        for m in formation.morphs:
            moving |= (t >= m.t_start) & (t < m.t_end)
        phase = np.searchsorted(formation.boundaries, t, side="right")
        for ph in np.unique(phase[~moving]):
            where = np.flatnonzero((phase == ph) & ~moving)
            z[where] += self._phase_sigma(float(t[where[0]]))[rows]
        for k in np.flatnonzero(moving):
            sigma, sigma_dot, _ = formation(float(t[k]))
            z[k] += sigma[rows]
            v[k] += sigma_dot[rows]
        return z, v

    @functools.cached_property
    def _static_sigma(self) -> Array:
        """(N, 2) sigma of a formation that never morphs, m (every pair's ``states`` reads it)."""
        return self.formation(0.0)[0]

    def _phase_sigma(self, t: float) -> Array:
        """(N, 2) sigma(t) at a time outside every morph, m: the same for the whole phase, so kept per phase
        (``meetings`` asks for it once per pair of groups)."""
        phase = int(np.searchsorted(self.formation.boundaries, t, side="right"))
        cache = self.__dict__.setdefault("_phases", {})
        if phase not in cache:
            cache[phase] = self.formation(t)[0]
        return cache[phase]

    def positions(self, k: int) -> Array:
        """(N, 2) every robot's predicted position at sample k, m."""
        sigma = self.formation(float(self.t[k]))[0]
        return self.reference[self.swarm.group_of, k] + sigma

    def velocities(self, k: int) -> Array:
        """(N, 2) every robot's predicted velocity at sample k, m/s."""
        sigma_dot = self.formation(float(self.t[k]))[1]
        return self.velocity[self.swarm.group_of, k] + sigma_dot


def predict(scenario: Scenario, *, until: float | None = None, swarm: Swarm | None = None) -> Prediction:
    """Every group's predicted motion without interaction, sampled at the control period.

    Args:
        scenario: the program.
        until: the last time, s (default the scenario's duration).
        swarm: its flattened robots, when built already.

    Returns:
        The prediction (``Prediction``).

    Raises:
        ValueError: more than MAX_PREDICTION_SAMPLES group-samples.
    """
    swarm = swarm if swarm is not None else Swarm.from_scenario(scenario)
    p = scenario.params
    ts = p.control_period
    end = scenario.duration if until is None else until
    steps = int(round(end / ts))
    n = len(scenario.groups)
    if n * (steps + 1) > MAX_PREDICTION_SAMPLES:
        raise ValueError(
            f"predicting {n} groups over {steps} control steps is {n * (steps + 1)} group-samples, over the limit "
            f"of {MAX_PREDICTION_SAMPLES}"
        )
    formation = Formation(scenario, swarm)
    t = np.arange(steps + 1) * ts
    reference = np.zeros((n, steps + 1, 2))
    velocity = np.zeros((n, steps + 1, 2))
    if not n:
        return Prediction(t, reference, velocity, formation, swarm)
    starts = swarm.group_start
    z0 = np.concatenate([g.initial_state()[0] for g in scenario.groups]) if swarm.n_robots else np.zeros((0, 2))
    v0 = np.concatenate([g.initial_state()[1] for g in scenario.groups]) if swarm.n_robots else np.zeros((0, 2))
    sigma0, sigma_dot0, _ = formation(0.0)
    pos = np.array([(z0 - sigma0)[starts[g] : starts[g + 1]].mean(axis=0) for g in range(n)])
    vel = np.array([(v0 - sigma_dot0)[starts[g] : starts[g + 1]].mean(axis=0) for g in range(n)])
    series = [desired_series(g.path, t) for g in scenario.groups]
    z_d = np.stack([s[0] for s in series], axis=1)  # (T, n, 2)
    v_d = np.stack([s[1] for s in series], axis=1)
    u_d = np.stack([s[2] for s in series], axis=1)
    half = 0.5 * ts * ts
    for k in range(steps + 1):
        reference[:, k], velocity[:, k] = pos, vel
        if k == steps:
            break
        u = -p.c3z * (pos - z_d[k]) - p.c3v * (vel - v_d[k]) + u_d[k]
        pos, vel = pos + ts * vel + half * u, vel + ts * u
    return Prediction(t, reference, velocity, formation, swarm)


def desired_series(path: DesiredPath, t: Array) -> tuple[Array, Array, Array]:
    """``path.evaluate`` at every time of t: ((T, 2) zbar^d, m; vbar^d, m/s; ubar^d, m/s^2).

    Step and smooth paths are evaluated all at once (the same formulas, tested equal); any other
    interpolation one time at a time.
    """
    if path.interpolation not in ("step", "smooth"):
        values = [path.evaluate(float(x)) for x in t]
        return tuple(np.array([v[i] for v in values]).reshape(-1, 2) for i in range(3))  # type: ignore[return-value]
    k = np.searchsorted(path.times, t, side="right") - 1
    held = np.maximum(k, 0)
    position = path.points[held].astype(np.float64)
    velocity = np.zeros_like(position)
    accel = np.zeros_like(position)
    if path.interpolation == "smooth" and path.times.size > 1:
        moving = (k >= 0) & (k < path.times.size - 1)
        km = k[moving]
        t0, t1 = path.times[km], path.times[km + 1]
        span = t1 - t0
        tau = (t[moving] - t0) / span
        s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2
        dds = 60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau)
        delta = path.points[km + 1] - path.points[km]
        position[moving] = path.points[km] + delta * s[:, None]
        velocity[moving] = delta * (ds / span)[:, None]
        accel[moving] = delta * (dds / span**2)[:, None]
    return position, velocity, accel


def group_circles(prediction: Prediction) -> tuple[Array, Array]:
    """Every group's bounding circle over time: ((n, T, 2) centres, m; (n, T) radii, m).

    The centre is p_g + the mean of sigma_g, the radius the farthest robot from it (both follow sigma(t)).
    """
    swarm, formation = prediction.swarm, prediction.formation
    n, steps = prediction.reference.shape[:2]
    mean = np.zeros((n, steps, 2))
    radius = np.zeros((n, steps))
    starts = swarm.group_start
    t = prediction.t

    def circles(sigma: Array) -> tuple[Array, Array]:
        c = np.zeros((n, 2))
        r = np.zeros(n)
        for g in range(n):
            part = sigma[starts[g] : starts[g + 1]]
            if len(part):
                c[g] = part.mean(axis=0)
                r[g] = float(np.hypot(*(part - c[g]).T).max())
        return c, r

    # sigma(t) changes only during morphs: once per phase between morph boundaries, else sample by sample.
    moving = np.zeros(steps, dtype=bool)
    for m in formation.morphs:
        moving |= (t >= m.t_start) & (t < m.t_end)
    phase = np.searchsorted(formation.boundaries, t, side="right")
    for ph in np.unique(phase[~moving]):
        where = np.flatnonzero((phase == ph) & ~moving)
        c, r = circles(formation(float(t[where[0]]))[0])
        mean[:, where] = c[:, None, :]
        radius[:, where] = r[:, None]
    for k in np.flatnonzero(moving):
        mean[:, k], radius[:, k] = circles(formation(float(t[k]))[0])
    return prediction.reference + mean, radius


INTERACTION_SPEED = 1e-5
"""m/s: a pair in the velocity cone whose relative speed is at most this is at rest, not interacting (the
run checks' ``core.checks.dynamic.INTERACTION_SPEED_TOLERANCE``: the same reading)."""


@dataclasses.dataclass(frozen=True)
class Contact:
    """What the collision terms would see between two groups over some samples of a prediction.

    Attributes:
        closest: the smallest distance between a robot of one group and one of the other, m (inf if none
            came within R_sense).
        t_closest: when, s (nan if never within R_sense).
        pair: (2,) the robots at that distance (global indices), (-1, -1) if none.
        t_sense: the first sample with a pair within R_sense, s (nan if none).
        t_last_sense: the last one, s.
        t_inside: the first sample with a pair inside R_safe, s (nan if none).
        t_interact: the first sample with a pair inside R_safe or in the active velocity cone, s (nan if none).
        t_last_interact: the last such sample, s (nan if none).
        interacting: (P, 2) the distinct pairs that interact (global indices, first group's robot first).
        inside: (Q, 2) the distinct pairs that come inside R_safe (a subset of ``interacting``).
        stride: samples were taken every ``stride`` control steps (1: all of them; more when the pairs x
            samples would exceed MAX_PAIR_SAMPLES).
    """

    closest: float
    t_closest: float
    pair: tuple[int, int]
    t_sense: float
    t_last_sense: float
    t_inside: float
    t_interact: float
    t_last_interact: float
    interacting: npt.NDArray[np.int64]
    inside: npt.NDArray[np.int64]
    stride: int = 1

    @property
    def meets(self) -> bool:
        """Whether the two groups come within R_sense of each other."""
        return bool(np.isfinite(self.t_sense))

    @property
    def interacts(self) -> bool:
        """Whether some pair comes inside R_safe or into the active velocity cone."""
        return bool(np.isfinite(self.t_interact))


def contact(
    positions_a: Array,
    positions_b: Array,
    velocities_a: Array,
    velocities_b: Array,
    t: Array,
    *,
    safe_radius: float,
    sense_radius: float,
    rows_a: npt.NDArray[np.int64],
    rows_b: npt.NDArray[np.int64],
    stride: int = 1,
    dense: bool | None = None,
) -> Contact:
    """The collision terms' view of two groups, sample by sample.

    A pair (i of a, j of b) interacts at a sample when it is inside R_safe (N^z, eq. 31) or within R_sense
    with the relative velocity v_i - v_j pointing into the R_safe cone around d = z_j - z_i (alpha < beta,
    eqs. 37-38: the line of the relative motion passes within R_safe, d . v > 0) at a relative speed above
    INTERACTION_SPEED.

    Args:
        positions_a, velocities_a: (S, m_a, 2) group a's robots, m and m/s; the same for b.
        t: (S,) sample times, s.
        safe_radius, sense_radius: R_safe and R_sense, m.
        rows_a, rows_b: (m_a,), (m_b,) the robots' global indices.
        stride: recorded in the result.
        dense: how a chunk's cone test is made, not what it finds: True on every pair-sample of the chunk (its
            (S, m_a, m_b) arrays, then masked to those within R_sense), False on those within R_sense alone
            (gathered by index); None: dense when at least DENSE_SHARE of the chunk's pair-samples are within
            R_sense (a large R_sense, such as four-swarms-centre's 10 m: gathering nearly every element costs
            more than testing them all). The same elementwise arithmetic, so the same result either way
            (``tests/core/geometry/test_contact_reference.py``, against the earlier code).
    """
    closest, t_closest, pair = float("inf"), float("nan"), (-1, -1)
    t_sense = t_last_sense = t_inside = t_interact = t_last = float("nan")
    m_a, m_b = positions_a.shape[1], positions_b.shape[1]
    ever_active = np.zeros((m_a, m_b), dtype=bool)  # the pairs that interact at some sample
    ever_inside = np.zeros((m_a, m_b), dtype=bool)
    r2_safe, r2_sense = safe_radius * safe_radius, sense_radius * sense_radius
    chunk = max(1, CONTACT_CHUNK // max(1, m_a * m_b))
    for lo in range(0, len(t), chunk):  # samples a chunk at a time: (m_a, m_b, S) arrays, bounded in size
        hi = min(lo + chunk, len(t))
        # (m_a, m_b, S): the samples along the last axis, x and y apart (a broadcast over small trailing axes,
        # (S, m_a, m_b, 2), costs several times as much for the same elementwise arithmetic)
        pa, pb, va, vb = (np.ascontiguousarray(x[lo:hi].transpose(2, 1, 0))
                          for x in (positions_a, positions_b, velocities_a, velocities_b))  # fmt: skip
        dx = pb[0][None, :, :] - pa[0][:, None, :]
        dy = pb[1][None, :, :] - pa[1][:, None, :]
        dist2 = dx**2 + dy**2
        near = dist2 < r2_sense
        sensed = np.flatnonzero(near.any(axis=(0, 1)))
        if not sensed.size:
            continue
        if not np.isfinite(t_sense):
            t_sense = float(t[lo + sensed[0]])
        t_last_sense = float(t[lo + sensed[-1]])
        flat = int(np.argmin(dist2.transpose(2, 0, 1)))  # the first closest in (sample, i, j) order
        k, rest = divmod(flat, m_a * m_b)
        i, j = divmod(rest, m_b)
        if dist2[i, j, k] < closest * closest:
            closest, t_closest = float(np.sqrt(dist2[i, j, k])), float(t[lo + k])
            pair = (int(rows_a[i]), int(rows_b[j]))
        if dense if dense is not None else near.mean() >= DENSE_SHARE:
            # Every pair-sample tested, then masked to those within R_sense.
            rx = va[0][:, None, :] - vb[0][None, :, :]
            ry = va[1][:, None, :] - vb[1][None, :, :]
            speed2 = rx**2 + ry**2
            toward = dx * rx + dy * ry
            across = dx * ry - dy * rx
            inside = near & (dist2 < r2_safe)
            cone = (toward > 0) & (across * across < r2_safe * speed2) & (speed2 > INTERACTION_SPEED**2)
            active = inside | (near & cone)
            at_inside = np.flatnonzero(inside.any(axis=(0, 1)))
            at_active = np.flatnonzero(active.any(axis=(0, 1)))
            first_inside = int(at_inside[0]) if at_inside.size else None
            first_active = int(at_active[0]) if at_active.size else None
            last_active = int(at_active[-1]) if at_active.size else None
            if at_inside.size:
                ever_inside |= inside.any(axis=2)
            if at_active.size:
                ever_active |= active.any(axis=2)
        else:
            # Only the pairs within R_sense can interact: their indices, and the cone test on them alone.
            ii, jj, kk = np.nonzero(near)
            dnx, dny = dx[ii, jj, kk], dy[ii, jj, kk]
            rx = va[0, ii, kk] - vb[0, jj, kk]
            ry = va[1, ii, kk] - vb[1, jj, kk]
            speed2 = rx**2 + ry**2
            toward = dnx * rx + dny * ry
            across = dnx * ry - dny * rx
            inside = dist2[ii, jj, kk] < r2_safe
            cone = (toward > 0) & (across * across < r2_safe * speed2) & (speed2 > INTERACTION_SPEED**2)
            active = inside | cone
            first_inside = int(kk[inside].min()) if inside.any() else None
            first_active = int(kk[active].min()) if active.any() else None
            last_active = int(kk[active].max()) if first_active is not None else None
            ever_inside[ii[inside], jj[inside]] = True
            ever_active[ii[active], jj[active]] = True
        if first_inside is not None and not np.isfinite(t_inside):
            t_inside = float(t[lo + first_inside])
        if first_active is not None:
            if not np.isfinite(t_interact):
                t_interact = float(t[lo + first_active])
            t_last = float(t[lo + last_active])
    return Contact(
        closest, t_closest, pair, t_sense, t_last_sense, t_inside, t_interact, t_last,
        _pairs(ever_active, rows_a, rows_b), _pairs(ever_inside, rows_a, rows_b), stride,
    )  # fmt: skip


def _pairs(marked: npt.NDArray[np.bool_], rows_a: npt.NDArray[np.int64], rows_b: npt.NDArray[np.int64]) -> Array:
    """(P, 2) the global indices of the marked (i of a, j of b) pairs, sorted by the first, then the second."""
    ii, jj = np.nonzero(marked)
    out = np.stack([np.asarray(rows_a)[ii], np.asarray(rows_b)[jj]], axis=1).astype(np.int64).reshape(-1, 2)
    return out[np.lexsort((out[:, 1], out[:, 0]))]


@dataclasses.dataclass(frozen=True)
class Meeting:
    """Two groups whose predicted robots come within R_sense of each other.

    Attributes:
        groups: (a, b) group indices, a < b.
        contact: what the collision terms would see (``Contact``).
        relative_velocity: (2,) dp_a/dt - dp_b/dt at the closest approach, m/s (the groups' relative velocity
            without their morphs).
        keys: (k_a, k_b) the key each group last reached at the closest approach (its picture then).
    """

    groups: tuple[int, int]
    contact: Contact
    relative_velocity: Array
    keys: tuple[int, int]


def _window_samples(prediction: Prediction, a: int, b: int, reach: float) -> npt.NDArray[np.int64]:
    """Samples at which the circles of groups a and b are within ``reach`` of each other."""
    centre, radius = prediction.circles
    gap = np.linalg.norm(centre[a] - centre[b], axis=1) - radius[a] - radius[b]
    return np.flatnonzero(gap < reach)


def pair_contact(prediction: Prediction, a: int, b: int, scenario: Scenario, *, samples=None) -> Contact:
    """The collision terms' view of groups a and b over the prediction (``contact``), at the samples whose
    group circles are within R_sense (or the given ones), every ``stride`` samples within MAX_PAIR_SAMPLES."""
    p = scenario.params
    if samples is None:
        samples = _window_samples(prediction, a, b, p.sense_radius)
    s = prediction.swarm.group_start
    rows_a, rows_b = np.arange(s[a], s[a + 1]), np.arange(s[b], s[b + 1])
    pairs = len(rows_a) * len(rows_b)
    stride = max(1, int(np.ceil(len(samples) * pairs / MAX_PAIR_SAMPLES))) if pairs else 1
    samples = np.asarray(samples, dtype=np.int64)[::stride]
    if not len(samples) or not pairs:
        nan = float("nan")
        none = np.zeros((0, 2), np.int64)
        return Contact(float("inf"), nan, (-1, -1), nan, nan, nan, nan, nan, none, none, stride)
    z, v = prediction.states(samples, np.concatenate([rows_a, rows_b]))
    m_a = len(rows_a)
    return contact(
        z[:, :m_a], z[:, m_a:], v[:, :m_a], v[:, m_a:], prediction.t[samples],
        safe_radius=p.safe_radius, sense_radius=p.sense_radius, rows_a=rows_a, rows_b=rows_b, stride=stride,
    )  # fmt: skip


def key_at(scenario: Scenario, group: int, t: float) -> int:
    """The key group ``group`` last reached at time t (0 without a storyboard)."""
    keys = scenario.groups[group].keys
    return max((k for k, key in enumerate(keys) if key.time <= t + 1e-9), default=0)


def _episodes(samples: npt.NDArray[np.int64]) -> list[npt.NDArray[np.int64]]:
    """Runs of consecutive sample indices."""
    if not len(samples):
        return []
    cuts = np.flatnonzero(np.diff(samples) > 1) + 1
    return np.split(samples, cuts)


def meetings(
    scenario: Scenario, prediction: Prediction | None = None, *, max_pairs: int | None = None
) -> list[Meeting]:
    """Every time two groups' predicted robots come within R_sense of each other, in order of first contact.

    A pair that meets, parts and meets again gives one meeting each time (each run of samples at which
    the groups' circles are within R_sense).

    Args:
        scenario: the program.
        prediction: its ``predict``, when made already.
        max_pairs: refuse (ValueError) when more pairs of groups than this come within R_sense (their circles).
    """
    prediction = prediction if prediction is not None else predict(scenario)
    found = []
    windows = window_pairs(prediction, scenario.params.sense_radius, max_pairs=max_pairs)
    for (a, b), samples in sorted(windows.items()):
        for run in _episodes(samples):
            c = pair_contact(prediction, a, b, scenario, samples=run)
            if not c.meets:
                continue
            k = int(np.searchsorted(prediction.t, c.t_closest - 1e-9))
            rel = prediction.velocity[a, k] - prediction.velocity[b, k]
            keys = (key_at(scenario, a, c.t_closest), key_at(scenario, b, c.t_closest))
            found.append(Meeting((a, b), c, rel, keys))
    return sorted(found, key=lambda m: (m.contact.t_sense, m.groups))


WINDOW_BLOCK = 64
"""Control steps per block of ``window_pairs``' search (each group's swept box over a block)."""


def window_pairs(
    prediction: Prediction, reach: float, *, max_pairs: int | None = None
) -> dict[tuple[int, int], npt.NDArray[np.int64]]:
    """Every pair of groups (a < b) whose circles come within ``reach`` of each other, with those samples
    (what ``_window_samples`` gives for the pair; pairs without such samples left out).

    Not pair by pair: over each block of WINDOW_BLOCK samples every group's circles sweep a box; a k-d tree
    of the boxes' centres finds the pairs whose boxes come within ``reach``, and only those pairs' circles are
    compared, sample by sample, all pairs of a block in one array.

    Raises:
        ValueError: more than ``max_pairs`` pairs (when given), as soon as that many are found.
    """
    centre, radius = prediction.circles
    n, steps = radius.shape
    if n < 2 or not steps:
        return {}
    found: dict[tuple[int, int], list[npt.NDArray[np.int64]]] = {}
    too_many = f"more than {max_pairs} pairs of groups come within {reach:g} m of each other (R_sense)"
    for lo in range(0, steps, WINDOW_BLOCK):
        hi = min(lo + WINDOW_BLOCK, steps)
        c, r = centre[:, lo:hi], radius[:, lo:hi]
        box_lo, box_hi = (c - r[..., None]).min(axis=1), (c + r[..., None]).max(axis=1)  # (n, 2)
        middle, half = 0.5 * (box_lo + box_hi), 0.5 * (box_hi - box_lo)
        diagonal = np.hypot(half[:, 0], half[:, 1])
        pairs = scipy.spatial.cKDTree(middle).query_pairs(2.0 * float(diagonal.max()) + reach, output_type="ndarray")
        if not len(pairs):
            continue
        ia, ib = pairs[:, 0], pairs[:, 1]
        # the boxes' gap along each axis; a pair whose boxes are farther apart than reach cannot come closer
        gap_xy = np.maximum(np.abs(middle[ia] - middle[ib]) - half[ia] - half[ib], 0.0)
        keep = np.hypot(gap_xy[:, 0], gap_xy[:, 1]) < reach
        ia, ib = ia[keep], ib[keep]
        per = max(1, CONTACT_CHUNK // (hi - lo))
        for start in range(0, len(ia), per):
            a, b = ia[start : start + per], ib[start : start + per]
            # the same formula as _window_samples, so the same samples
            gap = np.linalg.norm(centre[a, lo:hi] - centre[b, lo:hi], axis=2) - radius[a, lo:hi] - radius[b, lo:hi]
            p, k = np.nonzero(gap < reach)  # p ascending
            if not len(p):
                continue
            hits, first = np.unique(p, return_index=True)
            if max_pairs is not None and max(len(found), len(hits)) > max_pairs:
                raise ValueError(too_many)
            for q, ks in zip(hits.tolist(), np.split(k, first[1:]), strict=True):
                key = (int(min(a[q], b[q])), int(max(a[q], b[q])))
                found.setdefault(key, []).append(lo + ks)
            if max_pairs is not None and len(found) > max_pairs:
                raise ValueError(too_many)
    return {key: np.sort(np.concatenate(parts)) for key, parts in found.items()}
