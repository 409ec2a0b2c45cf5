"""Generator of the storyboard presets (format ``massgame.scenario/2``): ``mass-game.json`` and
``morph-breaks-a4.json``.

Run from the repository root: ``python -m scenarios.make_mass_game`` (writes both files next to
this one, in the canonical form ``massgame``'s own saver writes, so loading and saving them back
changes nothing). The geometry is here, as code, so that a change of it is a change of one number.

mass-game: four groups of 40 robots, three pictures each (and lanes between), drawn as a choreographer
would draw them and planned by the pass-through planner (``core.studies.passthrough.plan``, what
``massgame pass-through`` runs):
  1. the letters G A (above the field's centre line) and M E (below it) at the groups' starts: GAME;
  2. the two upper groups cross each other, and so do the two lower ones: drawn as letters walking
     through each other they would meet as walls and break (6) at 10 Hz (``massgame check`` warns), so
     the planner puts each pair in interleaved lanes for the crossing (a transit key: a shape passed
     through, not a picture), keeping every drawn key's time and shape;
  3. the groups stand on the centre line 20 m apart and morph into the letters M A S S;
  4. then into circles.
Letters and circles are spaced > sqrt(2) R_safe, so A4 holds through every morph (the assignment's bound,
storyboard notes; the planner checks its morphs exactly); the morphs into the lanes end before the pairs
come within R_sense and the later morphs happen while the groups stand more than R_sense apart, so no robot
that morphs interacts with another group (A3). ``drawn()`` is the program as drawn, so a test can plan it
again and compare it with the file.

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
from core.model.scenario import Scenario
from core.studies import passthrough

HERE = Path(__file__).resolve().parent
R_SAFE = 0.36  # Table 1
ROBOTS = 40
"""Robots per group: a capital letter's outline needs about 40 points to read (core.geometry.shapes)."""
SPACING = 0.6
"""m between neighbours in the letters and circles: > sqrt(2) R_safe = 0.509 m, so A4 holds through
every morph (the assignment's bound in the storyboard notes)."""
SLOTS = [(-30.0, 0.0), (-10.0, 0.0), (10.0, 0.0), (30.0, 0.0)]
"""m: where the letters M, A, S, S stand, 20 m apart (the circles, 7.6 m across, are then more than
R_sense = 10 m apart edge to edge, so no robot morphs while it interacts: A3)."""
FIRST = "GAME"
"""The first picture's letters, one a group in the order of GROUPS: G A above the centre line, M E below."""
LETTERS = "MASS"
DEPART = 20.0
"""s: the groups stand as G A M E at their starts until they set off."""
ARRIVE = 100.0
"""s: each group walks from its start to its slot on a timed path (at rest only at both ends, a smooth
blend of 30 m over 80 s: at most 0.70 m/s, halfway at 60 s, where the pairs cross in lanes), so its
targets move with feed-forward (v^d, u^d) and it arrives on time."""
MORPH_1 = (170.0, 20.0)
"""(time, duration) s of the morph into the letters: [150, 170] s, when the groups stand at their
slots, 20 m apart (more than R_sense)."""
MORPH_2 = (220.0, 20.0)
"""(time, duration) s of the morph into the circles: [200, 220] s."""
DURATION = 240.0
"""s: what a run needs: the circles are due at 220 s, held for the settle window of 20 s, over which
(8) asks every robot within 0.1 R_safe of its place."""
GRAPH = "path"

# Each group: name, colour, start (its first letter's centre), the slot of its letter. The upper pair
# (red, green) crosses above the centre line, the lower pair (blue, orange) below it.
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


def _text(letter: str) -> dict[str, Any]:
    return {"text": {"text": letter, "spacing": SPACING, "count": ROBOTS}}


def drawn_doc() -> dict[str, Any]:
    """The mass-game program as drawn (before the pass-through planner), a format-2 document."""
    groups = []
    _check(shapes.template("circle", ROBOTS, SPACING), "circle", SPACING)
    for (name, color, start, slot), first in zip(GROUPS, FIRST, strict=True):
        letter = LETTERS[slot]
        for shown in (first, letter):
            _check(shapes.text_points(shown, spacing=SPACING, count=ROBOTS), f"{name}'s letter {shown}", SPACING)
        keys = [
            {"time": 0.0, "morph": 0.0, **_text(first)},
            {"time": MORPH_1[0], "morph": MORPH_1[1], **_text(letter)},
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
                "waypoints": [{"t": DEPART, "at": list(start)}, {"t": ARRIVE, "at": list(SLOTS[slot])}],
            },
        })  # fmt: skip
    return {
        "format": "massgame.scenario/2",
        "name": "Mass game: G A M E cross in lanes, spell MASS, then form circles",
        "description": (
            f"A mass-game program (storyboard, format 2): four groups of {ROBOTS} robots. They start as the "
            f"letters G A (above the field's centre line) and M E (below it), {SPACING:g} m spaced, path graphs, "
            f"and stand until {DEPART:g} s; then each walks on a timed path to its slot on the centre line "
            f"(arriving at {ARRIVE:g} s): the two upper groups cross each other, so do the two lower ones. Drawn "
            "as letters walking through each other they would meet as walls and break (6) at 10 Hz (massgame "
            "check warns); the pass-through planner (massgame pass-through) morphs each pair into interleaved "
            "lanes along its relative velocity before they sense each other (transit keys), and they slide "
            "through each other: no robot comes near another group's robot, no collision term acts (no A3). "
            f"At their slots, 20 m apart, they morph (t {MORPH_1[0] - MORPH_1[1]:g}-{MORPH_1[0]:g} s) into the "
            f"letters M A S S and then (t {MORPH_2[0] - MORPH_2[1]:g}-{MORPH_2[0]:g} s) into circles; every drawn "
            "key is kept verbatim. Letters and circles are spaced more than sqrt(2) R_safe, so A4 holds through "
            "each morph. Table 1 parameters. The path graphs, made for the first letters, stretch up to 13 x in "
            "the later pictures: a graph warning, expected for pictures this unlike (each group keeps its graph "
            "for the whole program; the controller holds the formation whatever its edges' lengths). "
            "What a run shows (the test suite checks this against a fresh run): at 10 Hz (ZOH): (6) holds, (7) "
            "holds, (8) holds; stop: none; flags: graph; every picture stands at its place on time. Generated by "
            "scenarios/make_mass_game.py."
        ),
        "duration": DURATION,
        "settle_time": 20.0,
        "groups": groups,
    }


def drawn() -> Scenario:
    """The program as drawn, before planning."""
    from core.files import scenario_file

    return scenario_file.scenario_from_data(json.loads(json.dumps(drawn_doc())))


def planned() -> passthrough.Plan:
    """The plan of the drawn program (what ``mass-game.json`` holds: ``plan.scenario``)."""
    return passthrough.plan(drawn())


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
    from core.files import scenario_file

    plan = planned()
    if not plan.crossings or plan.shortfalls or plan.problems or plan.remaining:
        print(f"mass-game: not planned:\n{plan.report()}", file=sys.stderr)
        return 1
    path = HERE / "mass-game.json"
    path.write_text(scenario_file.dumps(plan.scenario))
    print(f"wrote {path}\n{plan.report()}")
    print(write(morph_breaks_a4(), "morph-breaks-a4"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
