"""The storyboard: each group's pictures over time, and the time-varying formation sigma(t).

A group has key shapes S_0, S_1, ... (``core.model.scenario.ShapeKey``), key k reached at t_k after a morph
of duration d_k over [t_k - d_k, t_k]. ``assign`` matches the robots to the slots of the next shape
(min sum of squared distances, CAPT), ``composed_offsets`` composes the matches from key to key
(P_0 = S_0, P_k[j] = S_k[pi_k(j)]), and ``Formation`` evaluates sigma(t), sigmadot(t), sigmaddot(t)
of every robot: straight lines between P_{k-1} and P_k with the quintic minimum-jerk profile
s = 10 tau^3 - 15 tau^4 + 6 tau^5, held still between morphs (``shared/spec/storyboard-notes.md``).

A format-1 group (no keys) has the constant sigma of ``Swarm.sigma``, and ``Formation`` hands
back exactly that array with zero derivatives, so format-1 runs are unchanged bit for bit.
"""

from __future__ import annotations

import dataclasses
import threading
import weakref
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from core.model import graphs

if TYPE_CHECKING:  # types only: core.model.scenario builds its DesiredTrajectory on this module (no import circle)
    from core.model.scenario import Group, Scenario, Swarm

Array = npt.NDArray[np.float64]

MAX_ASSIGNMENT_ROBOTS = 3_000
"""Robots of one group that morph (the assignment's cost matrix is m^2: 72 MB and about 2 s at 3,000)."""
MAX_ASSIGNMENT_ENTRIES = 40_000_000
"""Cost-matrix entries of all the morphs of a scenario together (sum of m^2 over the keys after the first)."""
MAX_KEYS = 100
"""Keys (pictures) of one group, the starting one included."""
MAX_KEY_POINTS = 500_000
"""Shape points of all keys of all groups together."""


def assign(previous: Array, shape: Array, *, where: str = "shape") -> npt.NDArray[np.int64]:
    """The robots' slots in the next shape: min sum of squared distances (CAPT).

    Args:
        previous: (m, 2) offsets P_{k-1} of the robots, m.
        shape: (m, 2) offsets S_k of the next shape's slots, m.
        where: the key's place, for messages.

    Returns:
        (m,) slot of each robot: P_k = shape[slots].

    Raises:
        ValueError: the counts differ, or the group is larger than MAX_ASSIGNMENT_ROBOTS.
    """
    m = previous.shape[0]
    if shape.shape[0] != m:
        raise ValueError(
            f"{where}: the shape has {shape.shape[0]} points, the group has {m} robots; they must be equal"
        )
    if m > MAX_ASSIGNMENT_ROBOTS:
        raise ValueError(
            f"{where}: a group of {m} robots cannot morph: the assignment is limited to "
            f"{MAX_ASSIGNMENT_ROBOTS} robots per group (its cost matrix is m^2)"
        )
    diff = previous[:, None, :] - shape[None, :, :]
    cost = diff[..., 0] ** 2 + diff[..., 1] ** 2
    import scipy.optimize  # here, not at the top: half a second of every command's start (scipy.linalg with it)

    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    slots = np.empty(m, dtype=np.int64)
    slots[rows] = cols
    return slots


_composed: dict[int, list[Array]] = {}
_composed_lock = threading.Lock()


def composed_offsets(group: Group) -> list[Array]:
    """P_0, P_1, ...: every key's offsets indexed by robot (each (m, 2), read-only); [formation] without keys.

    The assignment costs up to m^3: it is made once per group object (groups are immutable) and
    kept while the group lives.
    """
    found = _composed.get(id(group))
    if found is not None:
        return found
    check_keys(group)
    offsets = [np.asarray(group.formation, dtype=np.float64)]
    for k, key in enumerate(group.keys[1:], start=1):
        slots = assign(offsets[-1], key.offsets, where=f"group {group.name!r} shape {k}")
        offsets.append(np.ascontiguousarray(key.offsets[slots]))
    for array in offsets[1:]:
        array.setflags(write=False)
    with _composed_lock:
        if id(group) not in _composed:
            _composed[id(group)] = offsets
            weakref.finalize(group, _composed.pop, id(group), None)
    return offsets


def check_keys(group: Group) -> None:
    """Raise ValueError naming the group and the key when its keys are out of time order, a morph
    starts before the previous key is reached, or there are more than MAX_KEYS (a file's loading
    reports the same with places; this guards scenarios built in Python)."""
    if len(group.keys) > MAX_KEYS:
        raise ValueError(f"group {group.name!r}: {len(group.keys)} shapes, over the limit of {MAX_KEYS}")
    for k in range(1, len(group.keys)):
        key, before = group.keys[k], group.keys[k - 1]
        if key.time <= before.time:
            raise ValueError(f"group {group.name!r} shape {k}: times must increase: {key.time:g} after {before.time:g}")
        if key.time - key.morph < before.time:
            raise ValueError(
                f"group {group.name!r} shape {k}: the morph of {key.morph:g} s would start at "
                f"{key.time - key.morph:g} s, before the previous shape is reached at {before.time:g} s"
            )


@dataclasses.dataclass(frozen=True)
class Jump:
    """A zero-length morph's jump of the mix-up index: group ``group``'s key ``key``, by ``value`` m."""

    group: int
    key: int
    value: float


def mixup_jump(edges: npt.NDArray[np.int64], delta: Array) -> float:
    """max |L'(P_k - P_{k-1})|, m: how far a jump of sigma moves the mix-up index (z does not jump)."""
    if not len(delta):
        return 0.0
    return float(np.abs(graphs.laplacian(delta.shape[0], edges) @ delta).max())


def jumps(scenario: Scenario) -> list[Jump]:
    """The zero-length morphs that would jump the mix-up index to eps or beyond (refused: condition (6))."""
    found = []
    for gi, g in enumerate(scenario.groups):
        if len(g.keys) < 2:
            continue
        offsets = composed_offsets(g)
        for k in range(1, len(g.keys)):
            if g.keys[k].morph == 0:
                value = mixup_jump(g.edges, offsets[k] - offsets[k - 1])
                if value >= scenario.params.epsilon:
                    found.append(Jump(gi, k, value))
    return found


def profile(tau: float) -> tuple[float, float, float]:
    """The minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two derivatives in tau."""
    t2 = tau * tau
    s = t2 * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = 30.0 * t2 * (1.0 - tau) ** 2
    dds = 60.0 * tau * (1.0 + tau * (-3.0 + 2.0 * tau))
    return s, ds, dds


def profile_inverse(s):
    """tau with s(tau) = s for s in [0, 1] (the profile is monotone: bisection to the last bit).

    Args:
        s: a number or an array of them (clipped to [0, 1]).

    Returns:
        tau, a float for a number, else an array of the same shape. Near the ends the profile is
        flat (s = 1 - 10 (1 - tau)^3 + ...), so tau there is only as sharp as s allows.
    """
    target = np.clip(np.asarray(s, dtype=np.float64), 0.0, 1.0)
    lo, hi = np.zeros_like(target), np.ones_like(target)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        below = mid * mid * mid * (10.0 + mid * (-15.0 + 6.0 * mid)) < target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    tau = np.where(target <= 0.0, 0.0, np.where(target >= 1.0, 1.0, 0.5 * (lo + hi)))
    return float(tau) if tau.ndim == 0 else tau


_PROFILE = (0.0, 0.0, 0.0, 10.0, -15.0, 6.0)
"""s(y) = 10 y^3 - 15 y^4 + 6 y^5, lowest degree first."""


def _shifted_profile(alpha: float, beta: float) -> npt.NDArray[np.float64]:
    """(6,) coefficients in tau of s(alpha + beta tau), lowest degree first (binomial expansion)."""
    from math import comb

    q = np.zeros(6)
    for n, a_n in enumerate(_PROFILE):
        if a_n:
            for k in range(n + 1):
                q[k] += a_n * comb(n, k) * alpha ** (n - k) * beta**k
    return q


@dataclasses.dataclass(frozen=True)
class Morph:
    """One morph of one group: its robots' offsets move from ``start_offsets`` to ``end_offsets``.

    Attributes:
        group: group index.
        key: index of the key it reaches (>= 1).
        rows: (first, last + 1) global robot indices of the group.
        t_start, t_end: t_k - d_k and t_k, s.
        start_offsets: (m, 2) P_{k-1}, m.
        end_offsets: (m, 2) P_k, m.
    """

    group: int
    key: int
    rows: tuple[int, int]
    t_start: float
    t_end: float
    start_offsets: Array
    end_offsets: Array

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    @property
    def delta(self) -> Array:
        """(m, 2) P_k - P_{k-1}, m."""
        return self.end_offsets - self.start_offsets


@dataclasses.dataclass(frozen=True)
class _Phase:
    sigma: Array
    active: tuple[Morph, ...]


class Formation:
    """sigma(t), sigmadot(t), sigmaddot(t) of every robot (each (N, 2), group order).

    Between morphs the arrays are constant and shared from one call to the next (no allocation
    per step): treat them as read-only. The phases (the spans between consecutive morph starts and
    ends) are evaluated once each and a few are kept.

    Args:
        scenario: the groups and their keys.
        swarm: the flattened robots (its ``sigma`` is S_0).
        offsets: every group's composed offsets (``composed_offsets``), when computed already.
    """

    def __init__(self, scenario: Scenario, swarm: Swarm, offsets: list[list[Array]] | None = None) -> None:
        self._swarm = swarm
        self._zeros = np.zeros_like(swarm.sigma)
        self._zeros.setflags(write=False)
        self.static = not any(len(g.keys) > 1 for g in scenario.groups)
        self.offsets: list[list[Array]] = (
            offsets
            if offsets is not None
            else [composed_offsets(g) if len(g.keys) > 1 else [np.asarray(g.formation)] for g in scenario.groups]
        )
        morphs = []
        for gi, g in enumerate(scenario.groups):
            rows = (int(swarm.group_start[gi]), int(swarm.group_start[gi + 1]))
            for k, key in enumerate(g.keys[1:], start=1):
                morphs.append(
                    Morph(gi, k, rows, float(key.time - key.morph), float(key.time), self.offsets[gi][k - 1],
                          self.offsets[gi][k])
                )  # fmt: skip
        self.morphs: tuple[Morph, ...] = tuple(morphs)
        self.boundaries = np.unique(np.array([t for m in morphs for t in (m.t_start, m.t_end)], dtype=np.float64))
        self._phases: dict[int, _Phase] = {}
        self._lock = threading.Lock()  # a designer may evaluate one Formation from several threads

    def __getstate__(self) -> dict:
        # A run's checker (and so this) crosses process boundaries: the lock and the cache stay behind.
        state = dict(self.__dict__)
        del state["_lock"]
        state["_phases"] = {}
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._lock = threading.Lock()

    def phase(self, t: float) -> int:
        """Which span between morph boundaries t falls in (constant sigma and active morphs within one)."""
        return int(np.searchsorted(self.boundaries, t, side="right"))

    def moving(self, t: float) -> bool:
        """Whether some morph is under way at t (sigmadot may be non-zero)."""
        return not self.static and bool(self._phase(self.phase(t)).active)

    def last_change(self) -> float:
        """The end of the last morph, s (0 without morphs)."""
        return float(self.boundaries[-1]) if self.boundaries.size else 0.0

    def __call__(self, t: float) -> tuple[Array, Array, Array]:
        """(sigma, sigmadot, sigmaddot) at t, each (N, 2): m, m/s, m/s^2."""
        if self.static:
            return self._swarm.sigma, self._zeros, self._zeros
        phase = self._phase(self.phase(t))
        if not phase.active:
            return phase.sigma, self._zeros, self._zeros
        sigma = phase.sigma.copy()
        rate = np.zeros_like(sigma)
        accel = np.zeros_like(sigma)
        for m in phase.active:
            d = m.duration
            s, ds, dds = profile((t - m.t_start) / d)
            a, b = m.rows
            delta = m.end_offsets - m.start_offsets
            sigma[a:b] = m.start_offsets + s * delta
            rate[a:b] = (ds / d) * delta
            accel[a:b] = (dds / (d * d)) * delta
        return sigma, rate, accel

    def moving_within(self, t: float, period: float) -> bool:
        """Whether sigma changes anywhere in [t, t + period] (a morph under way, or one starting,
        ending or jumping inside it)."""
        if self.static:
            return False
        b = self.boundaries
        inside = np.searchsorted(b, t, side="right") < np.searchsorted(b, t + period, side="right")
        return bool(inside) or self.moving(t)

    def within_one_phase(self, t: float, period: float) -> bool:
        """Whether no morph starts, ends or jumps inside (t, t + period)."""
        b = self.boundaries
        return not np.any((b > t) & (b < t + period))

    def third_derivative_bound(self, t: float) -> float:
        """The sup of |d^3 sigma / dt^3| over the morphs under way at t, m/s^3 (60 |delta| / d^3: |s(3)| <= 60)."""
        if self.static:
            return 0.0
        return max(
            (60.0 / m.duration**3 * float(np.abs(m.end_offsets - m.start_offsets).max(initial=0.0))
             for m in self._phase(self.phase(t)).active),
            default=0.0,
        )  # fmt: skip

    def pieces(self, t: float, period: float) -> list[tuple[float, float, Array]]:
        """sigma(t + tau) over tau in [0, period] as polynomials in tau, piece by piece.

        The morph boundaries inside the period split it; on each piece every robot's sigma is a
        polynomial of degree 5 (a morph's quintic) or 0 (held).

        Returns:
            [(tau_start, tau_end, coefficients (6, N, 2), lowest degree first)], the pieces in order.
        """
        b = self.boundaries
        cuts = b[(b > t) & (b < t + period)] - t
        edges = [0.0, *cuts.tolist(), period]
        out = []
        for lo, hi in zip(edges[:-1], edges[1:], strict=True):
            phase = self._phase(self.phase(t + 0.5 * (lo + hi)))
            coef = np.zeros((6, *phase.sigma.shape))
            coef[0] = phase.sigma
            for m in phase.active:
                q = _shifted_profile((t - m.t_start) / m.duration, 1.0 / m.duration)
                a, e = m.rows
                delta = m.end_offsets - m.start_offsets
                coef[:, a:e] = q[:, None, None] * delta[None]
                coef[0, a:e] += m.start_offsets
            out.append((lo, hi, coef))
        return out

    def _phase(self, p: int) -> _Phase:
        found = self._phases.get(p)
        if found is not None:
            return found
        b = self.boundaries
        if p == 0:
            t = float("-inf")
        elif p == len(b):
            t = float("inf")
        else:
            t = 0.5 * (b[p - 1] + b[p])
        sigma = self._swarm.sigma.copy()
        active = []
        for m in self.morphs:
            a, e = m.rows
            if m.t_end <= t:
                sigma[a:e] = m.end_offsets  # keys in time order: the last completed one stays
            elif m.t_start <= t < m.t_end:
                active.append(m)
                sigma[a:e] = m.start_offsets
        sigma.setflags(write=False)
        found = _Phase(sigma, tuple(active))
        with self._lock:
            while len(self._phases) >= 8:
                self._phases.pop(next(iter(self._phases)))
            self._phases[p] = found
        return found


# ---------------------------------------------------------------------------------------------
# A4 along a morph


CANDIDATE_PAIRS = 200_000
"""Pairs of one morph that may come within R_safe (|a| or |b| <= sqrt(2) R_safe) that are tested; a
morph with more has shapes far denser than A4 allows at its keys, which that check reports."""


@dataclasses.dataclass(frozen=True)
class CloseApproach:
    """The pairs of one morph that come within a radius of each other, found exactly.

    Attributes:
        morph: the morph.
        pairs: (P, 2) robot indices within the group (j < l).
        distance: (P,) the smallest distance of each pair along the morph, m.
        time: (P,) when it is reached, s.
        t_in, t_out: (P,) the interval in which the pair is within the radius, s.
        candidates: how many pairs were tested (the others cannot come within the radius).
    """

    morph: Morph
    pairs: npt.NDArray[np.int64]
    distance: Array
    time: Array
    t_in: Array
    t_out: Array
    candidates: int


def segment_minimum(a: Array, b: Array) -> tuple[Array, Array]:
    """The exact minimum of ||(1 - s) a + s b|| over s in [0, 1], pair by pair.

    Args:
        a, b: (P, 2) a pair's relative offsets at the start and at the end of a morph, m.

    Returns:
        ((P,) minimum distances, m; (P,) s at the minimum: clip(-a.(b - a) / |b - a|^2, 0, 1)).
    """
    d = b - a
    dd = d[:, 0] ** 2 + d[:, 1] ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(dd > 0, -(a[:, 0] * d[:, 0] + a[:, 1] * d[:, 1]) / dd, 0.0)
    s = np.clip(s, 0.0, 1.0)
    p = a + s[:, None] * d
    return np.hypot(p[:, 0], p[:, 1]), s


def close_approaches(morph: Morph, radius: float) -> CloseApproach:
    """The pairs of a morph whose offsets come to ``radius`` or closer (A4 along the morph: R_safe).

    Only pairs with |a| or |b| <= sqrt(2) radius can (the assignment's bound, notes "Which robot goes
    where"): they are found with a k-d tree on each shape, then each is tested exactly
    (``segment_minimum``); the time follows by inverting the minimum-jerk profile.
    """
    import scipy.spatial

    start, end = morph.start_offsets, morph.end_offsets
    reach = float(np.sqrt(2.0) * radius)
    trees = [scipy.spatial.cKDTree(x) for x in (start, end)]
    m = start.shape[0]
    counts = [int(round((float(tree.count_neighbors(tree, reach)) - m) / 2)) for tree in trees]  # O(m) memory
    if sum(counts) > CANDIDATE_PAIRS:
        empty = np.zeros(0)
        return CloseApproach(morph, np.zeros((0, 2), np.int64), empty, empty, empty, empty, sum(counts))
    found = [tree.query_pairs(reach, output_type="ndarray") for tree in trees]
    pairs = np.unique(np.concatenate(found).reshape(-1, 2), axis=0)
    a = start[pairs[:, 1]] - start[pairs[:, 0]]
    b = end[pairs[:, 1]] - end[pairs[:, 0]]
    dist, s = segment_minimum(a, b)
    bad = dist <= radius
    a, b, s, dist, pairs = a[bad], b[bad], s[bad], dist[bad], pairs[bad]
    # |a + s (b - a)|^2 <= radius^2 between the roots of a quadratic in s.
    d = b - a
    k2 = np.sum(d * d, axis=1)
    k1 = 2.0 * np.sum(a * d, axis=1)
    k0 = np.sum(a * a, axis=1) - radius * radius
    root = np.sqrt(np.maximum(k1 * k1 - 4.0 * k2 * k0, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        s_in = np.where(k2 > 0, (-k1 - root) / (2.0 * k2), 0.0)
        s_out = np.where(k2 > 0, (-k1 + root) / (2.0 * k2), 1.0)
    s_in, s_out = np.clip(s_in, 0.0, 1.0), np.clip(s_out, 0.0, 1.0)

    def when(values: Array) -> Array:
        return morph.t_start + morph.duration * np.asarray(profile_inverse(values)).reshape(-1)

    return CloseApproach(morph, pairs.astype(np.int64), dist, when(s), when(s_in), when(s_out), sum(counts))
