"""The stage's light (app/designer/lighting.py): no environment map, whose cost every 3D frame of
software WebGL paid (bench/ui_latency.py), but an ambient light and the default lights without shadows."""

from __future__ import annotations

from tests.app.browser import protocol_frames


def _messages(page, wanted, timeout: float = 20.0) -> list[dict]:
    """Every message the server sent ``page`` up to the first batch holding one with ``wanted(message)``."""
    return [m for batch in protocol_frames(page, wanted, timeout) for m in batch]


def test_a_page_gets_no_environment_map_but_an_ambient_light_and_shadowless_default_lights(make_designer, browser):
    designer = make_designer()
    page = browser(designer)
    sent = _messages(page, lambda m: m.get("name") == "/ground")
    environment = [m for m in sent if m["type"] == "EnvironmentMapMessage"]
    assert environment and environment[-1]["hdri_data"] is None  # viser's default map switched off
    named: dict[str, str] = {}
    for m in sent:  # the message that added each node (later ones set its visibility, pose...)
        named.setdefault(m.get("name"), m["type"])
    assert named["/light/ambient"] == "AmbientLightMessage"
    assert named["/ground"] == "GridMessage"  # the grid stays
    lights = [m for m in sent if m["type"] == "EnableLightsMessage"]
    assert lights and lights[-1]["enabled"] and not lights[-1]["cast_shadow"]
