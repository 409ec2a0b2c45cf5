"""``app/viser_compat.py``, massgame's only use of viser's private API (issue 20, item 4): the installed
viser is a version it was checked against (else a message that says what to do), no other module
names a private viser name, and each of its functions does what the designer relies on, on a real
viser server with a client at the protocol level."""

from __future__ import annotations

import ast
import asyncio
import contextlib
import io
import re
import threading
import time
import tomllib
import urllib.error
import urllib.request
import uuid
import warnings
from pathlib import Path

import msgspec
import pytest
import viser
from websockets.sync.client import connect

from app import viser_compat
from tests.app.browser import frame_messages

ROOT = Path(__file__).resolve().parents[2]
SCANNED = ("app", "tests", "bench", "dev")
ALLOWED = {ROOT / "app" / "viser_compat.py", Path(__file__).resolve()}
"""The compat module, and this test (which names private names to find them)."""
VISER = Path(viser.__file__).parent
CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -10.0, 10.0), "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}  # fmt: skip


# -- the version -----------------------------------------------------------------------------------


def test_the_installed_viser_is_a_version_the_compat_module_was_checked_against():
    problem = viser_compat.version_problem()
    assert problem is None, problem


def test_another_viser_is_named_with_what_to_do():
    problem = viser_compat.version_problem("9.9.9")
    assert problem is not None
    assert "viser 9.9.9 is installed" in problem and "app/viser_compat.py" in problem
    assert f"checked against viser {', '.join(viser_compat.CHECKED_VERSIONS)}" in problem
    assert "CHECKED_VERSIONS" in problem and "tests/app/test_viser_compat.py" in problem


def test_the_pin_is_a_checked_version():
    dependencies = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    pins = [d for d in dependencies if re.match(r"viser\b", d)]
    assert len(pins) == 1 and (found := re.fullmatch(r"viser==([\w.]+)", pins[0].replace(" ", ""))), pins
    assert found.group(1) in viser_compat.CHECKED_VERSIONS, (pins, viser_compat.CHECKED_VERSIONS)


# -- the scan: private viser names only in the compat module ----------------------------------------


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_names_defined(files: list[Path], *, own: bool = False) -> set[str]:
    """The private names these files define: modules, functions, classes, class fields, attributes
    assigned (``own``: only the names the file's own objects carry, i.e. methods, class fields and
    attributes assigned on ``self`` or ``cls``: ``slider._marks = ...`` on a viser handle defines
    nothing, and a module-level ``def _helper`` is called by its bare name, not read as ``x._helper``)."""
    names = {p.stem for p in files if _private(p.stem)} | {p.parent.name for p in files if _private(p.parent.name)}
    for path in files:
        tree = ast.parse(path.read_text(), filename=str(path))
        in_class = {id(item) for node in ast.walk(tree) if isinstance(node, ast.ClassDef) for item in node.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                if not own or id(node) in in_class:
                    names.add(node.name)
            elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
                if not own or isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"):
                    names.add(node.attr)
            if isinstance(node, ast.ClassDef):
                for item in node.body:
                    target = item.target if isinstance(item, ast.AnnAssign) else None
                    targets = item.targets if isinstance(item, ast.Assign) else [target] if target else []
                    names |= {t.id for t in targets if isinstance(t, ast.Name)}
    return {n for n in names if _private(n) and n != "_"}  # "_": the throwaway name, everyone's


def house_files() -> list[Path]:
    return sorted(p for top in SCANNED for p in (ROOT / top).rglob("*.py") if ".venv" not in p.parts)


def private_viser_uses(path: Path, viser_names: set[str]) -> list[str]:
    """Where a file names viser's private API: a private viser module imported, a private viser name
    read or written on an object (``x._name``, ``getattr(x, "_name")``), viser's package path
    (``viser.__file__``), or an attribute of viser or of websockets (its transport) assigned."""
    found: list[tuple[int, str]] = []
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, f"import {a.name}") for a in node.names
                      if a.name.split(".")[0] == "viser" and any(map(_private, a.name.split(".")))]  # fmt: skip
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] == "viser":
            parts = node.module.split(".") + [a.name for a in node.names]
            if any(map(_private, parts)):
                found.append((node.lineno, f"from {node.module} import {', '.join(a.name for a in node.names)}"))
        elif isinstance(node, ast.Attribute):
            owner = node.value.id if isinstance(node.value, ast.Name) else None
            if node.attr in viser_names and owner not in ("self", "cls"):
                found.append((node.lineno, ast.unparse(node)))
            elif node.attr == "__file__" and owner == "viser":
                found.append((node.lineno, f"{ast.unparse(node)} (the client page by path)"))
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and len(node.args) >= 2:
            name = node.args[1]
            if node.func.id in ("getattr", "setattr", "hasattr", "delattr") and isinstance(name, ast.Constant):
                if name.value in viser_names:
                    found.append((node.lineno, ast.unparse(node)))
        if isinstance(node, ast.Assign | ast.AugAssign | ast.AnnAssign):
            for target in node.targets if isinstance(node, ast.Assign) else [node.target]:
                root = target
                while isinstance(root, ast.Attribute):
                    root = root.value
                if target is not root and isinstance(root, ast.Name) and root.id in ("viser", "websockets"):
                    found.append((node.lineno, f"{ast.unparse(target)} = ... (patches {root.id})"))
    where = path.relative_to(ROOT)
    return [f"{where}:{line} {text}" for line, text in sorted(found, key=lambda item: item[0])]


SHARED_NAMES = {"_thread"}
"""Private names the house gives its own objects that viser uses too (``Designer._thread``, its render
thread): read on a house object, not a way into viser."""


def viser_private_names() -> set[str]:
    return private_names_defined(sorted(VISER.rglob("*.py")))


def test_no_module_but_the_compat_one_names_a_private_viser_name():
    house = house_files()
    names = viser_private_names()
    assert {"_websock_server", "_websock_connection", "_messages", "_impl", "_marks"} <= names
    # A house name equal to a private viser one would hide that name from the scan (``x._name`` is
    # looked for whatever ``x`` is): each such name is one the house chose knowingly.
    shared = names & private_names_defined([p for p in house if p not in ALLOWED], own=True)
    assert shared <= SHARED_NAMES, (
        f"the house defines {sorted(shared - SHARED_NAMES)}, private names of viser's too: rename them, or "
        "add them to SHARED_NAMES if they are not a way to reach viser's private API"
    )
    found = [use for path in house if path not in ALLOWED for use in private_viser_uses(path, names - SHARED_NAMES)]
    assert not found, "private viser API outside app/viser_compat.py (move it there):\n" + "\n".join(found)


def test_the_scan_sees_each_kind_of_private_use(tmp_path, monkeypatch):
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    bad = tmp_path / "bad.py"
    bad.write_text(
        "import viser\nimport viser._messages\nimport websockets.asyncio.server\nfrom viser import _messages\n"
        "from viser._messages import GuiSliderMark\nfrom viser.infra import _infra\n"
        "page = viser.__file__\nserver._websock_server.register_handler(1, 2)\nslider._marks = ()\n"
        "buffer = getattr(client, '_websock_connection', None)\nwebsockets.asyncio.server.serve = None\n"
        "self._marks = 1\nmine._robots = 2\nfrom viser import uplot\n"
    )
    names = {"_websock_server", "_marks", "_websock_connection"}
    assert private_viser_uses(bad, names) == [
        "bad.py:2 import viser._messages",
        "bad.py:4 from viser import _messages",
        "bad.py:5 from viser._messages import GuiSliderMark",
        "bad.py:6 from viser.infra import _infra",
        "bad.py:7 viser.__file__ (the client page by path)",
        "bad.py:8 server._websock_server",
        "bad.py:9 slider._marks",
        "bad.py:10 getattr(client, '_websock_connection', None)",
        "bad.py:11 websockets.asyncio.server.serve = ... (patches websockets)",
    ]
    house = tmp_path / "house.py"
    house.write_text(
        "class Stage:\n    _marks: int = 0\n\n    def __init__(self, slider):\n        self._websock_server = 1\n"
        "        slider._impl = 2\n\n    def _label(self):\n        pass\n\n\ndef _helper():\n    pass\n"
    )
    # Not slider's _impl (viser's), nor the module's own _helper (called by its bare name).
    assert private_names_defined([house], own=True) == {"_marks", "_websock_server", "_label"}
    assert private_names_defined([house]) == {"_marks", "_websock_server", "_impl", "_label", "_helper"}


# -- each function, on a real viser server ---------------------------------------------------------


@pytest.fixture
def server():
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    with contextlib.redirect_stdout(io.StringIO()):
        server.stop()


def until(condition, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


class Page:
    """A client of a viser server at the protocol level, reading what the server sends: frames of a
    16-byte header and zstd-compressed msgpack ``{"messages": [...]}``."""

    def __init__(self, server: viser.ViserServer) -> None:
        known = set(server.get_clients())
        self.ws = connect(
            f"ws://127.0.0.1:{server.get_port()}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None
        )
        self.send(CAMERA)  # as a page does once connected
        assert until(lambda: set(server.get_clients()) - known), "viser did not see the page connect"
        (self.client_id,) = set(server.get_clients()) - known
        self.client = server.get_clients()[self.client_id]

    def send(self, message: dict) -> None:
        self.ws.send(msgspec.msgpack.encode(message))

    def batches_until(self, wanted, timeout: float = 10.0) -> list[list[dict]]:
        """The server's frames (each one batch's messages) up to the first with a message ``wanted(message)``."""
        got: list[list[dict]] = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                frame = self.ws.recv(timeout=0.2)
            except TimeoutError:
                continue
            got.append(frame_messages(frame))
            if any(wanted(m) for m in got[-1]):
                return got
        raise AssertionError("the server sent no such message")

    def wait_for(self, wanted, timeout: float = 10.0) -> dict:
        """The first message from the server for which ``wanted(message)`` is true."""
        return next(m for m in self.batches_until(wanted, timeout)[-1] if wanted(m))


def http_get(server: viser.ViserServer, path: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{server.get_port()}{path}", timeout=10) as answer:
            return answer.status, answer.read()
    except urllib.error.HTTPError as err:
        return err.code, err.read()


def test_the_client_page_is_the_one_viser_serves(server):
    status, body = http_get(server, "/")
    assert status == 200 and body.decode("utf-8") == viser_compat.client_page()
    assert "<script" in viser_compat.client_page()


def test_a_process_request_wrapper_answers_before_viser_s_own():
    import websockets.asyncio.server

    original = websockets.asyncio.server.serve

    def wrap(process_request):
        def check(connection, request):
            if request.path == "/refused":
                return connection.respond(403, "refused by the wrapper\n")
            return process_request(connection, request)

        return check

    with viser_compat.wrapping_process_request(wrap) as wrapped, contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        assert wrapped == [1] and websockets.asyncio.server.serve is original
        assert http_get(server, "/refused") == (403, b"refused by the wrapper\n")
        assert http_get(server, "/")[0] == 200  # the rest still goes to viser
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def test_a_share_request_from_a_page_reaches_only_the_replacement(server):
    asked = threading.Event()
    viser_compat.disable_share_url(server, on_request=asked.set)
    Page(server).send({"type": "ShareUrlRequest"})
    assert asked.wait(10), "viser's ShareUrlRequest handler no longer calls server.request_share_url"
    assert server.request_share_url() is None


def test_uploads_are_admitted_checked_watched_and_their_toast_hidden(server):
    button = server.gui.add_upload_button("Upload")
    asked: list[tuple[int, str, int]] = []
    started: list[tuple[int, str, str]] = []
    uploaded: list[bytes] = []
    viser_compat.guard_uploads(server.gui, lambda *args: asked.append(args) or args[2] <= 100)
    viser_compat.on_upload_start(server, lambda *args: started.append(args))
    button.on_upload(lambda event: uploaded.append(event.target.value.content))
    page = Page(server)
    source = viser_compat.handle_uuid(button)

    def start(transfer: str, size: int, parts: int = 1) -> None:
        page.send({"type": "FileTransferStartUpload", "source_component_uuid": source, "transfer_uuid": transfer,
                   "filename": f"{transfer}.json", "mime_type": "application/json", "part_count": parts,
                   "size_bytes": size})  # fmt: skip

    def part(transfer: str, content: bytes) -> None:
        page.send({"type": "FileTransferPart", "source_component_uuid": source, "transfer_uuid": transfer,
                   "part_index": 0, "content": content})  # fmt: skip

    big, liar, good = (uuid.uuid4().hex for _ in range(3))
    start(big, 1000)  # over what admit allows: never buffered
    assert until(lambda: len(asked) == 1) and asked == [(page.client_id, f"{big}.json", 1000)]
    assert viser_compat.bytes_declared(server.gui) == 0
    start(liar, 10, parts=3)
    assert until(lambda: viser_compat.bytes_declared(server.gui) == 10)
    part(liar, b"x" * 20)  # its first part is more than it declared: dropped at once, not buffered
    assert until(lambda: viser_compat.bytes_declared(server.gui) == 0)
    start(good, 5)
    part(good, b"hello")
    assert until(lambda: uploaded == [b"hello"]), uploaded
    assert started == [(page.client_id, source, t) for t in (big, liar, good)]
    viser_compat.hide_upload_toast(page.client, good)
    page.wait_for(lambda m: m["type"] == "RemoveNotificationMessage" and m["uuid"] == f"upload-{good}")


def test_a_handle_uuid_is_what_a_page_clicks(server):
    button = server.gui.add_button("Go")
    clicked = threading.Event()
    button.on_click(lambda _: clicked.set())
    click = {"type": "GuiUpdateMessage", "uuid": viser_compat.handle_uuid(button), "updates": {"value": True}}
    Page(server).send(click)
    assert clicked.wait(10)


def test_shown_on_tells_whose_handle_and_whether_removed(server):
    mine = server.gui.add_markdown("server's")
    page = Page(server)
    theirs = page.client.gui.add_markdown("the page's own")
    assert viser_compat.shown_on(mine, server.gui) and not viser_compat.shown_on(mine, page.client.gui)
    assert viser_compat.shown_on(theirs, page.client.gui) and not viser_compat.shown_on(theirs, server.gui)
    mine.remove()
    assert not viser_compat.shown_on(mine, server.gui)


def test_slider_marks_are_set_after_creation_and_sent(server):
    slider = server.gui.add_slider("t", 0.0, 10.0, 0.1, 0.0)
    page = Page(server)
    assert viser_compat.marks_of(slider) == []
    viser_compat.set_slider_marks(slider, viser_compat.slider_marks([(2.0, "2 s"), (5.0, None)]))
    assert viser_compat.marks_of(slider) == [(2.0, "2 s"), (5.0, None)]
    sent = page.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and m["uuid"] == viser_compat.handle_uuid(slider))
    assert sent["updates"] == {"_marks": [{"value": 2.0, "label": "2 s"}, {"value": 5.0, "label": None}]}
    viser_compat.set_slider_marks(slider, None)
    assert viser_compat.marks_of(slider) == []


def test_writes_to_a_closed_page_warn_only_outside_the_allowed_scope(server):
    page = Page(server)
    client = page.client
    assert not viser_compat.is_gone(client) and not viser_compat.is_gone(None)
    page.ws.close()
    assert until(lambda: viser_compat.is_gone(client))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with viser_compat.dead_writes_allowed(client):
            client.gui.add_markdown("dropped quietly")
        quiet = [str(w.message) for w in caught]
        client.gui.add_markdown("dropped with a warning")
    assert not [w for w in quiet if "closed connection" in w], quiet
    assert [w for w in map(str, (c.message for c in caught)) if "closed connection" in w], "viser no longer warns"
    with viser_compat.dead_writes_allowed(None):  # the server's own GUI: nothing to allow
        server.gui.add_markdown("fine")


def test_sent_lets_what_was_queued_leave_in_a_batch_before_what_comes_next(server):
    page = Page(server)
    note = page.client.gui.add_markdown("before")
    uuid = viser_compat.handle_uuid(note)
    page.wait_for(lambda m: m.get("uuid") == uuid)  # the page has the note
    for k in range(5):

        async def write(k=k) -> bool:  # on viser's loop, as View.between_inputs runs a refresh
            note.content = f"after {k}"
            done = await viser_compat.sent(page.client, 1.0)
            page.client.scene.add_frame(f"/marker{k}")
            return done

        assert asyncio.run_coroutine_threadsafe(write(), server.get_event_loop()).result(10)
        batches = page.batches_until(lambda m, k=k: m.get("name") == f"/marker{k}")
        (field,) = [i for i, b in enumerate(batches) for m in b if m.get("uuid") == uuid]
        assert field < len(batches) - 1, f"try {k}: the field left in one batch with the scene node"
    assert asyncio.run_coroutine_threadsafe(viser_compat.sent(None, 1.0), server.get_event_loop()).result(10)
