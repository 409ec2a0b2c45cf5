"""The live view at scale: the designer's server frames/s and bytes/s at 1,024 and 10,000 robots.

For each size it computes a few frames, then replays them through the designer's render thread as
fast as it draws (at most 30 frames/s: frames are skipped, never queued) while a protocol-level
WebSocket client, connected like a browser, counts the bytes the server sends it. Each size is
measured in the view the designer picks (``scene.level_of_detail``: meshes up to 2,000 robots, points
above) and, for comparison, with the meshes forced. ``--live`` also plays the simulation itself and
prints how the drawing keeps up with it (sim steps/s alone and live, draws/s, frames behind).

What this does not measure: what a browser makes of these frames. Here Chromium renders with
SwiftShader (software WebGL, 2 vCPU), which draws under 1 frame/s at 10,000 robots whatever the server
sends; a GPU browser's frame rate needs a machine with a GPU.

    python bench/live.py                          # 1,024 and 10,000 robots, 5 s each
    python bench/live.py --robots 1024 --live     # also the live simulation of the stadium showcase
    python bench/live.py --robots 1024 --clients 2  # two browsers: each person's stage is drawn for them
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
import math
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import msgspec  # noqa: E402
import viser  # noqa: E402
import websockets  # noqa: E402

import core  # noqa: E402
from app import storage  # noqa: E402
from app.designer import scene  # noqa: E402
from app.designer.app import Designer  # noqa: E402
from app.designer.document import Document  # noqa: E402
from app.designer.player import SPEEDS  # noqa: E402
from app.designer.session import Session  # noqa: E402
from bench.common import machine_line  # noqa: E402

SHOWCASE = Path(__file__).resolve().parents[1] / "scenarios" / "stadium-showcase.json"
MAX_ROBOTS = 20_000  # a bound on --robots: the bench builds every array of that size


def big_program(n: int) -> core.Scenario:
    """n robots in groups of at most 1,000 (grids 0.8 m apart, path graphs) on a circle, each
    moving 3 m outwards: a program that moves without crossing (the view, not the controller, is
    measured). 1,024 is the stadium showcase."""
    if n == 1024:
        return core.load_scenario(SHOWCASE)
    groups = max(1, -(-n // 1000))
    sizes = [n // groups + (1 if g < n % groups else 0) for g in range(groups)]
    radius = max(6.0 * groups, 0.8 * int(max(sizes) ** 0.5) + 2.0)  # wide enough that no two grids overlap
    doc_groups = []
    for g, size in enumerate(sizes):
        cols = int(size**0.5) or 1
        formation = [[0.8 * (k % cols), 0.8 * (k // cols)] for k in range(size)]
        angle = 2 * math.pi * g / groups
        start = [radius * math.cos(angle), radius * math.sin(angle)]
        goal = [(radius + 3.0) * math.cos(angle), (radius + 3.0) * math.sin(angle)]
        doc_groups.append({
            "name": f"g{g}", "formation": formation, "graph": "path", "start": start,
            "path": {"interpolation": "smooth", "waypoints": [{"t": 0.0, "at": start}, {"t": 30.0, "at": goal}]},
        })  # fmt: skip
    doc = {
        "format": "massgame.scenario/1", "name": f"live bench {n}", "duration": 30.0,
        "params": {"sense_radius": 1.5}, "groups": doc_groups,
    }  # fmt: skip
    return core.files.scenario_file.scenario_from_data(doc)


class ByteCounter:
    """A WebSocket client of the viser server that registers like a browser and counts what it gets."""

    def __init__(self, port: int) -> None:
        self.port = port
        self.bytes = 0
        self.messages = 0
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self._thread.start()
        if not self._ready.wait(10):
            raise RuntimeError("the byte counter could not connect")

    async def _run(self) -> None:
        url = f"ws://127.0.0.1:{self.port}"
        async with websockets.connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None) as ws:
            await ws.send(msgspec.msgpack.encode({
                "type": "ViewerCameraMessage", "wxyz": (1, 0, 0, 0), "position": (0, -60, 60), "fov": 1.0,
                "near": 0.01, "far": 1000.0, "image_height": 900, "image_width": 1400, "look_at": (0, 0, 0),
                "up_direction": (0, 0, 1),
            }))  # fmt: skip
            self._ready.set()
            while not self._stop.is_set():
                try:
                    message = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                self.bytes += len(message)
                self.messages += 1

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)


def measure_view(scenario: core.Scenario, seconds: float, frames: int, forced_meshes: bool, clients: int = 1) -> dict:
    """Replay `frames` computed frames through the render thread for `seconds`, to `clients` browsers
    (each has its own layer: every person's stage is drawn for them); draws/s and bytes/s (all browsers)."""
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(scenario))
    threshold = scene.POINTS_ABOVE
    if forced_meshes:
        scene.POINTS_ABOVE = 10**9
    designer = Designer(server, session, storage.ScenarioStore(Path(tempfile.mkdtemp())))
    counters = [ByteCounter(server.get_port()) for _ in range(clients)]
    draws: list[tuple[float, float]] = []
    original = designer._render

    def counted() -> None:
        start = time.perf_counter()
        original()
        draws.append((start, time.perf_counter() - start))

    designer._render = counted  # the render thread looks the method up on every call
    try:
        player = session.player
        player.set_speed(float("inf"))
        player.play()
        deadline = time.monotonic() + 120
        while len(player.frames) < frames and time.monotonic() < deadline and player.status == "playing":
            time.sleep(0.05)
        player.pause()
        computed = len(player.frames)
        if not computed:
            raise SystemExit(f"bench/live.py: {scenario_size(scenario)} robots computed no frame: {player.message}")
        time.sleep(1.0)  # the first draws (whole scene) go out before the window
        bytes0, start = sum(c.bytes for c in counters), time.perf_counter()
        k = 0
        while time.perf_counter() - start < seconds:
            with session.lock:  # the frame on view changes as when a new one is computed (a "frame" redraw)
                for state in session.clients.values():
                    state.view_frame = k % computed
            designer._mark("frame")
            k += 1
            time.sleep(1 / 120)
        elapsed = time.perf_counter() - start
        sent = sum(c.bytes for c in counters) - bytes0
    finally:
        for counter in counters:
            counter.close()
        designer.close()
        scene.POINTS_ABOVE = threshold
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
    window = [d for t, d in draws if start <= t < start + elapsed]
    fps = len(window) / elapsed
    return {
        "robots": scenario_size(scenario),
        "clients": clients,
        "view": "meshes" if forced_meshes else scene.level_of_detail(scenario_size(scenario)),
        "frames/s": fps,
        "MB/s": sent / elapsed / 1e6,
        "KB/frame": sent / max(len(window), 1) / 1e3,
        "draw ms": 1e3 * sum(window) / max(len(window), 1),
    }


def scenario_size(scenario: core.Scenario) -> int:
    return sum(g.size for g in scenario.groups)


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


def measure_live(scenario: core.Scenario, seconds: float, speed: str) -> None:
    """The simulation playing in the designer: how the drawing keeps up with it."""
    n = scenario_size(scenario)
    alone = simulation_alone(scenario, seconds / 2)
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(scenario))
    designer = Designer(server, session, storage.ScenarioStore(Path(tempfile.mkdtemp())))
    counter = ByteCounter(server.get_port())  # one browser: its layer draws the frames
    draws, lags = [], []
    lock = threading.Lock()
    original = designer._render

    def counted() -> None:
        original()
        with lock:
            frames = session.player.frames
            draws.append(time.perf_counter())
            for view in list(designer.views.values()):
                if len(frames) and view.layer.drawn_k >= 0:
                    lags.append(len(frames) - 1 - view.layer.drawn_k)

    designer._render = counted
    time.sleep(1.0)
    session.player.set_speed(SPEEDS[speed])
    session.player.play()
    start = time.perf_counter()
    time.sleep(seconds)
    session.player.pause()
    elapsed = time.perf_counter() - start
    computed = len(session.player.frames)
    counter.close()
    designer.close()
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()
    fps = len([t for t in draws if t >= start]) / elapsed
    live = computed / elapsed
    print(
        f"live N={n} speed={speed} draws_per_s={fps:.1f} sim_steps_per_s={live:.1f} "
        f"alone_steps_per_s={alone:.1f} behind_frames={max(lags) if lags else 0}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[1024, 10_000])
    parser.add_argument("--seconds", type=float, default=5.0, help="replay window per measurement")
    parser.add_argument("--frames", type=int, default=20, help="frames computed, then replayed")
    parser.add_argument("--live", action="store_true", help="also play the simulation live")
    parser.add_argument("--speed", default="max", choices=tuple(SPEEDS))
    parser.add_argument("--clients", type=int, default=1, help="browsers connected (each draws its own frame)")
    args = parser.parse_args()
    if any(not 1 <= n <= MAX_ROBOTS for n in args.robots):
        parser.error(f"--robots: each between 1 and {MAX_ROBOTS}")
    if not 0 < args.seconds <= 60 or not 1 <= args.frames <= 200 or not 1 <= args.clients <= 8:
        parser.error("--seconds in (0, 60], --frames in 1..200, --clients in 1..8")
    print(machine_line())
    head = ("robots", "clients", "view", "frames/s", "MB/s", "KB/frame", "draw ms")
    print(" ".join(f"{h:>9}" for h in head))
    for n in args.robots:
        scenario = big_program(n)
        runs = [measure_view(scenario, args.seconds, args.frames, False, args.clients)]
        if scene.level_of_detail(n) == "points":
            runs.append(measure_view(scenario, args.seconds, args.frames, True, args.clients))
        for row in runs:
            cells = [
                f"{row['robots']}", f"{row['clients']}", row["view"], f"{row['frames/s']:.1f}", f"{row['MB/s']:.2f}",
                f"{row['KB/frame']:.0f}", f"{row['draw ms']:.1f}",
            ]  # fmt: skip
            print(" ".join(f"{c:>9}" for c in cells))
        if args.live:
            measure_live(scenario, args.seconds, args.speed)


if __name__ == "__main__":
    main()
