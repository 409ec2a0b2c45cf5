"""The stage's light: viser's default lights, no shadows, no environment map, and an ambient light.

A frame of the page is what an edit shown on the stage waits for (``bench/ui_latency.py``), and on a
machine without a GPU (software WebGL, where the page's main thread also waits for each frame's
read-back) the default environment map (image-based light sampled by every lit pixel) is a good part
of each frame, as were the default light's three cascaded shadow maps. Without them, and with an
ambient light for what the map gave (no black sides), the robots stay shaded and in their group
colours (a shade darker and more saturated than under the map). viser's grid stays: a floor of line
segments in its place made frames dearer, not cheaper (docs/performance.md).
"""

from __future__ import annotations

import viser

AMBIENT = 1.0
"""The ambient light's intensity (viser's units)."""


def light_stage(scene: viser.SceneApi) -> None:
    """viser's default lights without shadows, without the environment map, with an ambient light."""
    scene.configure_default_lights(enabled=True, cast_shadow=False)
    scene.configure_environment_map(None)
    scene.add_light_ambient("/light/ambient", intensity=AMBIENT)
