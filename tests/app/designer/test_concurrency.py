"""Several clients at once, over viser's real websocket protocol (no browser): two clients editing
the same scenario see one consistent state, and clients that connect and disconnect repeatedly
during playback do not disturb it."""

from __future__ import annotations

import threading
import time
import warnings

import pytest

import core


@pytest.fixture
def live(make_designer):
    return make_designer(live=True)


def views_of(designer, count: int, timeout: float = 20.0) -> list:
    """The per-client views of the first ``count`` clients, once viser has connected them."""
    deadline = time.monotonic() + timeout
    while len(designer.views) < count and time.monotonic() < deadline:
        time.sleep(0.05)
    return [designer.views[k] for k in sorted(k for k in designer.views if k is not None)][:count]


def test_two_clients_adding_groups_at_once_see_one_consistent_scenario(live, browser):
    designer = live
    session = designer.session
    before = len(session.document.doc["groups"])
    clicks = 8
    sockets = [browser(designer) for _ in range(2)]
    views = views_of(designer, 2)
    assert len(views) == 2  # each browser has panels of its own

    def editor(ws, view) -> None:
        for _ in range(clicks):
            ws.click(view.groups.add_button)
        time.sleep(0.5)

    threads = [threading.Thread(target=editor, args=pair) for pair in zip(sockets, views, strict=True)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(30)
    deadline = time.monotonic() + 20
    while len(session.document.doc["groups"]) < before + 2 * clicks and time.monotonic() < deadline:
        time.sleep(0.05)
    for ws in sockets:
        ws.close()
    names = session.document.group_names
    assert len(names) == before + 2 * clicks  # every click landed, none lost
    assert len(set(names)) == len(names)  # and no two edits raced to the same name
    assert session.revision == 2 * clicks
    core.files.scenario_file.scenario_from_data(session.document.doc)  # the shared state is a valid scenario
    by_client = {}
    for entry in session.history:
        by_client.setdefault(entry.client, []).append(entry)
    assert sorted(len(v) for v in by_client.values()) == [clicks, clicks]  # each person's own history


def test_clients_connecting_and_disconnecting_during_playback(live, browser):
    designer = live
    player = designer.session.player
    player.set_speed(20.0)
    player.play()
    with warnings.catch_warnings(record=True) as caught:  # (global: it sees the render thread's too)
        warnings.simplefilter("always")
        for _ in range(30):
            ws = browser(designer)
            ws.recv(timeout=5)  # the scene and GUI arrive
            ws.close()
        frames = len(player.frames)
        time.sleep(0.5)
    closed = [str(w.message) for w in caught if "closed connection" in str(w.message)]
    assert not closed, closed[:3]  # a tab closing while its view is built or drawn is no warning in the log
    assert player.status == "playing" and len(player.frames) > frames  # still stepping
    assert designer._thread.is_alive()  # and the view is still being drawn
    ws = browser(designer)
    assert ws.recv(timeout=5)
    ws.close()
