"""The designer's words a newcomer stumbled on in round 7 of issue 24 (real viser, no browser)."""

from __future__ import annotations

from tests.app.designer.test_newcomer6_words import played_letters, words


def test_the_status_line_of_a_stopped_run_says_stopped_once(designer):
    """It read "t = 21.6 s of 60 s · computed to 21.6 s · stopped: stopped at t = 21.7 s (ZOH, ..."."""
    played_letters(designer)
    status = words(designer.playback.status.content)
    assert "· stopped at t = " in status and "stopped: stopped" not in status, status
