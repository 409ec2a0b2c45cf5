"""The designer on a real viser server: the one set-up of the designer's tests (issue 20, item 6).

- ``make_designer(scenario=None, *, live=False, autosave=...)`` makes a :class:`Designer` on a viser
  server of its own (loopback, a free port), its session on the scenario (a ``core.Scenario``, a
  scenario document, or None for the experiment preset), saving by name into ``tmp_path`` and
  autosaving to ``tmp_path / "autosave.json"`` (``autosave=None``: no autosave). Everything it made is
  closed and stopped at the end of the test.

  - ``live=False``: the test says when to draw (``designer.render_now()``; a first draw is made here),
    and the server's own panels are the designer's attributes (``designer.groups``, ``.playback`` ...);
    setting a GUI value from Python runs its callbacks inline (viser 1.1.1), so a test drives the same
    code a browser does, with ``client`` None.
  - ``live=True``: the render thread draws, and each connected client gets panels of its own
    (``designer.views``), as under ``massgame serve``.
- ``designer``: ``make_designer()``, the experiment preset, not live.
- ``browser(designer, *, drain=False)``: a client of the designer's viser server at the protocol level
  (viser's websocket, no page): it sends the camera message a page sends first (its panels are built
  then); ``drain=True`` reads and drops what the server sends, in a thread, as a page would. Closed at
  the end of the test, before the servers stop.
"""

from __future__ import annotations

import contextlib
import io
import threading
from pathlib import Path
from typing import Any

import msgspec
import pytest
import viser
from websockets.sync.client import connect

import core
from app import storage, viser_compat
from app.designer.app import Designer
from app.designer.document import Document
from app.designer.session import Session

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -10.0, 10.0), "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}  # fmt: skip
"""The camera message a viser page sends once it has connected."""
_DEFAULT = object()


@pytest.fixture
def make_designer(tmp_path) -> Any:
    made: list[Designer] = []

    def make(
        scenario: core.Scenario | dict | None = None, *, live: bool = False, autosave: Any = _DEFAULT
    ) -> Designer:
        if scenario is None:
            scenario = core.load_scenario(PRESETS / "experiment.json")
        document = Document.new(scenario) if isinstance(scenario, dict) else Document.from_scenario(scenario)
        session = Session(document, tmp_path / "autosave.json" if autosave is _DEFAULT else autosave)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner
            server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        designer = Designer(server, session, storage.ScenarioStore(tmp_path), live=live)
        made.append(designer)
        if not live:
            designer.render_now()
        return designer

    yield make
    for designer in reversed(made):
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            designer.server.stop()


@pytest.fixture
def designer(make_designer) -> Designer:
    return make_designer()


class Browser:
    """A client of a viser server at the protocol level (see the module docstring)."""

    def __init__(self, port: int, *, drain: bool) -> None:
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.send(CAMERA)
        self._stop = threading.Event()
        if drain:
            threading.Thread(target=self._drain, daemon=True).start()

    def _drain(self) -> None:
        with contextlib.suppress(Exception):  # ends when the socket closes
            while not self._stop.is_set():
                self.ws.recv(timeout=0.5)

    def send(self, message: dict[str, Any]) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def click(self, handle: Any) -> None:
        """A click on a button of the GUI, as the page sends it."""
        self.send({"type": "GuiUpdateMessage", "uuid": viser_compat.handle_uuid(handle), "updates": {"value": True}})

    def recv(self, timeout: float) -> Any:
        return self.ws.recv(timeout=timeout)

    def close(self) -> None:
        self._stop.set()
        self.ws.close()


@pytest.fixture
def browser(make_designer) -> Any:  # after make_designer: closed before its servers stop
    opened: list[Browser] = []

    def open_browser(designer: Designer, *, drain: bool = False) -> Browser:
        opened.append(Browser(designer.server.get_port(), drain=drain))
        return opened[-1]

    yield open_browser
    for page in opened:
        with contextlib.suppress(Exception):
            page.close()

