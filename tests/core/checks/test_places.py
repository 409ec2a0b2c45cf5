"""Guidance on the pictures as drawn (issue 24 item 4): how many robots a text needs to read, and a
picture of one group over another group's place at the same time, as warnings of the static checks and
of ``massgame check``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.spatial

import core
from core.checks import places
from core.checks.static import static_checks
from core.files import scenario_file
from core.geometry import shapes
from core.geometry.desired import DesiredTrajectory
from core.geometry.shapes.glyphs import outlines, polyline_length
from core.model.scenario import Swarm

PRESETS = Path(__file__).resolve().parents[3] / "scenarios"


def hi_ok(m_hi: int, m_ok: int, gap: float) -> dict:
    """The newcomer's program: two groups in lines morph into "HI" and "OK" (spacing 1 m) at 30 s, the
    letters' centres ``gap`` m apart."""
    doc = json.loads((PRESETS / "experiment.json").read_text())
    doc["format"], doc["name"], doc["duration"] = "massgame.scenario/2", "hi-ok", 60.0
    doc["groups"] = [
        {
            "name": name, "color": color, "graph": "delaunay", "start": [0.0, y],
            "shapes": [
                {"time": 0.0, "morph": 0.0, "template": {"kind": "line", "spacing": 1.0, "count": m}},
                {"time": 30.0, "morph": 10.0, "text": {"text": text, "spacing": 1.0}},
            ],
            "path": {"interpolation": "step", "waypoints": [{"t": 0.0, "at": [0.0, y]}, {"t": 5.0, "at": [x, 0.0]}]},
        }
        for name, text, m, x, y, color in (
            ("hi", "HI", m_hi, -gap / 2, -8.0, "#d62728"), ("ok", "OK", m_ok, gap / 2, -12.0, "#1f77b4")
        )
    ]  # fmt: skip
    return doc


@pytest.mark.parametrize("text", ["HI", "OK", "A", "MASS\nGAME"])
def test_robots_to_read_is_about_the_strokes_length_over_the_spacing(text):
    for spacing in (0.5, 1.0, 2.0):
        needed = shapes.robots_to_read(text, spacing=spacing)
        contours, cap = outlines(text, None)
        strokes = sum(polyline_length(c) for c in contours) * shapes.DEFAULT_HEIGHT_SPACINGS * spacing / cap  # m
        along = strokes / spacing / shapes.ARC_STEP  # points along the strokes every ARC_STEP spacings
        assert 0.75 * along <= needed <= along + len(contours)
        # that many robots make the letters at their default height, the points at the arc step apart
        made = shapes.text_points(text, spacing=spacing, count=needed)
        assert np.ptp(made[:, 1]) >= shapes.DEFAULT_HEIGHT_SPACINGS * spacing * 0.99
    assert shapes.robots_to_read("HI", spacing=1.0) == shapes.robots_to_read("HI", spacing=2.0)
    assert shapes.robots_to_read("HI", spacing=1.0, height=16.0) > shapes.robots_to_read("HI", spacing=1.0)


def test_a_text_with_too_few_robots_is_warned_with_the_count_it_needs():
    scenario = scenario_file.scenario_from_data(hi_ok(6, 6, 30.0))
    texts = {f.robots[0].split("/")[0]: f for f in static_checks(scenario) if f.check == "text"}
    assert set(texts) == {"hi", "ok"}
    for name, text in (("hi", "HI"), ("ok", "OK")):
        needed = shapes.robots_to_read(text, spacing=1.0)
        assert needed > 6 / places.LEGIBLE_SHARE
        flag = texts[name]
        assert flag.severity == "warning" and flag.t_start == 30.0 and flag.value == needed
        assert f"about {needed} " in flag.detail and "6 robots" in flag.detail and repr(text) in flag.detail
    enough = hi_ok(shapes.robots_to_read("HI", spacing=1.0), shapes.robots_to_read("OK", spacing=1.0), 30.0)
    assert not [f for f in static_checks(scenario_file.scenario_from_data(enough)) if f.check == "text"]


def test_a_picture_over_another_groups_place_is_warned_with_time_groups_and_distance():
    m_hi, m_ok = shapes.robots_to_read("HI", spacing=1.0), shapes.robots_to_read("OK", spacing=1.0)
    close = scenario_file.scenario_from_data(hi_ok(m_hi, m_ok, 2.0))
    flags = [f for f in static_checks(close) if f.check == "overlap"]
    assert flags, [f.check for f in static_checks(close)]
    swarm = Swarm.from_scenario(close)
    z = DesiredTrajectory(close, swarm)(30.0)[0]
    gap = scipy.spatial.distance.cdist(z[:m_hi], z[m_hi:]).min()  # recomputed: the closest pair of the letters
    assert gap < close.params.safe_radius
    flag = flags[0]
    assert flag.severity == "warning" and flag.t_start == 30.0
    assert {r.split("/")[0] for r in flag.robots} == {"hi", "ok"}
    assert flag.value == pytest.approx(gap)
    assert "'hi'" in flag.detail and "'ok'" in flag.detail and "t = 30.0 s" in flag.detail
    far = scenario_file.scenario_from_data(hi_ok(m_hi, m_ok, 40.0))  # the letters 40 m apart
    assert not [f for f in static_checks(far) if f.check == "overlap"]


def test_massgame_check_shows_both_warnings(tmp_path):
    doc = hi_ok(6, shapes.robots_to_read("OK", spacing=1.0), 2.0)
    doc["groups"][0]["shapes"][1]["text"]["count"] = 6
    path = tmp_path / "hi-ok.json"
    path.write_text(json.dumps(doc))
    out = subprocess.run([sys.executable, "-m", "app.cli", "check", str(path)], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[3], timeout=300)  # fmt: skip
    assert "WARNING   text: group 'hi'" in out.stdout, out.stdout + out.stderr
    assert "WARNING   overlap: the picture of group" in out.stdout, out.stdout + out.stderr


def test_the_presets_raise_neither_warning():
    for path in sorted(PRESETS.glob("*.json")):
        flags = static_checks(core.load_scenario(path))
        assert not [f.detail for f in flags if f.check in ("overlap", "text")], path.name
