"""Time and peak memory of each refusal (and acceptance) of a costly scenario, through the core
(parse + static checks), REST (POST /api/check) and the command line (`massgame check`); each case
in a fresh process, so its peak RSS (VmHWM) is its own; +MB is over the same process just
before parsing (imports done, body read). Then /api/health's latency while a large scenario,
inside every limit, is parsed and checked.

    python bench/load_refusals.py [PART_OF_A_CASE_NAME]
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.security.big_documents import one_group, text_bomb, text_doc  # noqa: E402  (the tests' own documents)


def many_waypoints():
    groups = [
        {
            "name": f"g{i}",
            "formation": [[0.0, 0.0]],
            "start": [3.0 * i, 0.0],
            "path": {"waypoints": [{"t": float(k), "at": [3.0 * i, 0.0]} for k in range(10_000)]},
        }
        for i in range(60)
    ]
    return {"format": "massgame.scenario/1", "name": "w", "duration": 10.0, "groups": groups}


def spacing(kind, value):
    """Issue 21 #2: a second key of this spacing (text 1e308 hung, template 1e308 printed RuntimeWarnings)."""
    second = {"kind": "grid", "spacing": value} if kind == "template" else {"text": "AB", "spacing": value}
    first = {"time": 0.0, "morph": 0.0, "template": {"kind": "grid", "spacing": 1.0, "count": 4}}
    return text_doc([first, {"time": 10.0, "morph": 5.0, kind: second}])


CASES = {
    "20 keys x 200-char text": text_bomb,
    "text spacing 1e308": lambda: spacing("text", 1e308),
    "text spacing 1e-320": lambda: spacing("text", 1e-320),
    "template spacing 1e308": lambda: spacing("template", 1e308),
    "50,000 robots, complete": lambda: one_group([[float(i), 0.0] for i in range(50_000)], "complete"),
    "5,000 robots, complete": lambda: one_group([[float(i), 0.0] for i in range(5_000)], "complete"),
    "633 robots, 200,028 explicit edges": lambda: one_group(
        [[float(i), 0.0] for i in range(633)], [[a, b] for a in range(633) for b in range(a + 1, 633)]
    ),
    "60 paths x 10,000 waypoints": many_waypoints,
    "50,000 collinear, delaunay (loads)": lambda: one_group([[0.5 * i, 0.25 * i] for i in range(50_000)], "delaunay"),
    "50,000 at one point, path (A1 flag)": lambda: one_group([[0.0, 0.0]] * 50_000, "path"),
}

CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
from core.checks import static
from core.files import scenario_file
from core.errors import ScenarioError
from fastapi.testclient import TestClient
from app.main import build_app
from app.settings import Settings
def hwm():  # this process's peak RSS, MB (ru_maxrss would include the parent's from before the fork)
    line = next(l for l in open("/proc/self/status") if l.startswith("VmHWM:"))
    return int(line.split()[1]) / 1024
body = Path(sys.argv[1]).read_bytes()
base = hwm()
start = time.perf_counter()
try:
    static.static_checks(scenario_file.parse_scenario(body, "body"))
    outcome = "loaded"
except ScenarioError as err:
    outcome = "refused: " + err.problems[0].message
core_s = time.perf_counter() - start
with tempfile.TemporaryDirectory() as tmp:
    client = TestClient(build_app(Settings(data_dir=Path(tmp))))
    start = time.perf_counter()
    r = client.post("/api/check", content=body, headers={"Host": "127.0.0.1", "Content-Type": "application/json"})
    rest_s = time.perf_counter() - start
peak = hwm()
print(json.dumps({"core_s": core_s, "rest_s": rest_s, "status": r.status_code, "base": base, "peak": peak,
                  "outcome": outcome}))
"""

HEALTH = r"""
import json, sys, tempfile, threading, time
from pathlib import Path
from fastapi.testclient import TestClient
from app.main import build_app
from app.settings import Settings
body = Path(sys.argv[1]).read_bytes()
headers = {"Host": "127.0.0.1", "Content-Type": "application/json"}
with tempfile.TemporaryDirectory() as tmp, TestClient(build_app(Settings(data_dir=Path(tmp)))) as client:
    done, latencies = threading.Event(), []
    def post():
        start = time.perf_counter()
        r = client.post("/api/check", content=body, headers=headers)
        post.result = (r.status_code, time.perf_counter() - start)
        done.set()
    worker = threading.Thread(target=post)
    worker.start()
    while not done.is_set():
        start = time.perf_counter()
        client.get("/api/health", headers={"Host": "127.0.0.1"})
        latencies.append(time.perf_counter() - start)
        time.sleep(0.02)
    worker.join()
print(json.dumps({"post": post.result, "health_max": max(latencies), "health_n": len(latencies)}))
"""


def run(args: list[str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)


def main(only: str | None = None) -> None:
    from bench.common import machine_line

    print(machine_line())
    print(f"{'case':<38} {'body KB':>8} {'core s':>7} {'REST s':>7} {'CLI s':>6} {'peak MB':>8} {'+MB':>5}  outcome")
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in CASES.items():
            if only is not None and only not in name:
                continue
            path = Path(tmp) / "case.json"
            path.write_text(json.dumps(make()))
            out = run(["-c", CHILD, str(path)])
            if out.returncode:
                print(f"{name:<38} failed: {out.stderr[-500:]}")
                continue
            r = json.loads(out.stdout.splitlines()[-1])
            start = time.perf_counter()
            cli = run(["-m", "app.cli", "check", str(path)])
            cli_s = time.perf_counter() - start
            print(
                f"{name:<38} {path.stat().st_size / 1024:>8.0f} {r['core_s']:>7.2f} {r['rest_s']:>7.2f} "
                f"{cli_s:>6.2f} {r['peak']:>8.0f} {r['peak'] - r['base']:>5.0f}  "
                f"{r['status']}, exit {cli.returncode}; {r['outcome'][:70]}"
            )
        if only is not None:
            return
        for special in ("/dev/zero", "fifo"):
            target = special
            if special == "fifo":
                import os

                target = str(Path(tmp) / "fifo.json")
                os.mkfifo(target)
            start = time.perf_counter()
            cli = run(["-m", "app.cli", "check", target], timeout=30)
            print(
                f"massgame check {special:<23} CLI {time.perf_counter() - start:.2f} s (with start-up), "
                f"exit {cli.returncode}: {cli.stderr.strip().splitlines()[-1]}"
            )
        path = Path(tmp) / "large.json"
        import numpy as np

        points = np.random.default_rng(0).uniform(0, 200, size=(50_000, 2)).round(3).tolist()
        path.write_text(json.dumps(one_group(points, "delaunay")))
        out = run(["-c", HEALTH, str(path)])
        r = json.loads(out.stdout.splitlines()[-1])
        print(
            f"/api/health during POST /api/check of 50,000 random robots (delaunay, {path.stat().st_size // 1024} KB): "
            f"check {r['post'][0]} in {r['post'][1]:.2f} s; health max {r['health_max'] * 1000:.0f} ms "
            f"over {r['health_n']} requests"
        )


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else None)  # a part of a case's name: only those cases
