"""Lane blocks: their lanes, spacings and the half-lane interleave of two blocks."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.geometry import lanes


def test_lane_block_stands_in_parallel_lanes():
    e = np.array([math.cos(0.3), math.sin(0.3)])
    block = lanes.lane_block(40, lanes=5, lane_spacing=0.9, along_spacing=0.6, direction=e)
    n = lanes.across(e)
    lateral, along = block @ n, block @ e
    assert block.shape == (40, 2)
    assert np.allclose(sorted(set(np.round(lateral, 9))), 0.9 * (np.arange(5) - 2))
    for y in set(np.round(lateral, 9)):
        row = np.sort(along[np.isclose(lateral, y)])
        assert np.allclose(np.diff(row), 0.6)
    assert np.allclose(block.mean(axis=0), 0.0)
    assert lanes.lane_counts(41, 5) == [8, 8, 9, 8, 8]


@settings(max_examples=200, deadline=None)
@given(
    lateral=st.floats(-20, 20),
    ka=st.integers(1, 9),
    kb=st.integers(1, 9),
    w=st.floats(0.5, 2.0),
)
def test_interleaved_blocks_keep_half_a_lane_between_them(lateral, ka, kb, w):
    shift_a, shift_b = lanes.interleave_shift(lateral, ka, kb, w)
    assert abs(shift_a) <= w / 4 + 1e-12 and abs(shift_b) <= w / 4 + 1e-12
    a = (np.arange(ka) - (ka - 1) / 2) * w + shift_a + lateral
    b = (np.arange(kb) - (kb - 1) / 2) * w + shift_b
    # Every lane of a lies half a lane off every lane of b (modulo the lane spacing): interleaved.
    offset = np.mod(a[:, None] - b[None, :], w)
    assert np.allclose(offset, w / 2, atol=1e-9 * max(1.0, abs(lateral)))


def test_lane_count_follows_the_picture():
    e = np.array([1.0, 0.0])
    long_across = np.column_stack([np.zeros(40), np.arange(40) * 0.6])  # a line across the lanes
    long_along = long_across[:, ::-1]
    assert lanes.lane_count_for(long_across, direction=e, lane_spacing=0.9, along_spacing=0.6) > 8
    assert lanes.lane_count_for(long_along, direction=e, lane_spacing=0.9, along_spacing=0.6) <= 2
