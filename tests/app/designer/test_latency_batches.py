"""A person's fields reach their page in a batch of their own, before the scene (issue 24 item 3).

viser's page applies a batch of GUI messages at once, but holds a batch that touches the scene
until its next 3D frame (a few hundred ms of software WebGL): a field sent with scene nodes shows
that much later. ``View.refresh_panels`` sends the fields first and waits until they have left
(``viser_compat.sent``); the scene follows in later batches. Here a page at the protocol level
picks another group and reads the frames the server sends back.
"""

from __future__ import annotations

import time

import msgspec
import zstandard

from app import viser_compat
from tests.app.designer.test_concurrency import views_of

GUI_ONLY = {
    "NotificationShowMessage", "NotificationUpdateMessage", "RemoveNotificationMessage", "SetGuiPanelLabelMessage",
}  # fmt: skip
"""Besides the Gui* messages (but Gui3DMessage, a scene node): what viser's page applies without a frame
(``isGuiOnlyMessage`` in viser 1.1.1's client, ``messageQueue.ts``)."""


def gui_only(message: dict) -> bool:
    kind = message["type"]
    return kind in GUI_ONLY or (kind.startswith("Gui") and kind != "Gui3DMessage")


def frames(page, until, timeout: float = 20.0) -> list[list[dict]]:
    """The server's frames (each the list of messages of one batch), up to the first that holds a
    message for which ``until(message)`` is true."""
    got: list[list[dict]] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            frame = page.recv(timeout=0.2)
        except TimeoutError:
            continue
        body = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompressobj().decompress(frame[16:]))
        got.append(body["messages"])
        if any(until(m) for m in body["messages"]):
            return got
    raise AssertionError(f"no such message in {len(got)} frames")


def test_a_select_shows_the_group_s_fields_in_a_batch_without_scene_nodes(make_designer, browser):
    designer = make_designer(live=True)
    page = browser(designer)
    (view,) = views_of(designer, 1)
    name_uuid = viser_compat.handle_uuid(view.groups.name)
    group_uuid = viser_compat.handle_uuid(view.groups.group)
    frames(page, lambda m: m.get("uuid") == name_uuid)  # the page has its panels
    time.sleep(1.0)  # the first draw and the static checks' refresh are through
    for k, name in enumerate(["blue", "red"] * 3):
        page.send({"type": "GuiUpdateMessage", "uuid": group_uuid, "updates": {"value": name}})

        def shows(m: dict, name: str = name) -> bool:
            return m["type"] == "GuiUpdateMessage" and m["uuid"] == name_uuid and m["updates"].get("value") == name

        got = frames(page, shows)
        scene = [m["type"] for m in got[-1] if not gui_only(m)]
        assert not scene, f"select {k} of {name!r}: the Name field came in one batch with scene messages {scene}"
        time.sleep(0.3)
