"""app/designer/placing.py: a label goes beside the robots it names, on a side where its box holds no robot."""

from __future__ import annotations

import numpy as np

from app.designer import placing


def inside(spot: placing.Placed, points: np.ndarray) -> int:
    """How many points lie in the label's box on the ground, rebuilt from its anchor (viser's meaning)."""
    (x, y, _), (w, h) = spot.position, spot.size
    vertical, horizontal = spot.anchor.split("-")
    left = x if horizontal == "left" else x - w if horizontal == "right" else x - w / 2
    bottom = y - h if vertical == "top" else y if vertical == "bottom" else y - h / 2
    return int(np.sum((points[:, 0] >= left) & (points[:, 0] <= left + w)
                      & (points[:, 1] >= bottom) & (points[:, 1] <= bottom + h)))  # fmt: skip


def test_a_label_goes_to_the_first_side_clear_of_every_robot():
    letter = np.array([[x, y] for x in np.linspace(0, 4, 5) for y in np.linspace(0, 5, 6)])
    below = letter - [0.0, 5.6]  # another group 0.6 m under the letter: no room for a label there
    everyone = np.concatenate([letter, below])
    size = (3.0, 0.8)
    spot = placing.place(size, letter, everyone, gap=0.1, margin=0.1)
    assert spot.side == "above" and spot.anchor == "bottom-center", spot  # below is taken
    assert inside(spot, everyone) == 0
    alone = placing.place(size, letter, letter, gap=0.1, margin=0.1)
    assert alone.side == "below" and inside(alone, letter) == 0
    assert placing.place(size, letter, everyone, gap=0.1, margin=0.1, order=("right",)).anchor == "center-left"


def test_a_second_label_of_a_place_goes_just_outside_the_first():
    spot = placing.place((2.0, 0.5), np.zeros((1, 2)), np.zeros((1, 2)), gap=0.1, margin=0.2)
    nxt = spot.further((4.0, 0.5), 0.1)
    assert nxt.anchor == spot.anchor and nxt.position[1] < spot.position[1] - 0.5
