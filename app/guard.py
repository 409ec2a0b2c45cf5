"""Checks on every request, with or without a token: the ``Host`` must be one of this server's names
(so a DNS-rebinding page cannot talk to it), a websocket or a state-changing request must come from
this server's own pages or carry no ``Origin`` at all (a script), and a body must be JSON (so a
cross-site ``text/plain`` form or ``no-cors`` fetch is refused before it reaches a route).

Plain ASGI, so it covers the designer's websocket too. Header bytes are decoded as latin-1, which
never fails: a stray ``\\xff`` is only a wrong value, never a 500.
"""

from __future__ import annotations

import ipaddress
import json
import re
from urllib.parse import urlsplit

LOOPBACK_NAMES = frozenset({"localhost", "127.0.0.1", "::1"})
STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
WITH_BODY = frozenset({"POST", "PUT", "PATCH"})
REFERRER_POLICY = (b"referrer-policy", b"no-referrer")


def headers_of(scope) -> dict[str, str]:
    """The request's headers, names lower-cased, bytes decoded as latin-1 (which cannot fail)."""
    return {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}


PORT = re.compile(r":[0-9]*")


def host_name(host: str) -> str:
    """The name part of a Host header value: 'a:80' -> 'a', '[::1]:80' -> '::1', '::1' -> '::1'.

    What follows the name must be a port (digits) or nothing, else the whole value is returned
    (no server's name): '[::1]evil.example' and 'localhost:evil.example' are not loopback names."""
    host = host.strip().lower()
    if host.startswith("["):
        end = host.find("]")
        return host[1:end] if end > 0 and (end + 1 == len(host) or PORT.fullmatch(host[end + 1 :])) else host
    if host.count(":") == 1:
        name, _, port = host.partition(":")
        if not PORT.fullmatch(f":{port}"):
            return host
        host = name
    return host.rstrip(".")


def origin_netloc(origin: str) -> str | None:
    """'http://a:8080' -> 'a:8080'; None for what is not a URL ('null', 'http://[::1')."""
    try:
        return urlsplit(origin).netloc.lower() or None
    except ValueError:
        return None


def is_allowed_host(name: str, extra: frozenset[str]) -> bool:
    if name in LOOPBACK_NAMES or name in extra:
        return True
    try:
        return ipaddress.ip_address(name).is_loopback
    except ValueError:
        return False


async def refuse(scope, send, status: int, message: str) -> None:
    """Answer with a JSON error (HTTP) or refuse the handshake (websocket: the client sees 403)."""
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": 1008})
        return
    body = json.dumps({"error": message}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), REFERRER_POLICY]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})


class RequestGuard:
    """ASGI middleware: Host allow list, Origin check, JSON bodies, ``Referrer-Policy: no-referrer``.

    allowed_hosts: names accepted in ``Host`` besides the loopback ones (the --host value and every
    --allow-host), compared without the port and case.
    """

    def __init__(self, app, allowed_hosts: tuple[str, ...] = ()) -> None:
        self.app = app
        self.allowed = frozenset(host_name(h) for h in allowed_hosts)

    def problem(self, scope) -> tuple[int, str] | None:
        headers = headers_of(scope)
        host = headers.get("host")
        if host is None:
            return 400, "the request has no Host header"
        if not is_allowed_host(host_name(host), self.allowed):
            return 403, (
                f"Host {host!r} is not one of this server's names; to reach it under that name, "
                "start it with --allow-host NAME"
            )
        method = scope.get("method", "GET")
        if scope["type"] == "websocket" or method in STATE_CHANGING:
            origin = headers.get("origin")
            if origin is not None and origin_netloc(origin) != host.strip().lower():
                return 403, f"Origin {origin!r} is not this server's: requests from other sites are refused"
        if scope["type"] == "http" and method in WITH_BODY:
            kind = headers.get("content-type", "").split(";", 1)[0].strip().lower()
            if kind != "application/json":
                return 415, f"the body must be sent as Content-Type: application/json, not {kind or 'nothing'!r}"
        return None

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        problem = self.problem(scope)
        if problem is not None:
            return await refuse(scope, send, *problem)
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def send_with_policy(message) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), REFERRER_POLICY]}
            await send(message)

        await self.app(scope, receive, send_with_policy)
