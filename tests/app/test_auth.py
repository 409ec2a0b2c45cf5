"""--token: every route, page and the designer's websocket need it."""

from __future__ import annotations

import re
import subprocess
import urllib.error
import urllib.request

import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.auth import COOKIE, TokenMiddleware
from app.main import build_app
from app.settings import Settings
from tests.app.browser import massgame_command


@pytest.fixture
def client(tmp_path):
    with TestClient(build_app(Settings(data_dir=tmp_path, token="s3cret"))) as c:
        yield c


@pytest.mark.parametrize("path", ["/api/health", "/api/presets", "/docs", "/openapi.json", "/", "/static/style.css"])
def test_everything_needs_the_token(client, path):
    response = client.get(path)
    assert response.status_code == 401 and "access token" in response.json()["error"]
    assert client.get(path, headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert client.get(path, headers={"Authorization": "Bearer s3cret"}).status_code == 200


def test_query_token_sets_a_cookie_that_later_requests_carry(client):
    first = client.get("/api/health?token=s3cret")
    assert first.status_code == 200 and COOKIE in first.headers["set-cookie"]
    assert "HttpOnly" in first.headers["set-cookie"]
    assert client.get("/api/health").status_code == 200  # the test client keeps the cookie
    client.cookies.clear()
    assert client.get("/api/health").status_code == 401


def test_a_websocket_without_the_token_is_refused():
    app = FastAPI()

    @app.websocket("/ws")
    async def ws(socket: WebSocket) -> None:
        await socket.accept()
        await socket.send_text("in")

    client = TestClient(TokenMiddleware(app, "s3cret"))
    with pytest.raises(WebSocketDisconnect) as info:
        with client.websocket_connect("/ws"):
            pass
    assert info.value.code == 1008
    with client.websocket_connect("/ws?token=s3cret") as socket:
        assert socket.receive_text() == "in"


def test_serve_with_a_token_prints_it_in_the_url_and_enforces_it(tmp_path):
    args = ["serve", "scenarios/experiment.json", "--port", "0", "--data", str(tmp_path), "--token", "t0k"]
    proc = subprocess.Popen(
        [*massgame_command(), *args],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    try:
        url = None
        for _ in range(20):
            line = proc.stdout.readline()
            match = re.search(r"open (http://\S+)", line)
            if match:
                url = match.group(1)
                break
        assert url and url.endswith("/designer/?token=t0k"), url
        base = url.split("/designer/")[0]
        with pytest.raises(urllib.error.HTTPError) as denied:
            urllib.request.urlopen(f"{base}/api/health", timeout=10)
        assert denied.value.code == 401
        assert urllib.request.urlopen(url, timeout=10).status == 200
        request = urllib.request.Request(f"{base}/api/health", headers={"Authorization": "Bearer t0k"})
        assert urllib.request.urlopen(request, timeout=10).status == 200
    finally:
        proc.terminate()
        proc.wait(15)
