"""The REST API through FastAPI's test client: real routes, real files in a temporary data folder."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import build_app
from app.settings import Settings
from core.files import run_writer
from core.files.run_writer import TIMELINE_HEADER
from core.results import record
from tests.helpers import TRIANGLE, document, group

PRESETS = Path(__file__).resolve().parents[2] / "scenarios"


@pytest.fixture
def client(tmp_path):
    settings = Settings(data_dir=tmp_path, max_body_bytes=200_000, api_max_robot_steps=100_000)
    with TestClient(build_app(settings), base_url="http://127.0.0.1") as c:
        yield c


def small_doc(duration=20.0):
    return document(
        [group("red", TRIANGLE, [0, 0], [3, 3]), group("blue", TRIANGLE, [3, 0], [0, 3])], duration=duration
    )


def test_health_and_schema(client):
    assert client.get("/api/health").json() == {"status": "ok", "format": "massgame.scenario/1", "designer": False}
    schema = client.get("/api/schema").json()
    assert schema["$id"] == "massgame.scenario" and "massgame.scenario/2" in schema["discriminator"]["mapping"]
    assert client.get("/docs").status_code == 200
    assert "/api/simulate" in client.get("/openapi.json").json()["paths"]


def test_landing_page_links_the_designer_and_docs(client):
    page = client.get("/").text
    assert 'href="designer/"' in page and 'href="docs"' in page  # relative: the page is also under the prefix


def test_presets(client):
    presets = client.get("/api/presets").json()
    names = {p["name"] for p in presets}
    assert {"experiment", "simulation1", "simulation2", "fig2-crossing"} <= names
    sim1 = next(p for p in presets if p["name"] == "simulation1")
    assert sim1["groups"] == 4 and sim1["robots"] == 48
    assert client.get("/api/presets/experiment").json()["format"] == "massgame.scenario/1"
    missing = client.get("/api/presets/nope")
    assert missing.status_code == 404 and "no preset" in missing.json()["error"]


def test_scenario_crud(client, tmp_path):
    assert client.get("/api/scenarios").json() == {"scenarios": []}
    put = client.put("/api/scenarios/crossing-1", json=small_doc())
    assert put.status_code == 200, put.text
    assert (tmp_path / "scenarios" / "crossing-1.json").exists()
    assert client.get("/api/scenarios").json() == {"scenarios": ["crossing-1"]}
    got = client.get("/api/scenarios/crossing-1").json()
    assert got["groups"][0]["name"] == "red" and got["params"]["safe_radius"] == 0.36
    assert client.delete("/api/scenarios/crossing-1").status_code == 204
    assert client.get("/api/scenarios/crossing-1").status_code == 404
    assert client.delete("/api/scenarios/crossing-1").status_code == 404


@pytest.mark.parametrize("name", ["..", ".hidden", "a b", "x" * 65, "semi;colon", "%2e%2e"])
def test_unsafe_names_are_refused(client, tmp_path, name):
    response = client.put(f"/api/scenarios/{name}", json=small_doc())
    assert response.status_code in (404, 422), response.text
    if response.status_code == 422:
        assert "invalid scenario name" in response.json()["error"]
    assert not any(p.suffix == ".json" for p in tmp_path.rglob("*") if p.parent != tmp_path / "scenarios")


def test_path_traversal_never_leaves_the_data_folder(client, tmp_path):
    for name in ("../../etc/passwd", "..%2F..%2Fx", "a/../../b"):
        response = client.get(f"/api/scenarios/{name}")
        assert response.status_code in (404, 422)
    assert [p.name for p in tmp_path.iterdir()] == ["scenarios"]


def test_bad_bodies_get_clear_422s_and_change_nothing(client, tmp_path):
    client.put("/api/scenarios/keep", json=small_doc())
    saved = (tmp_path / "scenarios" / "keep.json").read_text()
    bad = small_doc()
    bad["groups"][1]["formation"][0] = [1.0]
    bad["colour"] = 1
    response = client.put("/api/scenarios/keep", json=bad)
    assert response.status_code == 422
    body = response.json()
    assert body["error"] == "invalid scenario"
    assert {"place": "groups[1].formation[0]", "message": "expected [x, y], two numbers"} in body["problems"]
    assert {"place": "colour", "message": "unknown key"} in body["problems"]
    malformed = client.put("/api/scenarios/keep", content=b'{"format": ', headers={"content-type": "application/json"})
    assert malformed.status_code == 422 and "malformed JSON" in malformed.json()["problems"][0]["message"]
    assert (tmp_path / "scenarios" / "keep.json").read_text() == saved  # unchanged


def test_too_large_bodies_are_refused_before_parsing(client):
    big = b'{"format": "massgame.scenario/1", "name": "' + b"x" * 300_000 + b'"}'
    response = client.post("/api/check", content=big, headers={"content-type": "application/json"})
    assert response.status_code == 413 and "over the limit" in response.json()["error"]


def test_check_reports_static_flags(client):
    assert client.post("/api/check", json=small_doc()).json() == {"ok": True, "flags": []}
    overlap = document([group("red", TRIANGLE, [0, 0]), group("blue", TRIANGLE, [0.1, 0])])
    body = client.post("/api/check", json=overlap).json()
    assert body["ok"] is False and body["flags"][0]["check"] == "A1"


def test_check_warns_of_pictures_that_meet_without_lanes_and_not_of_their_pass_through(client):
    from core.files import scenario_file
    from core.studies import passthrough
    from tests.core.studies import crossing_programs as programs

    drawn = programs.letters(120.0)
    body = client.post("/api/check", json=scenario_file.to_document(drawn)).json()
    crossing = [f for f in body["flags"] if f["check"] == "crossing"]
    assert len(crossing) == 1 and crossing[0]["severity"] == "warning", body["flags"]
    assert crossing[0]["detail"].startswith("red's M meets green's A around t = ")
    assert "without lanes: (6) is expected to break" in crossing[0]["detail"]
    planned = passthrough.plan(drawn).scenario
    body = client.post("/api/check", json=scenario_file.to_document(planned)).json()
    assert not [f for f in body["flags"] if f["check"] == "crossing"], body["flags"]


def test_simulate_then_fetch_summary_and_timeline(client):
    response = client.post("/api/simulate", json=small_doc(duration=10.0))
    assert response.status_code == 200, response.text
    run_id, summary = response.json()["run_id"], response.json()["summary"]
    assert summary["n_steps"] == 100 and summary["conditions"]["mixup"]["holds"]
    assert client.get(f"/api/runs/{run_id}/summary").json() == summary
    timeline = client.get(f"/api/runs/{run_id}/timeline.csv")
    assert timeline.headers["content-type"].startswith("text/csv")
    rows = list(csv.reader(io.StringIO(timeline.text)))
    assert ",".join(rows[0]) == TIMELINE_HEADER and len(rows) == 1 + 100 * 6
    assert client.get("/api/runs/nope/summary").status_code == 404


def test_simulate_is_bounded_and_refuses_overlaps(client):
    too_long = client.post("/api/simulate", json=small_doc(duration=10_000.0))
    assert too_long.status_code == 413 and "too large" in too_long.json()["error"]
    overlap = document([group("red", TRIANGLE, [0, 0]), group("blue", TRIANGLE, [0.1, 0])])
    refused = client.post("/api/simulate", json=overlap)
    assert refused.status_code == 422 and "overlap" in refused.json()["error"]


def test_designer_state_needs_a_designer(client):
    response = client.get("/api/designer/state")
    assert response.status_code == 404 and json.loads(response.text)["error"]


def test_background_run_can_be_watched_and_cancelled_without_a_stuck_thread(client):
    import threading
    import time

    long = small_doc(duration=1000.0)  # 10,000 steps: long enough to cancel in the middle
    started = client.post("/api/runs", json=long)
    assert started.status_code == 202, started.text
    run_id = started.json()["run_id"]
    deadline = time.monotonic() + 20
    while client.get(f"/api/runs/{run_id}").json()["step"] < 5 and time.monotonic() < deadline:
        time.sleep(0.05)
    status = client.get(f"/api/runs/{run_id}").json()
    assert status["status"] == "running" and 0 < status["step"] < status["steps"] == 10_000
    cancelled = client.delete(f"/api/runs/{run_id}").json()
    assert cancelled["status"] == "cancelled"
    assert not [t for t in threading.enumerate() if t.name == f"massgame-job-{run_id}"]  # the worker ended
    summary = client.get(f"/api/runs/{run_id}/summary").json()
    assert summary["stop"]["reason"] == "cancelled" and summary["n_steps"] < 10_000
    assert client.delete("/api/runs/nope").status_code == 404


def test_background_runs_are_bounded(tmp_path):
    settings = Settings(data_dir=tmp_path, max_concurrent_runs=1)
    with TestClient(build_app(settings), base_url="http://127.0.0.1") as c:
        first = c.post("/api/runs", json=small_doc(duration=1000.0))
        assert first.status_code == 202
        second = c.post("/api/runs", json=small_doc(duration=10.0))
        assert second.status_code == 429 and second.headers["retry-after"] == "1"
        c.delete(f"/api/runs/{first.json()['run_id']}")
        again = c.post("/api/runs", json=small_doc(duration=10.0))
        assert again.status_code == 202  # the slot came back


def test_rest_timeline_parquet_is_streamed_from_the_record(tmp_path):
    """The REST API's timeline.parquet of a run is streamed from the run's record, the same float64s."""
    import pyarrow.parquet as pq

    app = build_app(Settings(data_dir=tmp_path, token=None))
    client = TestClient(app, base_url="http://127.0.0.1")
    doc = json.loads((PRESETS / "experiment.json").read_text())
    doc["duration"] = 3.0
    answer = client.post("/api/simulate", content=json.dumps(doc), headers={"Content-Type": "application/json"})
    assert answer.status_code == 200, answer.text
    run_id = answer.json()["run_id"]
    run = app.state.runs.get(run_id)
    got = client.get(f"/api/runs/{run_id}/timeline.parquet")
    assert got.status_code == 200 and "content-length" not in got.headers  # streamed, not built whole
    table = pq.read_table(io.BytesIO(got.content))
    assert table.column_names == list(record.TIMELINE_COLUMNS) and table.num_rows == 30 * 6
    np.testing.assert_array_equal(
        table.column("cmd_vx").to_numpy().view(np.uint64),
        (run.v[:-1] + run.scenario.params.control_period * run.u)[..., 0].ravel().view(np.uint64),
    )
    pieces = list(run_writer.iter_timeline_parquet(run))
    assert b"".join(pieces) == got.content
    assert client.get("/api/runs/nope/timeline.parquet").status_code == 404
