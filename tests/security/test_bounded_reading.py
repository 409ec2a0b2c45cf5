"""Issue 21, finding 1 (the server's part): a body that is slow to read is read where it can be stopped.

Two ``POST /api/check`` whose clients gave up after 5 s left every route with a body without an answer
for 40 s and more, the server burning CPU with no client, and SIGINT left it alive 140 s: the bodies
were read in threads, which run to their end. Now each is read in a worker process (``app.parsing``)
that is killed when its client goes, when it takes over ``parse_time_limit``, or when the server stops.

The slow body here is a valid one, not a bomb: thousands of small groups with Delaunay graphs (4.6 MB,
about 17 s to read on the machine these tests were written on).
"""

from __future__ import annotations

import concurrent.futures
import json
import signal
import socket
import time
from pathlib import Path
from urllib.parse import urlsplit

from fastapi.testclient import TestClient

from app.main import build_app
from app.settings import Settings
from tests.app.browser import api_url, request_json, serving, token_of
from tests.proc import cpu_seconds, descendants, still_there

SMALL = Path("scenarios/experiment.json").read_bytes()


def slow_body(groups: int = 5000) -> bytes:
    """A valid scenario that takes long to read: ``groups`` groups of 10 robots, Delaunay graphs, 20 waypoints."""
    every = []
    for k in range(groups):
        x0, y0 = 10.0 * (k % 70), 10.0 * (k // 70)
        every.append({
            "name": f"g{k}", "formation": [[0.5 * (i % 4), 0.5 * (i // 4)] for i in range(10)], "graph": "delaunay",
            "start": [x0, y0], "path": {"waypoints": [{"t": 5.0 * j, "at": [x0 + 0.1 * j, y0]} for j in range(20)]},
        })  # fmt: skip
    return json.dumps({"format": "massgame.scenario/1", "name": "slow", "duration": 100.0, "groups": every}).encode()


SLOW = slow_body()


def send_body(url: str, path: str, body: bytes) -> socket.socket:
    """A POST of ``body`` to the server that printed ``url``, sent whole; the answer is left unread."""
    port = urlsplit(url).port
    sock = socket.create_connection(("127.0.0.1", port), timeout=30)
    head = (
        f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nAuthorization: Bearer {token_of(url)}\r\n"
        f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n"
    ).encode()
    sock.sendall(head + body)
    return sock


def tree_cpu(root: int, seconds: float) -> float:
    """CPU seconds the process ``root`` and everything below it burn in the next ``seconds``."""
    pids = [root, *descendants(root)]
    before = cpu_seconds(pids)
    time.sleep(seconds)
    after = cpu_seconds([root, *descendants(root)])
    return sum(t - before.get(pid, 0.0) for pid, t in after.items())


def test_a_reading_whose_client_has_gone_is_stopped(tmp_path):
    with serving(data=tmp_path) as (proc, url):
        time.sleep(3)  # the workers are started
        readers = [send_body(url, "/api/check", SLOW) for _ in range(2)]
        try:
            time.sleep(1)
            reading = tree_cpu(proc.pid, 3.0)  # CPU-s in 3 s while both bodies are read (the machine may be busy)
            assert reading > 0.1, reading
        finally:
            for sock in readers:  # the clients give up
                sock.close()
        time.sleep(1.5)
        burned = tree_cpu(proc.pid, 3.0)
        assert burned < 0.2 * reading, f"{burned:.2f} CPU-s in 3 s after the clients went away, {reading:.2f} before"
        status, answer = request_json("POST", api_url(url, "/check"), SMALL, timeout=15)
        assert status == 200 and answer["ok"], answer


def test_routes_with_a_body_stay_answerable_while_slow_readings_run(tmp_path):
    with serving(data=tmp_path) as (proc, url):
        time.sleep(3)
        readers = [send_body(url, "/api/check", SLOW) for _ in range(2)]  # their clients wait
        try:
            time.sleep(1)
            calls = [("POST", "/check"), ("PUT", "/scenarios/small"), ("POST", "/runs")]

            def timed(method: str, path: str) -> tuple[int, float]:
                start = time.monotonic()
                status, _ = request_json(method, api_url(url, path), SMALL, timeout=15)
                return status, time.monotonic() - start

            with concurrent.futures.ThreadPoolExecutor(3) as pool:
                answers = list(pool.map(lambda call: timed(*call), calls))
            for (method, path), (status, took) in zip(calls, answers, strict=True):
                assert status in (200, 202, 429), (method, path, status)  # 429: retry, every reader is busy
                assert took < 8.0, f"{method} {path} answered after {took:.1f} s"
        finally:
            for sock in readers:
                sock.close()
        time.sleep(1.0)  # their readers are killed: the next bodies are read at once
        status, answer = request_json("PUT", api_url(url, "/scenarios/small"), SMALL, timeout=15)
        assert status == 200 and answer["saved"], answer


def test_ctrl_c_during_slow_readings_stops_the_server_at_once(tmp_path):
    with serving(data=tmp_path) as (proc, url):
        time.sleep(3)
        readers = [send_body(url, "/api/check", SLOW) for _ in range(2)]
        try:
            time.sleep(2)
            tree = descendants(proc.pid)
            start = time.monotonic()
            proc.send_signal(signal.SIGINT)
            code = proc.wait(30)
            took = time.monotonic() - start
        finally:
            for sock in readers:
                sock.close()
        assert code == 0 and took < 10.0, f"exit {code} {took:.1f} s after SIGINT"
        deadline = time.monotonic() + 10
        while still_there(tree) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not still_there(tree), still_there(tree)
        output = proc.stdout.read()
        assert "massgame designer stopped" in output and "Traceback" not in output, output


def test_a_reading_over_the_time_limit_is_refused_naming_the_limit(tmp_path):
    app = build_app(Settings(data_dir=tmp_path, token=None, parse_time_limit=1.0))
    with TestClient(app, base_url="http://127.0.0.1") as client:
        start = time.monotonic()
        response = client.post("/api/check", content=SLOW, headers={"Content-Type": "application/json"})
        took = time.monotonic() - start
        assert response.status_code == 413, response.text[:300]
        assert response.json()["limit"] == "parse_time_limit" and "1 s" in response.json()["error"]
        assert took < 8.0, took  # the limit, plus starting a worker
        ok = client.post("/api/check", content=SMALL, headers={"Content-Type": "application/json"})
        assert ok.status_code == 200 and ok.json()["ok"]


def test_an_app_started_again_reads_bodies_again(tmp_path):
    """A stop kills the readers; the app's next start (a test client's, or a server's) reads bodies again."""
    app = build_app(Settings(data_dir=tmp_path, token=None))
    for start in range(2):
        with TestClient(app, base_url="http://127.0.0.1") as client:
            response = client.post("/api/check", content=SMALL, headers={"Content-Type": "application/json"})
            assert response.status_code == 200 and response.json()["ok"], (start, response.text[:300])
