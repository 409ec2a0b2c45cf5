"""ROS 2 bag export: a rosbag2 folder in MCAP storage, written with the pure-Python ``rosbags``.

Per robot ``<group>_<index>``: ``/<ns>/cmd_vel`` (geometry_msgs/msg/Twist, or TwistStamped with
``stamped``) at every control step, linear.x/y the velocity command, and ``/<ns>/plan``
(nav_msgs/msg/Path, one message at t = 0) with the robot's desired trajectory. Message times are
the timeline's times (from t = 0 s); the plan's frame is ``map``.
"""

from __future__ import annotations

import re
import shutil
from pathlib import Path

from core.files.exporters.base import Exporter
from core.files.run_folder import RunFolder

ROSBAG_FORMAT = "massgame.rosbag2/1"
FRAME = "map"


def namespace(rid: str) -> str:
    """A valid ROS 2 name for a robot id: ``red team/3`` -> ``red_team_3`` (letters first)."""
    group, index = rid.rsplit("/", 1)
    name = re.sub(r"[^A-Za-z0-9_]", "_", group)
    if not name or not name[0].isalpha():
        name = "g_" + name
    return f"{name}_{index}"


def _stamp(types, t: float):
    sec = int(t // 1)
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def write_rosbag(run: RunFolder, out: Path, *, stamped: bool = False, **_: object) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    T = store.types
    twist_t = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
    Twist, Vector3 = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/Vector3"]
    Header = T["std_msgs/msg/Header"]
    PoseStamped, Pose, Point, Quaternion = (
        T["geometry_msgs/msg/PoseStamped"], T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"],
        T["geometry_msgs/msg/Quaternion"],
    )  # fmt: skip
    PathMsg = T["nav_msgs/msg/Path"]
    zero = Vector3(x=0.0, y=0.0, z=0.0)
    tmp = out.with_name(out.name + ".tmp")
    if tmp.exists():
        shutil.rmtree(tmp)
    with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        for batch in run.robot_batches():  # one pass over the timeline per batch of robots
            for j, i in enumerate(batch.robots):
                rid = run.ids[i]
                ns = namespace(rid)
                cmd_conn = writer.add_connection(f"/{ns}/cmd_vel", twist_t, typestore=store)
                plan_conn = writer.add_connection(f"/{ns}/plan", "nav_msgs/msg/Path", typestore=store)
                poses = [
                    PoseStamped(
                        header=Header(stamp=_stamp(T, float(t)), frame_id=FRAME),
                        pose=Pose(
                            position=Point(x=float(batch.z_d[k, j, 0]), y=float(batch.z_d[k, j, 1]), z=0.0),
                            orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                        ),
                    )
                    for k, t in enumerate(batch.t)
                ]
                plan = PathMsg(header=Header(stamp=_stamp(T, 0.0), frame_id=FRAME), poses=poses)
                writer.write(plan_conn, 0, store.serialize_cdr(plan, "nav_msgs/msg/Path"))
                for k, t in enumerate(batch.t):
                    linear = Vector3(x=float(batch.cmd[k, j, 0]), y=float(batch.cmd[k, j, 1]), z=0.0)
                    twist = Twist(linear=linear, angular=zero)
                    if stamped:
                        msg = T[twist_t](header=Header(stamp=_stamp(T, float(t)), frame_id=ns), twist=twist)
                    else:
                        msg = twist
                    writer.write(cmd_conn, int(round(float(t) * 1e9)), store.serialize_cdr(msg, twist_t))
    if out.exists():
        shutil.rmtree(out)
    tmp.rename(out)
    mcap = next(out.glob("*.mcap"))  # rosbags names the file after the folder it was written in
    if mcap.stem != out.name:
        mcap.rename(out / f"{out.name}.mcap")
        meta = out / "metadata.yaml"
        meta.write_text(meta.read_text().replace(mcap.name, f"{out.name}.mcap"))
    return out


ROSBAG = Exporter("rosbag", ROSBAG_FORMAT, "", write_rosbag, "rosbag2 (MCAP) with cmd_vel and plan per robot")
