"""Finding 6 of issue 11 (its first point): a \\xff byte in a cookie or any other header is a wrong
value (an answer in JSON, a refused websocket), never a 500 with a traceback."""

from __future__ import annotations

import json
from urllib.parse import urlsplit

import pytest

from tests.app.browser import serving, token_of
from tests.security.raw import raw_request, websocket_upgrade

MODES = {"--token": ("--token", "t0k-chosen"), "default": (), "--no-token": ("--no-token",)}


@pytest.mark.parametrize("args", MODES.values(), ids=MODES.keys())
def test_a_0xff_byte_in_any_header_never_gives_a_500(tmp_path, args):
    with serving(*args, data=tmp_path) as (proc, url):
        port = urlsplit(url).port
        host = f"127.0.0.1:{port}".encode()
        token = (token_of(url) or "").encode()
        cases = {
            "cookie": {"Host": host, "Cookie": b"massgame_token=\xff; other=\xff\xfe"},
            "cookie of ours": {"Host": host, "Cookie": f"massgame_token_{port}=".encode() + b"\xff"},
            "authorization": {"Host": host, "Authorization": b"Bearer \xff" + token},
            "any header": {"Host": host, "X-Anything": b"\xff", "Accept": b"text/\xffhtml"},
            "host": {"Host": host + b"\xff"},
            "origin": {"Host": host, "Origin": b"http://\xff.example", "Content-Type": b"application/json"},
            "content type": {"Host": host, "Content-Type": b"application/json\xff"},
            "broken origin": {"Host": host, "Origin": b"http://[::1", "Content-Type": b"application/json"},
        }
        for name, headers in cases.items():
            designer = urlsplit(url).path  # /s/<random>/designer/
            for method, path in (("GET", "/api/health"), ("GET", f"{designer}?token=\xff"), ("POST", "/api/check")):
                status, answer = raw_request(port, method, path.replace("\xff", "%FF"), headers, body=b"{}")
                assert status < 500, (name, method, path, answer[:400])
                if status >= 400 and b"text/html" not in answer:
                    body = answer.split(b"\r\n\r\n", 1)[1]
                    assert json.loads(body)["error"], (name, path, answer[:400])
            upgrade = {**websocket_upgrade(host.decode()), **headers}
            status, answer = raw_request(port, "GET", designer.rstrip("/"), upgrade)
            assert status < 500, (name, "websocket", answer[:400])
    assert "Traceback" not in proc.stdout.read()
