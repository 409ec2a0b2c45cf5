"""Issue 11, findings 4 and 5: no run or download can hold the server.

4. A run inside every other limit could hold a slot for minutes (fig2-crossing, 6 s, RK4 x 1000):
   its work is now counted before it starts (413), every REST and designer run has a wall-clock
   bound, and a synchronous run whose client went away is cancelled, its slot freed.
5. Every timeline.csv request built the whole file in memory: downloads are streamed, at most
   ``max_concurrent_downloads`` at once (429 beyond), and finished runs are kept within a byte budget.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

import core
from app.designer.player import Player
from app.main import build_app
from app.settings import Settings
from core.files import run_writer
from tests.security.live import live_server

FIG2 = json.loads((Path(__file__).resolve().parents[2] / "scenarios" / "fig2-crossing.json").read_text())
HEADERS = {"Content-Type": "application/json", "Host": "127.0.0.1"}


def settings(tmp_path, **kwargs) -> Settings:
    """Settings with only the fields this version has (so that the tests run, and fail, on older code)."""
    known = {f.name for f in dataclasses.fields(Settings)}
    return Settings(data_dir=tmp_path, token=None, **{k: v for k, v in kwargs.items() if k in known})


def fig2(duration: float = 6.0, method: str = "rk4", substeps: int = 1000) -> dict:
    doc = copy.deepcopy(FIG2)
    doc["duration"] = duration
    doc["integration"] = {"method": method, "substeps": substeps}
    return doc


LONG = fig2(60.0, "rk4", 100)  # a minute or more of computing, in control steps of a fraction of a second


def small(duration: float = 5.0) -> dict:
    return fig2(duration, "zoh", 10)


def client_for(app) -> TestClient:
    return TestClient(app, base_url="http://127.0.0.1")


def post(client, path: str, doc: dict):
    return client.post(path, content=json.dumps(doc), headers=HEADERS)


def wait_until(predicate, timeout: float):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    return predicate()


# -- finding 4 ------------------------------------------------------------------------------------


def test_rk4_x1000_is_refused_before_it_starts(tmp_path):
    """The body that held a slot for 165 s is refused at once, with a 413 naming the limit."""
    client = client_for(build_app(settings(tmp_path)))
    answers = []
    worker = threading.Thread(target=lambda: answers.append(post(client, "/api/simulate", fig2())), daemon=True)
    started = time.monotonic()
    worker.start()
    worker.join(5.0)
    assert answers, "POST /api/simulate of fig2-crossing with RK4 x 1000 was still running after 5 s"
    response = answers[0]
    assert response.status_code == 413, response.text
    assert "api_max_work" in response.json()["error"] and response.json()["limit"] == "api_max_work"
    assert time.monotonic() - started < 3.0  # refused on cost at once (1 s stated; slack for a loaded machine)
    assert post(client, "/api/runs", fig2()).status_code == 413  # the background route too
    one_step = post(client, "/api/simulate", fig2(duration=0.2))  # 2 steps, each of 4,000 evaluations
    assert one_step.status_code == 413 and one_step.json()["limit"] == "api_max_step_work", one_step.text


def test_a_run_stops_at_the_wall_clock_limit_and_frees_its_slot(tmp_path):
    """With the work limit lifted, the wall-clock bound (2 s here) still ends the run and frees its slot."""
    app = build_app(settings(tmp_path, api_max_work=10**15, run_time_limit=2.0, max_concurrent_runs=1))
    client = client_for(app)
    started = post(client, "/api/runs", LONG)
    assert started.status_code == 202, started.text
    run_id = started.json()["run_id"]
    status = wait_until(lambda: (s := client.get(f"/api/runs/{run_id}").json())["status"] != "running" and s, 15.0)
    assert status, f"still running 15 s after it started (limit 2 s): {client.get(f'/api/runs/{run_id}').json()}"
    assert status["status"] == "time-limit" and "wall-clock limit of 2 s" in status["message"], status
    summary = client.get(f"/api/runs/{run_id}/summary").json()
    assert summary["stop"]["reason"] == "time-limit" and summary["n_steps"] < 600  # the run so far is kept
    again = post(client, "/api/simulate", small())  # the slot is free again
    assert again.status_code == 200, again.text


def test_designer_run_stops_at_the_wall_clock_limit():
    """The designer's live preview gets the same bound (its computing time; pauses do not count)."""
    player = Player()
    player.time_limit = 1.0
    player.load(core.files.scenario_file.scenario_from_data(LONG))
    player.set_speed(float("inf"))
    player.play()
    try:
        assert wait_until(lambda: player.status != "playing", 8.0), "the preview was still computing after 8 s"
        assert player.status == "stopped" and "wall-clock limit of 1 s" in player.message, player.message
        assert player.frames  # the frames so far are kept
    finally:
        player.close()


def test_a_disconnecting_client_frees_its_slot(tmp_path):
    """A client that gives up on POST /api/simulate: its run is cancelled, the next request is not 429."""
    app = build_app(settings(tmp_path, api_max_work=10**15, max_concurrent_runs=1))
    with live_server(app) as url:
        with pytest.raises(httpx.TimeoutException):
            httpx.post(f"{url}/api/simulate", content=json.dumps(LONG), headers=HEADERS, timeout=1.5)
        gave_up = time.monotonic()
        answer = wait_until(
            lambda: (r := httpx.post(f"{url}/api/simulate", content=json.dumps(small()), headers=HEADERS, timeout=30))
            .status_code != 429 and r,
            10.0,
        )
        assert answer, "the slot of the client that went away was still busy 10 s later (429)"
        assert answer.status_code == 200, answer.text
        assert time.monotonic() - gave_up < 15.0
        assert app.state.run_pool.busy == 0  # the abandoned run ended (cancelled), not only this one


# -- finding 5 ------------------------------------------------------------------------------------


def test_finished_runs_are_kept_within_a_byte_budget(tmp_path):
    """Runs are dropped by bytes (oldest first), not by count; one run over the whole budget is answered, not kept."""
    run = core.simulate(core.files.scenario_file.scenario_from_data(small(20.0)))
    size = run.record.disk_bytes()  # the record, on disk while the run is kept
    size += sum(v.nbytes for v in vars(run).values() if isinstance(v, np.ndarray))
    size += sum(v.nbytes for v in vars(run.swarm).values() if isinstance(v, np.ndarray))
    size += sum(getattr(run.swarm.laplacian, a).nbytes for a in ("data", "indices", "indptr"))
    app = build_app(settings(tmp_path, runs_kept_bytes=int(2.5 * size)))
    client = client_for(app)
    ids = [post(client, "/api/simulate", small(20.0)).json()["run_id"] for _ in range(4)]
    kept = [client.get(f"/api/runs/{i}/summary").status_code for i in ids]
    assert kept == [404, 404, 200, 200], kept  # two fit in 2.5 runs' bytes; the oldest went first
    assert app.state.runs.nbytes <= 2.5 * size
    tiny = client_for(build_app(settings(tmp_path, runs_kept_bytes=1000)))
    answer = post(tiny, "/api/simulate", small(20.0))
    assert answer.status_code == 200 and answer.json()["run_id"] is None
    assert "not kept" in answer.json()["message"] and answer.json()["summary"]["n_steps"] == 200


def big_run():
    """400 robots x 500 steps: a timeline.csv of about 43 MB, far more than the socket buffers."""
    side = 20
    doc = small(50.0)
    group = doc["groups"][0]
    group["formation"] = [[0.8 * (i % side), 0.8 * (i // side)] for i in range(side * side)]
    group["graph"] = "delaunay"
    doc["groups"] = [group]
    return core.simulate(core.files.scenario_file.scenario_from_data(doc))


def test_timeline_downloads_stream_and_are_bounded(tmp_path):
    """Two downloads at once are built; a third is told 429 with Retry-After; each is streamed in chunks."""
    run = big_run()
    app = build_app(settings(tmp_path, max_concurrent_downloads=2))
    run_id = app.state.runs.add(run)
    with live_server(app) as url, httpx.Client(timeout=30) as http:
        path = f"{url}/api/runs/{run_id}/timeline.csv"
        with http.stream("GET", path) as one, http.stream("GET", path) as two:
            assert one.status_code == two.status_code == 200
            assert one.headers.get("transfer-encoding") == "chunked" and "content-length" not in one.headers
            # the chunks' iterator is kept: a dropped one is closed at once, and httpx then closes its connection,
            # which freed a slot before the third asked (seen twice in full-suite runs)
            one_chunks = one.iter_bytes()
            assert next(one_chunks).startswith(run_writer.TIMELINE_HEADER.encode())
            # answered while both downloads are still open: a third that waited for a slot would time out
            third = httpx.get(path, timeout=20)
            assert third.status_code == 429 and third.headers["retry-after"] == "1", third.status_code
            assert "downloads" in third.json()["error"]
        # both clients went away mid-download: their slots are free again
        small_id = app.state.runs.add(core.simulate(core.files.scenario_file.scenario_from_data(small())))
        small_path = f"{url}/api/runs/{small_id}/timeline.csv"
        whole = wait_until(lambda: (r := http.get(small_path)).status_code == 200 and r, 20.0)
        assert whole, "the downloads of clients that went away still held their slots"
        assert whole.text == run_writer.timeline_csv(app.state.runs.get(small_id))
    chunks = run_writer.iter_timeline_csv(run, rows_per_chunk=1000)  # the source: pieces of whole steps
    first, second = next(chunks), next(chunks)
    assert first == run_writer.TIMELINE_HEADER + "\n"
    assert second.count("\n") == 2 * 400  # two steps of 400 robots, not the file
