"""The access token: every route, page and the designer's websocket need it."""

from __future__ import annotations

import subprocess
import urllib.error
import urllib.request

import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.auth import COOKIE, TokenMiddleware
from app.main import build_app
from app.server import ServeError, choose_token
from app.settings import Settings
from tests.app.browser import api_url, get_json, massgame_command, open_page, serving


@pytest.fixture
def client(tmp_path):
    with TestClient(build_app(Settings(data_dir=tmp_path, token="s3cret-token")), base_url="http://127.0.0.1") as c:
        yield c


@pytest.mark.parametrize("path", ["/api/health", "/api/presets", "/docs", "/openapi.json", "/", "/static/style.css"])
def test_everything_needs_the_token(client, path):
    response = client.get(path)
    assert response.status_code == 401 and "access token" in response.json()["error"]
    assert client.get(path, headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert client.get(path, headers={"Authorization": "Bearer s3cret-token"}).status_code == 200


def test_a_page_without_the_token_says_to_open_the_printed_url(client):
    response = client.get("/designer/", headers={"Accept": "text/html,application/xhtml+xml"})
    assert response.status_code == 401 and response.headers["content-type"].startswith("text/html")
    assert "Open the URL that <code>massgame serve</code> printed" in response.text


def test_query_token_sets_a_cookie_and_redirects_without_it(client):
    first = client.get("/api/presets?token=s3cret-token&x=1", follow_redirects=False)
    assert first.status_code == 303 and first.headers["location"] == "/api/presets?x=1"
    cookie = first.headers["set-cookie"]
    assert cookie.startswith(f"{COOKIE}_80=s3cret-token;") and "HttpOnly" in cookie and "SameSite=Strict" in cookie
    assert first.headers["referrer-policy"] == "no-referrer"
    assert client.get("/api/health").status_code == 200  # the test client keeps the cookie
    client.cookies.clear()
    assert client.get("/api/health").status_code == 401
    assert client.get("/api/health?token=wrong", follow_redirects=False).status_code == 401


def test_a_websocket_without_the_token_is_refused():
    app = FastAPI()

    @app.websocket("/ws")
    async def ws(socket: WebSocket) -> None:
        await socket.accept()
        await socket.send_text("in")

    client = TestClient(TokenMiddleware(app, "s3cret-token"))
    with pytest.raises(WebSocketDisconnect) as info:
        with client.websocket_connect("/ws"):
            pass
    assert info.value.code == 1008
    with client.websocket_connect("/ws?token=s3cret-token") as socket:
        assert socket.receive_text() == "in"


def test_choosing_the_token(tmp_path, monkeypatch):
    monkeypatch.delenv("MASSGAME_TOKEN", raising=False)
    one, two = (choose_token(token=None, token_file=None, no_token=False, host="127.0.0.1") for _ in range(2))
    assert one != two and len(one) >= 30  # random per start
    assert choose_token(token="chosen-token", token_file=None, no_token=False, host="127.0.0.1") == "chosen-token"
    (tmp_path / "t").write_text("from-a-file\n")
    assert choose_token(token=None, token_file=str(tmp_path / "t"), no_token=False, host="::1") == "from-a-file"
    monkeypatch.setenv("MASSGAME_TOKEN", "from-the-env")
    assert choose_token(token=None, token_file=None, no_token=False, host="127.0.0.1") == "from-the-env"
    assert choose_token(token=None, token_file=None, no_token=True, host="localhost") is None
    with pytest.raises(ServeError, match="--no-token is refused with --host 0.0.0.0"):
        choose_token(token=None, token_file=None, no_token=True, host="0.0.0.0")
    with pytest.raises(ServeError, match="must be 8 to 256 characters"):
        choose_token(token="a b;c=d", token_file=None, no_token=False, host="127.0.0.1")
    with pytest.raises(ServeError, match="cannot read the token from"):
        choose_token(token=None, token_file=str(tmp_path / "missing"), no_token=False, host="127.0.0.1")


def test_no_token_with_a_public_host_exits_2_with_a_sentence(tmp_path):
    result = subprocess.run(
        [*massgame_command(), "serve", "--no-token", "--host", "0.0.0.0", "--port", "0", "--data", str(tmp_path)],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert result.returncode == 2 and "--no-token is refused with --host 0.0.0.0" in result.stderr
    assert "Traceback" not in result.stderr


def test_serve_with_a_chosen_token_prints_it_in_the_url_and_enforces_it(tmp_path):
    with serving("scenarios/experiment.json", "--token", "t0k-chosen", data=tmp_path) as (proc, url):
        assert url.endswith("/designer/?token=t0k-chosen"), url
        with pytest.raises(urllib.error.HTTPError) as denied:
            urllib.request.urlopen(api_url(url, "/health"), timeout=10)
        assert denied.value.code == 401
        assert b"<html" in open_page(url).lower()
        assert get_json(api_url(url, "/health"))["status"] == "ok"  # the helper adds the token
