"""Load on a real `massgame serve`: 20 clients send 200 requests in all, mixing POST /api/simulate
and GET /api/health on loopback; prints the health latencies (p50, p95, max) and the answers.

    python bench/load.py                         # this checkout
    python bench/load.py --repo /tmp/orig        # another checkout (same script, e.g. an older commit)
    python bench/load.py --clients 20 --requests 200 --duration 5

The server is started as `python -m app.cli serve --port 0 --data TMP` from the chosen checkout; the
URL it prints is read, token and all (`open http://HOST:PORT/designer/?token=T`), and the token, if
any, is sent as `Authorization: Bearer T`. Environment variables pass through (for example
MASSGAME_RUN_WORKERS=thread to compare thread and process workers). Bounded: at most --requests
requests, each with a 60 s timeout, and the server is stopped at the end.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TRIANGLE = [[-0.3, -0.2], [0.3, -0.2], [0.0, 0.35]]


def body(duration: float) -> bytes:
    def group(name, start, goal):
        return {
            "name": name,
            "formation": TRIANGLE,
            "graph": "complete",
            "start": start,
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": goal}]},
        }

    doc = {
        "format": "massgame.scenario/1",
        "name": "load",
        "duration": duration,
        "groups": [group("red", [0.0, 0.0], [3.0, 3.0]), group("blue", [3.0, 0.0], [0.0, 3.0])],
    }
    return json.dumps(doc).encode()


def start_server(repo: Path, data: str, timeout: float = 60.0) -> tuple[subprocess.Popen, str, str | None]:
    """`massgame serve` from repo; (process, API base URL, token or None)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", "0", "--data", data],
        cwd=repo, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    deadline = time.monotonic() + timeout
    lines = []
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        match = re.search(r"open (http://\S+?)/designer/(?:\?token=(\S+))?", line)
        if match:
            threading.Thread(target=proc.stdout.read, daemon=True).start()  # keep the pipe drained
            return proc, match.group(1) + "/api", match.group(2)
    proc.kill()
    raise SystemExit("massgame serve printed no URL:\n" + "".join(lines))


def request(url: str, token: str | None, data: bytes | None = None) -> tuple[int, float]:
    headers = {"Content-Type": "application/json"} if data is not None else {}
    if token:
        headers["Authorization"] = f"Bearer {token}"
    req = urllib.request.Request(url, data=data, headers=headers, method="POST" if data is not None else "GET")
    t0 = time.perf_counter()
    try:
        with urllib.request.urlopen(req, timeout=60) as response:
            response.read()
            code = response.status
    except urllib.error.HTTPError as err:
        err.read()
        code = err.code
    except OSError:
        code = -1
    return code, time.perf_counter() - t0


def busy_health(api: str, token: str | None, count: int) -> list[float]:
    """Health latencies, one request at a time, while two background runs of 1,500 s (15,000 steps) compute."""
    payload = body(1500.0)
    ids = []
    for _ in range(2):
        headers = {"Content-Type": "application/json", **({"Authorization": f"Bearer {token}"} if token else {})}
        req = urllib.request.Request(f"{api}/runs", data=payload, headers=headers, method="POST")
        with urllib.request.urlopen(req, timeout=60) as response:
            ids.append(json.load(response)["run_id"])
    time.sleep(0.5)
    times = []
    for _ in range(count):
        times.append(request(f"{api}/health", token)[1])
        time.sleep(0.05)
    for run_id in ids:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        req = urllib.request.Request(f"{api}/runs/{run_id}", headers=headers, method="DELETE")
        with contextlib.suppress(OSError):
            urllib.request.urlopen(req, timeout=60).read()
    return times


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repo", type=Path, default=ROOT, help="checkout to serve from (default: this one)")
    parser.add_argument("--clients", type=int, default=20)
    parser.add_argument("--requests", type=int, default=200, help="requests in all, half simulate, half health")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds of each run")
    parser.add_argument(
        "--busy", type=int, default=40, metavar="N",
        help="then N sequential health requests while 2 long background runs compute (0: skip)",
    )  # fmt: skip
    args = parser.parse_args()
    payload = body(args.duration)
    with tempfile.TemporaryDirectory(prefix="massgame-load-") as data:
        proc, api, token = start_server(args.repo.resolve(), data)
        try:
            request(f"{api}/health", token)
            request(f"{api}/simulate", token, payload)  # warm up (worker start, imports)
            time.sleep(1.0)
            health: list[float] = []
            codes: dict[str, dict[int, int]] = {"simulate": {}, "health": {}}
            lock = threading.Lock()
            base, extra = divmod(args.requests, args.clients)
            per_client = [base + (i < extra) for i in range(args.clients)]

            def client(i: int, count: int) -> None:
                for r in range(count):
                    kind = "simulate" if (i + r) % 2 == 0 else "health"
                    code, dt = request(f"{api}/{kind}", token, payload if kind == "simulate" else None)
                    with lock:
                        codes[kind][code] = codes[kind].get(code, 0) + 1
                        if kind == "health":
                            health.append(dt)

            threads = [threading.Thread(target=client, args=(i, n)) for i, n in enumerate(per_client)]
            t0 = time.perf_counter()
            for t in threads:
                t.start()
            for t in threads:
                t.join(600)
            wall = time.perf_counter() - t0
            busy = busy_health(api, token, args.busy) if args.busy else []
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(20)
            except subprocess.TimeoutExpired:
                proc.kill()
    workers = os.environ.get("MASSGAME_RUN_WORKERS", "default")
    print(f"repo {args.repo.resolve()} (workers: {workers}), token: {'yes' if token else 'no'}")
    print(f"{args.clients} clients, {sum(per_client)} requests in {wall:.1f} s")
    print(
        f"health: {len(health)} answers, p50 {percentile(health, 0.5):.3f} s, p95 {percentile(health, 0.95):.3f} s, "
        f"max {max(health):.3f} s"
    )
    for kind, counts in codes.items():
        shown = ", ".join(f"{code}: {n}" for code, n in sorted(counts.items()))
        print(f"{kind}: {shown}")
    if busy:
        print(
            f"health while 2 long runs compute: {len(busy)} answers, p50 {percentile(busy, 0.5):.3f} s, "
            f"p95 {percentile(busy, 0.95):.3f} s, max {max(busy):.3f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
