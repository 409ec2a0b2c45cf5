"""Which lanes a crossing pair gets: direction, spacing and interleave, chosen on the predicted motion.

A pair's lanes run along its relative velocity (``core.geometry.lanes``); the blocks are centred on the shapes the
groups stand in before, one moved across by half a lane from the other. A choice is judged on the prediction
(``core.geometry.crossings``) with the blocks held through the meeting: it must never bring a pair inside R_safe
nor into a velocity cone, and keep the predicted clearance; the relative velocity may turn during a crossing, so
turned and wider lanes are tried in turn.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import numpy.typing as npt

from core.geometry import crossings
from core.geometry.lanes import across, interleave_shift, lane_block, lane_count_for
from core.model.scenario import Scenario

Array = npt.NDArray[np.float64]

TURNS_DEG = (0.0, 0.5, -0.5, 1.0, -1.0, 2.0, -2.0, 4.0, -4.0)
"""Degrees the lanes are turned from the relative velocity at the closest approach, tried in turn when the
relative velocity turns during the crossing."""
WIDENINGS = (1.0, 1.2, 1.4)
"""Lane spacings tried, as multiples of 2 lane_clearance R_safe."""


def held_contact(
    prediction: crossings.Prediction,
    scenario: Scenario,
    a: int,
    b: int,
    shape_a: Array,
    shape_b: Array,
    samples: npt.NDArray[np.int64],
) -> crossings.Contact:
    """What groups a and b would see of each other at these samples if they held these shapes ((m_a, 2), (m_b, 2)
    offsets from their predicted representative points, m)."""
    p = scenario.params
    s = prediction.swarm.group_start
    t = prediction.t[samples]
    za = prediction.reference[a, samples][:, None, :] + shape_a[None]
    zb = prediction.reference[b, samples][:, None, :] + shape_b[None]
    va = np.repeat(prediction.velocity[a, samples][:, None, :], len(shape_a), axis=1)
    vb = np.repeat(prediction.velocity[b, samples][:, None, :], len(shape_b), axis=1)
    return crossings.contact(
        za, zb, va, vb, t, safe_radius=p.safe_radius, sense_radius=p.sense_radius,
        rows_a=np.arange(s[a], s[a + 1]), rows_b=np.arange(s[b], s[b + 1]),
    )  # fmt: skip


def last_approach(
    prediction: crossings.Prediction,
    scenario: Scenario,
    a: int,
    b: int,
    shape_a: Array,
    shape_b: Array,
    samples: npt.NDArray[np.int64],
) -> float:
    """s: the last of these samples at which a robot of a approaches a robot of b within R_sense, the shapes held
    (nan if none): from then on the pair only moves apart."""
    r2 = scenario.params.sense_radius**2
    last = float("nan")
    for k in samples:
        za = prediction.reference[a, k] + shape_a
        zb = prediction.reference[b, k] + shape_b
        d = zb[None, :, :] - za[:, None, :]
        rel = prediction.velocity[a, k] - prediction.velocity[b, k]
        near = (d[..., 0] ** 2 + d[..., 1] ** 2) < r2
        toward = d[..., 0] * rel[0] + d[..., 1] * rel[1]
        if np.any(near & (toward > 0)) and float(np.hypot(*rel)) > crossings.INTERACTION_SPEED:
            last = float(prediction.t[k])
    return last


@dataclasses.dataclass(frozen=True)
class LaneChoice:
    """The lanes of a pair: the two blocks ((m_a, 2), (m_b, 2) offsets in slot order, m), their direction (2,),
    lane spacing (m), lanes per block and what the blocks, held, would see of each other (``crossings.Contact``)."""

    shapes: tuple[Array, Array]
    direction: Array
    spacing: float
    counts: tuple[int, int]
    contact: crossings.Contact


def choose(
    scenario: Scenario,
    prediction: crossings.Prediction,
    meeting: crossings.Meeting,
    pictures: tuple[Array, Array] | list[Array],
    *,
    lane_clearance: float,
    min_clearance: float,
    along_spacing: float,
) -> LaneChoice | str:
    """The lane blocks of a meeting's pair, or why there are none.

    Lanes along the relative velocity at the closest approach (then turned by TURNS_DEG, then wider by
    WIDENINGS, in turn): the first choice whose held blocks never interact in the prediction and keep
    ``min_clearance`` R_safe is taken; else the sentence says how close the best came.

    Args:
        scenario: the program; prediction: its prediction; meeting: the pair's meeting.
        pictures: the two groups' shapes before the lanes ((m_a, 2), (m_b, 2)), m: the blocks are centred on theirs.
        lane_clearance: half the lane spacing, x R_safe.
        min_clearance: x R_safe.
        along_spacing: m.
    """
    a, b = meeting.groups
    p = scenario.params
    rel = meeting.relative_velocity
    speed = float(np.hypot(*rel))
    names = scenario.groups[a].name, scenario.groups[b].name
    if speed <= 1e-6:
        return (f"{names[0]} and {names[1]} meet at rest relative to each other (relative speed {speed:.2g} m/s at "
                f"t = {meeting.contact.t_closest:.1f} s): lanes need a relative motion to align with")  # fmt: skip
    along = along_spacing
    base_angle = math.atan2(rel[1], rel[0])
    centre = [pictures[i].mean(axis=0) for i in range(2)]
    k_star = int(np.searchsorted(prediction.t, meeting.contact.t_closest))
    best: LaneChoice | None = None
    for widen in WIDENINGS:
        w = 2.0 * lane_clearance * p.safe_radius * widen
        for turn in TURNS_DEG:
            e = np.array([math.cos(base_angle + math.radians(turn)), math.sin(base_angle + math.radians(turn))])
            n = across(e)
            counts = tuple(
                lane_count_for(pictures[i], direction=e, lane_spacing=w, along_spacing=along) for i in range(2)
            )
            lateral = float(
                (prediction.reference[a, k_star] + centre[0] - prediction.reference[b, k_star] - centre[1]) @ n
            )
            shift = interleave_shift(lateral, counts[0], counts[1], w)
            blocks = tuple(
                lane_block(len(pictures[i]), lanes=counts[i], lane_spacing=w, along_spacing=along,
                                 direction=e, shift=shift[i]) + centre[i]
                for i in range(2)
            )  # fmt: skip
            reach = p.sense_radius + sum(float(np.hypot(*(blk - blk.mean(axis=0)).T).max()) for blk in blocks)
            gap = np.linalg.norm(
                prediction.reference[a] + blocks[0].mean(axis=0) - prediction.reference[b] - blocks[1].mean(axis=0),
                axis=1,
            )
            samples = np.flatnonzero(gap < reach)
            c = held_contact(prediction, scenario, a, b, blocks[0], blocks[1], samples)
            found = LaneChoice(blocks, e, w, counts, c)
            if best is None or (not c.interacts, c.closest) > (not best.contact.interacts, best.contact.closest):
                best = found
            if not c.interacts and c.closest >= min_clearance * p.safe_radius:
                return found
    assert best is not None
    return (
        f"{names[0]} and {names[1]}: no lanes keep them apart (the best, {best.spacing:.3g} m apart, comes to "
        f"{best.contact.closest:.3g} m{' and interacts' if best.contact.interacts else ''}): their relative velocity "
        "turns too much while they cross"
    )
