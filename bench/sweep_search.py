"""The sweep's batched pair search alone (``BatchSearch.interactions``), this tree's against another checkout's, on
the states of the README's sweep of simulation1 (20 runs: safe_radius 0.30:0.50:5 x sense_radius 1,2,5,10).

    python bench/sweep_search.py --base /tmp/base     # batches of 20 and of 10, every 3rd state, 3 rounds
    python bench/sweep_search.py --base /tmp/base --stride 1 --rounds 1

The states are those this tree's batches step through (one batch of 20, then two of 10: what each call of
``interactions`` is handed, every ``--stride``-th kept). Each state is searched by both trees' search in turn,
call by call (the order swapped every round), and each call's CPU time summed; the least sum of the rounds is
printed for each, with the ratio. Every output of the two (N^z, the sensed pairs, the cone, the closest pairs,
the spread runs) is compared bit for bit, with and without ``keep_pair_order``: the script stops at the first
difference. ``--base``: a checkout (``git worktree add /tmp/base <commit>``) whose
``core/control/batch_search.py`` is loaded beside this tree's (the rest of ``core`` is this tree's).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line  # noqa: E402
from core.control import batch_search  # noqa: E402
from core.model.scenario import Swarm  # noqa: E402
from core.sim.batch import Member, simulate_batch  # noqa: E402
from core.studies.sweep import combination_scenario, combinations, parse_vary  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
VARY = ("safe_radius=0.30:0.50:5", "sense_radius=1,2,5,10")


def states(stride: int) -> tuple[Swarm, dict[str, list]]:
    """The (z, v, run params, params) of every ``stride``-th search of a batch of 20 and of two of 10."""
    document = json.loads((ROOT / "scenarios" / "simulation1.json").read_text())
    runs = [combination_scenario(document, c) for c in combinations([parse_vary(x) for x in VARY])]
    kept: dict[str, list] = {"20": [], "10": []}
    found = batch_search.BatchSearch.interactions
    calls = [0]
    label = ["20"]

    def keep(self, z, v, g, params):
        if calls[0] % stride == 0:
            kept[label[0]].append((z.copy(), v.copy(), g, list(params)))
        calls[0] += 1
        return found(self, z, v, g, params)

    batch_search.BatchSearch.interactions = keep
    try:
        simulate_batch([Member(s) for s in runs])
        label[0] = "10"
        simulate_batch([Member(s) for s in runs[:10]])
        simulate_batch([Member(s) for s in runs[10:]])
    finally:
        batch_search.BatchSearch.interactions = found
    return Swarm.from_scenario(runs[0]), kept


def base_module(base: Path):
    spec = importlib.util.spec_from_file_location("base_batch_search", base / "core" / "control" / "batch_search.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["base_batch_search"] = module
    spec.loader.exec_module(module)
    return module


def same(a, b) -> str | None:
    """What differs between two ``BatchInteractions`` (bit for bit), or None."""
    for name in ("pairs", "near", "sensed"):
        for field in ("i", "j", "d", "dist"):
            x, y = getattr(getattr(a, name), field), getattr(getattr(b, name), field)
            if x.shape != y.shape or x.tobytes() != y.tobytes():
                return f"{name}.{field}"
    for field in ("active", "tangent", "rel_vel"):
        x, y = getattr(a.cone, field), getattr(b.cone, field)
        if x.shape != y.shape or x.tobytes() != y.tobytes():
            return f"cone.{field}"
    if a.nearest != b.nearest:
        return "nearest"
    return None if np.array_equal(a.spread, b.spread) else "spread"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--base", type=Path, required=True, help="the other checkout")
    parser.add_argument("--stride", type=int, default=3, help="keep every n-th state (default 3)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of timing (default 3)")
    args = parser.parse_args()
    print(machine_line())
    base = base_module(args.base)
    swarm, kept = states(args.stride)
    for keep_order in (True, False):
        for label, calls in kept.items():
            here, there = batch_search.BatchSearch(swarm, keep_pair_order=keep_order), base.BatchSearch(
                swarm, keep_pair_order=keep_order)  # fmt: skip
            for c, (z, v, g, params) in enumerate(calls):
                diff = same(here.interactions(z, v, g, params), there.interactions(z, v, g, params))
                if diff is not None:
                    print(f"DIFFERENT: batches of {label}, state {c}, keep_pair_order {keep_order}: {diff}")
                    return 1
    print(f"identical outputs on {sum(map(len, kept.values()))} states, with and without keep_pair_order")
    for label, calls in kept.items():
        sums: dict[str, list[float]] = {"this tree": [], "base": []}
        for r in range(args.rounds):
            searches = [("this tree", batch_search.BatchSearch(swarm, keep_pair_order=False)),
                        ("base", base.BatchSearch(swarm, keep_pair_order=False))]  # fmt: skip
            if r % 2:
                searches.reverse()
            spent = dict.fromkeys(sums, 0.0)
            for z, v, g, params in calls:
                for name, search in searches:
                    start = time.process_time()
                    search.interactions(z, v, g, params)
                    spent[name] += time.process_time() - start
            for name in sums:
                sums[name].append(spent[name])
        here, there = min(sums["this tree"]), min(sums["base"])
        rounds = ", ".join(f"{b / a:.2f}" for a, b in zip(sums["this tree"], sums["base"], strict=True))
        print(f"batches of {label}: {len(calls)} states, this tree {here * 1e3 / len(calls):.3f} ms a call, "
              f"base {there * 1e3 / len(calls):.3f} ms, base / this tree {there / here:.2f}x (rounds: {rounds})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
