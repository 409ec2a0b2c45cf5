"""The designer under the FastAPI port: viser's page at /designer/ and its websocket at /designer.

viser cannot be mounted in FastAPI, so it listens on a loopback port of its own and this route
forwards the websocket both ways. The viser client derives its websocket address from the page's
address (query and trailing slash removed), so /designer/ connects to /designer.
"""

from __future__ import annotations

import asyncio
import contextlib
from pathlib import Path

import viser
import websockets
from fastapi import FastAPI, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse

VISER_INDEX = Path(viser.__file__).parent / "client" / "build" / "index.html"


def install(app: FastAPI, viser_port: int, path: str = "/designer") -> None:
    index = VISER_INDEX.read_text(encoding="utf-8")

    @app.get(path, include_in_schema=False)
    def designer_redirect() -> RedirectResponse:
        return RedirectResponse(f"{path}/")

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
                f"ws://127.0.0.1:{viser_port}", subprotocols=[protocol], max_size=None, compression=None
            )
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
