"""The costly scenario documents that the bounded-loading tests (``tests/security/bounded.py``) and the
refusal benchmark (``bench/load_refusals.py``) both send: built here once, plain dicts (no imports), so
that the benchmark times the very documents the tests refuse."""

from __future__ import annotations

from typing import Any


def one_group(formation: list[list[float]], graph: Any) -> dict[str, Any]:
    """A format-1 scenario of one group with this formation and graph, standing still at the origin."""
    return {
        "format": "massgame.scenario/1",
        "name": "big",
        "duration": 10.0,
        "groups": [
            {
                "name": "g",
                "formation": formation,
                "graph": graph,
                "start": [0.0, 0.0],
                "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
            }
        ],
    }


def text_bomb(keys: int = 20, chars: int = 200) -> dict[str, Any]:
    """One group whose first shape is one point, then ``keys`` keys of ``chars``-character text (issue 21 #1:
    20 keys of 200 characters took 48.7 s in ``check`` before the shape cost was counted first)."""
    text = ("MASS GAME " * (chars // 10 + 1))[:chars]
    shapes = [{"time": 0.0, "morph": 0.0, "points": [[0.0, 0.0]]}]
    shapes += [{"time": 10.0 * (k + 1), "morph": 5.0, "text": {"text": text, "spacing": 0.6}} for k in range(keys)]
    return text_doc(shapes)


def text_doc(shapes: list[dict[str, Any]]) -> dict[str, Any]:
    """A format-2 scenario of one group with these storyboard keys (10 s apart, and 10 s after the last)."""
    return {
        "format": "massgame.scenario/2",
        "name": "text",
        "duration": 10.0 * (len(shapes) + 1),
        "groups": [
            {
                "name": "g",
                "graph": "path",
                "start": [0.0, 0.0],
                "path": {"waypoints": [{"t": 0.0, "at": [0.0, 0.0]}]},
                "shapes": shapes,
            }
        ],
    }
