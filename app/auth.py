"""The access token: every route, page and the designer's websocket need it (``massgame serve``
makes a random one per start unless told otherwise).

It is presented as ``Authorization: Bearer TOKEN``, as the cookie, or once as ``?token=TOKEN`` in the
URL the server prints: that answer sets the cookie (HttpOnly, SameSite=Strict) and redirects (303)
to the same URL without the token, so it stays out of the address bar, the history and any
Referer. The cookie's name carries the port, so two servers on one machine keep their own.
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


def new_token() -> str:
    return secrets.token_urlsafe(24)


def cookie_name(scope) -> str:
    server = scope.get("server")
    return f"{COOKIE}_{server[1]}" if server and server[1] else COOKIE


class TokenMiddleware:
    """ASGI middleware: 401 (HTML for a page, JSON otherwise) or a refused websocket unless the
    request carries the token."""

    def __init__(self, app, token: str) -> None:
        self.app = app
        self.token = token.encode()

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
        location = quote(scope.get("root_path", "") + scope["path"]) + (f"?{urlencode(query)}" if query else "")
        cookie = f"{cookie_name(scope)}={self.token.decode()}; Path=/; HttpOnly; SameSite=Strict"
        headers = [(b"location", location.encode("latin-1", "replace")), (b"set-cookie", cookie.encode()),
                   (b"content-length", b"0"), (b"cache-control", b"no-store")]  # fmt: skip
        await send({"type": "http.response.start", "status": 303, "headers": headers})
        await send({"type": "http.response.body", "body": b""})
