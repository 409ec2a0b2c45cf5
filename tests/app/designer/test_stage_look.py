"""The stage's light and floor (app/designer/floor.py): no environment map and no shader grid, whose
cost every 3D frame of software WebGL paid (bench/ui_latency.py), but a floor with viser's grid's lines."""

from __future__ import annotations

import time

import msgspec
import numpy as np
import zstandard

from app.designer.floor import floor_lines


def _messages(page, wanted, timeout: float = 20.0) -> list[dict]:
    """Every message the server sent ``page`` up to the first batch holding one with ``wanted(message)``."""
    got: list[dict] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            frame = page.recv(timeout=0.2)
        except TimeoutError:
            continue
        batch = msgspec.msgpack.decode(zstandard.ZstdDecompressor().decompressobj().decompress(frame[16:]))
        got.extend(batch["messages"])
        if any(wanted(m) for m in batch["messages"]):
            return got
    raise AssertionError(f"no such message among {sorted({m['type'] for m in got})}")


def test_a_page_gets_no_environment_map_and_no_shader_grid_but_the_floor_and_plain_lights(make_designer, browser):
    designer = make_designer()
    page = browser(designer)
    sent = _messages(page, lambda m: m.get("name") == "/ground/sections")
    kinds = [m["type"] for m in sent]
    environment = [m for m in sent if m["type"] == "EnvironmentMapMessage"]
    assert environment and environment[-1]["hdri_data"] is None  # viser's default map switched off
    assert "GridMessage" not in kinds
    named: dict[str, str] = {}
    for m in sent:  # the message that added each node (later ones set its visibility, pose...)
        named.setdefault(m.get("name"), m["type"])
    assert named["/ground/plane"] == "ImageMessage"  # drawn unlit, in the plane's own colour
    assert named["/ground/cells"] == named["/ground/sections"] == "LineSegmentsMessage"
    assert named["/light/ambient"] == "AmbientLightMessage"
    lights = [m for m in sent if m["type"] == "EnableLightsMessage"]
    assert lights and lights[-1]["enabled"] and not lights[-1]["cast_shadow"]


def test_floor_lines_stand_where_viser_grid_drew_its_cells_and_sections():
    size, centre = 23.0, (4.0, -6.0)  # an odd size: the edges fall on half metres, as the grid's did
    cells = floor_lines(size, centre, 1.0, skip=5.0)
    sections = floor_lines(size, centre, 5.0)
    for segs, step in ((cells, 1.0), (sections, 5.0)):
        across = segs[np.isclose(segs[:, 0, 0], segs[:, 1, 0])]  # lines of constant x
        along = segs[np.isclose(segs[:, 0, 1], segs[:, 1, 1])]
        assert len(across) == len(along) == len(segs) // 2
        np.testing.assert_allclose(np.sort(across[:, 0, 1]), centre[1] - size / 2)  # each spans the floor
        np.testing.assert_allclose(np.sort(across[:, 1, 1]), centre[1] + size / 2)
        offsets = np.sort(across[:, 0, 0]) - centre[0]
        np.testing.assert_allclose(offsets, np.round(offsets / step) * step, atol=1e-5)  # on the step from the centre
        assert np.all(np.abs(offsets) <= size / 2)
    cell_x = np.sort(cells[np.isclose(cells[:, 0, 0], cells[:, 1, 0])][:, 0, 0]) - centre[0]
    section_x = np.sort(sections[np.isclose(sections[:, 0, 0], sections[:, 1, 0])][:, 0, 0]) - centre[0]
    np.testing.assert_allclose(section_x, [-10, -5, 0, 5, 10])
    assert len(cell_x) == 23 - 5 and not np.any(np.isclose(np.remainder(cell_x, 5.0), 0.0))  # no line drawn twice
