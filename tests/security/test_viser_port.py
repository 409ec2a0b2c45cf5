"""Finding 1 of issue 11: viser's own loopback port must not answer without the proxy's secret.

Every TCP socket the `massgame serve` process listens on is tried: only the public one may answer,
and it only with the token."""

from __future__ import annotations

import urllib.error
import urllib.request
from urllib.parse import urlsplit

import websockets.exceptions
import websockets.sync.client

from tests.app.browser import auth_headers, listening_ports, serving

PROTOCOL = "viser-v1.1.1"


def http_status(url: str) -> int | str:
    try:
        with urllib.request.urlopen(url, timeout=10) as response:
            return response.status
    except urllib.error.HTTPError as err:
        return err.code
    except OSError as err:
        return f"no answer ({err})"


def websocket_answers(url: str, headers: dict | None = None) -> bool:
    """True when a viser websocket opens at url and sends its first message."""
    try:
        with websockets.sync.client.connect(
            url, subprotocols=[PROTOCOL], additional_headers=headers, open_timeout=10, max_size=None
        ) as ws:
            return bool(ws.recv(timeout=10))
    except (OSError, TimeoutError, websockets.exceptions.WebSocketException):
        return False


def test_no_listening_socket_but_the_public_one_answers_and_that_one_needs_the_token(tmp_path):
    with serving("scenarios/experiment.json", data=tmp_path) as (proc, url):
        public = urlsplit(url).port
        ports = listening_ports(proc.pid)
        others = [port for _, port in ports if port != public]
        assert public in [port for _, port in ports] and others, ports  # viser's port is there
        for port in others:
            status = http_status(f"http://127.0.0.1:{port}/")
            assert status != 200, f"GET / on port {port} answered {status}"
            assert not websocket_answers(f"ws://127.0.0.1:{port}/"), f"a viser websocket opened on port {port}"
        assert http_status(f"http://127.0.0.1:{public}/designer/") == 401
        designer = urlsplit(url).path.rstrip("/")  # /s/<random>/designer
        assert not websocket_answers(f"ws://127.0.0.1:{public}{designer}")
        # Through the proxy, with the token, the designer still works.
        assert websocket_answers(f"ws://127.0.0.1:{public}{designer}", headers=auth_headers(url))
