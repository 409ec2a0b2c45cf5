"""``massgame serve``: the designer (viser) and the REST API (FastAPI) in one process, one URL.

FastAPI listens on the chosen host and port and serves the designer at /designer/ through a proxy
to viser, which listens on a loopback port of its own and is never reachable from outside. A port
that is taken is an error naming it (viser would silently move to the next one).
"""

from __future__ import annotations

import contextlib
import errno
import io
import ipaddress
import shutil
import socket
import sys
import tempfile
from pathlib import Path

import uvicorn
import viser

from app import storage
from app.designer.app import Designer
from app.designer.document import Document
from app.designer.session import Session
from app.main import build_app
from app.settings import Settings
from core import scenario_file

AUTOSAVE = "autosave.json"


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
    return Session(Document(), autosave), "empty stage"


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


def start_viser() -> viser.ViserServer:
    """viser on a free loopback port, its banner kept off the terminal (the one URL is ours)."""
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    # The share button asks viser to open a public tunnel through an outside service: disable it.
    server.request_share_url = lambda *args, **kwargs: None  # type: ignore[method-assign]
    return server


def serve(scenario_path: str | None, settings: Settings) -> None:
    """Run until Ctrl-C. Raises ServeError (or ScenarioError) before anything listens."""
    session, note = open_data_dir(scenario_path, settings.data_dir)
    sock = bind(settings.host, settings.port)
    port = sock.getsockname()[1]
    viser_server = start_viser()
    designer = Designer(viser_server, session, storage.ScenarioStore(settings.data_dir))
    app = build_app(settings, session=session, viser_port=viser_server.get_port())
    server = uvicorn.Server(uvicorn.Config(app, log_level="warning", lifespan="on"))
    shown = settings.host if ":" not in settings.host else f"[{settings.host}]"
    if not is_loopback(settings.host) and not settings.token:
        print(
            f"warning: listening on {settings.host}, not only this machine, without --token: the designer has no "
            "authentication of its own; anyone who can reach this address can edit and run programs.",
            file=sys.stderr,
        )
    print(f"massgame designer: {note}", flush=True)
    suffix = f"?token={settings.token}" if settings.token else ""
    print(f"open http://{shown}:{port}/designer/{suffix}", flush=True)
    try:
        server.run(sockets=[sock])
    finally:
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            viser_server.stop()
        sock.close()
        print("massgame designer stopped", flush=True)
