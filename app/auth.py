"""The access token: every route, page and the designer's websocket need it (``massgame serve``
makes a random one per start unless told otherwise).

It is presented as ``Authorization: Bearer TOKEN``, as the cookie, or once as ``?token=TOKEN`` in the
URL the server prints: a GET or HEAD with it sets the cookie (HttpOnly, SameSite=Strict) and redirects
(303) to the same place without the token, so it stays out of the address bar, the history and any
Referer. The redirect is a path on this server, never ``//host`` or a URL (the path's leading slashes
are folded into one). The cookie's name carries the port, so two servers on one machine keep their own.

Cookies are not scoped by port (RFC 6265): a cookie for 127.0.0.1 goes to every port of it, so any
other program listening there that the browser visits would read it. So ``massgame serve`` puts the
pages (the designer, the landing page, the API docs, and the REST routes again for them) under a random
path prefix per start, ``/s/<random>/`` (``Settings.prefix``), and scopes the cookie to that path: the
browser sends it elsewhere only to a URL under that prefix, which another program cannot know unless
it is given it. A ``?token=`` URL outside the prefix redirects into it. REST stays at ``/api/...``
(Bearer or ``?token=``); the designer is answered under the prefix only.
"""

from __future__ import annotations

import hmac
import json
import secrets
from urllib.parse import parse_qsl, quote, urlencode

from app.guard import headers_of

COOKIE = "massgame_token"
PAGE = """<!doctype html><html><head><meta charset="utf-8"><title>massgame: access token needed</title></head>
<body><h1>This massgame server needs its access token</h1>
<p>Open the URL that <code>massgame serve</code> printed in its terminal (the line that starts with
<code>open http://</code> and ends in <code>?token=...</code>). It sets a cookie in this browser, so
the designer's later requests carry the token.</p></body></html>"""
DESIGNER = "/designer"


def new_token() -> str:
    return secrets.token_urlsafe(24)


def new_prefix() -> str:
    """A random path prefix for the pages and the cookie, ``/s/<22 URL-safe characters>`` (128 bits)."""
    return f"/s/{secrets.token_urlsafe(16)}"


def cookie_name(scope) -> str:
    server = scope.get("server")
    return f"{COOKIE}_{server[1]}" if server and server[1] else COOKIE


def under(path: str, prefix: str) -> bool:
    """True when ``path`` is the prefix's own or below it (always, with no prefix)."""
    return not prefix or path == prefix or path.startswith(prefix + "/")


def local_location(path: str, prefix: str = "") -> str:
    """``path`` as a ``Location`` that stays on this server, under ``prefix``: quoted (so a ``\\``, which
    browsers read as ``/``, is ``%5C``), its leading slashes folded into one (``//evil.example/`` would be
    another host), and moved under the prefix when it is not there already."""
    here = "/" + quote(path).lstrip("/")
    if not prefix:
        return here
    if here == prefix:
        return prefix + "/"
    return here if here.startswith(prefix + "/") else prefix + here


class TokenMiddleware:
    """ASGI middleware: 401 (HTML for a page, JSON otherwise) or a refused websocket unless the
    request carries the token.

    Args:
        token: the access token.
        prefix: the pages' path prefix (``/s/<random>``), the cookie's ``Path``; ``""``: the root.
    """

    def __init__(self, app, token: str, prefix: str = "") -> None:
        self.app = app
        self.token = token.encode()
        self.prefix = prefix

    def _ok(self, presented: str | None) -> bool:
        return presented is not None and hmac.compare_digest(presented.encode("latin-1", "replace"), self.token)

    def _cookie(self, scope, headers: dict[str, str]) -> str | None:
        """Our cookie's value, read by hand: SimpleCookie drops every cookie after one it dislikes,
        and other programs on localhost set cookies of their own."""
        name = cookie_name(scope)
        for part in headers.get("cookie", "").split(";"):
            key, _, value = part.strip().partition("=")
            if key == name:
                return value.strip('"')
        return None

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        headers = headers_of(scope)
        query = parse_qsl(scope.get("query_string", b"").decode("latin-1"), keep_blank_values=True)
        from_query = next((v for k, v in query if k == "token"), None)
        auth = headers.get("authorization", "")
        bearer = auth[7:].strip() if auth.lower().startswith("bearer ") else None
        if self._ok(bearer) or self._ok(self._cookie(scope, headers)):
            return await self.app(scope, receive, send)
        if self._ok(from_query):
            if scope["type"] == "http" and scope.get("method") in ("GET", "HEAD"):
                return await self._redirect_with_cookie(scope, send, [(k, v) for k, v in query if k != "token"])
            return await self.app(scope, receive, send)
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008})
            return
        if "text/html" in headers.get("accept", ""):
            kind, body = b"text/html; charset=utf-8", PAGE.encode()
        else:
            kind = b"application/json"
            error = "this server needs its access token: open the URL it printed, or send Authorization: Bearer TOKEN"
            body = json.dumps({"error": error}).encode()
        start = {"type": "http.response.start", "status": 401,
                 "headers": [(b"content-type", kind), (b"content-length", str(len(body)).encode()),
                             (b"www-authenticate", b"Bearer")]}  # fmt: skip
        await send(start)
        await send({"type": "http.response.body", "body": body})

    async def _redirect_with_cookie(self, scope, send, query: list[tuple[str, str]]) -> None:
        # scope["path"] is the whole path (root_path included, as Starlette reads it)
        location = local_location(scope["path"], self.prefix) + (f"?{urlencode(query)}" if query else "")
        path = f"{self.prefix}/" if self.prefix else "/"
        cookie = f"{cookie_name(scope)}={self.token.decode()}; Path={path}; HttpOnly; SameSite=Strict"
        headers = [(b"location", location.encode("latin-1", "replace")), (b"set-cookie", cookie.encode()),
                   (b"content-length", b"0"), (b"cache-control", b"no-store")]  # fmt: skip
        await send({"type": "http.response.start", "status": 303, "headers": headers})
        await send({"type": "http.response.body", "body": b""})


class PagePrefix:
    """ASGI middleware: the whole app answered again under ``prefix`` (as if mounted there: the prefix
    becomes the request's ``root_path``), and the designer under it only.

    Args:
        prefix: ``/s/<random>``, or ``""`` (then this passes everything through).
    """

    def __init__(self, app, prefix: str) -> None:
        self.app = app
        self.prefix = prefix

    async def __call__(self, scope, receive, send) -> None:
        if not self.prefix or scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        path = scope["path"]
        if path.startswith(self.prefix + "/"):
            return await self.app({**scope, "root_path": scope.get("root_path", "") + self.prefix}, receive, send)
        if path == self.prefix and scope["type"] == "http":
            return await _send(send, 307, b"", [(b"location", f"{self.prefix}/".encode())])
        if path == DESIGNER or path.startswith(DESIGNER + "/"):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            body = json.dumps({"error": "the designer is at the URL that massgame serve printed"}).encode()
            return await _send(send, 404, body, [(b"content-type", b"application/json")])
        return await self.app(scope, receive, send)


async def _send(send, status: int, body: bytes, headers: list[tuple[bytes, bytes]]) -> None:
    headers = [*headers, (b"content-length", str(len(body)).encode())]
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
