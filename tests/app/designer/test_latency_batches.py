"""A person's fields reach their page in a batch of their own, before the scene (issue 24 item 3).

viser's page applies a batch of GUI messages at once, but holds a batch that touches the scene
until its next 3D frame (a few hundred ms of software WebGL): a field sent with scene nodes shows
that much later. ``View.refresh_panels`` sends the fields first and waits until they have left
(``viser_compat.sent``); the scene follows in later batches. Here a page at the protocol level
picks another group and reads the frames the server sends back.
"""

from __future__ import annotations

import contextlib
import time

from app import viser_compat
from tests.app.browser import frame_messages, protocol_frames
from tests.app.designer.test_concurrency import views_of

GUI_ONLY = {
    "NotificationShowMessage", "NotificationUpdateMessage", "RemoveNotificationMessage", "SetGuiPanelLabelMessage",
}  # fmt: skip
"""Besides the Gui* messages (but Gui3DMessage, a scene node): what viser's page applies without a frame
(``isGuiOnlyMessage`` in viser 1.1.1's client, ``messageQueue.ts``)."""


def gui_only(message: dict) -> bool:
    kind = message["type"]
    return kind in GUI_ONLY or (kind.startswith("Gui") and kind != "Gui3DMessage")


frames = protocol_frames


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


def _mass_game(make_designer, browser):
    """A live designer on mass-game (160 robots, four groups, flags after its checks) with a page at the
    protocol level that has its panels, the first draw and the static checks' flags."""
    import core
    from tests.app.designer.conftest import PRESETS

    designer = make_designer(core.load_scenario(PRESETS / "mass-game.json"), live=True)
    page = browser(designer)
    (view,) = views_of(designer, 1)
    name_uuid = viser_compat.handle_uuid(view.groups.name)
    frames(page, lambda m: m.get("uuid") == name_uuid)
    deadline = time.monotonic() + 30
    while not view.flags._buttons and time.monotonic() < deadline:
        time.sleep(0.05)
    assert view.flags._buttons, "mass-game's checks listed no flags"
    quiet(page)
    return designer, page, view


def quiet(page, for_s: float = 1.0) -> list[list[dict]]:
    """The server's frames until none came for ``for_s`` s."""
    got: list[list[dict]] = []
    while True:
        try:
            frame = page.recv(timeout=for_s)
        except TimeoutError:
            return got
        got.append(frame_messages(frame))


def test_add_group_builds_only_the_mix_up_plot_again_and_not_in_the_fields_batch(make_designer, browser):
    """A new plot is slow for the page to build: the fields' batch (applied at once) has none, and of the
    three plots only the mix-up one (a series per group) is made again."""
    designer, page, view = _mass_game(make_designer, browser)
    group_uuid = viser_compat.handle_uuid(view.groups.group)
    groups = len(designer.session.document.doc["groups"])
    new_curve = f"/paths/{groups}/curve"

    names = {g["name"] for g in designer.session.document.doc["groups"]}

    def shows_new_group(m: dict) -> bool:  # the Groups tab's "Group" shows the group added
        value = m["updates"].get("value") if m["type"] == "GuiUpdateMessage" and m["uuid"] == group_uuid else None
        return isinstance(value, str) and value not in names

    seen: set[str] = set()

    def done(m: dict) -> bool:  # the field and the stage's new path, in whichever order they come
        seen.update({"field"} if shows_new_group(m) else set())
        seen.update({"stage"} if m["type"] == "LineSegmentsMessage" and m.get("name") == new_curve else set())
        return seen == {"field", "stage"}

    page.click(view.groups.add_button)
    got = frames(page, done)
    (fields,) = [frame for frame in got if any(shows_new_group(m) for m in frame)]
    assert not [m for m in fields if m["type"] == "GuiUplotMessage"], "the fields' batch builds plots"
    got += quiet(page, 1.0)
    built = [m for frame in got for m in frame if m["type"] == "GuiUplotMessage"]
    assert len(built) == 1, f"{len(built)} plots built for one new group"
    assert built[0]["props"]["title"].startswith("mix-up"), built[0]["props"]["title"]


def test_a_waypoint_edit_writes_over_the_flag_buttons_instead_of_removing_and_adding_them(make_designer, browser):
    """Every edit empties the flags until its checks are back, most often with the same flags: the
    buttons are hidden and written over, not removed and made again (two renders of the panel)."""
    designer, page, view = _mass_game(make_designer, browser)
    buttons = {viser_compat.handle_uuid(b) for b in view.flags._buttons}
    at = view.path.at.value
    revision = designer.session.snapshot().revision
    page.send({"type": "GuiUpdateMessage", "uuid": viser_compat.handle_uuid(view.path.at),
               "updates": {"value": (at[0] + 0.25, at[1])}})  # fmt: skip
    deadline = time.monotonic() + 30
    got: list[list[dict]] = []
    while time.monotonic() < deadline:  # until the edit's checks have listed the flags again
        with contextlib.suppress(AssertionError):
            got += frames(page, lambda m: m["type"] in ("GuiUpdateMessage", "GuiButtonMessage"), timeout=1.0)
        if designer.session.snapshot().revision > revision and view.flags._shown and view.flags._buttons:
            break
    got += quiet(page, 1.0)
    assert designer.session.snapshot().revision > revision, "the edit was not made"
    removed = [m for frame in got for m in frame if m["type"] == "GuiRemoveMessage" and m["uuid"] in buttons]
    added = [m for frame in got for m in frame if m["type"] == "GuiButtonMessage"]
    assert not removed and not added, f"{len(removed)} flag buttons removed, {len(added)} buttons added"


def _move_waypoint(page, view, dx: float = 0.25) -> float:
    """Send the Path tab's "Waypoint x, y (m)" with x moved by dx, as a page does; returns the new x."""
    at = view.path.at.value
    page.send({"type": "GuiUpdateMessage", "uuid": viser_compat.handle_uuid(view.path.at),
               "updates": {"value": (at[0] + dx, at[1])}})  # fmt: skip
    return at[0] + dx


def _scene_names(frame: list[dict]) -> set[str]:
    return {str(m.get("name")) for m in frame if not gui_only(m)}


def test_a_waypoint_edit_sends_the_stage_s_markers_before_the_person_s_own_scene_nodes(
    make_designer, browser, monkeypatch
):
    """A page applies a scene batch at its next 3D frame, in the order the batches came: the waypoint
    markers (the shared stage) must not come after the person's selection nodes, or the page draws a frame
    without them and the marker waits for the next one. viser's window for the shared scene waited up to
    1/60 s and for its busy event loop, so the markers left after the selection's batch (issue 24 item 3)."""
    from app.designer import scene

    monkeypatch.setattr(scene, "PATHS_SEND_WAIT_S", 5.0)  # the order, not how long a loaded machine takes
    designer, page, view = _mass_game(make_designer, browser)
    for k in range(5):
        _move_waypoint(page, view, 0.25 if k % 2 == 0 else -0.25)
        got = frames(page, lambda m: m.get("name") == "/paths/waypoints" and m["type"] == "SceneNodeUpdateMessage")
        before = [names for names in map(_scene_names, got[:-1]) if names]
        assert not before, f"edit {k}: scene batches before the markers' batch: {before}"
        quiet(page, 1.0)


def test_a_waypoint_edit_s_static_checks_start_once_its_stage_is_drawn(make_designer, browser, monkeypatch):
    """The static checks (130 to 400 ms of Python on mass-game) took the CPU from the edit's draw when they
    started with the edit: the live designer's checking thread waits until the render has drawn the
    revision (``Player.drawn``), and the flags still come (issue 24 item 3)."""
    from app.designer import player, scene

    monkeypatch.setattr(player, "CHECKS_AFTER_DRAW_S", 30.0)  # the order, not how long a loaded machine takes
    events: list[tuple[str, int]] = []
    make, draw = player.StaticChecks.make, scene.Stage.draw

    def made(self, wanted=True):
        events.append(("checks", self.revision))
        return make(self, wanted)

    def drawn(self, snap):
        draw(self, snap)
        events.append(("stage drawn", snap.revision))

    monkeypatch.setattr(player.StaticChecks, "make", made)
    monkeypatch.setattr(scene.Stage, "draw", drawn)
    designer, page, view = _mass_game(make_designer, browser)
    for k in range(3):
        revision = designer.session.snapshot().revision
        events.clear()
        _move_waypoint(page, view, 0.25 if k % 2 == 0 else -0.25)
        deadline = time.monotonic() + 30
        while ("checks", revision + 1) not in events and time.monotonic() < deadline:
            time.sleep(0.02)
        assert ("checks", revision + 1) in events, f"edit {k}: its checks were not made: {events}"
        first = events.index(("checks", revision + 1))
        assert ("stage drawn", revision + 1) in events[:first], f"edit {k}: checked before it was drawn: {events}"
        while (not view.flags._shown or designer.session.snapshot().checking) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not designer.session.snapshot().checking, f"edit {k}: its flags never came"
        quiet(page, 1.0)
