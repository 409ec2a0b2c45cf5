"""Peak memory of controller steps at N robots (a fresh process per N), against the same process
after building the scenario but before stepping (the baseline).

    python bench/memory.py             # N = 1,000 and 10,000
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import resource, sys
sys.path.insert(0, {root!r})
from bench.common import crossing_swarms
from core.control.controller import CrossingController
scenario, swarm, z, v, z_d, v_d, u_d = crossing_swarms({n})
controller = CrossingController(scenario.params, swarm)
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
for _ in range(20):
    out = controller(z, v, z_d, v_d, u_d)
after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(before, after, len(out.nz_pairs) + len(out.nv_active_pairs))
"""


def main() -> None:
    sys.path.insert(0, str(ROOT))
    from bench.common import machine_line

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, action="append")
    args = parser.parse_args()
    print(machine_line())
    print(f"{'N':>7} {'baseline MB':>12} {'peak MB':>9} {'steps add MB':>13} {'pairs':>7}")
    for n in args.n or [1000, 10000]:
        out = subprocess.run(
            [sys.executable, "-c", CHILD.format(root=str(ROOT), n=n)], capture_output=True, text=True, check=True
        )
        before, after, pairs = (int(x) for x in out.stdout.split())
        print(f"{n:>7} {before / 1024:>12.1f} {after / 1024:>9.1f} {(after - before) / 1024:>13.1f} {pairs:>7}")
        print(f"N={n} peak_mb={after / 1024:.1f} baseline_mb={before / 1024:.1f}")


if __name__ == "__main__":
    main()
