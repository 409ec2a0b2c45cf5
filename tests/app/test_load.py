"""A bounded load test on loopback: 200 POST /api/simulate from 20 concurrent clients against a real
`massgame serve`; every answer is valid (200 with a run, or 429 busy, both JSON) and the server
stays responsive."""

from __future__ import annotations

import json
import threading
import time

from tests.app.browser import api_url, get_json, request_json, serving
from tests.helpers import TRIANGLE, document, group

BODY = json.dumps(
    document([group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=5.0)
).encode()


def post(url: str) -> tuple[int, dict]:
    status, body = request_json("POST", url, BODY)
    return status, body or {}


def test_200_requests_from_20_clients(tmp_path):
    with serving(data=tmp_path) as (proc, url):
        api = api_url(url)
        answers: list[tuple[int, dict]] = []
        lock = threading.Lock()

        def client() -> None:
            for _ in range(10):
                answer = post(f"{api}/simulate")
                with lock:
                    answers.append(answer)

        threads = [threading.Thread(target=client) for _ in range(20)]
        start = time.monotonic()
        for t in threads:
            t.start()
        health_times = []
        while any(t.is_alive() for t in threads) and time.monotonic() - start < 120:
            t0 = time.monotonic()
            assert get_json(f"{api}/health")["status"] == "ok"
            health_times.append(time.monotonic() - t0)
            time.sleep(0.1)
        for t in threads:
            t.join(120)
        codes = [code for code, _ in answers]
        assert len(answers) == 200
        assert set(codes) <= {200, 429}, codes
        assert all(body.get("run_id") for code, body in answers if code == 200)
        assert all("busy" in body["error"] for code, body in answers if code == 429)
        assert codes.count(200) >= 5  # the pool really ran work (14-30 here; the rest were busy)
        assert max(health_times) < 5.0, max(health_times)  # responsive while loaded (bench/load.py measures it)
        print(f"200: {codes.count(200)}, 429: {codes.count(429)}, worst health {max(health_times):.3f} s")
