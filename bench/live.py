"""The live preview with N robots: how many frames per second the designer draws while the
simulation runs, and how far the drawn frame trails the newest computed one. Frames are skipped,
never queued: the render loop draws the newest state at most 30 times a second. The baseline is the
simulation alone (steps per second without a designer).

    python bench/live.py                       # the 1,024-robot stadium showcase, 8 s at speed max
    python bench/live.py --speed x1            # real time
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import viser  # noqa: E402

import core  # noqa: E402
from app import storage  # noqa: E402
from app.designer.app import Designer  # noqa: E402
from app.designer.document import Document  # noqa: E402
from app.designer.player import SPEEDS  # noqa: E402
from app.designer.session import Session  # noqa: E402
from bench.common import machine_line  # noqa: E402

SHOWCASE = Path(__file__).resolve().parents[1] / "scenarios" / "stadium-showcase.json"


def simulation_alone(scenario, seconds: float) -> float:
    count = 0
    deadline = time.perf_counter() + seconds

    def on_step(info):
        nonlocal count
        count += 1
        return time.perf_counter() < deadline

    start = time.perf_counter()
    core.simulate(scenario, on_step=on_step)
    return count / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(SHOWCASE))
    parser.add_argument("--seconds", type=float, default=8.0)
    parser.add_argument("--speed", default="max", choices=tuple(SPEEDS))
    args = parser.parse_args()
    print(machine_line())
    scenario = core.load_scenario(args.scenario)
    n = sum(g.size for g in scenario.groups)
    alone = simulation_alone(scenario, args.seconds / 2)

    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(scenario))
    designer = Designer(server, session, storage.ScenarioStore(Path(tempfile.mkdtemp())))
    draws, lags = [], []
    lock = threading.Lock()
    original = designer.render_now

    def counted() -> None:
        original()
        with lock:
            frames = session.player.frames
            shown = session.player.frame(session.view_frame)
            draws.append(time.perf_counter())
            if frames and shown is not None:
                lags.append(frames[-1].k - shown.k)

    designer.render_now = counted  # the render thread looks the method up on every call
    time.sleep(1.0)
    session.player.set_speed(SPEEDS[args.speed])
    session.player.play()
    start = time.perf_counter()
    time.sleep(args.seconds)
    session.player.pause()
    elapsed = time.perf_counter() - start
    computed = len(session.player.frames)
    designer.close()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
    window = [t for t in draws if t >= start]
    fps = len(window) / elapsed
    worst_lag = max(lags) if lags else 0
    live = computed / elapsed
    head = ("robots", "speed", "sim steps/s alone", "sim steps/s live", "draws/s", "behind (frames)")
    print(" ".join(f"{h:>{max(7, len(h))}}" for h in head))
    row = (n, args.speed, f"{alone:.1f}", f"{live:.1f}", f"{fps:.1f}", worst_lag)
    print(" ".join(f"{str(v):>{max(7, len(h))}}" for v, h in zip(row, head, strict=True)))
    print(f"N={n} speed={args.speed} draws_per_s={fps:.1f} sim_steps_per_s={live:.1f} alone_steps_per_s={alone:.1f}")


if __name__ == "__main__":
    main()
