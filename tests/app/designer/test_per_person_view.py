"""Each person scrubs the time slider and clicks flags for themselves (issue 14): two browsers,
connected to the real viser server at the protocol level, each with their own slider, stage frame
and highlighted robots."""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

import core


def until(condition, timeout: float = 20.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


@pytest.fixture
def two_browsers(make_designer, browser):
    """A live designer with two pages connected, and their views (one each)."""
    designer = make_designer(live=True)
    session = designer.session
    session.edit("set_interpolation", session.document.ids[0], "smooth")  # red moves while the groups interact: A3
    for _ in range(2):
        browser(designer, drain=True)
    assert until(lambda: len(designer.views) == 2), designer.views
    return designer, [designer.views[k] for k in sorted(designer.views)]


def shown(designer, view) -> np.ndarray:
    """The robot positions this person's stage shows (before this issue: the one shared stage's)."""
    robots = getattr(view, "layer", designer.stage)._robots
    return np.asarray(robots.batched_positions)[:, :2] if robots is not None else np.zeros((0, 2))


def test_one_person_scrubbing_and_clicking_a_flag_moves_only_their_own_slider_and_stage(two_browsers):
    designer, (one, two) = two_browsers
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


def test_a_view_refreshed_after_its_browser_closed_sends_nothing_and_warns_nothing(make_designer, browser):
    """The render thread takes the list of views, then a tab closes: viser warned "Queued a
    GuiUpdateMessage on a closed connection" into the server log for the refresh already under way."""
    designer = make_designer(live=True)
    session, server = designer.session, designer.server
    ws = browser(designer)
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
