"""``crossings.contact`` finds what it found before its dense path (``reference_contact``: the function as it
was, per pair-sample within R_sense): every field equal, on the meetings of the presets, in both of its paths."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core.files import scenario_file
from core.geometry import crossings


def reference_contact(
    positions_a: np.ndarray,
    positions_b: np.ndarray,
    velocities_a: np.ndarray,
    velocities_b: np.ndarray,
    t: np.ndarray,
    *,
    safe_radius: float,
    sense_radius: float,
    rows_a: np.ndarray,
    rows_b: np.ndarray,
    stride: int = 1,
) -> crossings.Contact:
    """``core.geometry.crossings.contact`` as it was at 133f810 (before the dense path), kept as the oracle."""
    closest, t_closest, pair = float("inf"), float("nan"), (-1, -1)
    t_sense = t_last_sense = t_inside = t_interact = t_last = float("nan")
    found: set[tuple[int, int]] = set()
    entered: set[tuple[int, int]] = set()
    r2_safe, r2_sense = safe_radius * safe_radius, sense_radius * sense_radius
    m_a, m_b = positions_a.shape[1], positions_b.shape[1]
    chunk = max(1, crossings.CONTACT_CHUNK // max(1, m_a * m_b))
    for lo in range(0, len(t), chunk):  # samples a chunk at a time: (S, m_a, m_b) arrays, bounded in size
        hi = min(lo + chunk, len(t))
        d = positions_b[lo:hi, None, :, :] - positions_a[lo:hi, :, None, :]
        dist2 = d[..., 0] ** 2 + d[..., 1] ** 2
        near = dist2 < r2_sense
        sensed = np.flatnonzero(near.any(axis=(1, 2)))
        if not sensed.size:
            continue
        if not np.isfinite(t_sense):
            t_sense = float(t[lo + sensed[0]])
        t_last_sense = float(t[lo + sensed[-1]])
        flat = int(np.argmin(dist2))
        k, rest = divmod(flat, m_a * m_b)
        i, j = divmod(rest, m_b)
        if dist2[k, i, j] < closest * closest:
            closest, t_closest = float(np.sqrt(dist2[k, i, j])), float(t[lo + k])
            pair = (int(rows_a[i]), int(rows_b[j]))
        # Only the pairs within R_sense can interact: their indices, and the cone test on them alone.
        kk, ii, jj = np.nonzero(near)
        dn = d[kk, ii, jj]
        rel = velocities_a[lo + kk, ii] - velocities_b[lo + kk, jj]
        speed2 = rel[:, 0] ** 2 + rel[:, 1] ** 2
        toward = dn[:, 0] * rel[:, 0] + dn[:, 1] * rel[:, 1]
        across = dn[:, 0] * rel[:, 1] - dn[:, 1] * rel[:, 0]
        inside = dist2[kk, ii, jj] < r2_safe
        cone = (toward > 0) & (across * across < r2_safe * speed2) & (speed2 > crossings.INTERACTION_SPEED**2)
        active = inside | cone
        if inside.any():
            if not np.isfinite(t_inside):
                t_inside = float(t[lo + kk[inside].min()])
            entered.update(zip(rows_a[ii[inside]].tolist(), rows_b[jj[inside]].tolist(), strict=True))
        if active.any():
            if not np.isfinite(t_interact):
                t_interact = float(t[lo + kk[active].min()])
            t_last = float(t[lo + kk[active].max()])
            found.update(zip(rows_a[ii[active]].tolist(), rows_b[jj[active]].tolist(), strict=True))
    pairs = np.array(sorted(found), dtype=np.int64).reshape(-1, 2)
    inside_pairs = np.array(sorted(entered), dtype=np.int64).reshape(-1, 2)
    return crossings.Contact(
        closest, t_closest, pair, t_sense, t_last_sense, t_inside, t_interact, t_last, pairs, inside_pairs, stride
    )


def _same(a: crossings.Contact, b: crossings.Contact) -> list[str]:
    """The fields in which two contacts differ (arrays element by element, floats bit for bit, nan = nan)."""
    bad = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            equal = x.shape == y.shape and np.array_equal(x, y)
        elif isinstance(x, float):
            equal = x == y or (np.isnan(x) and np.isnan(y))
        else:
            equal = x == y
        if not equal:
            bad.append(f.name)
    return bad


@pytest.mark.parametrize(
    "name", ["four-swarms-centre", "fig2-crossing", "simulation1", "experiment", "../bench/three-way-crossing"]
)
def test_contact_is_the_reference_on_the_presets_meetings_dense_or_gathered(name):
    """Each meeting window of each pair of groups (its first three episodes): the dense path, the gathered
    path and the default's choice give the reference's closest pair and distance, first and last times and
    interacting and inside pairs exactly. four-swarms-centre (R_sense 10 m) takes the dense path by default,
    the others (R_sense 1 to 2 m, few pairs near) the gathered one."""
    sc = scenario_file.load_scenario(f"scenarios/{name}.json")
    prediction = crossings.predict(sc)
    p = sc.params
    compared = interacting = inside = 0
    for (a, b), samples in sorted(crossings.window_pairs(prediction, p.sense_radius).items()):
        for run in crossings._episodes(samples)[:3]:
            s = prediction.swarm.group_start
            rows_a, rows_b = np.arange(s[a], s[a + 1]), np.arange(s[b], s[b + 1])
            z, v = prediction.states(run, np.concatenate([rows_a, rows_b]))
            m = len(rows_a)
            args = (z[:, :m], z[:, m:], v[:, :m], v[:, m:], prediction.t[run])
            kw = dict(safe_radius=p.safe_radius, sense_radius=p.sense_radius, rows_a=rows_a, rows_b=rows_b)
            want = reference_contact(*args, **kw)
            for dense in (None, True, False):
                assert _same(want, crossings.contact(*args, **kw, dense=dense)) == [], (name, a, b, dense)
            compared += 1
            interacting += bool(want.interacts)
            inside += len(want.inside)
    assert compared and interacting  # the comparison saw pairs that interact
    assert inside or name != "four-swarms-centre"  # and, where the preset has them, pairs inside R_safe


@pytest.mark.parametrize("seed", range(4))
def test_contact_is_the_reference_on_random_swarms_in_every_path(seed):
    """Random positions and velocities of two groups (7 and 5 robots, 300 samples, the pairs within R_sense
    from a few to most, some heading at each other from beyond R_sense, some at rest): every path, every field
    equal, across more than one chunk."""
    rng = np.random.default_rng(seed)
    samples, m_a, m_b = 300, 7, 5
    za, zb = rng.uniform(-3, 3, (samples, m_a, 2)), rng.uniform(-3, 3, (samples, m_b, 2))
    va, vb = rng.normal(0, 1, (samples, m_a, 2)), rng.normal(0, 1, (samples, m_b, 2))
    va[:, 0] = 0.0
    vb[:, 0] = 0.0  # a pair at rest: never in the cone
    t = np.arange(samples) * 0.1
    rows_a, rows_b = np.arange(m_a) + 3, np.arange(m_b) + 20
    chunk = crossings.CONTACT_CHUNK
    try:
        crossings.CONTACT_CHUNK = m_a * m_b * 64  # chunks of 64 samples
        for sense in (0.5, 2.0, 6.0):
            kw = dict(safe_radius=0.4, sense_radius=sense, rows_a=rows_a, rows_b=rows_b)
            want = reference_contact(za, zb, va, vb, t, **kw)
            assert want.interacts and len(want.inside)
            for dense in (None, True, False):
                assert _same(want, crossings.contact(za, zb, va, vb, t, **kw, dense=dense)) == [], (sense, dense)
    finally:
        crossings.CONTACT_CHUNK = chunk
