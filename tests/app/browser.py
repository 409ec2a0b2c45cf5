"""Helpers for the end-to-end tests: a real `massgame serve` and a real headless Chromium.

Every test that starts `massgame serve` goes through `serving()`, which yields the URL the server
printed, token and all. A browser that opens that URL gets the cookie; `api_url`, `get_json` and
`request_json` add the token of the server they address, so tests need not know how it works.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip


def massgame_command() -> list[str]:
    exe = shutil.which("massgame")
    return [exe] if exe else [sys.executable, "-m", "app.cli"]


_TOKENS: dict[str, str] = {}  # origin (http://host:port) of a running server -> its token


def origin_of(url: str) -> str:
    parts = urllib.parse.urlsplit(url)
    return f"{parts.scheme}://{parts.netloc}"


def token_of(url: str) -> str | None:
    """The token in a printed URL (its ?token=), None when the server runs with --no-token."""
    return dict(urllib.parse.parse_qsl(urllib.parse.urlsplit(url).query)).get("token")


def api_url(url: str, path: str = "") -> str:
    """The REST address of the server that printed `url`: api_url(url, "/health") -> http://h:p/api/health."""
    return f"{origin_of(url)}/api{path}"


def auth_headers(url: str) -> dict[str, str]:
    token = _TOKENS.get(origin_of(url))
    return {"Authorization": f"Bearer {token}"} if token else {}


def server_environment() -> dict[str, str]:
    """The server's environment: this one, unbuffered, without a $MASSGAME_TOKEN of the user's."""
    return {**{k: v for k, v in os.environ.items() if k != "MASSGAME_TOKEN"}, "PYTHONUNBUFFERED": "1"}


@contextlib.contextmanager
def token_known(url: str):
    """While in this block, get_json and request_json send the token of the server that printed ``url``."""
    if token := token_of(url):
        _TOKENS[origin_of(url)] = token
    try:
        yield
    finally:
        _TOKENS.pop(origin_of(url), None)


@contextlib.contextmanager
def serving(*args: str, data: Path, timeout: float = 60.0, command: list[str] | None = None, cwd: Path | None = None):
    """Start `massgame serve ARGS --port 0 --data DATA`; yield (process, the URL it printed).

    The URL carries the token (`?token=...`) unless ARGS has --no-token; while the server runs,
    get_json and request_json send that token to it. `command` replaces the massgame command (an
    installed one, say), `cwd` the folder it runs in."""
    proc = subprocess.Popen(
        [*(command or massgame_command()), "serve", *args, "--port", "0", "--data", str(data)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=server_environment(), cwd=cwd,
    )  # fmt: skip
    url = None
    lines = []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            match = re.search(r"open (http://\S+/designer/\S*)", line)
            if match:
                url = match.group(1)
                break
        if url is None:
            proc.kill()
            pytest.fail("massgame serve printed no URL:\n" + "".join(lines) + (proc.stdout.read() or ""))
        with token_known(url):
            yield proc, url
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()


def open_page(url: str, timeout: float = 10) -> bytes:
    """The page at `url` as a browser gets it: the printed URL's ?token= sets a cookie, the 303 that
    follows carries it."""
    opener = urllib.request.build_opener(urllib.request.HTTPCookieProcessor())
    with opener.open(urllib.request.Request(url, headers={"Accept": "text/html"}), timeout=timeout) as response:
        return response.read()


def get_json(url: str, timeout: float = 10):
    """GET a JSON answer from a server started by serving() (its token added); raises on 4xx/5xx."""
    request = urllib.request.Request(url, headers=auth_headers(url))
    with urllib.request.urlopen(request, timeout=timeout) as response:
        return json.load(response)


def request_json(method: str, url: str, body=None, headers: dict | None = None, timeout: float = 30):
    """(status, JSON answer or None) of one request to a server started by serving(), its token added.
    `body` is sent as JSON (bytes as they are, with Content-Type: application/json)."""
    data = body if body is None or isinstance(body, bytes) else json.dumps(body).encode()
    all_headers = {**auth_headers(url), **({"Content-Type": "application/json"} if data is not None else {})}
    request = urllib.request.Request(url, data=data, method=method, headers={**all_headers, **(headers or {})})
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            status, raw = response.status, response.read()
    except urllib.error.HTTPError as err:
        status, raw = err.code, err.read()
    try:
        return status, json.loads(raw) if raw else None
    except ValueError:
        return status, None


def listening_ports(pid: int) -> list[tuple[str, int]]:
    """(address, port) of the TCP sockets the process listens on, read from `ss`."""
    out = subprocess.run(["ss", "-Hltnp"], capture_output=True, text=True).stdout
    found = []
    for line in out.splitlines():
        if f"pid={pid}," in line:
            local = line.split()[3]
            host, port = local.rsplit(":", 1)
            found.append((host.strip("[]"), int(port)))
    return found


def wait_for(predicate, timeout: float = 60.0, interval: float = 0.25):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"condition not met within {timeout} s")


def need_chromium() -> None:
    if not Path(CHROMIUM).exists():
        pytest.skip(f"{CHROMIUM} is not installed (apt-get install chromium; .ci/run does)")


def frame_messages(frame: bytes) -> list[dict]:
    """The messages of one frame a viser server sent: zstd, then msgpack, after a 16-byte header."""
    import msgspec
    import zstandard

    return msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompressobj().decompress(frame[16:]))["messages"]


def protocol_frames(page, until, timeout: float = 20.0) -> list[list[dict]]:
    """The frames a viser server sent a protocol-level page (each the list of messages of one batch,
    ``frame_messages``), up to the first that holds a message for which ``until(message)``
    is true. ``page`` is a websocket with ``recv(timeout=...)``."""
    got: list[list[dict]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            frame = page.recv(timeout=0.2)
        except TimeoutError:
            continue
        got.append(frame_messages(frame))
        if any(until(m) for m in got[-1]):
            return got
    raise AssertionError(f"no such message in {len(got)} frames: {sorted({m['type'] for b in got for m in b})}")
