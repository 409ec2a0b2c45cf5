"""How long one designer edit takes on a storyboard program (every command reloads the document).

    python bench/storyboard_edit.py

Every accepted command is validated by the core loader, which resolves every key (templates, text
through matplotlib), runs the assignment of every morph and the A4 checks along them. Prints one
line per program ``<program>: robots=<n> keys=<k> edit_ms=<median of 5>``, then the machine.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.designer.document import Document  # noqa: E402
from bench.common import machine_line  # noqa: E402
from core.files import scenario_file  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def timed_edit(doc: Document, rounds: int = 5) -> float:
    """Median ms of one settings edit (the cheapest command: the whole reload is the cost)."""
    times = []
    for k in range(rounds):
        start = time.perf_counter()
        doc.edit("set_param", None, "epsilon", 0.1 + 0.001 * (k + 1))
        times.append((time.perf_counter() - start) * 1000)
    return statistics.median(times)


def programs() -> list[tuple[str, Document]]:
    out = [("mass-game.json", Document.from_scenario(scenario_file.load_scenario(ROOT / "scenarios/mass-game.json")))]
    text = Document.new()
    for i in range(4):
        text, gid = text.edit("add_group", None, "grid", rows=4, cols=6, spacing=1.0)
        text, _ = text.edit("add_key", gid, {"text": {"text": "MG"[i % 2], "spacing": 0.6}})
        text, _ = text.edit("add_key", gid, {"template": {"kind": "circle", "spacing": 1.0}})
    out.append(("4 x 24 robots, a letter and a circle each", text))
    big = Document.new()
    big, gid = big.edit("add_group", None, "grid", rows=30, cols=34, spacing=1.0)
    big, _ = big.edit("add_key", gid, {"template": {"kind": "disc", "spacing": 1.0}})
    out.append(("1,020 robots, grid to disc", big))
    return out


def main() -> None:
    for name, doc in programs():
        robots = sum(g.size for g in doc.scenario.groups)
        keys = sum(len(g.keys) for g in doc.scenario.groups)
        print(f"{name}: robots={robots} keys={keys} edit_ms={timed_edit(doc):.0f}")
    print(machine_line())


if __name__ == "__main__":
    main()
