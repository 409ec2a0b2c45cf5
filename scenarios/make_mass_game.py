"""Generator of the storyboard presets (format ``massgame.scenario/2``): ``mass-game.json`` and
``morph-breaks-a4.json``.

Run from the repository root: ``python -m scenarios.make_mass_game`` (writes both files next to
this one, in the canonical form ``massgame``'s own saver writes, so loading and saving them back
changes nothing). The geometry is here, as code, so that a change of it is a change of one number.

mass-game: four groups of 40 robots, three pictures each:
  1. a 5 x 8 grid at the group's start (two groups above, two below the field's centre line);
  2. after the first crossing (the two upper groups cross each other, so do the two lower ones),
     the groups stand on the centre line 16 m apart and morph into the letters M A S S;
  3. after the second crossing (holding their letters), they morph into circles.
Every shape is spaced SPACING > sqrt(2) R_safe, so A4 holds through every morph (the assignment's
bound, storyboard notes); morphs happen only while the groups stand 16 m or more apart, beyond
R_sense, so no robot that morphs interacts with another group (A3).

morph-breaks-a4: the notes' construction: a line of robots spaced d (R_safe < d < 1.3 R_safe) turned
by 80 degrees about its centre; the assignment keeps the order, so halfway neighbours are d cos 40
degrees < R_safe apart and A4 breaks at the middle of the morph.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from core import shapes

HERE = Path(__file__).resolve().parent
R_SAFE = 0.36  # Table 1
SPACING = 0.55
"""m between neighbours in every shape of mass-game: > sqrt(2) R_safe = 0.509 m (A4 through morphs)."""
ROBOTS = 40
"""Robots per group: a capital letter's outline needs about 40 points to read (core.shapes)."""
SLOTS = [(-24.0, 0.0), (-8.0, 0.0), (8.0, 0.0), (24.0, 0.0)]
"""m: where the letters M, A, S, S stand (16 m apart: beyond R_sense = 10 m edge to edge)."""
LETTERS = "MASS"
FIRST_CROSSING_AT = 0.0
MORPH_1 = (50.0, 20.0)
"""(time, duration) s of the morph into the letters: [30, 50] s."""
SECOND_CROSSING_AT = 60.0
MORPH_2 = (140.0, 20.0)
"""(time, duration) s of the morph into circles: [120, 140] s."""
DURATION = 180.0
GRAPH = "path"

# Each group: name, colour, start (the grid's centre), the slot of its letter, its final place.
# The upper pair crosses above the centre line, the lower pair below it, then each pair crosses
# again on the other side.
GROUPS = [
    ("red", "#e6194b", (-24.0, 20.0), 1, (-24.0, -20.0)),
    ("green", "#3cb44b", (-8.0, 20.0), 0, (-8.0, -20.0)),
    ("blue", "#4363d8", (8.0, -20.0), 3, (8.0, 20.0)),
    ("orange", "#f58231", (24.0, -20.0), 2, (24.0, 20.0)),
]


def _check(points: Any, what: str) -> None:
    problems = shapes.a4_problems(points, SPACING * 0.999)
    if problems:
        raise SystemExit(f"{what}: {problems[0]}")


def mass_game() -> dict[str, Any]:
    """The mass-game program as a format-2 document."""
    groups = []
    for name, color, start, slot, final in GROUPS:
        letter = LETTERS[slot]
        keys = [
            {"time": 0.0, "morph": 0.0, "template": {"kind": "grid", "spacing": SPACING, "rows": 5, "cols": 8}},
            {"time": MORPH_1[0], "morph": MORPH_1[1], "text": {"text": letter, "spacing": SPACING, "count": ROBOTS}},
            {"time": MORPH_2[0], "morph": MORPH_2[1], "template": {"kind": "circle", "spacing": SPACING}},
        ]
        _check(shapes.template("grid", ROBOTS, SPACING, rows=5, cols=8), f"{name} grid")
        _check(shapes.text_points(letter, spacing=SPACING, count=ROBOTS), f"{name} letter {letter}")
        _check(shapes.template("circle", ROBOTS, SPACING), f"{name} circle")
        groups.append({
            "name": name,
            "color": color,
            "shapes": keys,
            "graph": GRAPH,
            "start": list(start),
            "path": {
                "interpolation": "step",
                "waypoints": [
                    {"t": FIRST_CROSSING_AT, "at": list(SLOTS[slot])},
                    {"t": SECOND_CROSSING_AT, "at": list(final)},
                ],
            },
        })  # fmt: skip
    return {
        "format": "massgame.scenario/2",
        "name": "Mass game: grids, the word MASS, circles",
        "description": (
            "A mass-game program (storyboard, format 2): four groups of 40 robots, three pictures each. They "
            "start as 5 x 8 grids, two above and two below the field's centre line; the two upper groups cross "
            "each other, so do the two lower ones, and all four stand on the centre line 16 m apart, where they "
            f"morph (t {MORPH_1[0] - MORPH_1[1]:g}-{MORPH_1[0]:g} s) into the letters M A S S. Holding their "
            "letters they cross again in pairs on the other side and morph "
            f"(t {MORPH_2[0] - MORPH_2[1]:g}-{MORPH_2[0]:g} s) into circles. Every shape is spaced "
            f"{SPACING:g} m > sqrt(2) R_safe, so A4 holds through each morph; the groups morph only while "
            "more than R_sense apart (A3). Table 1 parameters, fixed (step) targets. Generated by "
            "scenarios/make_mass_game.py."
        ),
        "duration": DURATION,
        "settle_time": 20.0,
        "groups": groups,
    }


LINE_ROBOTS = 9
LINE_D = 0.42
"""m: the line's spacing d, R_safe < d < 1.3 R_safe (0.36 < 0.42 < 0.468)."""
TURN_DEG = 80.0
TURN = (30.0, 20.0)
"""(time, duration) s of the turn: [10, 30] s, halfway at 20 s."""


def morph_breaks_a4() -> dict[str, Any]:
    """The notes' line turned by 80 degrees, as a format-2 document."""
    line = [[round(x, 6) + 0.0, round(y, 6) + 0.0] for x, y in shapes.template("line", LINE_ROBOTS, LINE_D)]
    turned = [
        [round(x, 6) + 0.0, round(y, 6) + 0.0]
        for x, y in shapes.template("line", LINE_ROBOTS, LINE_D, heading=TURN_DEG)
    ]
    halfway = LINE_D * math.cos(math.radians(TURN_DEG / 2))
    return {
        "format": "massgame.scenario/2",
        "name": "A morph that breaks A4 halfway",
        "description": (
            f"The storyboard notes' construction: a line of {LINE_ROBOTS} robots spaced d = {LINE_D:g} m "
            f"(R_safe = {R_SAFE:g} m < d < 1.3 R_safe) turns by {TURN_DEG:g} degrees about its centre "
            f"(morph t {TURN[0] - TURN[1]:g}-{TURN[0]:g} s). Both keys keep A4, but the assignment keeps the "
            f"order, so halfway (t = {TURN[0] - TURN[1] / 2:g} s) neighbours are d cos {TURN_DEG / 2:g} deg = "
            f"{halfway:.3f} m apart: A4 is broken along the morph, and the check says so with the pair and "
            "the time. Table 1 parameters; the group holds still. Generated by scenarios/make_mass_game.py."
        ),
        "duration": 50.0,
        "settle_time": 10.0,
        "groups": [
            {
                "name": "line",
                "color": "#4363d8",
                "shapes": [
                    {"time": 0.0, "morph": 0.0, "points": line},
                    {"time": TURN[0], "morph": TURN[1], "points": turned},
                ],
                "graph": "path",
                "start": [0.0, 0.0],
                "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
            }
        ],
    }


def write(doc: dict[str, Any], name: str) -> Path:
    """``doc`` as ``massgame`` saves it (canonical), after loading it with every check of the format."""
    from core import scenario_file

    path = HERE / f"{name}.json"
    path.write_text(scenario_file.dumps(scenario_file.scenario_from_data(json.loads(json.dumps(doc)))))
    return path


def main(argv: list[str] | None = None) -> int:
    for doc, name in ((mass_game(), "mass-game"), (morph_breaks_a4(), "morph-breaks-a4")):
        print(write(doc, name))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
