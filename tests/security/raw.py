"""Requests written byte by byte, for headers no client library lets through (a foreign Host on a
websocket upgrade, a \\xff byte)."""

from __future__ import annotations

import base64
import os
import socket

Headers = dict[str, bytes | str]


def raw_request(port: int, method: str, path: str, headers: Headers, body: bytes = b"") -> tuple[int, bytes]:
    """(status, first bytes of the answer) of one HTTP/1.1 request to 127.0.0.1:port."""
    lines = [f"{method} {path} HTTP/1.1".encode()]
    for name, value in {"Connection": "close", **headers}.items():
        lines.append(name.encode() + b": " + (value if isinstance(value, bytes) else value.encode()))
    if body:
        lines.append(f"Content-Length: {len(body)}".encode())
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(b"\r\n".join(lines) + b"\r\n\r\n" + body)
        answer = b""
        while b"\r\n\r\n" not in answer and len(answer) < 65536:
            chunk = sock.recv(4096)
            if not chunk:
                break
            answer += chunk
        try:  # the body too, when it comes at once
            sock.settimeout(1)
            answer += sock.recv(65536)
        except OSError:
            pass
    return int(answer.split(b" ", 2)[1]), answer


def websocket_upgrade(host: str, origin: str | None = None, **extra: bytes | str) -> Headers:
    """The headers of a viser websocket handshake."""
    headers = {
        "Host": host, "Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
        "Sec-WebSocket-Key": base64.b64encode(os.urandom(16)).decode(), "Sec-WebSocket-Protocol": "viser-v1.1.1",
    }  # fmt: skip
    if origin is not None:
        headers["Origin"] = origin
    return {**headers, **extra}
