"""Where a waypoint edit's time goes on the server, up to the stage's waypoint marker (issue 24 item 3).

    python bench/waypoint_trace.py                  # this tree, mass-game, 20 edits
    PYTHONPATH=/path/to/tree python /path/to/this/bench/waypoint_trace.py --tree /path/to/tree

A live designer (the render thread, a view per client, as under ``massgame serve``) on a real viser
server, and a client at viser's protocol level (its websocket; what a page sends: the camera message,
then a GuiUpdateMessage of the Path tab's "Waypoint x, y (m)"). For each edit it stamps, with
``time.perf_counter`` in the server's own process: the input's arrival in the field's callback, the
edit made (the document's next revision), each phase of the render that follows (the panels' batch,
the stage's draw, the person's scene part: selection, plots, layer, framing), and, on the client's
side, every batch the server sends until one holds the waypoint markers' new positions. Prints the
median of each stamp (ms after the input was sent) over the edits, and what the marker's batch held.
A figure of this script is the server's part only: the page then waits for its next 3D frame
(``docs/performance.md``). Benchmarks print figures; nothing here asserts.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import functools
import io
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tree", type=Path, default=ROOT, help="the checkout whose designer runs (its code first)")
    parser.add_argument("--preset", default="mass-game")
    parser.add_argument("--tries", type=int, default=20)
    parser.add_argument("--hold-background", type=float, default=0.0, metavar="S",
                        help="a probe: the static checks and autosave writes start S s late (their CPU out of the way)")
    parser.add_argument("--panels", action="store_true", help="stamp each panel's refresh too")
    args = parser.parse_args()
    sys.path.insert(0, str(args.tree))
    import viser

    import core
    from app import storage, viser_compat
    from app.designer import app as designer_app
    from app.designer import player, scene, session, view
    from app.designer.document import Document

    stamps: dict[str, list[float]] = collections.defaultdict(list)  # the first of each name in each try
    clock = {"t0": None, "log": []}

    def stamp(name: str) -> None:
        if clock["t0"] is not None:
            clock["log"].append(((time.perf_counter() - clock["t0"]) * 1e3, name))

    def timed(cls, name: str, label: str | None = None) -> None:
        fn = getattr(cls, name, None)
        if fn is None:
            return

        @functools.wraps(fn)
        def wrapper(*a, **k):
            stamp(f"{label or name} start")
            try:
                return fn(*a, **k)
            finally:
                stamp(f"{label or name} end")

        setattr(cls, name, wrapper)

    timed(session.Session, "edit", "session.edit")
    timed(player.Player, "load", "player.load")
    timed(designer_app.Designer, "_render", "render")
    timed(view.View, "refresh_panels", "view.refresh_panels")
    timed(scene.Stage, "draw", "stage.draw")
    timed(view.View, "refresh_scene", "view.refresh_scene")
    timed(scene.Stage, "draw_selection", "stage.draw_selection")
    timed(view.View, "_follow_edit", "view._follow_edit")
    from app.designer import layer

    timed(layer.FrameLayer, "draw", "layer.draw")
    from app.designer.panels import plots

    timed(plots.PlotsPanel, "refresh", "plots.refresh")
    if args.panels:
        import importlib

        for name in ("autosave", "edit", "files", "flags", "groups", "params", "passthrough", "path", "playback",
                     "repair", "storyboard"):  # fmt: skip
            module = importlib.import_module(f"app.designer.panels.{name}")
            for cls in vars(module).values():
                if isinstance(cls, type) and cls.__module__ == module.__name__ and "refresh" in vars(cls):
                    timed(cls, "refresh", f"{cls.__name__}.refresh")

    buffer_type = own_compat().message_buffer_type()
    push = buffer_type.push

    def pushed(self, message):
        if getattr(message, "name", None) == "/paths/waypoints":
            stamp("server: the markers' update queued")
        return push(self, message)

    buffer_type.push = pushed
    windows = buffer_type.window_generator

    def window_generator(self, client_id, *a, **k):
        inner = windows(self, client_id, *a, **k)
        which = "broadcast" if self.persistent_messages else "client"

        async def outer():
            async for window in inner:
                names = sorted({type(m).__name__ for m in window})
                stamp(f"server: a {which} window taken ({len(window)}: {', '.join(names)[:120]})")
                yield window

        return outer()

    buffer_type.window_generator = window_generator

    if args.hold_background:
        make, write = player.StaticChecks.make, session.AutosaveWriter._write

        def late_make(self, wanted=True):
            time.sleep(args.hold_background)
            return make(self, wanted)

        def late_write(self, document):
            time.sleep(args.hold_background)
            return write(self, document)

        player.StaticChecks.make, session.AutosaveWriter._write = late_make, late_write

    scenario = core.load_scenario(args.tree / "scenarios" / f"{args.preset}.json")
    tmp = Path(tempfile.mkdtemp(prefix="waypoint-trace-"))
    sess = session.Session(Document.from_scenario(scenario), tmp / "autosave.json")
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    designer = designer_app.Designer(server, sess, storage.ScenarioStore(tmp), live=True)
    page = Browser(server.get_port())
    try:
        deadline = time.monotonic() + 60
        while not [k for k in designer.views if k is not None] and time.monotonic() < deadline:
            time.sleep(0.05)
        (v,) = [designer.views[k] for k in designer.views if k is not None]
        time.sleep(3.0)  # the first draw, the static checks, the run started
        drain(page, 1.0, frame_messages)
        at_uuid = viser_compat.handle_uuid(v.path.at)
        start = tuple(v.path.at.value)
        held: collections.Counter = collections.Counter()
        for k in range(args.tries):
            x = round(start[0] + 0.25 * (1 + k % 2), 2)
            clock["t0"] = time.perf_counter()
            page.send({"type": "GuiUpdateMessage", "uuid": at_uuid, "updates": {"value": (x, start[1])}})
            deadline = time.monotonic() + 20
            batches = 0
            while time.monotonic() < deadline:
                try:
                    frame = page.recv(timeout=0.5)
                except TimeoutError:
                    continue
                messages = frame_messages(frame)
                now = (time.perf_counter() - clock["t0"]) * 1e3
                batches += 1
                kinds = ", ".join(sorted({_kind(m) for m in messages}))[:300]
                clock["log"].append((now, f"client: batch {batches}: {kinds}"))
                hit = [m for m in messages if m.get("name") == "/paths/waypoints" and _kind(m) != m["type"]]
                if hit:  # the one move of the markers an edit makes (its positions are in the frame's binary part)
                    clock["log"].append((now, "client: the marker's batch received"))
                    stamps["client: batches up to the marker's"].append(batches)
                    held.update({_kind(m) for m in messages})
                    break
            time.sleep(0.3)
            clock["t0"] = None
            log, clock["log"] = sorted(clock["log"]), []
            first: dict[str, float] = {}
            for t, name in log:
                first.setdefault(name if not name.startswith("client: batch ") else "x", t)
            for name, t in first.items():
                if name != "x":
                    stamps[name].append(t)
            if k in (args.tries // 2, args.tries // 2 + 1):
                print(f"edit {k}: the timeline (ms after the input was sent)")
                for t, name in log:
                    print(f"  {t:8.1f}  {name}")
            drain(page, 1.5, frame_messages)  # the checks' flags, the run's frames
        rows = sorted(((statistics.median(v), name, len(v)) for name, v in stamps.items()), key=lambda r: r[0])
        print(f"{args.tree}: {args.preset}, {args.tries} waypoint x edits; median ms after the input was sent "
              "(the first of each in an edit)")
        for med, name, n in rows:
            unit = "" if "batches" in name else " ms"
            print(f"  {med:8.1f}{unit}  {name} (n={n})")
        print("  the marker's batch held:", dict(held))
    finally:
        page.close()
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def own_compat():
    """This checkout's ``app.viser_compat`` (the tree measured may predate its probe hooks)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("massgame_probe_compat", ROOT / "app" / "viser_compat.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -10.0, 10.0), "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}  # fmt: skip
"""The camera message a viser page sends once it has connected (its panels are built then)."""


class Browser:
    """A client of the viser server at the protocol level (as tests/app/designer/conftest.py's; a copy, so that
    the script runs against a tree without it)."""

    def __init__(self, port: int) -> None:
        import msgspec
        import viser
        from websockets.sync.client import connect

        self._encode = msgspec.msgpack.encode
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"], max_size=None)
        self.send(CAMERA)

    def send(self, message: dict) -> None:
        self.ws.send(self._encode(message))

    def recv(self, timeout: float):
        return self.ws.recv(timeout=timeout)

    def close(self) -> None:
        self.ws.close()


def frame_messages(frame: bytes) -> list[dict]:
    """The messages of one frame a viser server sent: zstd, then msgpack, after a 16-byte header."""
    import msgspec
    import zstandard

    return msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompressobj().decompress(frame[16:]))["messages"]


def _kind(message: dict) -> str:
    return message["type"] + (f" {message.get('name')}" if message["type"] == "SceneNodeUpdateMessage" else "")


def drain(page, quiet_s: float, decode) -> None:
    while True:
        try:
            page.recv(timeout=quiet_s)
        except TimeoutError:
            return


if __name__ == "__main__":
    main()
