"""Robot-ready exports: every format written and read back against the run, robot limits, the report."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

import core
from core.control.saturation import saturate
from core.files.exporters import get_exporter, read_run_folder
from core.files.exporters.rosbag import namespace
from core.model.params import RobotLimits

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    run = core.simulate(core.load_scenario(SCENARIOS / "experiment.json"), duration=30.0)
    core.write_run(run, folder)
    return folder


def test_run_folder_reads_back_the_timeline(run_dir):
    run = read_run_folder(run_dir)
    assert run.z.shape == (300, 6, 2) and run.ids[:3] == ["red/0", "red/1", "red/2"]
    np.testing.assert_allclose(run.cmd, run.v + 0.1 * run.u, atol=1e-15)


@pytest.mark.parametrize("stamped", [False, True])
def test_rosbag_round_trip_with_rosbags_and_mcap(run_dir, tmp_path, stamped):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    run = read_run_folder(run_dir)
    bag = get_exporter("rosbag").write(run, tmp_path / "bag", stamped=stamped)
    store = get_typestore(Stores.ROS2_HUMBLE)
    cmd = {rid: [] for rid in run.ids}
    plans = {}
    by_ns = {namespace(rid): rid for rid in run.ids}
    with Reader(bag) as reader:
        for conn, stamp, raw in reader.messages():
            ns, kind = conn.topic.strip("/").split("/")
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if kind == "cmd_vel":
                assert conn.msgtype == ("geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist")
                twist = msg.twist if stamped else msg
                cmd[by_ns[ns]].append((stamp, twist.linear.x, twist.linear.y))
                if stamped:
                    assert msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 == pytest.approx(stamp * 1e-9)
            else:
                assert conn.msgtype == "nav_msgs/msg/Path"
                plans[by_ns[ns]] = np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses])
    for i, rid in enumerate(run.ids):
        got = np.array(cmd[rid])
        np.testing.assert_array_equal(got[:, 0], np.round(run.t * 1e9))  # message times follow the timeline
        np.testing.assert_array_equal(got[:, 1:], run.cmd[:, i])  # every command, bit for bit
        np.testing.assert_array_equal(plans[rid], run.z_d[:, i])
    # A second, independent reader decodes the same MCAP file.
    seen = 0
    with open(next(bag.glob("*.mcap")), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages():
            if channel.topic == "/red_1/cmd_vel":
                twist = decoded.twist if stamped else decoded
                assert (twist.linear.x, twist.linear.y) == tuple(run.cmd[seen, 1])
                seen += 1
    assert seen == len(run.t)


def test_ros_names_are_valid():
    assert namespace("red/0") == "red_0" and namespace("red team/3") == "red_team_3" and namespace("9x/1") == "g_9x_1"


def test_show_file_round_trip(run_dir, tmp_path):
    run = read_run_folder(run_dir)
    doc = json.loads(get_exporter("show").write(run, tmp_path / "show.json").read_text())
    assert doc["format"] == "massgame.show/1" and len(doc["robots"]) == 6
    blue1 = next(r for r in doc["robots"] if r["id"] == "blue/1")
    np.testing.assert_array_equal(np.array(blue1["position"]), run.z[:, 4])
    np.testing.assert_array_equal(np.array(blue1["velocity_command"]), run.cmd[:, 4])
    assert blue1["home"] == run.z[0, 4].tolist() and blue1["t"] == run.t.tolist()


def test_robot_csv_zip_round_trip(run_dir, tmp_path):
    run = read_run_folder(run_dir)
    with zipfile.ZipFile(get_exporter("robot-csv").write(run, tmp_path / "robots.zip")) as zf:
        assert zf.read("FORMAT").decode().strip() == "massgame.robot-csv/1"
        rows = list(csv.reader(io.StringIO(zf.read("red_2.csv").decode())))
    assert rows[0] == ["t", "x", "y", "vx", "vy"]
    values = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(values[:, 1:3], run.z[:, 2])
    np.testing.assert_array_equal(values[:, 3:5], run.v[:, 2])


def test_long_csv_export_is_the_timeline(run_dir, tmp_path):
    out = get_exporter("csv").write(read_run_folder(run_dir), tmp_path / "t.csv")
    assert out.read_bytes() == (run_dir / "timeline.csv").read_bytes()


def limited(**limits):
    sc = core.load_scenario(SCENARIOS / "experiment.json")
    return dataclasses.replace(sc, robot=RobotLimits(**limits), duration=60.0)


def test_commands_beyond_the_limits_are_flagged_with_robots_and_amounts():
    run = core.simulate(limited(max_speed=0.05, max_accel=0.05, max_jerk=0.5))
    summary = core.summarize(run)
    flags = summary["flags"]
    speed = [f for f in flags if f["check"] == "limit:speed"]
    assert speed and all(f["value"] > 0.05 for f in speed) and "over the robots' limit of 0.05" in speed[0]["detail"]
    cmd = np.hypot(*run.command_velocity().transpose(2, 0, 1))
    k, i = np.unravel_index(np.argmax(cmd), cmd.shape)
    worst = max(speed, key=lambda f: f["value"])
    assert worst["value"] == pytest.approx(cmd.max()) and worst["t_start"] <= run.t[k] <= worst["t_end"]
    assert run.swarm.robot_id(int(i)) in worst["robots"]
    assert any(f["check"] == "limit:accel" for f in flags) and any(f["check"] == "limit:jerk" for f in flags)
    assert summary["limits"]["max_speed"]["ok"] is False


def test_saturation_keeps_every_command_within_the_limits():
    run = core.simulate(limited(max_speed=0.05, max_accel=0.05, saturate=True))
    speed = np.hypot(*run.command_velocity().transpose(2, 0, 1))
    accel = np.hypot(*run.u.transpose(2, 0, 1))
    assert speed.max() <= 0.05 * (1 + 1e-12) and accel.max() <= 0.05 * (1 + 1e-12)
    summary = core.summarize(run)
    assert summary["limits"]["max_speed"]["ok"] and summary["limits"]["max_accel"]["ok"]
    assert not [f for f in summary["flags"] if f["check"].startswith("limit:")]
    saturated = [f for f in summary["flags"] if f["check"] == "saturated"]
    assert saturated and saturated[0]["severity"] == "warning"  # the flag says when clipping was active


def test_saturate_clips_accel_then_speed():
    u = np.array([[3.0, 4.0], [0.0, 0.1]])
    v = np.array([[0.0, 0.0], [0.5, 0.0]])
    out, changed = saturate(u, v, RobotLimits(max_accel=1.0, max_speed=0.5), 0.1)
    assert np.hypot(*out[0]) == pytest.approx(1.0) and changed.tolist() == [True, True]
    assert np.hypot(*(v[1] + 0.1 * out[1])) == pytest.approx(0.5)


def test_report_renders_the_figures_and_tables(run_dir, tmp_path):
    out = get_exporter("report").write(read_run_folder(run_dir), tmp_path / "report.html")
    page = out.read_text()
    for alt in ("mixup", "distance", "tracking", "paths"):
        assert f'alt="{alt}" src="data:image/png;base64,' in page
    assert page.count("<table>") >= 3 and "Robot limits" in page and "(6) mix-up" in page
    import base64

    png = page.split('alt="paths" src="data:image/png;base64,')[1].split('"')[0]
    assert base64.b64decode(png)[:8] == b"\x89PNG\r\n\x1a\n"


REGISTRY_PROBE = """
import json
from core.files.exporters import EXPORTERS
from app.cli import build_parser
export = build_parser()._subparsers._group_actions[0].choices["export"]
formats = next(a.choices for a in export._actions if a.dest == "format")
print(json.dumps({"registered": list(EXPORTERS), "cli": list(formats)}))
"""


def test_the_registry_is_whole_on_first_import_and_the_cli_lists_its_formats():
    """A fresh interpreter that imports the package and nothing else sees every exporter (no format module
    has to be imported first to register itself), and ``massgame export --format`` offers what it lists."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", REGISTRY_PROBE], cwd=SCENARIOS.parent, capture_output=True,
                         text=True, check=True)  # fmt: skip
    seen = json.loads(out.stdout)
    assert sorted(seen["registered"]) == ["csv", "report", "robot-csv", "rosbag", "show"]
    assert seen["cli"] == [name for name in seen["registered"] if name != "report"]  # the report: `massgame report`
