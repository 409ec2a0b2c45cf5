"""Each person scrubs the time slider and clicks flags for themselves (issue 14): two browsers,
connected to the real viser server at the protocol level, each with their own slider, stage frame
and highlighted robots."""

from __future__ import annotations

import contextlib
import io
import threading
import time
import warnings
from pathlib import Path

import msgspec
import numpy as np
import viser
from websockets.sync.client import connect

import core
from app import storage
from app.designer.app import Designer
from app.designer.document import Document
from app.designer.session import Session

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"
CAMERA = {
    "type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, -10.0, 10.0), "fov": 1.0,
    "near": 0.01, "far": 1000.0, "image_height": 800, "image_width": 1280, "look_at": (0.0, 0.0, 0.0),
    "up_direction": (0.0, 0.0, 1.0),
}  # fmt: skip


def until(condition, timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


@contextlib.contextmanager
def two_browsers(tmp_path):
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    doc = Document.from_scenario(core.load_scenario(PRESETS / "experiment.json"))
    session = Session(doc, tmp_path / "autosave.json")
    session.edit("set_interpolation", doc.ids[0], "smooth")  # red moves while the groups interact: A3
    designer = Designer(server, session, storage.ScenarioStore(tmp_path))  # live: the render thread draws
    stop = threading.Event()
    sockets = []
    for _ in range(2):
        ws = connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[f"viser-v{viser.__version__}"],
                     max_size=None)  # fmt: skip
        ws.send(msgspec.msgpack.encode(CAMERA))
        sockets.append(ws)

        def drain(ws=ws) -> None:
            with contextlib.suppress(Exception):
                while not stop.is_set():
                    ws.recv(timeout=0.5)

        threading.Thread(target=drain, daemon=True).start()
    try:
        assert until(lambda: len(designer.views) == 2), designer.views
        yield designer, [designer.views[k] for k in sorted(designer.views)]
    finally:
        stop.set()
        for ws in sockets:
            ws.close()
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def shown(designer, view) -> np.ndarray:
    """The robot positions this person's stage shows (before this issue: the one shared stage's)."""
    robots = getattr(view, "layer", designer.stage)._robots
    return np.asarray(robots.batched_positions)[:, :2] if robots is not None else np.zeros((0, 2))


def test_one_person_scrubbing_and_clicking_a_flag_moves_only_their_own_slider_and_stage(tmp_path):
    with two_browsers(tmp_path) as (designer, (one, two)):
        session = designer.session
        player = session.player
        player.set_speed(float("inf"))
        one.playback.press("Play")
        assert player.wait(60) and player.status == "finished"
        last = player.frame()
        assert until(lambda: all(np.allclose(shown(designer, v), last.z, atol=1e-5) for v in (one, two)))

        one.playback.time.value = 5.0  # person one scrubs back
        five = player.frame(one.person.view_frame)
        assert five.t == 5.0 and not np.allclose(five.z, last.z, atol=1e-3)
        assert until(lambda: np.allclose(shown(designer, one), five.z, atol=1e-5))
        assert two.person.view_frame is None and np.allclose(shown(designer, two), last.z, atol=1e-5)
        assert until(lambda: abs(two.playback.time.value - last.t) < 1e-9)  # two's slider stays at the end
        assert abs(one.playback.time.value - 5.0) < 1e-9

        assert until(lambda: any(b.label.startswith("A3") for b in two.flags._buttons)), player.flags
        target = next(i for i, b in enumerate(two.flags._buttons) if b.label.startswith("A3"))
        flag = next(f for f in core.checks.dynamic.order_flags(player.flags) if f.check == "A3")
        two.flags._buttons[target].value = True  # person two clicks a flag
        at = round(flag.t_start / session.document.scenario.params.control_period)
        assert two.person.view_frame == at and set(two.person.highlight) == set(flag.ringed)
        assert one.person.view_frame == five.k and one.person.highlight == ()  # one's view stays where it was
        flagged = player.frame(at)
        assert until(lambda: np.allclose(shown(designer, two), flagged.z, atol=1e-5))
        ringed = [designer.stage.index[r] for r in flag.ringed]
        assert until(lambda: two.layer._halo.visible and len(two.layer._halo.batched_positions) == len(ringed))
        np.testing.assert_allclose(np.asarray(two.layer._halo.batched_positions)[:, :2], flagged.z[ringed], atol=1e-5)
        assert np.allclose(shown(designer, one), five.z, atol=1e-5)
        highlight = np.array([255, 215, 0], dtype=np.uint8)
        assert (np.asarray(two.layer._robots.batched_colors)[ringed] == highlight).all()
        assert not (np.asarray(one.layer._robots.batched_colors) == highlight).all(axis=1).any()

        one.playback.press("Play")  # Play follows the newest frame again, for the one who pressed it
        assert until(lambda: one.person.view_frame is None)
        assert two.person.view_frame == at


def test_a_view_refreshed_after_its_browser_closed_sends_nothing_and_warns_nothing(tmp_path):
    """The render thread takes the list of views, then a tab closes: viser warned "Queued a
    GuiUpdateMessage on a closed connection" into the server log for the refresh already under way."""
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    session = Session(Document.from_scenario(core.load_scenario(PRESETS / "experiment.json")),
                      tmp_path / "autosave.json")  # fmt: skip
    designer = Designer(server, session, storage.ScenarioStore(tmp_path))
    try:
        ws = connect(f"ws://127.0.0.1:{server.get_port()}", subprotocols=[f"viser-v{viser.__version__}"],
                     max_size=None)  # fmt: skip
        ws.send(msgspec.msgpack.encode(CAMERA))
        assert until(lambda: len(designer.views) == 1)
        (view,) = designer.views.values()
        time.sleep(0.3)  # its first draws go out
        ws.close()
        assert until(lambda: not designer.views and not server.get_clients())
        red = session.document.ids[0]
        session.edit("set_start", red, (3.0, 1.0))  # something for its panels to show
        session.player.set_speed(float("inf"))
        session.player.play()
        assert session.player.wait(60)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            view.mark("scenario")
            view.refresh(session.snapshot(), designer.stage, {"scenario", "frame"})  # the refresh under way
        closed = [str(w.message) for w in caught if "closed connection" in str(w.message)]
        assert not closed, closed[:2]
    finally:
        designer.close()
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()
