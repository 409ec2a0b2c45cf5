"""An optional access token for everything the server serves: REST routes, pages, the designer's
websocket. Given as ``Authorization: Bearer TOKEN``, ``?token=TOKEN`` (which also sets a cookie, so
the designer page's own requests and websocket carry it), or that cookie."""

from __future__ import annotations

import hmac
import json
from http.cookies import SimpleCookie
from urllib.parse import parse_qs

COOKIE = "massgame_token"


class TokenMiddleware:
    """ASGI middleware: 401 (HTTP) or close 1008 (websocket) unless the request carries the token."""

    def __init__(self, app, token: str) -> None:
        self.app = app
        self.token = token

    def _presented(self, scope) -> tuple[str | None, bool]:
        headers = {k.decode().lower(): v.decode() for k, v in scope.get("headers", [])}
        query = parse_qs(scope.get("query_string", b"").decode())
        if "token" in query:
            return query["token"][0], True
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip(), False
        cookie = SimpleCookie(headers.get("cookie", ""))
        return (cookie[COOKIE].value if COOKIE in cookie else None), False

    def _ok(self, presented: str | None) -> bool:
        return presented is not None and hmac.compare_digest(presented.encode(), self.token.encode())

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] not in ("http", "websocket"):
            return await self.app(scope, receive, send)
        presented, from_query = self._presented(scope)
        if not self._ok(presented):
            if scope["type"] == "websocket":
                await send({"type": "websocket.close", "code": 1008})
                return
            body = json.dumps({"error": "this server needs its access token (?token=... or Authorization: Bearer)"})
            await send(
                {"type": "http.response.start", "status": 401,
                 "headers": [(b"content-type", b"application/json"), (b"www-authenticate", b"Bearer")]}
            )  # fmt: skip
            await send({"type": "http.response.body", "body": body.encode()})
            return
        if not from_query or scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def send_with_cookie(message) -> None:
            if message["type"] == "http.response.start":
                cookie = f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict".encode()
                message = {**message, "headers": [*message.get("headers", []), (b"set-cookie", cookie)]}
            await send(message)

        await self.app(scope, receive, send_with_cookie)
