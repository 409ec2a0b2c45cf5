"""``massgame serve``: the designer (viser) and the REST API (FastAPI) in one process, one URL.

FastAPI listens on the chosen host and port and serves the designer at <prefix>/designer/ (a random
prefix per start, the token cookie's path: app/auth.py) through a proxy to viser, which listens on a
loopback port of its own that answers only the proxy (app/proxy.py).
A port that is taken is an error naming it (viser would silently move to the next one). A random
access token is made per start unless one is given (app/auth.py); the one URL printed carries it.
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import errno
import io
import ipaddress
import os
import re
import secrets
import shutil
import signal
import socket
import sys
import tempfile
from pathlib import Path

import uvicorn
import viser
from uvicorn.protocols.http.h11_impl import H11Protocol

from app import proxy, storage, viser_compat
from app.auth import new_prefix, new_token
from app.designer.app import Designer
from app.designer.document import Document
from app.designer.session import Session
from app.main import build_app, stop_work
from app.settings import Settings
from core.files import scenario_file

AUTOSAVE = "autosave.json"
HEADER_TIMEOUT = 10.0
"""Seconds a connection may take to send a request's headers (from its start, or from the previous
answer on a kept-alive connection); then it is closed. uvicorn has no such bound: without it, any
local program could hold connections that send half a request forever, until the process has no
file descriptors left (slowloris)."""


class H11WithHeaderTimeout(H11Protocol):
    """uvicorn's HTTP/1.1 protocol, closing a connection whose request headers have not all come
    within HEADER_TIMEOUT (a websocket, once upgraded, and a request being answered are left alone)."""

    def connection_made(self, transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_header_timer()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        self._arm_header_timer()

    def _arm_header_timer(self) -> None:
        self.loop.call_later(HEADER_TIMEOUT, self._headers_late, self.cycle)

    def _headers_late(self, cycle) -> None:
        waiting = self.cycle is cycle and (cycle is None or cycle.response_complete)  # no new request began
        if waiting and not self.transport.is_closing() and self.transport.get_protocol() is self:
            self.transport.close()


class ServeError(RuntimeError):
    """The server cannot start: a taken port, an unreadable scenario."""


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on host:port, or ServeError saying which port is taken."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        if err.errno == errno.EADDRINUSE:
            raise ServeError(f"port {port} on {host} is already in use: choose another with --port") from None
        raise ServeError(f"cannot listen on {host}:{port}: {err.strerror}") from None
    sock.listen(128)
    return sock


def make_session(scenario_path: str | None, data_dir: Path) -> tuple[Session, str]:
    """The designer's session: the given scenario, else the autosaved work, else an empty stage."""
    autosave = data_dir / AUTOSAVE
    if scenario_path is not None:
        scenario = scenario_file.load_scenario(scenario_path)  # ScenarioError goes up to the CLI
        note = f"loaded {scenario_path}"
        if autosave.exists():  # keep the unsaved work of the last session rather than overwrite it
            shutil.copyfile(autosave, data_dir / "autosave.prev.json")
            note += f" (the previous unsaved work is kept in {data_dir / 'autosave.prev.json'})"
        session = Session(Document.from_scenario(scenario), autosave)
        session.autosave()
        return session, note
    restored = Session.restore(autosave)
    if restored is not None:
        return restored, f"restored the unsaved work from {autosave}"
    return Session(Document.new(), autosave), "empty stage"


def open_data_dir(scenario_path: str | None, data_dir: Path) -> tuple[Session, str]:
    """The data folder made ready (it must take files: the autosave lives there) and the session,
    or ServeError with one sentence: a read-only or full folder is the user's to fix, not a traceback."""
    try:
        (data_dir / "scenarios").mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=data_dir):
            pass
        session, note = make_session(scenario_path, data_dir)
    except OSError as err:
        raise ServeError(
            f"cannot use the data folder {data_dir}: {err.strerror or err}; "
            "choose a writable folder with --data DIR or $MASSGAME_DATA"
        ) from None
    if session.autosave_failure is not None:
        session.close()
        raise ServeError(
            f"cannot use the data folder {data_dir}: the autosave cannot be written there "
            f"({session.autosave_failure.cause}); choose a writable folder with --data DIR or $MASSGAME_DATA"
        )
    return session, note


TOKEN_CHARS = re.compile(r"[A-Za-z0-9._~-]{8,256}")


def choose_token(*, token: str | None, token_file: str | None, no_token: bool, host: str) -> str | None:
    """The access token: --token, else --token-file's content (blanks trimmed, at most 1 KB read), else
    $MASSGAME_TOKEN, else a random one; None with --no-token, which only a loopback --host may have.
    ServeError says what is wrong."""
    if no_token:
        if not is_loopback(host):
            raise ServeError(
                f"--no-token is refused with --host {host}, which other machines can reach: "
                "keep the token (the default) or listen on 127.0.0.1"
            )
        return None
    source = "--token"
    if token is None and token_file is not None:
        source = f"--token-file {token_file}"
        try:
            with open(token_file, "rb") as file:
                token = file.read(1024).decode("utf-8").strip()
        except (OSError, UnicodeDecodeError) as err:
            reason = getattr(err, "strerror", None) or err
            raise ServeError(f"cannot read the token from {token_file}: {reason}") from None
    elif token is None and os.environ.get("MASSGAME_TOKEN"):
        source, token = "$MASSGAME_TOKEN", os.environ["MASSGAME_TOKEN"].strip()
    if token is None:
        return new_token()
    if not TOKEN_CHARS.fullmatch(token):
        raise ServeError(
            f"the token from {source} must be 8 to 256 characters among letters, digits and . _ ~ - "
            f"(got {len(token)} characters)"
        )
    return token


def start_viser(secret: str) -> viser.ViserServer:
    """viser on a free loopback port that answers only requests carrying the secret (the proxy's),
    its banner kept off the terminal (the one URL is ours)."""
    with contextlib.redirect_stdout(io.StringIO()), proxy.requiring_secret(secret) as guarded:
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    if not guarded:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
        raise ServeError(f"viser {viser.__version__} did not start its server the way massgame guards it: cannot serve")
    # The share button asks viser to open a public tunnel through an outside service: disable it.
    viser_compat.disable_share_url(server)
    limit_uploads(server, scenario_file.MAX_FILE_BYTES)
    return server


def limit_uploads(server: viser.ViserServer, max_bytes: int) -> None:
    """viser buffers an upload in memory, of whatever size its client declares, before the designer
    sees it (and its size check): one websocket with the token held 250 MB that way. Here a transfer
    that declares more than ``max_bytes``, or would take the uploads in progress (of every person)
    over twice that, is refused at its start (the client is told), and one whose parts add up to more
    than it declared is dropped (``viser_compat.guard_uploads``). viser keeps uploads per GuiApi (the
    server's, and each client's own, made as it connects): every one of them is guarded."""
    every_gui: list[viser.GuiApi] = []

    def guard(gui: viser.GuiApi, client_of) -> None:
        every_gui.append(gui)

        def admit(client_id: int, filename: str, size_bytes: int) -> bool:
            held = sum(viser_compat.bytes_declared(known) for known in list(every_gui))
            if 0 <= size_bytes <= max_bytes and held + size_bytes <= 2 * max_bytes:
                return True
            client = client_of(client_id)
            if client is not None:
                what = "over" if size_bytes > max_bytes else "with the uploads in progress, over twice"
                client.add_notification(
                    f"{filename} not loaded", f"the file is {size_bytes} bytes, {what} {max_bytes}",
                    color="red", auto_close_seconds=6.0,
                )  # fmt: skip
            return False

        viser_compat.guard_uploads(gui, admit)

    guard(server.gui, lambda client_id: server.get_clients().get(client_id))

    @server.on_client_connect
    def _(client: viser.ClientHandle) -> None:  # each person's panels live on their own GuiApi
        guard(client.gui, lambda client_id: client)

    @server.on_client_disconnect
    def _(client: viser.ClientHandle) -> None:
        every_gui[:] = [known for known in every_gui if known is not client.gui]


class StoppingServer(uvicorn.Server):
    """uvicorn's server, which first stops the work (``on_stop``: runs cancelled, the readers of request
    bodies killed) when told to stop, then waits for its connections (at most GRACEFUL_S): a request that
    waits for a run or a reading then ends at once, instead of holding the stop for as long as it takes."""

    def __init__(self, config: uvicorn.Config, on_stop) -> None:
        super().__init__(config)
        self.on_stop = on_stop

    async def shutdown(self, sockets=None) -> None:
        await asyncio.to_thread(self.on_stop)  # joins the workers: off the event loop, which answers meanwhile
        await super().shutdown(sockets)


GRACEFUL_S = 5.0
"""Seconds a stop waits for the requests in progress (the work stopped first) before cancelling them."""


def serve(scenario_path: str | None, settings: Settings) -> None:
    """Run until Ctrl-C or SIGTERM, which stop it the same way (runs cancelled, the autosave flushed,
    KeyboardInterrupt raised to the caller). Raises ServeError (or ScenarioError) before anything listens."""
    # uvicorn catches SIGTERM while it runs, then raises it again under the handler it found: the default
    # one killed the process there, before the cleanup below (exit -15, the workers left behind).
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    settings = dataclasses.replace(settings, prefix=settings.prefix or new_prefix())  # the cookie's path: app/auth.py
    session, note = open_data_dir(scenario_path, settings.data_dir)
    sock = bind(settings.host, settings.port)
    port = sock.getsockname()[1]
    secret = secrets.token_urlsafe(32)
    viser_server = start_viser(secret)
    designer = Designer(viser_server, session, storage.ScenarioStore(settings.data_dir))
    app = build_app(settings, session=session, viser_port=viser_server.get_port(), viser_secret=secret)
    # No access log: it would hold every URL, the ?token= one included.
    config = uvicorn.Config(
        app, log_level="warning", access_log=False, lifespan="on", http=H11WithHeaderTimeout,
        timeout_graceful_shutdown=GRACEFUL_S,
    )  # fmt: skip
    server = StoppingServer(config, on_stop=lambda: stop_work(app))
    shown = settings.host if ":" not in settings.host else f"[{settings.host}]"
    if not is_loopback(settings.host):
        print(
            f"warning: listening on {settings.host}, which other machines can reach, over plain HTTP: the token "
            "travels in clear text. Put a TLS reverse proxy in front (docs/security.md).",
            file=sys.stderr,
        )
    print(f"massgame designer: {note}", flush=True)
    suffix = f"?token={settings.token}" if settings.token else ""
    print(f"open http://{shown}:{port}{settings.prefix}/designer/{suffix}", flush=True)
    try:
        server.run(sockets=[sock])
    finally:
        for stop in (signal.SIGINT, signal.SIGTERM):  # the cleanup is bounded: a second Ctrl-C waits for it
            signal.signal(stop, signal.SIG_IGN)
        stop_work(app)  # done already after a stop; not if the server failed
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            viser_server.stop()
        sock.close()
        print("massgame designer stopped", flush=True)
