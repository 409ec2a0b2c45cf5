"""Generator of the storyboard presets (format ``massgame.scenario/2``): ``mass-game.json`` and
``morph-breaks-a4.json``.

Run from the repository root: ``python -m scenarios.make_mass_game`` (writes both files next to
this one, in the canonical form ``massgame``'s own saver writes, so loading and saving them back
changes nothing). The geometry is here, as code, so that a change of it is a change of one number.

mass-game: four groups of 40 robots, three pictures each:
  1. a 5 x 8 grid at the group's start (two groups above, two below the field's centre line);
  2. after the crossings (the two upper groups cross each other, holding their grids, and so do
     the two lower ones), the groups stand on the centre line 20 m apart and morph into the
     letters M A S S;
  3. then into circles.
Morph shapes are spaced > sqrt(2) R_safe, so A4 holds through every morph (the assignment's bound,
storyboard notes); morphs happen only while the groups stand more than R_sense apart, so no robot
that morphs interacts with another group (A3).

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

from core.geometry import shapes

HERE = Path(__file__).resolve().parent
R_SAFE = 0.36  # Table 1
ROBOTS = 40
"""Robots per group: a capital letter's outline needs about 40 points to read (core.geometry.shapes)."""
GRID_SPACING = 1.1
"""m between grid neighbours: the crossing shape. At 10 Hz two 40-robot swarms cross each other
without stepping past the formation barrier only as grids this sparse (the paper's are 1.2 m), with
the path graph running along the direction of travel; letters, circles, discs and wedges of 40
robots broke (6) at 10 Hz in every pair crossing tried (60 to 120 degrees, 20 to 30 m legs)."""
SPACING = 0.6
"""m between neighbours in the letters and circles: > sqrt(2) R_safe = 0.509 m, so A4 holds through
every morph (the assignment's bound in the storyboard notes)."""
SLOTS = [(-30.0, 0.0), (-10.0, 0.0), (10.0, 0.0), (30.0, 0.0)]
"""m: where the letters M, A, S, S stand, 20 m apart (the circles, 7.6 m across, are then more than
R_sense = 10 m apart edge to edge, so no robot morphs while it interacts: A3)."""
LETTERS = "MASS"
ARRIVE = 90.0
"""s: each group walks from its start to its slot on a timed path (at rest only at both ends, a
smooth blend of 30 m: at most 0.62 m/s, halfway at 45 s, where the pairs cross), so its targets
move with feed-forward (v^d, u^d) and it arrives on time; the crossing's disturbance then decays
with Table 1's slow tracking pole (about 34 s)."""
MORPH_1 = (170.0, 20.0)
"""(time, duration) s of the morph into the letters: [150, 170] s, when the groups stand at their
slots, 20 m apart (more than R_sense), and the crossing's disturbance has died down (the farthest
robot is 3.3 cm from its place at 170 s, measured; 0.25 R_safe = 9 cm is the picture's tolerance)."""
MORPH_2 = (220.0, 20.0)
"""(time, duration) s of the morph into the circles: [200, 220] s."""
DURATION = 240.0
"""s: what a run needs: the circles are due at 220 s, held for the settle window of 20 s, over which
(8) asks every robot within 0.1 R_safe of its place (every robot is, for good, from about 168 s)."""
GRAPH = "path"

# Each group: name, colour, start (the grid's centre), the slot of its letter. The upper pair
# (red, green) crosses above the centre line, the lower pair (blue, orange) below it; each grid
# stands with its long side (and its path graph) along the bisector of its pair's paths.
GROUPS = [
    ("red", "#e6194b", (-30.0, 22.0), 1),
    ("green", "#3cb44b", (-10.0, 22.0), 0),
    ("blue", "#4363d8", (10.0, -22.0), 3),
    ("orange", "#f58231", (30.0, -22.0), 2),
]


def _check(points: Any, what: str, spacing: float) -> None:
    """Every shape is checked against A4 (and its own spacing) before it is written."""
    problems = shapes.a4_problems(points, R_SAFE) or shapes.a4_problems(points, 0.999 * spacing)
    if problems:
        raise SystemExit(f"{what}: {problems[0]}")


def mass_game() -> dict[str, Any]:
    """The mass-game program as a format-2 document."""
    groups = []
    grid = {"kind": "grid", "spacing": GRID_SPACING, "rows": 5, "cols": 8, "heading": 90.0}
    _check(shapes.template("grid", ROBOTS, GRID_SPACING, rows=5, cols=8, heading=90.0), "grid", GRID_SPACING)
    _check(shapes.template("circle", ROBOTS, SPACING), "circle", SPACING)
    for name, color, start, slot in GROUPS:
        letter = LETTERS[slot]
        _check(shapes.text_points(letter, spacing=SPACING, count=ROBOTS), f"{name}'s letter {letter}", SPACING)
        keys = [
            {"time": 0.0, "morph": 0.0, "template": grid},
            {"time": MORPH_1[0], "morph": MORPH_1[1], "text": {"text": letter, "spacing": SPACING, "count": ROBOTS}},
            {"time": MORPH_2[0], "morph": MORPH_2[1], "template": {"kind": "circle", "spacing": SPACING}},
        ]
        groups.append({
            "name": name,
            "color": color,
            "shapes": keys,
            "graph": GRAPH,
            "start": list(start),
            "path": {
                "interpolation": "timed",
                "waypoints": [{"t": 0.0, "at": list(start)}, {"t": ARRIVE, "at": list(SLOTS[slot])}],
            },
        })  # fmt: skip
    return {
        "format": "massgame.scenario/2",
        "name": "Mass game: four grids cross and spell MASS, then form circles",
        "description": (
            f"A mass-game program (storyboard, format 2): four groups of {ROBOTS} robots, three pictures each. "
            f"They start as 5 x 8 grids ({GRID_SPACING:g} m, path graphs), two above and two below the field's "
            "centre line; the two upper groups cross each other, so do the two lower ones, and the four come to "
            f"stand on the centre line 20 m apart, where they morph (t {MORPH_1[0] - MORPH_1[1]:g}-{MORPH_1[0]:g} s) "
            f"into the letters M A S S and then (t {MORPH_2[0] - MORPH_2[1]:g}-{MORPH_2[0]:g} s) into circles. "
            f"Letters and circles are spaced {SPACING:g} m > sqrt(2) R_safe, so A4 holds through each morph; the "
            "groups morph only while more than R_sense apart. Table 1 parameters. Each group walks to its slot on "
            f"a timed path (at rest only at its start and at its slot, arriving at {ARRIVE:g} s), so the crossings "
            "happen while the targets move: A3 is flagged (the paper's Theorem 1 assumes fixed targets while groups "
            "interact; (6) and (7) hold in the run all the same). The timeline shows every picture at its place on "
            "time: the crossing's disturbance decays with Table 1's slow tracking (a 34 s pole), so the groups stand "
            f"at their slots until the letters' morph ({MORPH_1[0] - MORPH_1[1]:g} s); when the letters are due each "
            "group's farthest robot is 3.2 to 3.4 cm from its place (the tolerance is 9 cm), 0.9 to 1.0 cm for the "
            "circles; A3 is flagged from 25 to 50 s; the path graphs, made for the grids, stretch up to 7 x in the "
            "circles (a warning). "
            "What a run shows (the test suite checks this against a fresh run): at 10 Hz (ZOH): (6) holds, (7) "
            "holds, (8) holds; stop: none; flags: A3, graph; every picture stands at its place on time. Generated by "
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
TURN_DURATION = 40.0
"""s: what the run needs: the turn ends at 30 s (every robot is within 0.1 R_safe of its place
throughout), then the settle window of 10 s."""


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
            f"{halfway:.3f} m apart: A4 is broken along the morph (the check names the pairs and the time of "
            "the closest approach, exactly, from the straight-line segments), and the robots, following sigma(t), "
            "come inside R_safe of each other (A5). Table 1 parameters; the group holds still (no other group: no "
            "A3). What a run shows (the test suite checks this against a fresh run): at 10 Hz (ZOH): (6) holds, (7) "
            "holds, (8) holds; stop: none; flags: A4, A5. Generated by scenarios/make_mass_game.py."
        ),
        "duration": TURN_DURATION,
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
    from core.files import scenario_file

    path = HERE / f"{name}.json"
    path.write_text(scenario_file.dumps(scenario_file.scenario_from_data(json.loads(json.dumps(doc)))))
    return path


def main(argv: list[str] | None = None) -> int:
    for doc, name in ((mass_game(), "mass-game"), (morph_breaks_a4(), "morph-breaks-a4")):
        print(write(doc, name))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
