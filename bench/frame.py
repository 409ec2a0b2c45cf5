"""Python time to push one frame of N robots to the designer's stage (positions, velocity segments,
graph edges, colours, labels), against a bare batched-positions assignment (viser's floor).

    python bench/frame.py              # N = 1,000 and 10,000
"""

from __future__ import annotations

import argparse
import contextlib
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import viser  # noqa: E402

from app import storage  # noqa: E402
from app.designer.app import Designer  # noqa: E402
from app.designer.document import Document  # noqa: E402
from app.designer.player import Frame  # noqa: E402
from app.designer.session import Session  # noqa: E402
from bench.common import crossing_swarms, machine_line  # noqa: E402


def measure(n: int, frames: int = 60) -> tuple[float, float]:
    scenario, swarm, z, v, z_d, _, _ = crossing_swarms(n)
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(scenario))
    designer = Designer(server, session, storage.ScenarioStore(Path(tempfile.mkdtemp())), live=False)
    designer.render_now()
    rng = np.random.default_rng(0)
    player = session.player
    stage_times, floor_times = [], []
    for k in range(frames):
        zk = z + rng.normal(scale=0.01, size=z.shape)
        player.frames.append(Frame(k, 0.1 * k, zk, v, z_d, np.zeros(len(swarm.group_names)), 1.0, 1.0))
        start = time.perf_counter()
        designer.stage.draw_frame()
        stage_times.append(time.perf_counter() - start)
        pos = np.concatenate([zk, np.full((n, 1), 0.12)], axis=1)
        start = time.perf_counter()
        designer.stage._robots.batched_positions = pos
        floor_times.append(time.perf_counter() - start)
    designer.close()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
    return statistics.median(stage_times) * 1e3, statistics.median(floor_times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, action="append")
    args = parser.parse_args()
    print(machine_line())
    print(f"{'N':>7} {'stage frame ms':>15} {'positions only ms':>18}")
    for n in args.n or [1000, 10000]:
        frame_ms, floor_ms = measure(n)
        print(f"{n:>7} {frame_ms:>15.3f} {floor_ms:>18.3f}")
        print(f"N={n} frame_ms={frame_ms:.3f} positions_only_ms={floor_ms:.3f}")


if __name__ == "__main__":
    main()
