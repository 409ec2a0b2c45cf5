"""Finding 2 of issue 11: DNS rebinding and cross-site requests.

A random token per start by default, never logged; in every mode a Host allow list, an Origin check
on the websocket and on state-changing routes, JSON bodies, no CORS; and a real Chromium page from
another loopback port can neither start a run, save a scenario nor open the designer websocket."""

from __future__ import annotations

import contextlib
import functools
import http.server
import threading
from pathlib import Path
from urllib.parse import urlsplit

import pytest
from fastapi.testclient import TestClient

from app.main import build_app
from app.settings import Settings
from tests.app.browser import (
    CHROMIUM,
    CHROMIUM_ARGS,
    api_url,
    get_json,
    listening_ports,
    need_chromium,
    open_page,
    request_json,
    serving,
    token_of,
)  # fmt: skip
from tests.security.raw import raw_request, websocket_upgrade

MODES = {"token (default)": (), "--no-token": ("--no-token",)}
SCENARIO = Path("scenarios/simulation1.json").read_text()


def test_the_default_is_a_random_token_per_start_printed_once_and_never_logged(tmp_path):
    with serving(data=tmp_path) as (proc, url):
        token = token_of(url)
        assert token and len(token) >= 30, url
        port = urlsplit(url).port
        assert b"<html" in open_page(url).lower()  # ?token= -> cookie -> 303 -> the page
        designer = urlsplit(url).path  # /s/<random>/designer/
        status, answer = raw_request(port, "GET", f"{designer}?token={token}&x=1", {"Host": f"127.0.0.1:{port}"})
        assert status == 303 and f"location: {designer}?x=1\r\n".lower().encode() in answer.lower()
        assert b"referrer-policy: no-referrer" in answer.lower()
        assert raw_request(port, "GET", "/api/health?token=wrong", {"Host": f"127.0.0.1:{port}"})[0] == 401
        assert raw_request(port, "GET", "/api/health", {"Host": "evil.example"})[0] == 403
    output = proc.stdout.read()
    with serving(data=tmp_path) as (_, second):
        assert token_of(second) != token
    assert token not in output, output  # after the URL line (which serving read), nothing shows it


@pytest.mark.parametrize("args", MODES.values(), ids=MODES.keys())
def test_a_foreign_host_is_refused_on_routes_pages_and_the_websocket(tmp_path, args):
    with serving(*args, data=tmp_path) as (proc, url):
        port = urlsplit(url).port
        for host in ("evil.example", f"evil.example:{port}", "127.0.0.1.evil.example", "0.0.0.0"):
            for path in ("/api/health", "/designer/", "/", urlsplit(url).path):
                status, answer = raw_request(port, "GET", path, {"Host": host})
                assert status == 403 and b"--allow-host" in answer, (host, path, answer[:300])
            assert raw_request(port, "GET", "/designer", websocket_upgrade(host))[0] == 403, host
        for host in (f"127.0.0.1:{port}", f"localhost:{port}", "localhost", f"[::1]:{port}", "127.3.4.5"):
            status, _ = raw_request(port, "GET", "/api/schema", {"Host": host, **auth(url)})
            assert status == 200, host


def auth(url: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token_of(url)}"} if token_of(url) else {}


@pytest.mark.parametrize("token", ["s3cret-token", None], ids=["token", "no token"])
def test_origin_json_bodies_and_no_cors_in_every_mode(tmp_path, token):
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    body = Path("scenarios/experiment.json").read_bytes()
    app = build_app(Settings(data_dir=tmp_path, token=token, allowed_hosts=("testserver",)))
    with TestClient(app, base_url="http://127.0.0.1:8080") as client:
        json_body = {"content": body, "headers": {**headers, "Content-Type": "application/json"}}
        for origin in ("http://127.0.0.1:9999", "http://evil.example", "null"):
            for method, path in (("POST", "/api/check"), ("PUT", "/api/scenarios/x"), ("DELETE", "/api/scenarios/x")):
                response = client.request(
                    method, path, **{**json_body, "headers": {**json_body["headers"], "Origin": origin}}
                )
                assert response.status_code == 403 and "Origin" in response.json()["error"], (origin, method)
        assert client.post("/api/check", **json_body).status_code == 200  # a script: no Origin at all
        same = {**json_body["headers"], "Origin": "http://127.0.0.1:8080"}
        assert client.post("/api/check", content=body, headers=same).status_code == 200  # our own pages
        for kind in ("text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x", None):
            sent = {**headers, **({"Content-Type": kind} if kind else {})}
            for method, path in (("POST", "/api/runs"), ("PUT", "/api/scenarios/x"), ("POST", "/api/simulate")):
                response = client.request(method, path, content=body, headers=sent)
                assert response.status_code == 415 and "application/json" in response.json()["error"], (kind, path)
        assert client.get("/api/scenarios", headers=headers).json() == {"scenarios": []}
        preflight = {"Origin": "http://127.0.0.1:9999", "Access-Control-Request-Method": "PUT"}
        for response in (
            client.options("/api/scenarios/x", headers=preflight),
            client.get("/api/health", headers={**headers, "Origin": "http://127.0.0.1:9999"}),
        ):
            assert not [h for h in response.headers if h.lower().startswith("access-control-")], response.headers
            assert response.headers["referrer-policy"] == "no-referrer"


ATTACK = """async ([target, body, inner]) => {
  const out = {};
  for (const i of [1, 2]) {
    try {
      await fetch(target + '/api/runs', {method: 'POST', mode: 'no-cors', credentials: 'include',
                                         headers: {'Content-Type': 'text/plain'}, body});
      out['post' + i] = 'sent';
    } catch (e) { out['post' + i] = 'failed: ' + e; }
  }
  try {
    const r = await fetch(target + '/api/scenarios/x', {method: 'PUT', credentials: 'include',
                                                     headers: {'Content-Type': 'application/json'}, body});
    out.put = 'answered ' + r.status;
  } catch (e) { out.put = 'failed: ' + e; }
  try {
    await fetch(target + '/api/scenarios/y', {method: 'POST', mode: 'no-cors', credentials: 'include',
                                             headers: {'Content-Type': 'text/plain'}, body});
  } catch (e) {}
  const tryWebSocket = (address) => new Promise((resolve) => {
    const ws = new WebSocket(address, 'viser-v1.1.1');
    ws.onopen = () => resolve('open');
    ws.onerror = () => resolve('refused');
    setTimeout(() => resolve('timeout'), 10000);
  });
  out.ws = await tryWebSocket(target.replace('http', 'ws') + '/designer');
  out.inner = await Promise.all(inner.map(tryWebSocket));  // viser's own port, straight
  return out;
}"""


@contextlib.contextmanager
def attacker_site(folder: Path):
    """A page on another loopback port: the attacker's."""
    (folder / "index.html").write_text("<!doctype html><title>another site</title><p>hello</p>")
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/index.html"
    finally:
        server.shutdown()
        server.server_close()


@pytest.mark.browser
@pytest.mark.parametrize("args", MODES.values(), ids=MODES.keys())
def test_a_page_from_another_loopback_port_cannot_run_save_or_open_the_designer(tmp_path, args):
    need_chromium()
    from playwright.sync_api import sync_playwright

    (tmp_path / "site").mkdir()
    with serving("scenarios/experiment.json", *args, data=tmp_path / "data") as (proc, url), \
            attacker_site(tmp_path / "site") as evil:  # fmt: skip
        # the attacker is given the pages' prefix (the worst case): the cookie goes with its requests there
        target = f"http://127.0.0.1:{urlsplit(url).port}{urlsplit(url).path.removesuffix('/designer/')}"
        revision = get_json(api_url(url, "/designer/state"))["revision"]
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS)
            context = browser.new_context()
            mine = context.new_page()
            mine.goto(url)  # the user opened the designer: this browser has the cookie (same site as the attacker)
            page = context.new_page()
            page.goto(evil)
            inner = [f"ws://127.0.0.1:{p}/" for _, p in listening_ports(proc.pid) if p != urlsplit(url).port]
            result = page.evaluate(ATTACK, [target, SCENARIO, inner])
            browser.close()
        assert inner and result["ws"] != "open" and "open" not in result["inner"], result
        assert not result["put"].startswith("answered 2"), result
        # On the server: no scenario saved, the stage unchanged, both run slots free.
        assert get_json(api_url(url, "/scenarios"))["scenarios"] == []
        assert get_json(api_url(url, "/designer/state"))["revision"] == revision
        started = [request_json("POST", api_url(url, "/runs"), SCENARIO.encode()) for _ in range(2)]
        assert [status for status, _ in started] == [202, 202], started  # 429 if the attacker's runs held the slots
        for _, answer in started:
            request_json("DELETE", api_url(url, f"/runs/{answer['run_id']}"))
