"""Every use of viser's private API, in one place (issue 20, item 4).

viser 1.1.1 has no public hook for several things massgame needs; each is reached here through a
private name, and nowhere else (``tests/app/test_viser_compat.py`` scans the house for private
viser names outside this module, and drives each function below against the installed viser):

- ``client_page``: the client's page, read from the package folder (``viser/client/build``).
- ``wrapping_process_request``: the HTTP/websocket request check in front of viser's own port. viser's
  constructor calls ``websockets.asyncio.server.serve(..., process_request=...)`` (``viser.infra``);
  that module attribute is swapped for the constructor's duration.
- ``disable_share_url``: the share button's ``ShareUrlRequest`` handler calls the server's
  ``request_share_url`` attribute when the message arrives; the attribute is replaced.
- ``guard_uploads``, ``bytes_declared``, ``forget_uploads``: the upload handlers of a ``GuiApi``
  (``_websock_interface``, ``_handle_file_transfer_start/_part``, ``_current_file_upload_states``
  and the messages ``FileTransferStartUpload`` / ``FileTransferPart`` of ``viser._messages``).
- ``on_upload_start``, ``hide_upload_toast``: the server's message router (``_websock_server``),
  a client's connection (``_websock_connection``), ``RemoveNotificationMessage``, and the client's
  toast id ``upload-<transfer id>``.
- ``handle_uuid``, ``shown_on``: a GUI handle's ``_impl`` (its uuid, its GuiApi, removed or not).
- ``slider_marks``, ``set_slider_marks``, ``marks_of``: ``GuiSliderMark`` and the slider's private
  ``_marks`` prop (1.1.1 takes marks only at creation).
- ``dead_writes_allowed``: a client's message buffer (``_websock_connection.get_message_buffer()``,
  ``sanctioned_dead_writes``).
- ``sent``: the same buffer's ``message_counter``, ``generator_cursors`` (how far the connection's window
  generator has taken messages), ``flush`` and ``done``.

Before moving the ``viser`` pin in ``pyproject.toml``: re-check each of the names above in the new
viser's source, run ``tests/app/test_viser_compat.py`` and the designer tests, then add the version to
``CHECKED_VERSIONS``. The version test fails, naming this module, until that is done.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import viser
import websockets.asyncio.server

CHECKED_VERSIONS: tuple[str, ...] = ("1.1.1",)
"""The viser versions every function of this module was checked against (source read, tests run)."""

ProcessRequest = Callable[[Any, Any], Any]
"""A websockets ``process_request(connection, request)``: None to go on, or a response to send."""


def version_problem(version: str | None = None) -> str | None:
    """What is wrong with the installed viser (or ``version``) for this module, or None if nothing."""
    version = viser.__version__ if version is None else version
    if version in CHECKED_VERSIONS:
        return None
    return (
        f"viser {version} is installed, but app/viser_compat.py (massgame's only use of viser's private API) "
        f"was checked against viser {', '.join(CHECKED_VERSIONS)} only: re-check every private name its "
        "docstring lists against the new viser, run tests/app/test_viser_compat.py, then add the version to "
        "CHECKED_VERSIONS (or install a checked one: pip install 'viser==" + CHECKED_VERSIONS[-1] + "')"
    )


# -- the server ------------------------------------------------------------------------------------


def client_page() -> str:
    """The viser client's single page (HTML with its scripts inlined), as viser itself serves it."""
    return (Path(viser.__file__).parent / "client" / "build" / "index.html").read_text(encoding="utf-8")


@contextlib.contextmanager
def wrapping_process_request(wrap: Callable[[ProcessRequest | None], ProcessRequest]) -> Iterator[list[int]]:
    """Within this block, every websockets server that viser starts answers its requests (HTTP, and
    websocket upgrades) through ``wrap(viser's own process_request)`` instead. Use it around the
    ``ViserServer`` constructor alone: it returns once the port listens.

    Yields:
        A list with one entry per server so wrapped: empty after the block means viser started its
        server some other way (a viser this module was not checked against), and the caller must not
        rely on the wrapper.
    """
    original = websockets.asyncio.server.serve
    wrapped: list[int] = []

    def serve(handler, *args, process_request=None, **kwargs):
        wrapped.append(1)
        return original(handler, *args, process_request=wrap(process_request), **kwargs)

    websockets.asyncio.server.serve = serve
    try:
        yield wrapped
    finally:
        websockets.asyncio.server.serve = original


def disable_share_url(server: viser.ViserServer, on_request: Callable[[], None] | None = None) -> None:
    """The share button's request (a public tunnel through an outside service) does nothing: viser's
    handler calls ``server.request_share_url`` on its thread pool, which now only calls ``on_request``.
    (The button itself is hidden with ``configure_theme(show_share_button=False)``; a client can still
    send the message.)"""

    def refuse(*args: Any, **kwargs: Any) -> None:
        if on_request is not None:
            on_request()

    server.request_share_url = refuse  # type: ignore[method-assign]


# -- uploads ---------------------------------------------------------------------------------------


def guard_uploads(gui: viser.GuiApi, admit: Callable[[int, str, int], bool]) -> None:
    """Put checks in front of viser's upload handlers of one GuiApi (the server's, or a client's own).

    viser buffers an upload in memory, of whatever size its client declares, before any upload
    callback runs. Here a transfer starts only if ``admit(client_id, filename, declared bytes)`` is
    true (``admit`` tells the person why not), and one whose parts add up to more than it declared
    is dropped. viser registers these handlers per GuiApi, as bound methods: they are swapped on it.
    """
    from viser import _messages

    interface = gui._websock_interface  # the one the handlers were registered on
    start, part = gui._handle_file_transfer_start, gui._handle_file_transfer_part
    states = gui._current_file_upload_states

    def bounded_start(client_id, message) -> None:
        if admit(client_id, message.filename, message.size_bytes):
            start(client_id, message)

    def bounded_part(client_id, message) -> None:
        state = states.get(message.transfer_uuid)
        if state is not None and state["transferred_bytes"] + len(message.content) > state["total_bytes"]:
            states.pop(message.transfer_uuid, None)
            return
        part(client_id, message)

    for kind, original, bounded in (
        (_messages.FileTransferStartUpload, start, bounded_start),
        (_messages.FileTransferPart, part, bounded_part),
    ):
        interface.unregister_handler(kind, original)
        interface.register_handler(kind, bounded)


def bytes_declared(gui: viser.GuiApi) -> int:
    """The bytes declared by the uploads in progress on this GuiApi (viser holds up to that much)."""
    return sum(state["total_bytes"] for state in list(gui._current_file_upload_states.values()))


def on_upload_start(server: viser.ViserServer, callback: Callable[[int, str, str], None]) -> None:
    """Call ``callback(client_id, upload button uuid, transfer id)`` as any client starts an upload
    (before viser's own handler, whether or not the transfer is then admitted)."""
    from viser import _messages

    def started(client_id: int, message: _messages.FileTransferStartUpload) -> None:
        callback(client_id, message.source_component_uuid, message.transfer_uuid)

    server._websock_server.register_handler(_messages.FileTransferStartUpload, started)


def hide_upload_toast(client: viser.ClientHandle, transfer: str) -> None:
    """Hide the "File uploaded successfully." toast viser's client shows once a transfer's bytes have
    arrived (whatever the server makes of them): its id is ``upload-<transfer id>``."""
    from viser import _messages

    client._websock_connection.queue_message(_messages.RemoveNotificationMessage("upload-" + transfer))


# -- GUI handles -----------------------------------------------------------------------------------


def handle_uuid(handle: Any) -> str:
    """The id viser's client knows a GUI handle by (its messages carry it)."""
    return handle._impl.uuid


def shown_on(handle: Any, gui: viser.GuiApi) -> bool:
    """Whether a GUI handle belongs to this GuiApi and has not been removed."""
    return handle._impl.gui_api is gui and not handle._impl.removed


def slider_marks(marks: list[tuple[float, str | None]]) -> tuple[Any, ...]:
    """Slider marks (value, label or None), in viser's type."""
    from viser._messages import GuiSliderMark

    return tuple(GuiSliderMark(value=value, label=label) for value, label in marks)


def set_slider_marks(slider: viser.GuiSliderHandle, marks: tuple[Any, ...] | None) -> None:
    """Replace a slider's marks (``slider_marks``; None: none). viser 1.1.1 sets them only at creation."""
    slider._marks = marks


def marks_of(slider: viser.GuiSliderHandle) -> list[tuple[float, str | None]]:
    """A slider's marks as (value, label or None)."""
    return [(mark.value, mark.label) for mark in slider._marks or ()]


# -- clients ---------------------------------------------------------------------------------------


def _message_buffer(client: viser.ClientHandle | None) -> Any:
    connection = getattr(client, "_websock_connection", None)
    return connection.get_message_buffer() if connection is not None else None


def is_gone(client: viser.ClientHandle | None) -> bool:
    """Whether this client's connection has closed (viser's message buffer for it is done)."""
    buffer = _message_buffer(client)
    return buffer is not None and buffer.done


def dead_writes_allowed(client: viser.ClientHandle | None):
    """A scope in which writes to this client, should it have closed, are dropped without viser's
    "closed connection" warning (a null scope for no client, i.e. the server's own GUI)."""
    buffer = _message_buffer(client)
    return buffer.sanctioned_dead_writes() if buffer is not None else contextlib.nullcontext()


async def sent(client: viser.ClientHandle | None, timeout: float) -> bool:
    """On viser's event loop: flush this client's messages and wait until every one queued so far has
    been taken into a window (a batch the page applies together), so that what is queued next goes in
    a later one. True when they were within ``timeout`` s (also for no client, or a closed one)."""
    buffer = _message_buffer(client)
    if buffer is None:
        return True
    return await _taken(buffer, (client.client_id,), timeout)


def message_buffer_type() -> type:
    """viser's message buffer (one per page, one for what goes to every page): for a probe's stamps of what is
    queued and when a window of it is taken (``bench/waypoint_trace.py``)."""
    from viser.infra._async_message_buffer import AsyncMessageBuffer

    return AsyncMessageBuffer


async def broadcast_sent(server: viser.ViserServer, timeout: float) -> bool:
    """On viser's event loop: as ``sent``, for what the server queued for every client (``server.scene``,
    ``server.gui``): flushed at once (viser's window for it otherwise waits up to 1/60 s after a message,
    and as long as its event loop is busy), and waited for until every connected page's window has taken
    it. True when they all had within ``timeout`` s."""
    buffer = server._websock_server.get_message_buffer()
    return await _taken(buffer, tuple(server.get_clients()), timeout)


async def _taken(buffer: Any, client_ids: tuple[int, ...], timeout: float) -> bool:
    last = buffer.message_counter - 1
    buffer.flush()
    deadline = time.monotonic() + timeout
    while not buffer.done and any(buffer.generator_cursors.get(c, last) < last for c in client_ids):
        if time.monotonic() > deadline:
            return False
        await asyncio.sleep(0.001)
    await asyncio.sleep(0)  # the window's sender writes it to the socket in the step after taking it
    return True
