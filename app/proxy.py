"""The designer under the FastAPI port: viser's page at /designer/ and its websocket at /designer.

viser cannot be mounted in FastAPI, so it listens on a loopback port of its own and this route
forwards the websocket both ways. The viser client derives its websocket address from the page's
address (query and trailing slash removed), so /designer/ connects to /designer. ``massgame serve``
answers both under the pages' random prefix only (``/s/<random>/designer/``: app/auth.py).

viser's own port would answer anyone on this machine (its page, and a websocket that edits the
scene), bypassing the token and the Host/Origin checks of the public port. So viser is started
inside ``requiring_secret``: every request to its port, page or websocket, must carry
``X-Massgame-Proxy: SECRET``, a random value only this process knows and only this proxy sends.
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import http

import websockets
import websockets.asyncio.server
from fastapi import FastAPI, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse

from app import viser_compat

SECRET_HEADER = "X-Massgame-Proxy"


@contextlib.contextmanager
def requiring_secret(secret: str):
    """Within this block, a websockets server that viser starts refuses (403) every request, HTTP
    or websocket upgrade, without ``X-Massgame-Proxy: SECRET``.

    viser has no hook for this: the check is put in front of viser's own ``process_request`` while
    its constructor starts the server (``viser_compat.wrapping_process_request``). Use it around the
    constructor alone. Yields a list that holds one entry per server so guarded: empty means viser
    started its server some other way (a newer viser) and the caller must not go on.
    """
    expected = secret.encode()

    def wrap(process_request):
        def check(connection, request):
            values = request.headers.get_all(SECRET_HEADER)  # .get raises on two: a 500 and a traceback
            presented = values[0].encode("latin-1", "replace") if len(values) == 1 else b""
            if not hmac.compare_digest(presented, expected):
                return connection.respond(http.HTTPStatus.FORBIDDEN, "this port is massgame's internal one\n")
            return process_request(connection, request) if process_request is not None else None

        return check

    with viser_compat.wrapping_process_request(wrap) as guarded:
        yield guarded


def install(app: FastAPI, viser_port: int, secret: str, path: str = "/designer") -> None:
    index = viser_compat.client_page()

    @app.get(path, include_in_schema=False)
    def designer_redirect(request: Request) -> RedirectResponse:
        return RedirectResponse(f"{request.scope.get('root_path', '')}{path}/")  # under the pages' prefix

    @app.get(f"{path}/", response_class=HTMLResponse, include_in_schema=False)
    def designer_page() -> HTMLResponse:
        return HTMLResponse(index)

    @app.websocket(path)
    async def designer_socket(ws: WebSocket) -> None:
        protocol = next((p for p in ws.scope.get("subprotocols", []) if p.startswith("viser-v")), None)
        if protocol is None:
            await ws.close(code=1002)
            return
        await ws.accept(subprotocol=protocol)
        try:
            upstream_cm = websockets.connect(
                f"ws://127.0.0.1:{viser_port}", subprotocols=[protocol], max_size=None, compression=None,
                additional_headers={SECRET_HEADER: secret},
            )  # fmt: skip
            async with upstream_cm as upstream:

                async def browser_to_viser() -> None:
                    while True:  # ends on the browser's disconnect message
                        message = await ws.receive()
                        if message["type"] == "websocket.disconnect":
                            return
                        if message.get("bytes") is not None:
                            await upstream.send(message["bytes"])
                        elif message.get("text") is not None:
                            await upstream.send(message["text"])

                async def viser_to_browser() -> None:
                    with contextlib.suppress(WebSocketDisconnect, websockets.exceptions.ConnectionClosed):
                        async for data in upstream:
                            await (ws.send_bytes(data) if isinstance(data, bytes) else ws.send_text(data))

                tasks = [asyncio.create_task(browser_to_viser()), asyncio.create_task(viser_to_browser())]
                _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                for task in pending:
                    task.cancel()
        except (OSError, websockets.exceptions.WebSocketException, WebSocketDisconnect):
            pass  # one side went away: the other is closed below
        finally:
            with contextlib.suppress(Exception):
                await ws.close()
